// Small pieces every abstraction stage shares: per-task random streams, the OpenMP loop over
// independent tasks in a chosen order (core/parallel.hpp has the loop), and column/row gathering
// of state variables. Kept here so that each stage header stays usable on its own.
#pragma once

#include <algorithm>
#include <concepts>
#include <cstdint>
#include <span>
#include <vector>

#include <Eigen/Core>

#include "dpa/core/error.hpp"
#include "dpa/core/parallel.hpp"
#include "dpa/core/random.hpp"
#include "dpa/core/stopwatch.hpp"
#include "dpa/core/types.hpp"

namespace dpa::abstraction {

// Stage tags for task_rng, so that stage k's task i never shares a stream with stage j's task i.
enum class Stage : std::uint64_t { partition = 1, precondition, effect, symbol, grounding, goal, goal_search, symbol_merge, symbol_union, feasibility };

// splitmix64 gives unrelated mt19937_64 seeds to distinct (seed, stage, index) triples; the
// per-task streams are what keeps results independent of the thread count.
inline Rng task_rng(std::uint64_t seed, Stage stage, std::uint64_t index) {
  return Rng(splitmix64(splitmix64(seed ^ splitmix64(static_cast<std::uint64_t>(stage))) + index));
}

// At most k of `rows`, evenly spaced and in their order (all of them when there are no more than k):
// a deterministic subsample that needs no random stream.
inline std::vector<Index> evenly_spaced(const std::vector<Index>& rows, Index k) {
  const auto n = static_cast<Index>(rows.size());
  if (k <= 0 || n <= k) return rows;
  std::vector<Index> out(static_cast<std::size_t>(k));
  for (Index i = 0; i < k; ++i) out[static_cast<std::size_t>(i)] = rows[static_cast<std::size_t>(i * n / k)];
  return out;
}

using dpa::parallel_for;  // core/parallel.hpp

// parallel_for over tasks in the given order (a permutation of [0, n)): scheduling the costly
// tasks first shortens the tail of a dynamic schedule; results do not depend on the order.
template <typename Body>
void parallel_for_in_order(std::span<const Index> order, int threads, Body&& body) {
  parallel_for(static_cast<Index>(order.size()), threads, [&](Index i) { body(order[static_cast<std::size_t>(i)]); });
}

// The given rows (columns of `points`) restricted to the given variables, as a new matrix.
template <typename Derived>
Points gather(const Eigen::MatrixBase<Derived>& points, std::span<const Index> columns, std::span<const int> variables) {
  Points out(static_cast<Index>(variables.size()), static_cast<Index>(columns.size()));
  for (std::size_t c = 0; c < columns.size(); ++c)
    for (std::size_t v = 0; v < variables.size(); ++v)
      out(static_cast<Index>(v), static_cast<Index>(c)) = points(variables[v], columns[c]);
  return out;
}

template <typename Derived>
Points gather(const Eigen::MatrixBase<Derived>& points, std::span<const Index> columns) {
  Points out(points.rows(), static_cast<Index>(columns.size()));
  for (std::size_t c = 0; c < columns.size(); ++c) out.col(static_cast<Index>(c)) = points.col(columns[c]);
  return out;
}

// The columns of each part in turn, as one matrix of `rows` rows (every part has that many).
inline Points side_by_side(const std::vector<Points>& parts, Index rows) {
  Index cols = 0;
  for (const auto& p : parts) cols += p.cols();
  Points out(rows, cols);
  Index at = 0;
  for (const auto& p : parts) out.middleCols(at, p.cols()) = p, at += p.cols();
  return out;
}

// Positions of `subset` inside the sorted variable list `within` (both ascending); fails when a
// variable is missing, which would mean a mask that is not a union of the given variables.
inline std::vector<int> positions_in(std::span<const int> subset, std::span<const int> within, const char* what) {
  std::vector<int> out;
  out.reserve(subset.size());
  for (int v : subset) {
    auto it = std::lower_bound(within.begin(), within.end(), v);
    if (it == within.end() || *it != v) fail("{}: variable {} is not among the estimator's variables", what, v);
    out.push_back(static_cast<int>(it - within.begin()));
  }
  return out;
}

using dpa::Stopwatch;  // core/stopwatch.hpp

}  // namespace dpa::abstraction
