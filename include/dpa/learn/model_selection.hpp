// Model selection: stratified k-fold splits, the scores dpa selects by (accuracy, balanced accuracy,
// log-likelihood), and a grid search over any parameter grid with any score, parallel over grid points
// with OpenMP and deterministic for a seed whatever the thread count.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <map>
#include <span>
#include <vector>

#include <Eigen/Core>

#include "dpa/core/error.hpp"
#include "dpa/core/parallel.hpp"
#include "dpa/core/types.hpp"
#include "dpa/core/random.hpp"

namespace dpa::learn {

struct Fold {
  std::vector<Index> train;  // ascending
  std::vector<Index> test;   // ascending
};

// k stratified folds over the labels y (any integer classes). Unshuffled (rng == nullptr) it is
// scikit-learn's StratifiedKFold(shuffle=False), the reference's splitter: the per-class fold sizes
// come from dealing the sorted labels round-robin over the folds, and each class fills the folds with
// contiguous runs of its members in input order. With rng, each class's members are shuffled first.
inline std::vector<Fold> stratified_kfold(const Labels& y, int k, Rng* rng = nullptr) {
  const Index n = y.size();
  if (k < 2) fail("stratified_kfold: k = {} must be >= 2", k);
  if (n < k) fail("stratified_kfold: {} points cannot fill k = {} folds", n, k);
  std::map<int, std::vector<Index>> members;  // classes ascending, as sorted labels
  for (Index i = 0; i < n; ++i) members[y(i)].push_back(i);
  // Deal the sorted labels: fold f gets positions f, f+k, f+2k, ... of the sorted sequence.
  std::vector<int> fold_of(static_cast<std::size_t>(n));
  Index position = 0;
  for (auto& [label, idx] : members) {
    if (rng) dpa::shuffle(idx, *rng);
    std::vector<Index> count(static_cast<std::size_t>(k), 0);
    for (std::size_t r = 0; r < idx.size(); ++r) ++count[static_cast<std::size_t>((position + Index(r)) % k)];
    position += static_cast<Index>(idx.size());
    std::size_t r = 0;
    for (int f = 0; f < k; ++f)
      for (Index c = 0; c < count[static_cast<std::size_t>(f)]; ++c) fold_of[static_cast<std::size_t>(idx[r++])] = f;
  }
  std::vector<Fold> folds(static_cast<std::size_t>(k));
  for (Index i = 0; i < n; ++i)
    for (int f = 0; f < k; ++f) (fold_of[static_cast<std::size_t>(i)] == f ? folds[f].test : folds[f].train).push_back(i);
  return folds;
}

// Share of predictions equal to the truth.
inline double accuracy(const Labels& truth, const Labels& predicted) {
  if (truth.size() != predicted.size()) fail("accuracy: {} labels and {} predictions", truth.size(), predicted.size());
  if (truth.size() == 0) fail("accuracy: no labels");
  return static_cast<double>((truth.array() == predicted.array()).count()) / static_cast<double>(truth.size());
}

// Mean per-class recall over the classes present in the truth (scikit-learn's balanced_accuracy_score):
// a classifier that always answers the majority class scores 1/(number of classes), not its share.
inline double balanced_accuracy(const Labels& truth, const Labels& predicted) {
  if (truth.size() != predicted.size())
    fail("balanced_accuracy: {} labels and {} predictions", truth.size(), predicted.size());
  if (truth.size() == 0) fail("balanced_accuracy: no labels");
  std::map<int, std::pair<Index, Index>> per_class;  // correct, total
  for (Index i = 0; i < truth.size(); ++i) {
    auto& [correct, total] = per_class[truth(i)];
    correct += truth(i) == predicted(i);
    ++total;
  }
  double sum = 0;
  for (const auto& [label, ct] : per_class) sum += static_cast<double>(ct.first) / static_cast<double>(ct.second);
  return sum / static_cast<double>(per_class.size());
}

// The held-out log-likelihood: the sum of the log-densities (what the KDE bandwidth search maximises).
inline double log_likelihood(const Eigen::VectorXd& log_densities) {
  if (log_densities.hasNaN()) fail("log_likelihood: a log-density is NaN");
  return log_densities.sum();
}

template <typename Param>
struct GridSearchResult {
  std::size_t best = 0;        // index into the grid
  Param best_param{};
  double best_score = -std::numeric_limits<double>::infinity();
  std::vector<double> scores;  // one per grid point, in grid order
};

namespace detail {

// Runs body(g) for g in [0, count) on the calling thread's OpenMP team (core/parallel.hpp: an
// abstraction's or a trial's ThreadLimit caps it).
template <typename Body>
void parallel_for(std::size_t count, Body&& body) {
  dpa::parallel_for(static_cast<Index>(count), 0, [&](Index g) { body(static_cast<std::size_t>(g)); });
}

template <typename Param>
GridSearchResult<Param> pick_best(std::span<const Param> grid, std::vector<double> scores) {
  GridSearchResult<Param> r;
  for (std::size_t g = 0; g < grid.size(); ++g)
    if (scores[g] > r.best_score) r.best_score = scores[g], r.best = g;  // ties: the first grid point
  r.best_param = grid[r.best];
  r.scores = std::move(scores);
  return r;
}

}  // namespace detail

// Scores every grid point with score(param) -> double (higher is better) and returns the best; ties go
// to the first grid point, NaN scores never win. score is called concurrently from several threads when
// OpenMP is on, so it must not share mutable state between calls.
template <typename Param, typename Score>
GridSearchResult<Param> grid_search(std::span<const Param> grid, Score&& score) {
  if (grid.empty()) fail("grid_search: the grid is empty");
  std::vector<double> scores(grid.size());
  detail::parallel_for(grid.size(), [&](std::size_t g) { scores[g] = score(grid[g]); });
  return detail::pick_best(grid, std::move(scores));
}

// As above for a randomized score(param, Rng&): one generator per grid point, seeded from `rng` in
// grid order before any work starts, so the result is the same for any number of threads.
template <typename Param, typename Score>
GridSearchResult<Param> grid_search(std::span<const Param> grid, Score&& score, Rng& rng) {
  if (grid.empty()) fail("grid_search: the grid is empty");
  std::vector<std::uint64_t> seeds(grid.size());
  for (auto& s : seeds) s = rng();
  std::vector<double> scores(grid.size());
  detail::parallel_for(grid.size(), [&](std::size_t g) {
    Rng local(seeds[g]);
    scores[g] = score(grid[g], local);
  });
  return detail::pick_best(grid, std::move(scores));
}

template <typename Param, typename Score>
GridSearchResult<Param> grid_search(const std::vector<Param>& grid, Score&& score) {
  return grid_search(std::span<const Param>(grid), std::forward<Score>(score));
}
template <typename Param, typename Score>
GridSearchResult<Param> grid_search(const std::vector<Param>& grid, Score&& score, Rng& rng) {
  return grid_search(std::span<const Param>(grid), std::forward<Score>(score), rng);
}

// The mean over folds of fold_score(fold) (scikit-learn's cross_val_score(...).mean()).
template <typename FoldScore>
double cross_validate(const std::vector<Fold>& folds, FoldScore&& fold_score) {
  if (folds.empty()) fail("cross_validate: no folds");
  double sum = 0;
  for (const auto& f : folds) sum += fold_score(f);
  return sum / static_cast<double>(folds.size());
}

// The Cartesian product of two parameter lists, first list outer (the reference's C-then-gamma order).
template <typename A, typename B>
std::vector<std::pair<A, B>> product_grid(const std::vector<A>& a, const std::vector<B>& b) {
  std::vector<std::pair<A, B>> out;
  for (const auto& x : a)
    for (const auto& y : b) out.emplace_back(x, y);
  return out;
}

}  // namespace dpa::learn
