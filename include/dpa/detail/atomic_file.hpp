// Writing a whole file atomically: the text goes to a temporary file beside the target, which is then
// renamed over it, so a reader (or a crash) never sees half a file and a failure leaves none behind.
// One implementation for every layer that writes files (datasets, PPDDL, SVG, experiment results).
#pragma once

#include <atomic>
#include <filesystem>
#include <fstream>
#include <string>
#include <string_view>
#include <system_error>
#include <vector>

#include <fmt/format.h>

#include "dpa/core/error.hpp"
#include "dpa/detail/platform.hpp"

#if DPA_POSIX_FILES
#include <unistd.h>
#else
#include <chrono>
#endif

namespace dpa::detail {

// Distinguishes this process's temporary files from another's: the process id, or without POSIX the
// start time in nanoseconds.
inline unsigned long long process_tag() {
#if DPA_POSIX_FILES
  return static_cast<unsigned long long>(::getpid());
#else
  static const auto tag = static_cast<unsigned long long>(std::chrono::steady_clock::now().time_since_epoch().count());
  return tag;
#endif
}

// Writes `text` to a fresh temporary file beside `path` and returns its name; on failure removes it
// and throws dpa::Error naming `path`.
inline std::filesystem::path write_temporary(const std::filesystem::path& path, std::string_view text) {
  // Unique per process and call, so that writers started together in one folder (experiment shards)
  // never write through each other's temporary file.
  static std::atomic<unsigned> counter{0};
  auto tmp = path;
  tmp += fmt::format(".tmp.{}.{}", process_tag(), counter++);
  std::error_code ignored;
  std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
  if (!out) fail("{}: cannot open for writing", path.string());
  out.write(text.data(), static_cast<std::streamsize>(text.size()));
  out.flush();
  if (!out) {
    out.close();
    std::filesystem::remove(tmp, ignored);
    fail("{}: write error (disk full?)", path.string());
  }
  out.close();
  if (!out) {
    std::filesystem::remove(tmp, ignored);
    fail("{}: write error (disk full?)", path.string());
  }
  return tmp;
}

// Renames a complete temporary file over its target (atomic within one filesystem).
inline void move_into_place(const std::filesystem::path& tmp, const std::filesystem::path& path) {
  std::error_code ec, ignored;
  std::filesystem::rename(tmp, path, ec);
  if (ec) {
    std::filesystem::remove(tmp, ignored);
    fail("{}: cannot move the written file into place ({})", path.string(), ec.message());
  }
}

inline void write_file_atomically(const std::filesystem::path& path, std::string_view text) {
  move_into_place(write_temporary(path, text), path);
}

// Files that belong together (a model's domain, problem and description): every text is written to
// its temporary file first, and only when all are complete are they renamed into place, so a failure
// while writing (a full disk) leaves every target as it was. Only a failing rename, after the data is
// safely written, can leave some targets new and others old.
struct OutputFile {
  std::filesystem::path path;
  std::string text;
};

inline void write_files_atomically(const std::vector<OutputFile>& files) {
  std::vector<std::filesystem::path> written;
  std::error_code ignored;
  try {
    for (const auto& f : files) written.push_back(write_temporary(f.path, f.text));
  } catch (...) {
    for (const auto& tmp : written) std::filesystem::remove(tmp, ignored);
    throw;
  }
  for (std::size_t k = 0; k < files.size(); ++k) {
    try {
      move_into_place(written[k], files[k].path);
    } catch (...) {
      for (std::size_t rest = k + 1; rest < written.size(); ++rest) std::filesystem::remove(written[rest], ignored);
      throw;
    }
  }
}

}  // namespace dpa::detail
