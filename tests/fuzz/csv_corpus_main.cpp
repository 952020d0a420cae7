// Runs the CSV reader over files, without libFuzzer: every argument is a file or a folder of files.
//   dpa_csv_corpus --expect-error DIR   each file must be refused with a dpa::Error whose message
//                                       starts with "<file>:<line>" (files named initiation-* are
//                                       read as initiation tables, the rest as transitions), quotes
//                                       at most a short excerpt (under 400 bytes) and is printable ASCII
//   dpa_csv_corpus FILE...              each file goes through the fuzz target's checks
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>
#include <vector>

#include <dpa/core/csv.hpp>

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size);

namespace {

std::string slurp(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

bool printable(const std::string& s) {
  for (unsigned char c : s)
    if (c < 0x20 || c >= 0x7f) return false;
  return true;
}

bool refused_well(const std::filesystem::path& path) {
  const std::string text = slurp(path);
  const std::string source = path.filename().string();
  try {
    if (source.rfind("initiation-", 0) == 0)
      dpa::csv::parse_initiation(text, source);
    else
      dpa::csv::parse_transitions(text, source);
  } catch (const dpa::Error& e) {
    const std::string message = e.what();
    const bool ok = message.rfind(source + ":", 0) == 0 && message.size() < 400 && printable(message);
    std::printf("%s %s\n", ok ? "ok  " : "FAIL", printable(message) ? message.c_str() : "(unprintable message)");
    return ok;
  }
  std::printf("FAIL %s was accepted\n", source.c_str());
  return false;
}

std::vector<std::filesystem::path> files_of(const std::filesystem::path& p) {
  std::vector<std::filesystem::path> out;
  if (std::filesystem::is_directory(p)) {
    for (const auto& e : std::filesystem::directory_iterator(p))
      if (e.is_regular_file()) out.push_back(e.path());
  } else {
    out.push_back(p);
  }
  return out;
}

}  // namespace

int main(int argc, char** argv) {
  bool expect_error = false;
  int failures = 0, files = 0;
  for (int a = 1; a < argc; ++a) {
    const std::string arg = argv[a];
    if (arg == "--expect-error") {
      expect_error = true;
      continue;
    }
    for (const auto& f : files_of(arg)) {
      ++files;
      if (expect_error) {
        failures += refused_well(f) ? 0 : 1;
      } else {
        const std::string text = slurp(f);
        LLVMFuzzerTestOneInput(reinterpret_cast<const std::uint8_t*>(text.data()), text.size());
      }
    }
  }
  std::printf("%d files, %d failures\n", files, failures);
  return files > 0 && failures == 0 ? 0 : 1;
}
