// What an experiment is: the grid of domains × strategies × trials × cycles, the runs it holds and
// their seeds, slices of it for batch systems (shards), and its description in a folder's grid.txt.
#pragma once

#include <algorithm>
#include <charconv>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <map>
#include <optional>
#include <sstream>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include <fmt/format.h>

#include "dpa/core/error.hpp"
#include "dpa/core/random.hpp"
#include "dpa/detail/atomic_file.hpp"

namespace dpa::agent {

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
  // Strategies that take another strategy's run seeds (strategy, the one whose seeds it takes), so
  // that a new strategy pairs with an old one trial by trial from the same start (compare_paired);
  // empty for most grids (grid.txt then has no seed_as line).
  std::vector<std::pair<std::string, std::string>> seed_as;

  void validate() const;
  // The seed of one run (run_seed of the strategy's seed_as name).
  std::uint64_t seed_of(std::string_view domain, std::string_view strategy, int trial) const;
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

// Calls visit(line, number) for each line of `text` (numbers from 1), without its line break.
template <typename Visit>
void for_each_line(std::string_view text, Visit&& visit) {
  std::size_t pos = 0, number = 0;
  while (pos < text.size()) {
    std::size_t end = text.find('\n', pos);
    if (end == std::string_view::npos) end = text.size();
    std::string_view line = text.substr(pos, end - pos);
    pos = end + 1;
    if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
    visit(line, ++number);
  }
}

// The whole of `text` as an integer, or nullopt (empty, a sign or digit missing, anything after).
template <typename T>
std::optional<T> parse_integer(std::string_view text) {
  T v{};
  auto [ptr, ec] = std::from_chars(text.data(), text.data() + text.size(), v);
  if (text.empty() || ec != std::errc{} || ptr != text.data() + text.size()) return std::nullopt;
  return v;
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
      const auto v = detail::parse_integer<int>(part);
      if (!v) fail("--shard '{}': expected k/n with whole numbers, e.g. 2/8", text);
      return *v;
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
        if (shard.contains(index)) out.push_back({index, d, s, t, grid.seed_of(d, s, t), grid.cycles, 0});
  return out;
}


namespace detail {

// The position of `name` in `names` (a grid's domains, strategies or columns), or -1.
inline int position_of(const std::vector<std::string>& names, std::string_view name) {
  const auto it = std::find(names.begin(), names.end(), name);
  return it == names.end() ? -1 : static_cast<int>(it - names.begin());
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
  for (const auto& [strategy, as] : seed_as) {
    detail::check_name(strategy, "strategy");
    detail::check_name(as, "strategy");
    if (strategy.find('=') != std::string::npos || as.find('=') != std::string::npos)
      fail("Grid: seed_as names '{}' and '{}' must not hold '='", strategy, as);
  }
  if (build.find_first_of("\n\r") != std::string::npos) fail("Grid: build must be one line");
}

inline std::uint64_t Grid::seed_of(std::string_view domain, std::string_view strategy, int trial) const {
  for (const auto& [s, as] : seed_as)
    if (s == strategy) return run_seed(seed, domain, as, trial);
  return run_seed(seed, domain, strategy, trial);
}

inline std::string Grid::describe() const {
  std::string aliases;
  for (const auto& [s, as] : seed_as) aliases += fmt::format("{}{}={}", aliases.empty() ? "" : " ", s, as);
  return fmt::format(
             "# dpa experiment grid: results in this folder belong to this grid only\n"
             "domains: {}\nstrategies: {}\ntrials: {}\ncycles: {}\nseed: {}\n",
             detail::join_names(domains), detail::join_names(strategies), trials, cycles, seed) +
         (aliases.empty() ? std::string() : fmt::format("seed_as: {}\n", aliases)) +
         fmt::format("columns: {}\nsettings: {}\n", detail::join_names(columns), settings) +
         (build.empty() ? std::string() : fmt::format("build: {}\n", build));
}

// The fields in which two grids differ, in grid.txt order: "domains", "strategies", "trials",
// "cycles", "seed", "seed_as", "columns", "settings", "build".
inline std::vector<std::string> differing_fields(const Grid& a, const Grid& b) {
  std::vector<std::string> out;
  if (a.domains != b.domains) out.emplace_back("domains");
  if (a.strategies != b.strategies) out.emplace_back("strategies");
  if (a.trials != b.trials) out.emplace_back("trials");
  if (a.cycles != b.cycles) out.emplace_back("cycles");
  if (a.seed != b.seed) out.emplace_back("seed");
  if (a.seed_as != b.seed_as) out.emplace_back("seed_as");
  if (a.columns != b.columns) out.emplace_back("columns");
  if (a.settings != b.settings) out.emplace_back("settings");
  if (a.build != b.build) out.emplace_back("build");
  return out;
}

// Parses a grid.txt sidecar (the inverse of Grid::describe).
inline Grid parse_grid(std::string_view text, const std::string& source) {
  Grid g;
  std::map<std::string, std::string> kv;
  detail::for_each_line(text, [&](std::string_view line, std::size_t line_no) {
    if (line.empty() || line[0] == '#') return;
    const auto colon = line.find(": ");
    const auto bare = line.size() > 0 && line.back() == ':';
    if (colon == std::string_view::npos && !bare) fail("{}:{}: expected 'key: value'", source, line_no);
    const std::string key(bare && colon == std::string_view::npos ? line.substr(0, line.size() - 1) : line.substr(0, colon));
    kv[key] = bare && colon == std::string_view::npos ? std::string() : std::string(line.substr(colon + 2));
  });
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
  auto integer = [&]<typename T>(const char* key, T) {
    const auto s = get(key);
    const auto v = detail::parse_integer<T>(s);
    if (!v) fail("{}: '{}' is not a number: '{}'", source, key, s);
    return *v;
  };
  g.domains = names(get("domains"));
  g.strategies = names(get("strategies"));
  g.trials = integer("trials", int{});
  g.cycles = integer("cycles", int{});
  g.seed = integer("seed", std::uint64_t{});
  g.columns = names(get("columns"));
  g.settings = get("settings");
  if (auto it = kv.find("build"); it != kv.end()) g.build = it->second;  // optional: older folders lack it
  if (auto it = kv.find("seed_as"); it != kv.end())
    for (const auto& pair : names(it->second)) {
      const auto eq = pair.find('=');
      if (eq == std::string::npos || eq == 0 || eq + 1 == pair.size())
        fail("{}: seed_as entry '{}' is not strategy=strategy", source, pair);
      g.seed_as.emplace_back(pair.substr(0, eq), pair.substr(eq + 1));
    }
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

}  // namespace dpa::agent
