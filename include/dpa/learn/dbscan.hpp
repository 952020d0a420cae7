// DBSCAN (Ester et al. 1996): density-based clustering with Euclidean distance, optionally on a subset
// of the dimensions. The Clusterer policy of dpa: effect clustering and the start-set overlap tests of
// partitioning.
#pragma once

#include <cmath>
#include <utility>
#include <vector>

#include "dpa/core/error.hpp"
#include "dpa/core/types.hpp"
#include "dpa/learn/detail/grid_index.hpp"

namespace dpa::learn {

struct DbscanConfig {
  double eps = 0.05;          // neighbourhood radius (distance <= eps counts)
  int min_samples = 5;        // a core point has at least this many points within eps, itself included
  std::vector<int> dims{};    // the coordinates to cluster on (row indices of X); empty = all
};

// Labels: 0, 1, ... numbered in order of the first point (in input order) of each cluster, -1 for noise.
// A border point within eps of core points of several clusters joins the cluster whose first core point
// comes first in input order, so the result depends on nothing but the input and its order.
// Neighbour queries go through a uniform grid over (up to) the three widest dimensions with cells of
// side eps, on the distinct points only: O(n log n + sum of distinct-neighbour counts).
class Dbscan {
public:
  explicit Dbscan(DbscanConfig config = {}) : config_(std::move(config)) {
    if (!(config_.eps >= 0) || !std::isfinite(config_.eps))
      fail("Dbscan: eps = {} must be finite and >= 0", config_.eps);
    if (config_.min_samples < 1) fail("Dbscan: min_samples = {} must be >= 1", config_.min_samples);
    for (std::size_t a = 0; a < config_.dims.size(); ++a) {
      if (config_.dims[a] < 0) fail("Dbscan: dims[{}] = {} is negative", a, config_.dims[a]);
      for (std::size_t b = 0; b < a; ++b)
        if (config_.dims[a] == config_.dims[b]) fail("Dbscan: dims lists dimension {} twice", config_.dims[a]);
    }
  }

  const DbscanConfig& config() const { return config_; }

  Labels cluster(const Points& X) const {
    if (X.cols() == 0) fail("Dbscan::cluster: X has no points (0 columns)");
    if (X.rows() == 0) fail("Dbscan::cluster: X has dimension 0");
    std::vector<int> dims = config_.dims;
    if (dims.empty())
      for (int j = 0; j < static_cast<int>(X.rows()); ++j) dims.push_back(j);
    for (int d : dims)
      if (d >= X.rows()) fail("Dbscan::cluster: dims holds {}, but X has dimension {}", d, X.rows());
    for (int d : dims)
      if (!X.row(d).allFinite()) fail("Dbscan::cluster: X holds a NaN or infinite value in dimension {}", d);
    // Beyond it squared distances overflow and the grid's cell coordinates are no longer numbers.
    for (int d : dims)
      if (const Index j = column_beyond_magnitude(X.row(d)); j >= 0)
        fail("Dbscan::cluster: point {} holds {:g} in dimension {}, beyond dpa::max_magnitude = {:g} (its square would "
             "overflow a double)",
             j, X(d, j), d, max_magnitude);

    const detail::GridIndex index(X, dims, config_.eps);
    const double eps2 = config_.eps * config_.eps;
    const Index m = index.site_count();

    // Core sites: the weight of all sites in reach (identical points share one site and one answer).
    std::vector<char> core(static_cast<std::size_t>(m), 0);
    for (Index s = 0; s < m; ++s) {
      Index count = 0;
      index.for_each_neighbour(s, eps2, [&](Index t) { count += index.weight(t); });
      core[static_cast<std::size_t>(s)] = count >= config_.min_samples;
    }

    // Grow clusters from core sites, visiting the first core point of each cluster in input order.
    constexpr int unassigned = -2;
    std::vector<int> site_label(static_cast<std::size_t>(m), unassigned);
    std::vector<Index> stack;
    int clusters = 0;
    for (Index i = 0; i < X.cols(); ++i) {
      const Index s0 = index.site_of(i);
      if (!core[static_cast<std::size_t>(s0)] || site_label[static_cast<std::size_t>(s0)] != unassigned) continue;
      const int c = clusters++;
      site_label[static_cast<std::size_t>(s0)] = c;
      stack.assign(1, s0);
      while (!stack.empty()) {
        const Index s = stack.back();
        stack.pop_back();
        index.for_each_neighbour(s, eps2, [&](Index t) {
          auto& label = site_label[static_cast<std::size_t>(t)];
          if (label != unassigned) return;
          label = c;
          if (core[static_cast<std::size_t>(t)]) stack.push_back(t);
        });
      }
    }

    // Renumber by the first point of each cluster in input order (a border point can precede its
    // cluster's first core point).
    std::vector<int> renumber(static_cast<std::size_t>(clusters), -1);
    int next = 0;
    Labels labels(X.cols());
    for (Index i = 0; i < X.cols(); ++i) {
      const int l = site_label[static_cast<std::size_t>(index.site_of(i))];
      if (l < 0) {
        labels(i) = -1;
        continue;
      }
      auto& r = renumber[static_cast<std::size_t>(l)];
      if (r < 0) r = next++;
      labels(i) = r;
    }
    return labels;
  }

private:
  DbscanConfig config_;
};

}  // namespace dpa::learn
