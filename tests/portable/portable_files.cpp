// The library's file input and output without POSIX (DPA_NO_POSIX: the standard library alone, as on
// a system without <unistd.h>): a dataset written atomically reads back the same, and a directory or
// a missing file given as input is refused with a message naming it. Exits 0 when all hold.
#define DPA_NO_POSIX 1
#include <cstdio>
#include <filesystem>
#include <string>

#include <dpa/core/csv.hpp>
#include <dpa/ppddl/parser.hpp>

namespace fs = std::filesystem;

namespace {
int failures = 0;
void expect(bool ok, const std::string& what) {
  if (!ok) {
    std::fprintf(stderr, "portable_files: FAILED: %s\n", what.c_str());
    ++failures;
  }
}
template <typename F>
void expect_refusal(F&& f, const std::string& needle, const std::string& what) {
  try {
    f();
    expect(false, what + " (no error)");
  } catch (const dpa::Error& e) {
    expect(std::string(e.what()).find(needle) != std::string::npos, what + ": message '" + e.what() + "'");
  }
}
}  // namespace

int main(int argc, char** argv) {
  static_assert(!DPA_POSIX_FILES && !DPA_MEMORY_ADVICE, "DPA_NO_POSIX must switch the POSIX paths off");
  const fs::path dir = argc > 1 ? fs::path(argv[1]) : fs::temp_directory_path() / "dpa-portable-files";
  fs::remove_all(dir);
  fs::create_directories(dir);

  dpa::TransitionData data(2);
  data.append(0, dpa::State{{0.25, 0.5}}, dpa::State{{0.75, 0.5}}, -1.0);
  data.append(1, dpa::State{{0.75, 0.5}}, dpa::State{{0.75, 1.0}}, -2.0);
  const fs::path file = dir / "transitions.csv";
  dpa::csv::write_transitions(data, file);
  const auto back = dpa::csv::read_transitions(file);
  expect(back.size() == 2, "two rows read back");
  expect(back.size() == 2 && back.next_state(0)(0) == 0.75 && back.mask(1) == dpa::Mask{1}, "rows read back as written");
  int leftovers = 0;
  for (const auto& entry : fs::directory_iterator(dir)) leftovers += entry.path().filename() != "transitions.csv";
  expect(leftovers == 0, "no temporary file left beside the written one");

  expect_refusal([&] { dpa::csv::read_transitions(dir); }, "is a directory", "a directory as input");
  expect_refusal([&] { dpa::csv::read_transitions(dir / "none.csv"); }, "none.csv", "a missing input");
  expect_refusal([&] { dpa::ppddl::read_domain(dir); }, "is a directory", "a directory as a PPDDL input");
  fs::remove_all(dir);
  if (failures == 0) std::puts("portable_files: standard-library file input and output hold");
  return failures == 0 ? 0 : 1;
}
