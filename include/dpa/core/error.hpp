// dpa::Error: the one exception type every bad input ends in.
// The message always names the input (file, line, column; option id, row; parameter) and the fault,
// so that a user can fix their data without reading the library's source.
#pragma once

#include <cstddef>
#include <stdexcept>
#include <string>
#include <string_view>
#include <utility>

#include <fmt/format.h>

namespace dpa {

class Error : public std::runtime_error {
public:
  explicit Error(std::string message) : std::runtime_error(std::move(message)) {}

  // Error{"where", "what"} formats as "where: what".
  Error(const std::string& where, const std::string& what) : std::runtime_error(where + ": " + what) {}
};

// Throws dpa::Error with a fmt-formatted message; keeps call sites to one line.
template <typename... Args>
[[noreturn]] void fail(fmt::format_string<Args...> format, Args&&... args) {
  throw Error(fmt::format(format, std::forward<Args>(args)...));
}

// A piece of the input quoted in a message: at most `limit` bytes of it, each byte a terminal would
// mangle (control bytes, non-ASCII, backslash) written as \xNN, and "... (N bytes)" when cut, so
// that a 10 MB field or a binary file neither floods nor garbles the message.
inline std::string excerpt(std::string_view text, std::size_t limit = 80) {
  std::string out;
  const std::size_t shown = text.size() < limit ? text.size() : limit;
  out.reserve(shown + 16);
  for (std::size_t i = 0; i < shown; ++i) {
    const auto byte = static_cast<unsigned char>(text[i]);
    if (byte < 0x20 || byte >= 0x7f || byte == '\\')
      out += fmt::format("\\x{:02x}", byte);
    else
      out += static_cast<char>(byte);
  }
  if (shown < text.size()) out += fmt::format("... ({} bytes)", text.size());
  return out;
}

}  // namespace dpa
