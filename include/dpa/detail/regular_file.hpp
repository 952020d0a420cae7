// Opening input files so that only a regular file is ever read: a FIFO, a device or a directory given
// as an input is refused with a message saying what it is, instead of blocking or reading forever.
// One implementation for every reader (datasets, PPDDL, maps) and for the programs' input checks.
#pragma once

#include <cerrno>
#include <cstring>
#include <filesystem>
#include <string>
#include <string_view>
#include <system_error>

#include "dpa/core/error.hpp"
#include "dpa/detail/platform.hpp"

#if DPA_POSIX_FILES
#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>
#else
#include <fstream>
#include <iterator>
#endif

namespace dpa::detail {

#if DPA_POSIX_FILES

// What a path that is not a regular file is, in words for a message.
inline std::string_view file_kind(mode_t mode) {
  if (S_ISDIR(mode)) return "a directory";
  if (S_ISFIFO(mode)) return "a FIFO (named pipe)";
  if (S_ISCHR(mode)) return "a character device";
  if (S_ISBLK(mode)) return "a block device";
  if (S_ISSOCK(mode)) return "a socket";
  if (S_ISREG(mode)) return "a regular file";
  return "not a regular file";
}

// Refuses `path` unless it names a regular file (after symbolic links). Never opens it.
inline void require_regular_file(const std::filesystem::path& path) {
  struct stat info {};
  if (::stat(path.c_str(), &info) != 0) fail("{}: cannot read the file ({})", path.string(), std::strerror(errno));
  if (!S_ISREG(info.st_mode)) fail("{}: is {}, not a regular file", path.string(), file_kind(info.st_mode));
}

// A read-only descriptor of a regular file, closed by its destructor. Opened without blocking and
// checked with fstat, so a FIFO cannot stall the open and a file swapped after a check is still caught.
class RegularFile {
public:
  explicit RegularFile(const std::filesystem::path& path) {
    fd_ = ::open(path.c_str(), O_RDONLY | O_NONBLOCK | O_CLOEXEC);
    if (fd_ < 0) fail("{}: cannot open for reading ({})", path.string(), std::strerror(errno));
    struct stat info {};
    if (::fstat(fd_, &info) != 0) {
      ::close(fd_);
      fail("{}: cannot read the file's status ({})", path.string(), std::strerror(errno));
    }
    if (!S_ISREG(info.st_mode)) {
      ::close(fd_);
      fail("{}: is {}, not a regular file", path.string(), file_kind(info.st_mode));
    }
    size_ = static_cast<std::size_t>(info.st_size);
    path_ = path;
  }
  RegularFile(const RegularFile&) = delete;
  RegularFile& operator=(const RegularFile&) = delete;
  ~RegularFile() { ::close(fd_); }

  int descriptor() const { return fd_; }
  std::size_t size() const { return size_; }

  // The whole contents (the file may have grown or shrunk since it was opened).
  std::string read_all() const {
    std::string text;
    text.resize(size_);
    std::size_t used = 0;
    while (true) {
      if (used == text.size()) text.resize(text.size() + 65536);
      const std::size_t n = read_some(text.data() + used, text.size() - used);
      if (n == 0) break;
      used += n;
    }
    text.resize(used);
    return text;
  }

  // Reads up to `capacity` bytes from where the last read stopped into `out`; 0 at the end.
  std::size_t read_some(char* out, std::size_t capacity) const {
    while (true) {
      const ssize_t n = ::read(fd_, out, capacity);
      if (n < 0 && errno == EINTR) continue;
      if (n < 0) fail("{}: reading failed ({})", path_.string(), std::strerror(errno));
      return static_cast<std::size_t>(n);
    }
  }

private:
  int fd_ = -1;
  std::size_t size_ = 0;
  std::filesystem::path path_;
};

#else  // the standard library only: the type is checked before opening (a FIFO still cannot block it)

inline std::string_view file_kind(std::filesystem::file_type type) {
  using std::filesystem::file_type;
  switch (type) {
    case file_type::directory: return "a directory";
    case file_type::fifo: return "a FIFO (named pipe)";
    case file_type::character: return "a character device";
    case file_type::block: return "a block device";
    case file_type::socket: return "a socket";
    case file_type::regular: return "a regular file";
    default: return "not a regular file";
  }
}

inline void require_regular_file(const std::filesystem::path& path) {
  std::error_code ec;
  const auto status = std::filesystem::status(path, ec);
  if (ec) fail("{}: cannot read the file ({})", path.string(), ec.message());
  if (status.type() != std::filesystem::file_type::regular)
    fail("{}: is {}, not a regular file", path.string(), file_kind(status.type()));
}

class RegularFile {
public:
  explicit RegularFile(const std::filesystem::path& path) : path_(path) {
    require_regular_file(path);
    in_.open(path, std::ios::binary);
    if (!in_) fail("{}: cannot open for reading", path.string());
    std::error_code ec;
    size_ = static_cast<std::size_t>(std::filesystem::file_size(path, ec));
  }
  std::size_t size() const { return size_; }
  std::string read_all() {
    std::string text((std::istreambuf_iterator<char>(in_)), std::istreambuf_iterator<char>());
    if (in_.bad()) fail("{}: reading failed", path_.string());
    return text;
  }
  std::size_t read_some(char* out, std::size_t capacity) {
    in_.read(out, static_cast<std::streamsize>(capacity));
    if (in_.bad()) fail("{}: reading failed", path_.string());
    return static_cast<std::size_t>(in_.gcount());
  }

private:
  std::ifstream in_;
  std::size_t size_ = 0;
  std::filesystem::path path_;
};
#endif

inline std::string read_regular_file(const std::filesystem::path& path) { return RegularFile(path).read_all(); }

}  // namespace dpa::detail
