// What every example program does at its edges, in one place: checks its input files, output folders
// and option values before it computes (a mistake found after an hour of work wastes the hour), and
// turns every failure into one line "program: message" and exit status 1 instead of an abort.
#pragma once

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <exception>
#include <filesystem>
#include <new>
#include <string>
#include <string_view>
#include <system_error>

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <fmt/format.h>

#include <dpa/core/error.hpp>
#include <dpa/detail/regular_file.hpp>

namespace dpa_examples {

namespace fs = std::filesystem;

// Refuses an input that is not a regular file: a missing path, a folder, a device, or a FIFO (which
// would block the program forever on its first read). `what` names the input ("transitions").
inline void require_input_file(const fs::path& path, std::string_view what) {
  struct stat info {};
  if (path.empty()) dpa::fail("{}: no file given", what);
  if (::stat(path.c_str(), &info) != 0) {
    if (errno == ENOENT || errno == ENOTDIR) dpa::fail("{} {}: does not exist", what, path.string());
    dpa::fail("{} {}: cannot be read ({})", what, path.string(), std::strerror(errno));
  }
  if (!S_ISREG(info.st_mode))
    dpa::fail("{} {}: is {}, not a regular file", what, path.string(), dpa::detail::file_kind(info.st_mode));
  if (::access(path.c_str(), R_OK) != 0) dpa::fail("{} {}: cannot be read ({})", what, path.string(), std::strerror(errno));
}

namespace detail {

// The first existing ancestor of `path` (itself included) that is not a folder, or an empty path.
inline fs::path non_folder_on_the_way(const fs::path& path) {
  fs::path prefix;
  for (const auto& part : path) {
    prefix /= part;
    struct stat info {};
    if (::stat(prefix.c_str(), &info) != 0) return {};  // from here on nothing exists yet
    if (!S_ISDIR(info.st_mode)) return prefix;
  }
  return {};
}

inline std::string_view kind_of(const fs::path& path) {
  struct stat info {};
  return ::stat(path.c_str(), &info) == 0 ? dpa::detail::file_kind(info.st_mode) : std::string_view("missing");
}

}  // namespace detail

// Creates the output folder (and its parents) and proves it writable by creating and removing a
// probe file. Refuses a path that is a file or lies under one, and a folder that cannot be created
// (a read-only mount) or written. `option` names the setting in the message ("--out").
inline void prepare_output_folder(const fs::path& dir, std::string_view option) {
  if (dir.empty()) dpa::fail("{}: no output folder given", option);
  if (const fs::path blocker = detail::non_folder_on_the_way(dir); !blocker.empty()) {
    if (blocker == dir) dpa::fail("{} {}: is {}, not a folder", option, dir.string(), detail::kind_of(dir));
    dpa::fail("{} {}: {} is {}, not a folder", option, dir.string(), blocker.string(), detail::kind_of(blocker));
  }
  std::error_code ec;
  fs::create_directories(dir, ec);
  if (ec) dpa::fail("{} {}: cannot create the folder ({})", option, dir.string(), ec.message());
  const fs::path probe = dir / fmt::format(".dpa-write-test-{}", ::getpid());
  const int fd = ::open(probe.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0600);
  if (fd < 0) dpa::fail("{} {}: the folder is not writable ({})", option, dir.string(), std::strerror(errno));
  ::close(fd);
  ::unlink(probe.c_str());
}

// An output file: its folder is prepared as above, and the path itself must not be a folder.
inline void prepare_output_file(const fs::path& file, std::string_view option) {
  if (file.empty()) dpa::fail("{}: no output file given", option);
  struct stat info {};
  if (::stat(file.c_str(), &info) == 0 && S_ISDIR(info.st_mode))
    dpa::fail("{} {}: is a directory, not a file", option, file.string());
  prepare_output_folder(file.has_parent_path() ? file.parent_path() : fs::path("."), option);
}

// Refuses an option value below `minimum`; `meaning` says what the values mean ("0 = all cores").
template <typename T>
void require_at_least(std::string_view option, T value, T minimum, std::string_view meaning = {}) {
  if (!(value >= minimum))
    dpa::fail("{} {}: must be >= {}{}", option, value, minimum, meaning.empty() ? "" : fmt::format(" ({})", meaning));
}

// The message of a failure as one line: without the program's name when the message already starts
// with it (it would read "abstract: abstract: ..."), line breaks folded into "; ".
inline std::string one_line(std::string_view program, std::string message) {
  const std::string prefix = std::string(program) + ": ";
  while (message.rfind(prefix, 0) == 0) message.erase(0, prefix.size());
  while (!message.empty() && (message.back() == '\n' || message.back() == '\r')) message.pop_back();
  std::string out;
  for (char c : message) {
    if (c == '\n') out += "; ";
    else if (c != '\r') out += c;
  }
  return out;
}

// Runs a program's body and returns its exit status. Every exception ends as one line
// "program: message" on stderr and status 1, so no failure aborts the process (an uncaught
// std::filesystem::error would, after all the work was done).
template <typename Body>
int guarded_main(std::string_view program, Body&& body) noexcept {
  std::string message;
  try {
    return body();
  } catch (const std::bad_alloc&) {
    message = "out of memory";
  } catch (const std::exception& e) {
    message = e.what();
  } catch (...) {
    message = "unknown error (an exception that is not a std::exception)";
  }
  try {
    std::fflush(stdout);
    fmt::print(stderr, "{}: {}\n", program, one_line(program, std::move(message)));
  } catch (...) {
  }
  return 1;
}

}  // namespace dpa_examples
