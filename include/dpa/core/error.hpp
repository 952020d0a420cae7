// dpa::Error: the one exception type every bad input ends in.
// The message always names the input (file, line, column; option id, row; parameter) and the fault,
// so that a user can fix their data without reading the library's source.
#pragma once

#include <stdexcept>
#include <string>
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

}  // namespace dpa
