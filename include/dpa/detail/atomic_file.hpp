// Writing a whole file atomically: the text goes to a temporary file beside the target, which is then
// renamed over it, so a reader (or a crash) never sees half a file and a failure leaves none behind.
// One implementation for every layer that writes files (datasets, PPDDL, SVG, experiment results).
#pragma once

#include <atomic>
#include <filesystem>
#include <fstream>
#include <string_view>
#include <system_error>

#include <fmt/format.h>
#include <unistd.h>

#include "dpa/core/error.hpp"

namespace dpa::detail {

inline void write_file_atomically(const std::filesystem::path& path, std::string_view text) {
  // Unique per process and call, so that writers started together in one folder (experiment shards)
  // never write through each other's temporary file.
  static std::atomic<unsigned> counter{0};
  auto tmp = path;
  tmp += fmt::format(".tmp.{}.{}", ::getpid(), counter++);
  std::error_code ignored;
  {
    std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
    if (!out) fail("{}: cannot open for writing", path.string());
    out.write(text.data(), static_cast<std::streamsize>(text.size()));
    out.flush();
    if (!out) {
      out.close();
      std::filesystem::remove(tmp, ignored);
      fail("{}: write error (disk full?)", path.string());
    }
  }
  std::error_code ec;
  std::filesystem::rename(tmp, path, ec);
  if (ec) {
    std::filesystem::remove(tmp, ignored);
    fail("{}: cannot move the written file into place ({})", path.string(), ec.message());
  }
}

}  // namespace dpa::detail
