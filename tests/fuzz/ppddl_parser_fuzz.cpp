// The libFuzzer target for the PPDDL parser. Any input must either be refused with dpa::Error or give
// a model whose text is a fixed point of write∘parse; a crash, a hang, another exception or a changed
// text is a bug. The same entry point backs the corpus ctest (corpus_main.cpp) when libFuzzer is absent.
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <string_view>

#include <dpa/ppddl/parser.hpp>
#include <dpa/ppddl/writer.hpp>

namespace {

[[noreturn]] void broken(const char* what, const std::string& text) {
  std::fprintf(stderr, "ppddl fuzz: %s\n--- text ---\n%s\n", what, text.c_str());
  std::abort();
}

// Writing what was parsed must succeed, and parsing that text must give the same text again.
template <typename Model, typename Parse>
void check_fixed_point(const Model& model, Parse parse) {
  std::string first = dpa::ppddl::to_text(model);  // a parsed model is always writable
  Model again;
  try {
    again = parse(first);
  } catch (const dpa::Error& e) {
    broken(e.what(), first);
  }
  if (dpa::ppddl::to_text(again) != first) broken("write(parse(write(m))) != write(m)", first);
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  std::string_view text(reinterpret_cast<const char*>(data), size);
  try {
    auto domain = dpa::ppddl::parse_domain(text, "fuzz");
    check_fixed_point(domain, [](const std::string& t) { return dpa::ppddl::parse_domain(t, "rewritten"); });
  } catch (const dpa::Error&) {
  }
  try {
    auto problem = dpa::ppddl::parse_problem(text, "fuzz");
    check_fixed_point(problem, [](const std::string& t) { return dpa::ppddl::parse_problem(t, "rewritten"); });
  } catch (const dpa::Error&) {
  }
  return 0;
}
