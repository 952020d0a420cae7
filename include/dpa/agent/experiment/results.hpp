// An experiment's rows: one cycle's metrics (CycleRecord), the results table keyed by run and cycle
// with its CSV form, reading a folder's results, and merging the results files of shards.
#pragma once

#include <algorithm>
#include <charconv>
#include <compare>
#include <cstddef>
#include <filesystem>
#include <map>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include <fmt/format.h>

#include "dpa/core/error.hpp"
#include "dpa/agent/experiment/grid.hpp"

namespace dpa::agent {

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

}  // namespace detail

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
    const int i = detail::position_of(*columns_, column);
    if (i < 0) fail("CycleRecord: no column '{}' in the grid", column);
    values_[static_cast<std::size_t>(i)] = std::move(text);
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
    if (fresh) return;
    // The same cycle twice (two runs of one shard, a resumed run): it must agree in everything but
    // the wall times (columns time_*), which no two runs share; the first row's times are kept.
    for (std::size_t c = 0; c < values.size(); ++c)
      if (!grid_.columns[c].starts_with("time_") && it->second[c] != values[c])
        fail("{}: two different rows for domain {} strategy {} trial {} cycle {} (column {}: {} and {})", source,
             grid_.domains[key.domain], grid_.strategies[key.strategy], key.trial, key.cycle, grid_.columns[c],
             it->second[c], values[c]);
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
                                 std::to_string(grid_.seed_of(grid_.domains[static_cast<std::size_t>(k.domain)],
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
    bool header_seen = false;
    detail::for_each_line(text, [&](std::string_view line, std::size_t line_no) {
      if (line.empty()) return;
      const std::string where = fmt::format("{}:{}", source, line_no);
      auto fields = detail::csv_split(line, where);
      if (!header_seen) {
        if (fields != header())
          fail("{}: the header does not match the grid's columns (expected '{}')", where, fmt::join(header(), ","));
        header_seen = true;
        return;
      }
      if (fields.size() != header().size())
        fail("{}: {} fields, the header has {}", where, fields.size(), header().size());
      auto find = [&](const std::vector<std::string>& names, const std::string& name, const char* what) {
        const int i = detail::position_of(names, name);
        if (i < 0) fail("{}: {} '{}' is not in the grid", where, what, name);
        return i;
      };
      auto integer = [&](const std::string& s, const char* what) {
        const auto v = detail::parse_integer<int>(s);
        if (!v) fail("{}: {} '{}' is not an integer", where, what, s);
        return *v;
      };
      Key k{find(grid_.domains, fields[0], "domain"), find(grid_.strategies, fields[1], "strategy"),
            integer(fields[2], "trial"), integer(fields[4], "cycle")};
      if (k.trial < 0 || k.trial >= grid_.trials) fail("{}: trial {} is outside 0..{}", where, k.trial, grid_.trials - 1);
      if (k.cycle < 0 || k.cycle >= grid_.cycles) fail("{}: cycle {} is outside 0..{}", where, k.cycle, grid_.cycles - 1);
      const auto seed = std::to_string(grid_.seed_of(fields[0], fields[1], k.trial));
      if (fields[3] != seed) fail("{}: seed {} is not this grid's seed {} for the run", where, fields[3], seed);
      insert(k, std::vector<std::string>(fields.begin() + 5, fields.end()), where);
    });
    if (!header_seen) fail("{}: empty file (no header)", source);
  }

  // The value of a column for one row, as a number (throws naming the row if it is not one).
  double number(const Key& key, std::string_view column) const {
    const int i = detail::position_of(grid_.columns, column);
    if (i < 0) fail("Results: no column '{}'", column);
    const auto& text = rows_.at(key)[static_cast<std::size_t>(i)];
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

}  // namespace dpa::agent
