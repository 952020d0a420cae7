// Runs the PPDDL parser over files, without libFuzzer: every argument is a file or a folder of files.
//   dpa_ppddl_corpus --expect-error DIR   each file must be refused with a dpa::Error whose message
//                                         starts with "<file>:<line>:<column>: " (files named
//                                         problem-* are read as problems, the rest as domains)
//   dpa_ppddl_corpus FILE...              each file goes through the fuzz target's checks
#include <algorithm>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <regex>
#include <string>
#include <vector>

#include <dpa/ppddl/parser.hpp>

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size);

namespace {

std::string slurp(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

bool refused_with_position(const std::filesystem::path& path) {
  std::string text = slurp(path);
  std::string source = path.filename().string();
  try {
    if (source.rfind("problem-", 0) == 0)
      dpa::ppddl::parse_problem(text, source);
    else
      dpa::ppddl::parse_domain(text, source);
  } catch (const dpa::Error& e) {
    std::string message = e.what();
    static const std::regex positioned(R"(^[^:]+:[0-9]+:[0-9]+: .+)");
    bool ok = message.rfind(source + ":", 0) == 0 && std::regex_match(message, positioned);
    std::printf("%s %s\n", ok ? "ok  " : "FAIL", message.c_str());
    return ok;
  }
  std::printf("FAIL %s: parsed without an error\n", source.c_str());
  return false;
}

}  // namespace

int main(int argc, char** argv) {
  bool expect_error = false;
  std::vector<std::filesystem::path> files;
  for (int i = 1; i < argc; ++i) {
    std::string arg = argv[i];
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
    std::fprintf(stderr, "dpa_ppddl_corpus: no input files\n");
    return 2;
  }
  int failures = 0;
  for (const auto& f : files) {
    std::string text = slurp(f);
    // The fuzz target aborts on a property violation; for broken files it must just return.
    LLVMFuzzerTestOneInput(reinterpret_cast<const std::uint8_t*>(text.data()), text.size());
    if (expect_error && !refused_with_position(f)) ++failures;
  }
  std::printf("%zu files, %d failures\n", files.size(), failures);
  return failures == 0 ? 0 : 1;
}
