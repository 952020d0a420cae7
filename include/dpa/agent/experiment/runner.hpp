// Running a grid: trials in parallel threads, every cycle's row written to the results CSV at once
// (atomically, in grid order), resuming a folder where it stopped, and stopping cleanly on Ctrl-C.
#pragma once

#include <algorithm>
#include <atomic>
#include <csignal>
#include <cstdio>
#include <signal.h>  // sigaction (POSIX)
#include <exception>
#include <filesystem>
#include <functional>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include <fmt/format.h>

#include "dpa/core/archive.hpp"
#include "dpa/core/error.hpp"
#include "dpa/core/parallel.hpp"
#include "dpa/agent/experiment/grid.hpp"
#include "dpa/agent/experiment/results.hpp"

namespace dpa::agent {

// ---------------------------------------------------------------------------------------------
// Running
// ---------------------------------------------------------------------------------------------

namespace detail {

// Constant-initialised, lock-free: the one thing a signal handler may touch.
inline std::atomic<bool> sigint_raised{false};
inline std::atomic<bool>& sigint_flag() { return sigint_raised; }

extern "C" inline void on_sigint(int) { sigint_raised.store(true); }

// Installs a SIGINT handler for its lifetime that only raises a flag (the runner then stops after
// the cycles in progress). SA_RESETHAND: a second Ctrl-C gets the default action and ends the
// process at once; the CSV on disk is still whole because it is only ever replaced by rename.
class SigintGuard {
public:
  explicit SigintGuard(bool enabled) : enabled_(enabled) {
    if (!enabled_) return;
    sigint_flag().store(false);
    struct sigaction action {};
    action.sa_handler = on_sigint;
    sigemptyset(&action.sa_mask);
    action.sa_flags = SA_RESETHAND;
    ::sigaction(SIGINT, &action, &previous_);
  }
  ~SigintGuard() {
    if (enabled_) ::sigaction(SIGINT, &previous_, nullptr);
  }
  SigintGuard(const SigintGuard&) = delete;
  SigintGuard& operator=(const SigintGuard&) = delete;

private:
  bool enabled_;
  struct sigaction previous_ {};
};

static_assert(std::atomic<bool>::is_always_lock_free, "the SIGINT flag must be lock-free to be signal-safe");

}  // namespace detail

// A trial's state after one of its cycles, as the trial saved it (agent/experiment/checkpoint.hpp).
struct TrialCheckpoint {
  int cycle = -1;
  std::string state;
};

// Where a trial sends its cycles. report() returns false when the runner wants the trial to stop
// (Ctrl-C, a stop request, another trial's failure): the trial should return promptly. A trial that
// can save its state passes it with each row; the runner writes it before the row, and a resumed
// trial finds it in resume() and goes on at the cycle after it (otherwise it starts at cycle 0).
class CycleSink {
public:
  using Report = std::function<bool(int, const CycleRecord&, const std::string*)>;
  CycleSink(Report report, const std::vector<std::string>& columns, std::optional<TrialCheckpoint> resume = {},
            bool checkpoints = false)
      : report_(std::move(report)), columns_(&columns), resume_(std::move(resume)), checkpoints_(checkpoints) {}
  CycleRecord record() const { return CycleRecord(*columns_); }
  bool report(int cycle, const CycleRecord& record) { return report_(cycle, record, nullptr); }
  bool report(int cycle, const CycleRecord& record, const std::string& state) { return report_(cycle, record, &state); }
  // Whether the runner keeps checkpoints (RunnerConfig::checkpoints): without, a trial need not save its state.
  bool checkpoints() const { return checkpoints_; }
  // The state saved after the trial's last checkpointed cycle, when the run resumes from one.
  const std::optional<TrialCheckpoint>& resume() const { return resume_; }

private:
  Report report_;
  const std::vector<std::string>* columns_;
  std::optional<TrialCheckpoint> resume_;
  bool checkpoints_;
};

struct RunnerConfig {
  std::filesystem::path out;  // the experiment folder (created if missing)
  Shard shard{};
  // Trials at once (0 = std::thread::hardware_concurrency()); with more than one, each trial's
  // OpenMP loops get hardware_concurrency() / threads threads (at least 1).
  int threads = 0;
  bool handle_sigint = true;
  const std::atomic<bool>* stop = nullptr;  // an extra stop request (tests, embedding programs)
  // Called after each new row, under the runner's lock (e.g. io::Progress::advance).
  std::function<void(const Run&, int cycle)> on_cycle{};
  // Called once before the runs start with the rows already done for this shard (resume).
  std::function<void(long long rows_done, long long rows_total)> on_start{};
  // Keep each trial's last checkpoint in <out>/checkpoints/ (removed when the trial completes), so
  // that a killed trial resumes at its next cycle instead of cycle 0.
  bool checkpoints = true;
  // Called after a cycle's checkpoint is written and before its row (tests stop a trial there).
  std::function<void(const Run&, int cycle)> after_checkpoint{};
};

namespace detail {

inline constexpr const char* checkpoint_tag = "dpa experiment checkpoint 1";

inline std::filesystem::path checkpoint_path(const std::filesystem::path& out, const Run& run) {
  return out / "checkpoints" / fmt::format("{}-{}-trial{}.bin", run.domain, run.strategy, run.trial);
}

// A checkpoint file: what grid and run it belongs to, the cycle, that cycle's row and the trial's state.
inline std::string checkpoint_file(const Grid& grid, const Run& run, int cycle, const std::vector<std::string>& row,
                                   const std::string& state) {
  ArchiveWriter ar;
  ar(std::string(checkpoint_tag), fnv1a64(grid.describe()), run.domain, run.strategy, run.trial, run.seed, cycle, row,
     state);
  return ar.take();
}

struct CheckpointFile {
  int cycle = -1;
  std::vector<std::string> row;
  std::string state;
};

inline CheckpointFile read_checkpoint_file(const std::filesystem::path& path, const Grid& grid, const Run& run) {
  const std::string bytes = read_text(path);
  ArchiveReader ar(bytes, path.string());
  std::string tag, domain, strategy;
  std::uint64_t grid_hash = 0, seed = 0;
  int trial = -1;
  CheckpointFile f;
  ar(tag);
  if (tag != checkpoint_tag) ar.corrupt("not a dpa experiment checkpoint");
  ar(grid_hash, domain, strategy, trial, seed, f.cycle, f.row, f.state);
  if (!ar.done()) ar.corrupt("bytes after the end");
  if (grid_hash != fnv1a64(grid.describe()) || domain != run.domain || strategy != run.strategy || trial != run.trial ||
      seed != run.seed)
    fail("{}: a checkpoint of another grid or run (domain {} strategy {} trial {}); delete it to recompute that trial",
         path.string(), domain, strategy, trial);
  if (f.cycle < 0 || f.cycle >= grid.cycles || f.row.size() != grid.columns.size())
    ar.corrupt(fmt::format("cycle {} with {} values for a grid of {} cycles and {} columns", f.cycle, f.row.size(),
                           grid.cycles, grid.columns.size()));
  return f;
}

}  // namespace detail

struct RunnerSummary {
  long long rows_total = 0;     // runs in this shard × cycles
  long long rows_resumed = 0;   // found on disk
  long long rows_written = 0;   // new in this session
  int runs_skipped = 0;         // complete on disk, not run
  bool interrupted = false;     // stopped before finishing (Ctrl-C or stop request)
  std::filesystem::path results;
  bool complete() const { return rows_resumed + rows_written == rows_total; }
};

// Runs the grid's runs of one shard. `trial(run, sink)` runs one trial and reports every cycle
// 0..cycles-1 through the sink. Results go to <out>/<shard file>, rewritten atomically after every
// new row and sorted in grid order, so the file does not depend on thread count or timing.
template <typename Trial>
RunnerSummary run_grid(const Grid& grid, Trial&& trial, const RunnerConfig& config) {
  grid.validate();
  namespace fs = std::filesystem;
  if (config.out.empty()) fail("run_grid: no output folder given");
  std::error_code ec;
  fs::create_directories(config.out, ec);
  if (ec || !fs::is_directory(config.out))
    fail("{}: cannot create the output folder ({})", config.out.string(), ec ? ec.message() : "not a folder");
  const fs::path sidecar = config.out / "grid.txt";
  const fs::path results_path = config.out / config.shard.file_name();

  // Refuse to mix grids: a folder's results belong to the grid its grid.txt describes.
  if (fs::exists(sidecar)) {
    const auto existing = detail::read_text(sidecar);
    if (existing != grid.describe()) {
      const Grid other = parse_grid(existing, sidecar.string());
      const auto out = config.out.string();
      auto recorded = [](const std::string& build) { return build.empty() ? std::string("not recorded") : build; };
      const auto diff = differing_fields(other, grid);
      if (diff == std::vector<std::string>{"build"})
        fail("{}: holds results of another build ({}, this program is {}), whose models may differ; use a new --out "
             "folder",
             out, recorded(other.build), recorded(grid.build));
      if (diff.empty())  // the same fields, another text (e.g. its comment was edited)
        fail("{}: its grid.txt differs from this grid's description; use a new --out folder", out);
      // Every field that differs, and the two values of the one-line fields a user most often changes.
      std::string values;
      if (other.settings != grid.settings)
        values += fmt::format("; settings there '{}', here '{}'", other.settings, grid.settings);
      if (other.build != grid.build)
        values += fmt::format("; build there {}, here {}", recorded(other.build), recorded(grid.build));
      std::string names;  // "trials, settings and build"
      for (std::size_t i = 0; i < diff.size(); ++i)
        names += (i == 0 ? "" : i + 1 == diff.size() ? " and " : ", ") + diff[i];
      fail("{}: holds the results of another grid (its {} differ{}: see {}); use a new --out folder", out, names,
           values, sidecar.string());
    }
  } else {
    for (const auto& entry : fs::directory_iterator(config.out)) {
      const auto name = entry.path().filename().string();
      if (name.starts_with("results") && name.ends_with(".csv"))
        fail("{}: holds {} but no grid.txt, so its grid is unknown; refusing to resume into it", config.out.string(), name);
    }
    detail::write_atomically(sidecar, grid.describe());
  }

  // Results of another slicing (a whole run beside shards, or shards of another count) would not be
  // resumed from but computed again beside them: refuse. Shards k/n of one n may share a folder.
  for (const auto& entry : fs::directory_iterator(config.out)) {
    const auto name = entry.path().filename().string();
    int k = 0, n = 0;
    char tail = 0;
    const bool shard_file = std::sscanf(name.c_str(), "results-%d-of-%d.cs%c", &k, &n, &tail) == 3 && tail == 'v';
    const bool other = name == "results.csv" ? !config.shard.whole() : shard_file && n != config.shard.count;
    if (other)
      fail("{}: holds {}, the results of {}, and this is {}; run each slicing in a folder of its own and join them "
           "with merge",
           config.out.string(), name, shard_file ? fmt::format("shard {}/{}", k, n) : std::string("a run without --shard"),
           config.shard.whole() ? std::string("a run without --shard")
                                : fmt::format("shard {}/{}", config.shard.index, config.shard.count));
  }
  Results results(grid);
  if (fs::exists(results_path)) results.parse_csv(detail::read_text(results_path), results_path.string());

  auto runs = runs_of(grid, config.shard);
  RunnerSummary summary;
  summary.results = results_path;
  summary.rows_total = static_cast<long long>(runs.size()) * grid.cycles;
  std::vector<Run> todo;
  for (auto& r : runs) {
    const int d = detail::position_of(grid.domains, r.domain), s = detail::position_of(grid.strategies, r.strategy);
    int present = 0;
    for (int c = 0; c < grid.cycles; ++c) present += results.contains({d, s, r.trial, c});
    summary.rows_resumed += present;
    r.resume_from = results.cycles_present(d, s, r.trial);
    if (r.resume_from == grid.cycles) {
      ++summary.runs_skipped;
      fs::remove(detail::checkpoint_path(config.out, r), ec);  // left by a kill after the last row
    } else {
      todo.push_back(r);
    }
  }
  if (config.checkpoints && !todo.empty()) {
    fs::create_directories(config.out / "checkpoints", ec);
    if (ec || !fs::is_directory(config.out / "checkpoints"))
      fail("{}: cannot create the checkpoint folder ({})", (config.out / "checkpoints").string(),
           ec ? ec.message() : "not a folder");
  }
  if (config.on_start) config.on_start(summary.rows_resumed, summary.rows_total);

  detail::SigintGuard guard(config.handle_sigint);
  std::atomic<bool> failed{false};
  auto stop_requested = [&] {
    return failed.load() || (config.handle_sigint && detail::sigint_flag().load()) || (config.stop && config.stop->load());
  };
  std::mutex mutex;
  std::exception_ptr first_error;
  std::atomic<std::size_t> next{0};

  const unsigned hw = std::max(1u, std::thread::hardware_concurrency());
  const std::size_t threads =
      std::min<std::size_t>(todo.size(), config.threads > 0 ? static_cast<std::size_t>(config.threads) : hw);
  // Trials side by side share the cores: each worker's OpenMP loops (the learners' own included)
  // get an equal share of them rather than a team of all cores each (core/parallel.hpp says why).
  const int share = threads > 1 ? std::max(1, static_cast<int>(hw / threads)) : 0;
  auto worker = [&] {
    const ThreadLimit limit(share);
    while (!stop_requested()) {
      const std::size_t i = next++;
      if (i >= todo.size()) return;
      const Run& run = todo[i];
      const int d = detail::position_of(grid.domains, run.domain);
      const int s = detail::position_of(grid.strategies, run.strategy);
      int reported = 0;
      const fs::path checkpoint = detail::checkpoint_path(config.out, run);
      std::optional<TrialCheckpoint> resume;
      auto add_row = [&](int cycle, std::vector<std::string> values, const std::string& source) {
        const Results::Key key{d, s, run.trial, cycle};
        if (results.contains(key)) return;
        results.insert(key, std::move(values), source);
        detail::write_atomically(results_path, results.to_csv());
        ++summary.rows_written;
        if (config.on_cycle) config.on_cycle(run, cycle);
      };
      CycleSink::Report report = [&](int cycle, const CycleRecord& record, const std::string* state) {
            if (reported == 0 && resume && cycle == resume->cycle + 1) reported = cycle;  // resumed at its checkpoint
            if (cycle != reported)
              fail("trial reported cycle {} after {} cycles (cycles must come in order 0, 1, ...)", cycle, reported);
            ++reported;
            auto values = record.values();
            // The checkpoint first, holding the row: a kill between the two loses nothing.
            if (state && config.checkpoints) {
              detail::write_atomically(checkpoint, detail::checkpoint_file(grid, run, cycle, values, *state));
              if (config.after_checkpoint) config.after_checkpoint(run, cycle);
            }
            std::lock_guard lock(mutex);
            add_row(cycle, std::move(values), "trial");
            return !stop_requested();
          };
      try {
        // A checkpoint whose earlier rows are all present is resumed from (its own row added if missing).
        if (config.checkpoints && fs::exists(checkpoint)) {
          auto f = detail::read_checkpoint_file(checkpoint, grid, run);
          std::lock_guard lock(mutex);
          if (f.cycle <= results.cycles_present(d, s, run.trial)) {
            add_row(f.cycle, std::move(f.row), checkpoint.string());
            resume = TrialCheckpoint{f.cycle, std::move(f.state)};
          }
        }
        if (resume && resume->cycle + 1 == grid.cycles) {
          reported = grid.cycles;
        } else {
          CycleSink sink(report, grid.columns, resume, config.checkpoints);
          trial(run, sink);
        }
        if (reported < grid.cycles && !stop_requested())
          fail("trial returned after {} of {} cycles without being asked to stop", reported, grid.cycles);
        std::error_code removed;  // a checkpoint left behind is only space: the next run removes it
        if (reported == grid.cycles) fs::remove(checkpoint, removed);
      } catch (...) {
        std::lock_guard lock(mutex);
        if (!first_error) {
          try {
            throw;
          } catch (const std::exception& e) {
            first_error = std::make_exception_ptr(
                Error(fmt::format("run domain={} strategy={} trial={} seed={}: {}", run.domain, run.strategy, run.trial,
                                  run.seed, e.what())));
          } catch (...) {
            first_error = std::current_exception();
          }
        }
        failed.store(true);
      }
    }
  };

  if (threads <= 1) {
    worker();
  } else {
    std::vector<std::thread> pool;
    for (std::size_t t = 0; t < threads; ++t) pool.emplace_back(worker);
    for (auto& t : pool) t.join();
  }
  fs::remove(config.out / "checkpoints", ec);  // only when empty: every trial completed
  if (first_error) std::rethrow_exception(first_error);
  summary.interrupted = !summary.complete();
  return summary;
}

}  // namespace dpa::agent
