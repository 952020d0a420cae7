// Label conflicts: variables that the cross-validated selection misses because they matter only in a
// small region. The selection scores a variable by what it adds to the whole training set, so a
// variable that decides the outcome for a few percent of the positives gains less than the
// thresholds, and the precondition then promises that outcome where it does not happen. Here the
// training points are grouped into cells of the selected variables; a cell that holds both labels
// is a conflict the selected variables cannot resolve, and a candidate variable that splits such cells
// (a threshold with the labels on either side, a gap between them) clearly more often than the same
// variable shuffled within each cell is added, the most useful first, until none qualifies.
// A cell is a run of each selected variable's values with no gap of `gap` in it, not a fixed grid:
// one situation's values spread (a lever's angle over 0.15, a floor's height over a few pixels), and a
// grid would cut it into cells too small to hold both labels.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <map>
#include <utility>
#include <vector>

#include <Eigen/Core>

#include "dpa/core/error.hpp"
#include "dpa/core/random.hpp"
#include "dpa/core/types.hpp"

namespace dpa::learn {

struct ConflictConfig {
  double gap = 0.02;           // values this far apart lie in different cells (states are in [0, 1])
  Index min_per_label = 2;     // a cell counts as a conflict with at least this many of each label
  double purity = 0.9;         // a split resolves a cell when it recalls this share of each label
  Index min_resolved = 4;      // ... and a variable is added when it resolves this many points of each label
  int permutations = 8;        // shuffles of the candidate within each cell, for the chance baseline
  double over_chance = 3.0;    // resolved points must be at least this multiple of the baseline's
};

struct ConflictReport {
  Index conflict_cells = 0;   // before any addition
  Index conflict_points = 0;
  std::vector<int> added;     // in the order they were added
};

namespace detail {

// The run of each value of variable `v`: sorted, a new run starts where a value lies at least `gap`
// above the previous one.
inline std::vector<std::int64_t> value_runs(const Points& X, int v, double gap) {
  const Index n = X.cols();
  std::vector<Index> order(static_cast<std::size_t>(n));
  for (Index i = 0; i < n; ++i) order[static_cast<std::size_t>(i)] = i;
  std::sort(order.begin(), order.end(), [&](Index a, Index b) { return X(v, a) < X(v, b); });
  std::vector<std::int64_t> run(static_cast<std::size_t>(n), 0);
  std::int64_t k = 0;
  for (std::size_t r = 1; r < order.size(); ++r) {
    if (X(v, order[r]) - X(v, order[r - 1]) >= gap) ++k;
    run[static_cast<std::size_t>(order[r])] = k;
  }
  return run;
}

// Points (column indices) per cell of `features`, only the cells holding both labels with at least
// min_per_label of each.
inline std::vector<std::vector<Index>> conflict_cells(const Points& X, const Labels& y, const std::vector<int>& features,
                                                      const ConflictConfig& config) {
  std::vector<std::vector<std::int64_t>> runs;
  for (int f : features) runs.push_back(value_runs(X, f, config.gap));
  std::map<std::vector<std::int64_t>, std::vector<Index>> cells;
  std::vector<std::int64_t> key(features.size());
  for (Index i = 0; i < X.cols(); ++i) {
    for (std::size_t a = 0; a < features.size(); ++a) key[a] = runs[a][static_cast<std::size_t>(i)];
    cells[key].push_back(i);
  }
  std::vector<std::vector<Index>> out;
  for (auto& [k, rows] : cells) {
    Index pos = 0;
    for (Index i : rows) pos += y(i) == 1;
    const Index neg = static_cast<Index>(rows.size()) - pos;
    if (pos >= config.min_per_label && neg >= config.min_per_label) out.push_back(std::move(rows));
  }
  return out;
}

// The best threshold on the values for the labels (either orientation); the points it classifies
// correctly, per label, when it recalls at least `purity` of each label (a cell of many negatives
// and few positives is not resolved by calling everything negative) and the values on either side of
// it are at least `gap` apart; else {0, 0}.
inline std::pair<Index, Index> resolved_by_split(std::vector<std::pair<double, int>> vl, double purity, double gap) {
  std::sort(vl.begin(), vl.end());
  const auto n = static_cast<Index>(vl.size());
  Index total_pos = 0;
  for (const auto& [v, l] : vl) total_pos += l;
  const Index total_neg = n - total_pos;
  std::pair<Index, Index> best{0, 0};
  Index pos_below = 0;
  for (Index k = 1; k < n; ++k) {  // split between k-1 and k
    pos_below += vl[static_cast<std::size_t>(k - 1)].second;
    if (vl[static_cast<std::size_t>(k)].first - vl[static_cast<std::size_t>(k - 1)].first < gap) continue;
    const Index neg_below = k - pos_below;
    // positives below: correct = pos_below + negatives above; positives above: the converse.
    const std::pair<Index, Index> low{pos_below, total_neg - neg_below}, high{total_pos - pos_below, neg_below};
    for (const auto& c : {low, high})
      if (double(c.first) >= purity * double(total_pos) && double(c.second) >= purity * double(total_neg) &&
          c.first + c.second > best.first + best.second)
        best = c;
  }
  return best;
}

// Points of each label that candidate v resolves over the cells; with `rng`, v shuffled within each cell.
inline std::pair<Index, Index> resolved_points(const Points& X, const Labels& y, const std::vector<std::vector<Index>>& cells,
                                               int v, const ConflictConfig& config, Rng* rng) {
  std::pair<Index, Index> sum{0, 0};
  std::vector<std::pair<double, int>> vl;
  std::vector<double> values;
  for (const auto& rows : cells) {
    values.clear();
    for (Index i : rows) values.push_back(X(v, i));
    if (rng) dpa::shuffle(values, *rng);
    vl.clear();
    for (std::size_t k = 0; k < rows.size(); ++k) vl.emplace_back(values[k], y(rows[k]) == 1 ? 1 : 0);
    const auto r = resolved_by_split(vl, config.purity, config.gap);
    sum.first += r.first, sum.second += r.second;
  }
  return sum;
}

}  // namespace detail

// Throws dpa::Error naming the first bad setting (PreconditionSvm checks it when constructed).
inline void check_conflict_config(const ConflictConfig& config) {
  if (!(config.gap > 0) || !std::isfinite(config.gap)) fail("ConflictConfig: gap = {} must be finite and > 0", config.gap);
  if (!(config.purity > 0.5 && config.purity <= 1)) fail("ConflictConfig: purity = {} must be in (0.5, 1]", config.purity);
  if (config.permutations < 1) fail("ConflictConfig: permutations = {} must be >= 1", config.permutations);
}

// `features` plus the variables that resolve label conflicts (ascending). X: dim x n, y in {0, 1}.
inline std::vector<int> resolve_label_conflicts(const Points& X, const Labels& y, std::vector<int> features,
                                                const ConflictConfig& config, Rng& rng, ConflictReport* report = nullptr) {
  check_conflict_config(config);
  if (y.size() != X.cols()) fail("resolve_label_conflicts: {} labels for {} points", y.size(), X.cols());
  if (!X.allFinite()) fail("resolve_label_conflicts: X holds a NaN or infinite value");
  for (int f : features)
    if (f < 0 || f >= X.rows()) fail("resolve_label_conflicts: feature {} of a {}-variable state", f, X.rows());
  std::sort(features.begin(), features.end());
  ConflictReport local;
  ConflictReport& rep = report ? *report : local;
  rep = {};
  for (bool first = true;; first = false) {
    const auto cells = detail::conflict_cells(X, y, features, config);
    if (first) {
      rep.conflict_cells = static_cast<Index>(cells.size());
      for (const auto& c : cells) rep.conflict_points += static_cast<Index>(c.size());
    }
    if (cells.empty()) break;
    int best = -1;
    Index best_score = 0;
    for (int v = 0; v < static_cast<int>(X.rows()); ++v) {
      if (std::binary_search(features.begin(), features.end(), v)) continue;
      const auto real = detail::resolved_points(X, y, cells, v, config, nullptr);
      if (real.first < config.min_resolved || real.second < config.min_resolved) continue;
      double chance = 0;
      for (int p = 0; p < config.permutations; ++p) {
        const auto s = detail::resolved_points(X, y, cells, v, config, &rng);
        chance += double(s.first + s.second);
      }
      chance /= config.permutations;
      const Index score = real.first + real.second;
      if (double(score) < config.over_chance * chance) continue;
      if (score > best_score) best = v, best_score = score;
    }
    if (best < 0) break;
    features.insert(std::upper_bound(features.begin(), features.end(), best), best);
    rep.added.push_back(best);
  }
  return features;
}

}  // namespace dpa::learn
