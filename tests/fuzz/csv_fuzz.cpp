// The libFuzzer target for the dataset CSV reader. Any input must either be refused with dpa::Error
// or give a table whose formatted text is a fixed point of format∘parse; a crash, a hang, another
// exception or a changed text is a bug. The same entry point backs the CSV corpus ctest
// (corpus_main.cpp) when libFuzzer is absent.
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <string_view>

#include <dpa/core/csv.hpp>

namespace {

[[noreturn]] void broken(const char* what, const std::string& text) {
  std::fprintf(stderr, "csv fuzz: %s\n--- text ---\n%s\n", what, text.c_str());
  std::abort();
}

// Formatting what was parsed and parsing that text again must give the same text.
template <typename Format, typename Parse>
void check_fixed_point(const std::string& first, Format format, Parse parse) {
  try {
    if (format(parse(first)) != first) broken("format(parse(format(t))) != format(t)", first);
  } catch (const dpa::Error& e) {
    broken(e.what(), first);
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  std::string_view text(reinterpret_cast<const char*>(data), size);
  try {
    const auto t = dpa::csv::parse_transitions(text, "fuzz");
    check_fixed_point(dpa::csv::format_transitions(t), [](const auto& d) { return dpa::csv::format_transitions(d); },
                      [](const std::string& s) { return dpa::csv::parse_transitions(s, "rewritten"); });
  } catch (const dpa::Error&) {
  }
  try {
    const auto i = dpa::csv::parse_initiation(text, "fuzz");
    check_fixed_point(dpa::csv::format_initiation(i), [](const auto& d) { return dpa::csv::format_initiation(d); },
                      [](const std::string& s) { return dpa::csv::parse_initiation(s, "rewritten"); });
  } catch (const dpa::Error&) {
  }
  return 0;
}
