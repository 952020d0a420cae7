// Runs a fuzz target's reader over files, without libFuzzer: every argument is a file or a folder of
// files. Built once per reader, chosen by DPA_CORPUS_CSV or DPA_CORPUS_PPDDL.
//   <program> --expect-error DIR   each file must be refused with a dpa::Error whose message starts
//                                  with "<file>:<line>" (PPDDL: "<file>:<line>:<column>: "), quotes
//                                  at most a short excerpt (under 400 bytes) and is printable ASCII.
//                                  CSV: files named initiation-* are initiation tables, the rest
//                                  transitions; PPDDL: files named problem-* are problems, the rest domains.
//   <program> FILE...              each file goes through the fuzz target's checks
#include <algorithm>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <regex>
#include <string>
#include <vector>

#if defined(DPA_CORPUS_CSV)
#include <dpa/core/csv.hpp>
#elif defined(DPA_CORPUS_PPDDL)
#include <dpa/ppddl/parser.hpp>
#else
#error "define DPA_CORPUS_CSV or DPA_CORPUS_PPDDL"
#endif

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size);

namespace {

#if defined(DPA_CORPUS_CSV)
constexpr const char* program = "dpa_csv_corpus";
void parse(const std::string& text, const std::string& source) {
  if (source.rfind("initiation-", 0) == 0)
    dpa::csv::parse_initiation(text, source);
  else
    dpa::csv::parse_transitions(text, source);
}
const std::regex positioned(R"(^[^:]+:[0-9]+.*)");
#else
constexpr const char* program = "dpa_ppddl_corpus";
void parse(const std::string& text, const std::string& source) {
  if (source.rfind("problem-", 0) == 0)
    dpa::ppddl::parse_problem(text, source);
  else
    dpa::ppddl::parse_domain(text, source);
}
const std::regex positioned(R"(^[^:]+:[0-9]+:[0-9]+: .+)");
#endif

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
    parse(text, source);
  } catch (const dpa::Error& e) {
    const std::string message = e.what();
    const bool ok = message.rfind(source + ":", 0) == 0 && message.size() < 400 && printable(message) &&
                    std::regex_match(message, positioned);
    std::printf("%s %s\n", ok ? "ok  " : "FAIL", printable(message) ? message.c_str() : "(unprintable message)");
    return ok;
  }
  std::printf("FAIL %s was accepted\n", source.c_str());
  return false;
}

}  // namespace

int main(int argc, char** argv) {
  bool expect_error = false;
  std::vector<std::filesystem::path> files;
  for (int a = 1; a < argc; ++a) {
    const std::string arg = argv[a];
    if (arg == "--expect-error") {
      expect_error = true;
    } else if (std::filesystem::is_directory(arg)) {
      for (const auto& entry : std::filesystem::directory_iterator(arg))
        if (entry.is_regular_file()) files.push_back(entry.path());
    } else {
      files.emplace_back(arg);
    }
  }
  std::sort(files.begin(), files.end());
  if (files.empty()) {
    std::fprintf(stderr, "%s: no input files\n", program);
    return 2;
  }
  int failures = 0;
  for (const auto& f : files) {
    const std::string text = slurp(f);
    // The fuzz target aborts on a property violation; for broken files it must just return.
    LLVMFuzzerTestOneInput(reinterpret_cast<const std::uint8_t*>(text.data()), text.size());
    if (expect_error && !refused_well(f)) ++failures;
  }
  std::printf("%zu files, %d failures\n", files.size(), failures);
  return failures == 0 ? 0 : 1;
}
