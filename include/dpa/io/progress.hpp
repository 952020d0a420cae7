// A progress report for long runs: a redrawn bar with rate and ETA when the stream is a terminal,
// plain timestamped lines (at most one per `line_interval`) when it is a file or a pipe, so that batch
// logs stay readable. Thread-safe: parallel trials may all call advance().
#pragma once

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <functional>
#include <mutex>
#include <string>
#include <string_view>

#include <unistd.h>

#include <fmt/format.h>

#include "dpa/core/error.hpp"

namespace dpa::io {

// "42s", "3m07s", "1h02m": ETA and elapsed time at a glance.
inline std::string format_duration(double seconds) {
  if (!std::isfinite(seconds) || seconds < 0) return "--";
  const auto s = static_cast<long long>(std::llround(seconds));
  if (s < 60) return fmt::format("{}s", s);
  if (s < 3600) return fmt::format("{}m{:02}s", s / 60, s % 60);
  return fmt::format("{}h{:02}m", s / 3600, (s / 60) % 60);
}

struct ProgressConfig {
  enum class Mode { automatic, bar, lines, quiet };
  Mode mode = Mode::automatic;  // automatic: bar if the stream is a terminal, else lines
  int width = 30;               // bar cells
  double line_interval = 10.0;  // seconds between plain lines (the last one is always printed)
  // Seconds since an arbitrary origin; replaceable so that tests control time.
  std::function<double()> clock{};
};

class Progress {
public:
  using Mode = ProgressConfig::Mode;

  // `total` units of work (e.g. cycles of all runs); `label` prefixes every report.
  Progress(long long total, std::string label, std::FILE* stream = stderr, ProgressConfig config = {})
      : total_(total), label_(std::move(label)), stream_(stream), config_(std::move(config)) {
    if (total < 0) fail("Progress: total {} must be >= 0", total);
    if (config_.width < 1) fail("Progress: bar width {} must be >= 1", config_.width);
    if (!config_.clock) {
      config_.clock = [] {
        return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
      };
    }
    if (config_.mode == Mode::automatic)
      config_.mode = stream_ && ::isatty(::fileno(stream_)) ? Mode::bar : Mode::lines;
    start_ = config_.clock();
    last_line_ = start_;
  }

  Progress(const Progress&) = delete;
  Progress& operator=(const Progress&) = delete;
  ~Progress() { finish(); }

  Mode mode() const { return config_.mode; }
  long long done() const {
    std::lock_guard lock(mutex_);
    return done_;
  }

  // Work already done before this session (a resumed experiment): counts towards the bar, not
  // towards the rate, so the ETA is not fooled by the instant "progress" of skipped work.
  void skip(long long units) {
    std::lock_guard lock(mutex_);
    done_ += units;
    skipped_ += units;
  }

  // `units` more done; `note` (e.g. "domain 3 DB trial 2 cycle 7") shows what finished last.
  void advance(long long units = 1, std::string_view note = {}) {
    std::lock_guard lock(mutex_);
    done_ = std::min(total_, done_ + units);
    note_ = note;
    const double now = config_.clock();
    if (config_.mode == Mode::bar) {
      draw_bar(now);
    } else if (config_.mode == Mode::lines && (now - last_line_ >= config_.line_interval || done_ == total_)) {
      last_line_ = now;
      write_line(now);
    }
  }

  // A message that must not be overwritten by the bar (a warning, a finished run).
  void message(std::string_view text) {
    std::lock_guard lock(mutex_);
    if (!stream_ || config_.mode == Mode::quiet) return;
    if (config_.mode == Mode::bar && drawn_) std::fputs("\r\033[K", stream_);
    fmt::print(stream_, "{}\n", text);
    if (config_.mode == Mode::bar && drawn_) draw_bar(config_.clock());
    std::fflush(stream_);
  }

  // Ends the bar's line. Idempotent; the destructor calls it.
  void finish() {
    std::lock_guard lock(mutex_);
    if (finished_) return;
    finished_ = true;
    if (stream_ && config_.mode == Mode::bar && drawn_) {
      std::fputc('\n', stream_);
      std::fflush(stream_);
    }
  }

  // Seconds left at the current rate of this session; NaN before any unit was done.
  double eta() const {
    std::lock_guard lock(mutex_);
    return eta_at(config_.clock());
  }

private:
  double eta_at(double now) const {
    const long long fresh = done_ - skipped_;
    if (fresh <= 0) return std::nan("");
    const double rate = static_cast<double>(fresh) / std::max(now - start_, 1e-9);
    return static_cast<double>(total_ - done_) / rate;
  }

  std::string summary(double now) const {
    const double fraction = total_ > 0 ? static_cast<double>(done_) / static_cast<double>(total_) : 1.0;
    std::string out = fmt::format("{} {}/{} ({:.0f}%) elapsed {} eta {}", label_, done_, total_, 100 * fraction,
                                  format_duration(now - start_), format_duration(eta_at(now)));
    if (!note_.empty()) out += fmt::format(" | {}", note_);
    return out;
  }

  void draw_bar(double now) {
    if (!stream_) return;
    const double fraction = total_ > 0 ? static_cast<double>(done_) / static_cast<double>(total_) : 1.0;
    const int filled = static_cast<int>(std::floor(fraction * config_.width));
    std::string bar(static_cast<std::size_t>(filled), '#');
    bar.resize(static_cast<std::size_t>(config_.width), '.');
    fmt::print(stream_, "\r\033[K[{}] {}", bar, summary(now));
    std::fflush(stream_);
    drawn_ = true;
  }

  void write_line(double now) {
    if (!stream_) return;
    fmt::print(stream_, "{}\n", summary(now));
    std::fflush(stream_);
  }

  long long total_;
  std::string label_;
  std::FILE* stream_;
  ProgressConfig config_;
  mutable std::mutex mutex_;
  long long done_ = 0, skipped_ = 0;
  double start_ = 0, last_line_ = 0;
  std::string note_;
  bool drawn_ = false, finished_ = false;
};

}  // namespace dpa::io
