// The experiment grid runner: domains × strategies × trials × cycles, generic over a callable that
// runs one trial and reports each cycle. Trials run in parallel; every cycle's row lands in a CSV that
// is rewritten atomically, so an interrupted grid (Ctrl-C, a killed job) resumes where it stopped.
#pragma once

#include <algorithm>
#include <atomic>
#include <charconv>
#include <cmath>
#include <csignal>
#include <cstdint>
#include <exception>
#include <filesystem>
#include <fstream>
#include <functional>
#include <map>
#include <mutex>
#include <optional>
#include <sstream>
#include <string>
#include <string_view>
#include <thread>
#include <tuple>
#include <utility>
#include <vector>

#include <unistd.h>

#include <fmt/format.h>

#include "dpa/core/error.hpp"
#include "dpa/core/random.hpp"
#include "dpa/detail/atomic_file.hpp"

namespace dpa::agent {

// ---------------------------------------------------------------------------------------------
// The grid and its runs
// ---------------------------------------------------------------------------------------------

// What an experiment is. Two folders hold results of the same grid iff their descriptions match,
// so everything that changes the numbers belongs here (`settings` carries the protocol's knobs).
struct Grid {
  std::vector<std::string> domains;
  std::vector<std::string> strategies;
  int trials = 10;
  int cycles = 15;
  std::uint64_t seed = 0;            // the experiment seed every run seed derives from
  std::vector<std::string> columns;  // the metrics each cycle reports, in CSV order
  std::string settings;              // free text (one line), e.g. "dpa_eps=4 d_steps=200"
  // The code that produces the rows (one line, e.g. a commit), so that a folder is not resumed by a
  // program whose model differs; empty = not recorded (grid.txt then has no build line).
  std::string build;

  void validate() const;
  // The sidecar text (grid.txt): one `key: value` line per field.
  std::string describe() const;
  long long run_count() const {
    return static_cast<long long>(domains.size()) * static_cast<long long>(strategies.size()) * trials;
  }
};

// One trial of one strategy on one domain.
struct Run {
  int index = 0;  // position in grid order (domain, strategy, trial)
  std::string domain;
  std::string strategy;
  int trial = 0;
  std::uint64_t seed = 0;
  int cycles = 0;
  // The first cycle not yet in the results (0 for a fresh run). A trial that cannot restore its state
  // mid-way simply runs from cycle 0; the runner drops the rows it already has.
  int resume_from = 0;
};

namespace detail {

inline std::uint64_t fnv1a64(std::string_view text) {
  std::uint64_t h = 0xcbf29ce484222325ULL;
  for (unsigned char c : text) h = (h ^ c) * 0x100000001b3ULL;
  return h;
}

}  // namespace detail

// The seed of one run: splitmix64 chained over (experiment seed, FNV-1a(domain), FNV-1a(strategy),
// trial). It depends on the names, not on positions in the grid, so adding a domain or running a
// shard never changes another run's seed, and `run --domain D --strategy S --seed <the CSV's seed>`
// repeats one run alone. splitmix64 makes nearby inputs (trial 3 and 4) give unrelated streams.
inline std::uint64_t run_seed(std::uint64_t experiment_seed, std::string_view domain, std::string_view strategy,
                              int trial) {
  std::uint64_t h = splitmix64(experiment_seed);
  h = splitmix64(h ^ detail::fnv1a64(domain));
  h = splitmix64(h ^ detail::fnv1a64(strategy));
  return splitmix64(h ^ static_cast<std::uint64_t>(trial));
}

// A slice k of n (1-based): runs whose grid index ≡ k-1 (mod n). Round-robin rather than blocks so
// that every shard gets a similar mix of cheap and expensive domains.
struct Shard {
  int index = 1;
  int count = 1;

  static Shard parse(std::string_view text) {
    const auto slash = text.find('/');
    auto number = [&](std::string_view part) {
      int v = 0;
      auto [ptr, ec] = std::from_chars(part.data(), part.data() + part.size(), v);
      if (part.empty() || ec != std::errc{} || ptr != part.data() + part.size())
        fail("--shard '{}': expected k/n with whole numbers, e.g. 2/8", text);
      return v;
    };
    if (slash == std::string_view::npos) fail("--shard '{}': expected k/n, e.g. 2/8", text);
    Shard s{number(text.substr(0, slash)), number(text.substr(slash + 1))};
    if (s.count < 1 || s.index < 1 || s.index > s.count)
      fail("--shard '{}': need 1 <= k <= n", text);
    return s;
  }
  bool whole() const { return count == 1; }
  bool contains(int run_index) const { return run_index % count == index - 1; }
  // The results file of this shard inside the output folder.
  std::string file_name() const {
    return whole() ? std::string("results.csv") : fmt::format("results-{}-of-{}.csv", index, count);
  }
};

inline std::vector<Run> runs_of(const Grid& grid, Shard shard = {}) {
  grid.validate();
  std::vector<Run> out;
  int index = 0;
  for (const auto& d : grid.domains)
    for (const auto& s : grid.strategies)
      for (int t = 0; t < grid.trials; ++t, ++index)
        if (shard.contains(index)) out.push_back({index, d, s, t, run_seed(grid.seed, d, s, t), grid.cycles, 0});
  return out;
}

// ---------------------------------------------------------------------------------------------
// CSV text (RFC 4180 quoting, so that option names such as "(go_left,go_up)" survive)
// ---------------------------------------------------------------------------------------------

namespace detail {

inline std::string csv_field(std::string_view value) {
  if (value.find_first_of(",\"\n\r") == std::string_view::npos) return std::string(value);
  std::string out = "\"";
  for (char c : value) {
    if (c == '"') out += '"';
    out += c;
  }
  return out + '"';
}

// Splits one line; `where` names the file and line for the message.
inline std::vector<std::string> csv_split(std::string_view line, const std::string& where) {
  std::vector<std::string> out(1);
  bool quoted = false;
  for (std::size_t i = 0; i < line.size(); ++i) {
    const char c = line[i];
    if (quoted) {
      if (c == '"' && i + 1 < line.size() && line[i + 1] == '"') {
        out.back() += '"';
        ++i;
      } else if (c == '"') {
        quoted = false;
      } else {
        out.back() += c;
      }
    } else if (c == '"' && out.back().empty()) {
      quoted = true;
    } else if (c == ',') {
      out.emplace_back();
    } else {
      out.back() += c;
    }
  }
  if (quoted) fail("{}: unterminated quoted field", where);
  return out;
}

inline std::string join_names(const std::vector<std::string>& names) {
  std::string out;
  for (const auto& n : names) out += (out.empty() ? "" : " ") + n;
  return out;
}

inline void check_name(const std::string& name, const char* what) {
  if (name.empty()) fail("Grid: empty {} name", what);
  if (name.find_first_of(" \t\n\r,\"") != std::string::npos)
    fail("Grid: {} name '{}' holds a space, comma, quote or line break", what, name);
}

inline std::string read_text(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) fail("{}: cannot open for reading", path.string());
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

// Temp file + rename, with a temp name unique to this process and call, so that shards started at
// the same moment in one folder never write through each other's temporary file.
inline void write_atomically(const std::filesystem::path& path, std::string_view text) {
  dpa::detail::write_file_atomically(path, text);
}

}  // namespace detail

inline void Grid::validate() const {
  if (domains.empty()) fail("Grid: no domains");
  if (strategies.empty()) fail("Grid: no strategies");
  if (trials < 1) fail("Grid: trials = {} (need at least 1)", trials);
  if (cycles < 1) fail("Grid: cycles = {} (need at least 1)", cycles);
  for (const auto& d : domains) detail::check_name(d, "domain");
  for (const auto& s : strategies) detail::check_name(s, "strategy");
  for (const auto* names : {&domains, &strategies}) {
    auto sorted = *names;
    std::sort(sorted.begin(), sorted.end());
    if (auto it = std::adjacent_find(sorted.begin(), sorted.end()); it != sorted.end())
      fail("Grid: '{}' is listed twice", *it);
  }
  for (const auto& c : columns) {
    detail::check_name(c, "column");
    for (const char* key : {"domain", "strategy", "trial", "seed", "cycle"})
      if (c == key) fail("Grid: column '{}' is reserved for the run's key", c);
  }
  if (settings.find_first_of("\n\r") != std::string::npos) fail("Grid: settings must be one line");
  if (build.find_first_of("\n\r") != std::string::npos) fail("Grid: build must be one line");
}

inline std::string Grid::describe() const {
  return fmt::format(
      "# dpa experiment grid: results in this folder belong to this grid only\n"
      "domains: {}\nstrategies: {}\ntrials: {}\ncycles: {}\nseed: {}\ncolumns: {}\nsettings: {}\n",
      detail::join_names(domains), detail::join_names(strategies), trials, cycles, seed,
      detail::join_names(columns), settings) +
         (build.empty() ? std::string() : fmt::format("build: {}\n", build));
}

// ---------------------------------------------------------------------------------------------
// One cycle's metrics
// ---------------------------------------------------------------------------------------------

class CycleRecord {
public:
  explicit CycleRecord(const std::vector<std::string>& columns) : columns_(&columns), values_(columns.size()) {}

  CycleRecord& set(std::string_view column, double value) { return set_text(column, fmt::format("{}", value)); }
  CycleRecord& set(std::string_view column, long long value) { return set_text(column, fmt::format("{}", value)); }
  CycleRecord& set(std::string_view column, int value) { return set(column, static_cast<long long>(value)); }
  CycleRecord& set(std::string_view column, std::size_t value) { return set_text(column, fmt::format("{}", value)); }
  CycleRecord& set(std::string_view column, bool value) { return set(column, value ? 1LL : 0LL); }
  CycleRecord& set(std::string_view column, std::string_view value) {
    if (value.find_first_of("\n\r") != std::string_view::npos)
      fail("CycleRecord: value of column '{}' holds a line break", column);
    return set_text(column, std::string(value));
  }
  CycleRecord& set(std::string_view column, const char* value) { return set(column, std::string_view(value)); }

  // The values in column order; throws naming the first column left unset.
  std::vector<std::string> values() const {
    std::vector<std::string> out;
    for (std::size_t i = 0; i < values_.size(); ++i) {
      if (!values_[i]) fail("CycleRecord: column '{}' was not set", (*columns_)[i]);
      out.push_back(*values_[i]);
    }
    return out;
  }

private:
  CycleRecord& set_text(std::string_view column, std::string text) {
    auto it = std::find(columns_->begin(), columns_->end(), column);
    if (it == columns_->end()) fail("CycleRecord: no column '{}' in the grid", column);
    values_[static_cast<std::size_t>(it - columns_->begin())] = std::move(text);
    return *this;
  }

  const std::vector<std::string>* columns_;
  std::vector<std::optional<std::string>> values_;
};

// ---------------------------------------------------------------------------------------------
// Results tables
// ---------------------------------------------------------------------------------------------

// The rows of a results CSV, keyed by (domain, strategy, trial, cycle) in grid order.
class Results {
public:
  struct Key {
    int domain, strategy, trial, cycle;
    auto operator<=>(const Key&) const = default;
  };

  explicit Results(Grid grid) : grid_(std::move(grid)) { grid_.validate(); }

  const Grid& grid() const { return grid_; }
  std::size_t size() const { return rows_.size(); }
  const std::map<Key, std::vector<std::string>>& rows() const { return rows_; }

  std::vector<std::string> header() const {
    std::vector<std::string> h{"domain", "strategy", "trial", "seed", "cycle"};
    h.insert(h.end(), grid_.columns.begin(), grid_.columns.end());
    return h;
  }

  // Inserts a row of column values; an existing row must be identical (else the data disagree).
  void insert(const Key& key, std::vector<std::string> values, const std::string& source) {
    if (values.size() != grid_.columns.size())
      fail("{}: {} metric values, the grid has {} columns", source, values.size(), grid_.columns.size());
    auto [it, fresh] = rows_.try_emplace(key, values);
    if (!fresh && it->second != values)
      fail("{}: two different rows for domain {} strategy {} trial {} cycle {}", source, grid_.domains[key.domain],
           grid_.strategies[key.strategy], key.trial, key.cycle);
  }

  bool contains(const Key& key) const { return rows_.count(key) != 0; }

  // The number of leading cycles 0..k-1 present for a run.
  int cycles_present(int domain, int strategy, int trial) const {
    int c = 0;
    while (c < grid_.cycles && contains({domain, strategy, trial, c})) ++c;
    return c;
  }

  std::string to_csv() const {
    std::string out;
    auto line = [&](const std::vector<std::string>& fields) {
      for (std::size_t i = 0; i < fields.size(); ++i) out += (i ? "," : "") + detail::csv_field(fields[i]);
      out += '\n';
    };
    line(header());
    for (const auto& [k, values] : rows_) {
      std::vector<std::string> f{grid_.domains[static_cast<std::size_t>(k.domain)],
                                 grid_.strategies[static_cast<std::size_t>(k.strategy)], std::to_string(k.trial),
                                 std::to_string(run_seed(grid_.seed, grid_.domains[static_cast<std::size_t>(k.domain)],
                                                         grid_.strategies[static_cast<std::size_t>(k.strategy)], k.trial)),
                                 std::to_string(k.cycle)};
      f.insert(f.end(), values.begin(), values.end());
      line(f);
    }
    return out;
  }

  // Reads rows of this grid from CSV text; anything that does not fit the grid is an error naming
  // the file and line (a results file of another grid must not be mixed in silently).
  void parse_csv(std::string_view text, const std::string& source) {
    std::size_t pos = 0, line_no = 0;
    bool header_seen = false;
    while (pos < text.size()) {
      std::size_t end = text.find('\n', pos);
      if (end == std::string_view::npos) end = text.size();
      std::string_view line = text.substr(pos, end - pos);
      pos = end + 1;
      ++line_no;
      if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
      if (line.empty()) continue;
      const std::string where = fmt::format("{}:{}", source, line_no);
      auto fields = detail::csv_split(line, where);
      if (!header_seen) {
        if (fields != header())
          fail("{}: the header does not match the grid's columns (expected '{}')", where, fmt::join(header(), ","));
        header_seen = true;
        continue;
      }
      if (fields.size() != header().size())
        fail("{}: {} fields, the header has {}", where, fields.size(), header().size());
      auto find = [&](const std::vector<std::string>& names, const std::string& name, const char* what) {
        auto it = std::find(names.begin(), names.end(), name);
        if (it == names.end()) fail("{}: {} '{}' is not in the grid", where, what, name);
        return static_cast<int>(it - names.begin());
      };
      auto integer = [&](const std::string& s, const char* what) {
        long long v = 0;
        auto [ptr, ec] = std::from_chars(s.data(), s.data() + s.size(), v);
        if (s.empty() || ec != std::errc{} || ptr != s.data() + s.size()) fail("{}: {} '{}' is not an integer", where, what, s);
        return v;
      };
      Key k{find(grid_.domains, fields[0], "domain"), find(grid_.strategies, fields[1], "strategy"),
            static_cast<int>(integer(fields[2], "trial")), static_cast<int>(integer(fields[4], "cycle"))};
      if (k.trial < 0 || k.trial >= grid_.trials) fail("{}: trial {} is outside 0..{}", where, k.trial, grid_.trials - 1);
      if (k.cycle < 0 || k.cycle >= grid_.cycles) fail("{}: cycle {} is outside 0..{}", where, k.cycle, grid_.cycles - 1);
      const auto seed = std::to_string(run_seed(grid_.seed, fields[0], fields[1], k.trial));
      if (fields[3] != seed) fail("{}: seed {} is not this grid's seed {} for the run", where, fields[3], seed);
      insert(k, std::vector<std::string>(fields.begin() + 5, fields.end()), where);
    }
    if (!header_seen) fail("{}: empty file (no header)", source);
  }

  // The value of a column for one row, as a number (throws naming the row if it is not one).
  double number(const Key& key, std::string_view column) const {
    auto it = std::find(grid_.columns.begin(), grid_.columns.end(), column);
    if (it == grid_.columns.end()) fail("Results: no column '{}'", column);
    const auto& text = rows_.at(key)[static_cast<std::size_t>(it - grid_.columns.begin())];
    double v = 0;
    auto [ptr, ec] = std::from_chars(text.data(), text.data() + text.size(), v);
    if (text.empty() || ec != std::errc{} || ptr != text.data() + text.size())
      fail("Results: column '{}' holds '{}', not a number (domain {} trial {} cycle {})", column, text,
           grid_.domains[static_cast<std::size_t>(key.domain)], key.trial, key.cycle);
    return v;
  }

private:
  Grid grid_;
  std::map<Key, std::vector<std::string>> rows_;
};

// Parses a grid.txt sidecar (the inverse of Grid::describe).
inline Grid parse_grid(std::string_view text, const std::string& source) {
  Grid g;
  std::map<std::string, std::string> kv;
  std::size_t pos = 0, line_no = 0;
  while (pos < text.size()) {
    std::size_t end = text.find('\n', pos);
    if (end == std::string_view::npos) end = text.size();
    std::string_view line = text.substr(pos, end - pos);
    pos = end + 1;
    ++line_no;
    if (line.empty() || line[0] == '#') continue;
    const auto colon = line.find(": ");
    const auto bare = line.size() > 0 && line.back() == ':';
    if (colon == std::string_view::npos && !bare) fail("{}:{}: expected 'key: value'", source, line_no);
    const std::string key(bare && colon == std::string_view::npos ? line.substr(0, line.size() - 1) : line.substr(0, colon));
    kv[key] = bare && colon == std::string_view::npos ? std::string() : std::string(line.substr(colon + 2));
  }
  auto get = [&](const char* key) {
    auto it = kv.find(key);
    if (it == kv.end()) fail("{}: no '{}' line", source, key);
    return it->second;
  };
  auto names = [](const std::string& s) {
    std::vector<std::string> out;
    std::istringstream in(s);
    for (std::string w; in >> w;) out.push_back(w);
    return out;
  };
  auto integer = [&](const char* key) {
    const auto s = get(key);
    long long v = 0;
    auto [ptr, ec] = std::from_chars(s.data(), s.data() + s.size(), v);
    if (s.empty() || ec != std::errc{} || ptr != s.data() + s.size()) fail("{}: '{}' is not a number: '{}'", source, key, s);
    return v;
  };
  g.domains = names(get("domains"));
  g.strategies = names(get("strategies"));
  g.trials = static_cast<int>(integer("trials"));
  g.cycles = static_cast<int>(integer("cycles"));
  {
    const auto s = get("seed");
    auto [ptr, ec] = std::from_chars(s.data(), s.data() + s.size(), g.seed);
    if (s.empty() || ec != std::errc{} || ptr != s.data() + s.size()) fail("{}: 'seed' is not a number: '{}'", source, s);
  }
  g.columns = names(get("columns"));
  g.settings = get("settings");
  if (auto it = kv.find("build"); it != kv.end()) g.build = it->second;  // optional: older folders lack it
  try {
    g.validate();
  } catch (const Error& e) {
    fail("{}: {}", source, e.what());
  }
  return g;
}

inline Grid read_grid(const std::filesystem::path& folder) {
  const auto path = folder / "grid.txt";
  if (!std::filesystem::exists(path)) fail("{}: no grid.txt (not an experiment folder)", folder.string());
  return parse_grid(detail::read_text(path), path.string());
}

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

// Where a trial sends its cycles. report() returns false when the runner wants the trial to stop
// (Ctrl-C, a stop request, another trial's failure): the trial should return promptly.
class CycleSink {
public:
  CycleSink(std::function<bool(int, const CycleRecord&)> report, const std::vector<std::string>& columns)
      : report_(std::move(report)), columns_(&columns) {}
  CycleRecord record() const { return CycleRecord(*columns_); }
  bool report(int cycle, const CycleRecord& record) { return report_(cycle, record); }

private:
  std::function<bool(int, const CycleRecord&)> report_;
  const std::vector<std::string>* columns_;
};

struct RunnerConfig {
  std::filesystem::path out;  // the experiment folder (created if missing)
  Shard shard{};
  int threads = 0;  // trials at once; 0 = std::thread::hardware_concurrency()
  bool handle_sigint = true;
  const std::atomic<bool>* stop = nullptr;  // an extra stop request (tests, embedding programs)
  // Called after each new row, under the runner's lock (e.g. io::Progress::advance).
  std::function<void(const Run&, int cycle)> on_cycle{};
  // Called once before the runs start with the rows already done for this shard (resume).
  std::function<void(long long rows_done, long long rows_total)> on_start{};
};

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
      std::string diff;
      if (other.domains != grid.domains) diff = "domains";
      else if (other.strategies != grid.strategies) diff = "strategies";
      else if (other.trials != grid.trials) diff = "trials";
      else if (other.cycles != grid.cycles) diff = "cycles";
      else if (other.seed != grid.seed) diff = "seed";
      else if (other.columns != grid.columns) diff = "columns";
      else if (other.settings != grid.settings) diff = "settings";
      else if (other.build == grid.build) diff = "descriptions";
      else
        fail("{}: holds results of another build ({}, this program is {}), whose models may differ; use a new --out "
             "folder",
             config.out.string(), other.build.empty() ? "not recorded" : other.build,
             grid.build.empty() ? "not recorded" : grid.build);
      fail("{}: holds the results of another grid (its {} differ: see {}); use a new --out folder", config.out.string(),
           diff, sidecar.string());
    }
  } else {
    for (const auto& entry : fs::directory_iterator(config.out)) {
      const auto name = entry.path().filename().string();
      if (name.starts_with("results") && name.ends_with(".csv"))
        fail("{}: holds {} but no grid.txt, so its grid is unknown; refusing to resume into it", config.out.string(), name);
    }
    detail::write_atomically(sidecar, grid.describe());
  }

  Results results(grid);
  if (fs::exists(results_path)) results.parse_csv(detail::read_text(results_path), results_path.string());

  auto runs = runs_of(grid, config.shard);
  RunnerSummary summary;
  summary.results = results_path;
  summary.rows_total = static_cast<long long>(runs.size()) * grid.cycles;
  auto index_of = [](const std::vector<std::string>& names, const std::string& n) {
    return static_cast<int>(std::find(names.begin(), names.end(), n) - names.begin());
  };
  std::vector<Run> todo;
  for (auto& r : runs) {
    const int d = index_of(grid.domains, r.domain), s = index_of(grid.strategies, r.strategy);
    int present = 0;
    for (int c = 0; c < grid.cycles; ++c) present += results.contains({d, s, r.trial, c});
    summary.rows_resumed += present;
    r.resume_from = results.cycles_present(d, s, r.trial);
    if (r.resume_from == grid.cycles) ++summary.runs_skipped;
    else todo.push_back(r);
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

  auto worker = [&] {
    while (!stop_requested()) {
      const std::size_t i = next++;
      if (i >= todo.size()) return;
      const Run& run = todo[i];
      const int d = index_of(grid.domains, run.domain), s = index_of(grid.strategies, run.strategy);
      int reported = 0;
      CycleSink sink(
          [&](int cycle, const CycleRecord& record) {
            if (cycle != reported)
              fail("trial reported cycle {} after {} cycles (cycles must come in order 0, 1, ...)", cycle, reported);
            ++reported;
            auto values = record.values();
            std::lock_guard lock(mutex);
            const Results::Key key{d, s, run.trial, cycle};
            if (!results.contains(key)) {
              results.insert(key, std::move(values), "trial");
              detail::write_atomically(results_path, results.to_csv());
              ++summary.rows_written;
              if (config.on_cycle) config.on_cycle(run, cycle);
            }
            return !stop_requested();
          },
          grid.columns);
      try {
        trial(run, sink);
        if (reported < grid.cycles && !stop_requested())
          fail("trial returned after {} of {} cycles without being asked to stop", reported, grid.cycles);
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

  const unsigned hw = std::max(1u, std::thread::hardware_concurrency());
  const std::size_t threads =
      std::min<std::size_t>(todo.size(), config.threads > 0 ? static_cast<std::size_t>(config.threads) : hw);
  if (threads <= 1) {
    worker();
  } else {
    std::vector<std::thread> pool;
    for (std::size_t t = 0; t < threads; ++t) pool.emplace_back(worker);
    for (auto& t : pool) t.join();
  }
  if (first_error) std::rethrow_exception(first_error);
  summary.interrupted = !summary.complete();
  return summary;
}

// ---------------------------------------------------------------------------------------------
// Merging shards
// ---------------------------------------------------------------------------------------------

struct MergeSummary {
  Grid grid;
  std::size_t rows = 0;
  long long rows_expected = 0;
  std::vector<std::string> incomplete_runs;  // "domain strategy trial" with missing cycles
};

// Joins results files (or folders: every results*.csv in them) of one grid into <out>/results.csv
// and <out>/grid.txt. Every input's folder must hold the same grid.txt; rows present in several
// inputs must agree.
inline MergeSummary merge_results(const std::vector<std::filesystem::path>& inputs, const std::filesystem::path& out) {
  namespace fs = std::filesystem;
  if (inputs.empty()) fail("merge: no input files");
  std::vector<fs::path> files;
  for (const auto& in : inputs) {
    if (fs::is_directory(in)) {
      std::vector<fs::path> found;
      for (const auto& entry : fs::directory_iterator(in)) {
        const auto name = entry.path().filename().string();
        if (name.starts_with("results") && name.ends_with(".csv")) found.push_back(entry.path());
      }
      if (found.empty()) fail("merge: {} holds no results*.csv", in.string());
      std::sort(found.begin(), found.end());
      files.insert(files.end(), found.begin(), found.end());
    } else if (fs::exists(in)) {
      files.push_back(in);
    } else {
      fail("merge: {} does not exist", in.string());
    }
  }
  std::optional<std::string> description;
  std::optional<Results> merged;
  for (const auto& f : files) {
    const auto folder = f.has_parent_path() ? f.parent_path() : fs::path(".");
    const auto sidecar = folder / "grid.txt";
    if (!fs::exists(sidecar)) fail("merge: {} has no grid.txt beside it", f.string());
    const auto text = detail::read_text(sidecar);
    if (!description) {
      description = text;
      merged.emplace(parse_grid(text, sidecar.string()));
    } else if (text != *description) {
      fail("merge: {} belongs to another grid than {} (their grid.txt differ)", f.string(), files.front().string());
    }
    merged->parse_csv(detail::read_text(f), f.string());
  }
  MergeSummary summary{merged->grid(), merged->size(), 0, {}};
  const auto& g = merged->grid();
  summary.rows_expected = g.run_count() * g.cycles;
  for (std::size_t d = 0; d < g.domains.size(); ++d)
    for (std::size_t s = 0; s < g.strategies.size(); ++s)
      for (int t = 0; t < g.trials; ++t) {
        int present = 0;
        for (int c = 0; c < g.cycles; ++c) present += merged->contains({int(d), int(s), t, c});
        if (present < g.cycles) summary.incomplete_runs.push_back(fmt::format("{} {} {}", g.domains[d], g.strategies[s], t));
      }
  std::error_code ec;
  fs::create_directories(out, ec);
  if (ec || !fs::is_directory(out)) fail("{}: cannot create the output folder", out.string());
  const auto out_sidecar = out / "grid.txt";
  if (fs::exists(out_sidecar) && detail::read_text(out_sidecar) != *description)
    fail("merge: {} holds the results of another grid; use a new output folder", out.string());
  detail::write_atomically(out / "results.csv", merged->to_csv());
  if (!fs::exists(out_sidecar)) detail::write_atomically(out_sidecar, *description);
  return summary;
}

inline Results read_results(const std::filesystem::path& folder_or_file) {
  namespace fs = std::filesystem;
  if (!fs::exists(folder_or_file)) fail("{}: does not exist", folder_or_file.string());
  const auto file = fs::is_directory(folder_or_file) ? folder_or_file / "results.csv" : folder_or_file;
  if (!fs::exists(file)) fail("{}: no results.csv (merge the shards first)", folder_or_file.string());
  const auto folder = file.has_parent_path() ? file.parent_path() : fs::path(".");
  Results r(read_grid(folder));
  r.parse_csv(detail::read_text(file), file.string());
  return r;
}

// ---------------------------------------------------------------------------------------------
// Summaries
// ---------------------------------------------------------------------------------------------

// The Wilson score interval for a binomial proportion (k successes in n): unlike mean ± z·se it
// stays inside [0, 1] and does not collapse to zero width at 0/10 or 10/10.
inline std::pair<double, double> wilson_interval(double successes, double n, double z = 1.959963984540054) {
  if (n <= 0) return {0.0, 1.0};
  const double p = successes / n, z2 = z * z;
  const double centre = (p + z2 / (2 * n)) / (1 + z2 / n);
  const double half = z * std::sqrt(p * (1 - p) / n + z2 / (4 * n * n)) / (1 + z2 / n);
  // The exact ends at 0/n and n/n (the formula gives them up to rounding).
  return {successes <= 0 ? 0.0 : std::max(0.0, centre - half), successes >= n ? 1.0 : std::min(1.0, centre + half)};
}

struct CellSummary {
  int trials = 0;        // rows found for this (domain, strategy, cycle)
  double mean = 0;       // mean of the metric over trials
  double low = 0, high = 1;  // 95% Wilson interval of the mean read as a proportion
};

// Per domain, strategy and cycle: the mean over trials of a metric in [0, 1] (e.g. success) with
// its Wilson interval. Indexed [domain][strategy][cycle] in grid order.
inline std::vector<std::vector<std::vector<CellSummary>>> summarize(const Results& results, std::string_view metric) {
  const auto& g = results.grid();
  std::vector<std::vector<std::vector<CellSummary>>> out(
      g.domains.size(), std::vector<std::vector<CellSummary>>(g.strategies.size(), std::vector<CellSummary>(
                                                                                        static_cast<std::size_t>(g.cycles))));
  std::vector<std::vector<std::vector<double>>> sums(
      g.domains.size(), std::vector<std::vector<double>>(g.strategies.size(), std::vector<double>(static_cast<std::size_t>(g.cycles))));
  for (const auto& [k, values] : results.rows()) {
    const double v = results.number(k, metric);
    auto& cell = out[static_cast<std::size_t>(k.domain)][static_cast<std::size_t>(k.strategy)][static_cast<std::size_t>(k.cycle)];
    cell.trials += 1;
    sums[static_cast<std::size_t>(k.domain)][static_cast<std::size_t>(k.strategy)][static_cast<std::size_t>(k.cycle)] += v;
  }
  for (std::size_t d = 0; d < out.size(); ++d)
    for (std::size_t s = 0; s < out[d].size(); ++s)
      for (std::size_t c = 0; c < out[d][s].size(); ++c) {
        auto& cell = out[d][s][c];
        if (cell.trials == 0) continue;
        cell.mean = sums[d][s][c] / cell.trials;
        std::tie(cell.low, cell.high) = wilson_interval(sums[d][s][c], cell.trials);
      }
  return out;
}

}  // namespace dpa::agent
