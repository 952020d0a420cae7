// Isotropic Gaussian kernel density estimation: p(x) = (1/n) sum_i N(x; x_i, h^2 I). The
// DensityEstimator policy of dpa, used for effect distributions and symbols, with the bandwidth
// fixed, by Scott's or Silverman's rule, or by k-fold cross-validation.
#pragma once

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <span>
#include <utility>
#include <vector>

#include <Eigen/Core>

#include "dpa/core/error.hpp"
#include "dpa/core/types.hpp"
#include "dpa/core/random.hpp"
#include "dpa/learn/detail/sweep_index.hpp"

namespace dpa::learn {

// The reference's bandwidth grid: 0.001, 0.002, ..., 0.099.
inline std::vector<double> default_kde_bandwidth_grid() {
  std::vector<double> grid;
  for (int i = 1; i <= 99; ++i) grid.push_back(i / 1000.0);
  return grid;
}

struct GaussianKdeConfig {
  enum class Bandwidth { fixed, scott, silverman, cross_validated };
  Bandwidth method = Bandwidth::cross_validated;
  double bandwidth = 0.001;                           // the bandwidth of `fixed` (and the fallback of the rules)
  std::vector<double> grid = default_kde_bandwidth_grid();  // candidates of `cross_validated`
  int folds = 3;                                      // contiguous folds in input order, as the reference
  double floor = 0;                                   // no bandwidth below this (grid values below are skipped)
};

class GaussianKde {
public:
  explicit GaussianKde(GaussianKdeConfig config = {}) : config_(std::move(config)) {
    if (config_.method == GaussianKdeConfig::Bandwidth::fixed && !(config_.bandwidth > 0 && std::isfinite(config_.bandwidth)))
      fail("GaussianKde: bandwidth = {} must be finite and > 0", config_.bandwidth);
    if (!(config_.floor >= 0) || !std::isfinite(config_.floor)) fail("GaussianKde: floor = {} must be finite and >= 0", config_.floor);
    if (config_.method == GaussianKdeConfig::Bandwidth::cross_validated) {
      if (config_.grid.empty()) fail("GaussianKde: the bandwidth grid is empty");
      for (double h : config_.grid)
        if (!(h > 0) || !std::isfinite(h)) fail("GaussianKde: bandwidth grid value {} must be finite and > 0", h);
      if (config_.folds < 2) fail("GaussianKde: folds = {} must be >= 2", config_.folds);
    }
  }

  // Saves or restores the configuration, the points and the bandwidth (core/archive.hpp).
  template <typename Archive>
  void serialize(Archive& ar) {
    ar(config_.method, config_.bandwidth, config_.grid, config_.folds, config_.floor, points_, h_, at_edge_, cv_scores_);
    if constexpr (Archive::loading) {
      if (h_ > 0 && (points_.cols() == 0 || !(std::isfinite(h_)) || !points_.allFinite()))
        fail("GaussianKde: restored bandwidth {} with {} x {} points", h_, points_.rows(), points_.cols());
      if (h_ > 0) index_ = detail::SweepIndex(points_);
    }
  }

  // A KDE over given points with a given bandwidth, without any fitting.
  static GaussianKde from_points(Points points, double bandwidth) {
    if (points.cols() == 0 || points.rows() == 0) fail("GaussianKde::from_points: points are empty ({} x {})", points.rows(), points.cols());
    if (!points.allFinite()) fail("GaussianKde::from_points: points hold a NaN or infinite value");
    check_magnitude(points, "from_points");
    if (!(bandwidth > 0) || !std::isfinite(bandwidth)) fail("GaussianKde::from_points: bandwidth {} must be finite and > 0", bandwidth);
    GaussianKde kde({.method = GaussianKdeConfig::Bandwidth::fixed, .bandwidth = bandwidth});
    kde.set(std::move(points), bandwidth);
    return kde;
  }

  // Chooses the bandwidth by the configured method and keeps the points. `rng` is unused by the
  // built-in methods (the folds are contiguous) but is part of the DensityEstimator contract.
  void fit(const Points& X, Rng& rng) {
    (void)rng;
    if (X.cols() == 0 || X.rows() == 0) fail("GaussianKde::fit: X is empty ({} x {})", X.rows(), X.cols());
    if (!X.allFinite()) fail("GaussianKde::fit: X holds a NaN or infinite value");
    check_magnitude(X, "fit");
    at_edge_ = false;
    cv_scores_.clear();
    double h = config_.bandwidth;
    using B = GaussianKdeConfig::Bandwidth;
    switch (config_.method) {
      case B::fixed: break;
      case B::scott:
      case B::silverman: h = rule_of_thumb(X, config_.method == B::scott); break;
      case B::cross_validated: h = cross_validate(X); break;
    }
    set(X, std::max(h, config_.floor));
  }

  Index dim() const { return points_.rows(); }
  double bandwidth() const { return h_; }
  const Points& points() const { return points_; }
  bool fitted() const { return h_ > 0; }
  // Whether cross-validation chose the smallest or largest usable grid value (the optimum may lie
  // outside the grid; on quantised data it is usually the lower edge).
  bool bandwidth_at_grid_edge() const { return at_edge_; }
  // The held-out log-likelihood of each usable grid value, in ascending bandwidth order (cross_validated).
  const std::vector<std::pair<double, double>>& cv_scores() const { return cv_scores_; }

  // n samples: a stored point chosen uniformly plus N(0, h^2) noise on every dimension.
  Points sample(Index n, Rng& rng) const {
    require_fitted("sample");
    if (n < 0) fail("GaussianKde::sample: n = {} is negative", n);
    Points out(dim(), n);
    for (Index k = 0; k < n; ++k) {
      const auto i = static_cast<Index>(dpa::uniform_index(rng, static_cast<std::uint64_t>(points_.cols())));
      for (Index j = 0; j < dim(); ++j) out(j, k) = points_(j, i) + h_ * dpa::standard_normal(rng);
    }
    return out;
  }

  Eigen::VectorXd log_density(const Points& X) const {
    require_fitted("log_density");
    if (X.rows() != dim()) fail("GaussianKde::log_density: X has dimension {}, the estimator {}", X.rows(), dim());
    if (!X.allFinite()) fail("GaussianKde::log_density: X holds a NaN or infinite value");
    Eigen::VectorXd out(X.cols());
    const double norm = log_normaliser(static_cast<double>(points_.cols()), h_, dim());
    for (Index k = 0; k < X.cols(); ++k) out(k) = index_.log_kernel_sum(X.col(k), h_) - norm;
    return out;
  }

  // The exact marginal over the kept dimensions (ascending indices into this estimator's own): a
  // product kernel integrates out by dropping coordinates, so points and bandwidth carry over.
  GaussianKde marginal(std::span<const int> dims) const {
    require_fitted("marginal");
    if (dims.empty()) fail("GaussianKde::marginal: dims is empty");
    for (std::size_t a = 0; a < dims.size(); ++a) {
      if (dims[a] < 0 || dims[a] >= dim()) fail("GaussianKde::marginal: dims[{}] = {} is outside [0, {})", a, dims[a], dim());
      if (a > 0 && dims[a] <= dims[a - 1]) fail("GaussianKde::marginal: dims must be strictly ascending (dims[{}] = {})", a, dims[a]);
    }
    Points kept(static_cast<Index>(dims.size()), points_.cols());
    for (std::size_t a = 0; a < dims.size(); ++a) kept.row(static_cast<Index>(a)) = points_.row(dims[a]);
    GaussianKde out(config_);
    out.set(std::move(kept), h_);
    out.at_edge_ = at_edge_;
    return out;
  }

private:
  static double log_normaliser(double n, double h, Index d) {
    return std::log(n) + 0.5 * static_cast<double>(d) * std::log(2 * std::numbers::pi * h * h);
  }

  // Squared distances between points beyond dpa::max_magnitude overflow into inf and NaN.
  static void check_magnitude(const Points& X, const char* what) {
    if (const Index j = column_beyond_magnitude(X); j >= 0)
      fail("GaussianKde::{}: point {} holds a value of magnitude {:g}, beyond dpa::max_magnitude = {:g} (its square "
           "would overflow a double)",
           what, j, X.col(j).cwiseAbs().maxCoeff(), max_magnitude);
  }

  void require_fitted(const char* what) const {
    if (!fitted()) fail("GaussianKde::{}: called before fit", what);
  }

  void set(Points X, double h) {
    points_ = std::move(X);
    h_ = h;
    index_ = detail::SweepIndex(points_);
  }

  // sigma * n^(-1/(d+4)) (Scott) or sigma * (n (d+2) / 4)^(-1/(d+4)) (Silverman), with sigma the root
  // mean per-dimension variance (one bandwidth for all dimensions).
  double rule_of_thumb(const Points& X, bool scott) const {
    const double n = static_cast<double>(X.cols()), d = static_cast<double>(X.rows());
    if (X.cols() < 2) return config_.bandwidth;
    const Eigen::VectorXd mean = X.rowwise().mean();
    const double var = (X.colwise() - mean).squaredNorm() / ((n - 1) * d);
    if (!(var > 0)) return config_.bandwidth;
    const double factor = scott ? std::pow(n, -1.0 / (d + 4)) : std::pow(n * (d + 2) / 4, -1.0 / (d + 4));
    return std::sqrt(var) * factor;
  }

  // Total held-out log-likelihood over contiguous folds (sklearn's KFold without shuffling: the first
  // n % k folds one point longer); the best grid value wins, ties to the smaller one.
  double cross_validate(const Points& X) {
    std::vector<double> grid;
    for (double h : config_.grid)
      if (h >= config_.floor) grid.push_back(h);
    std::sort(grid.begin(), grid.end());
    grid.erase(std::unique(grid.begin(), grid.end()), grid.end());
    if (grid.empty()) return config_.floor;
    const Index n = X.cols(), k = config_.folds;
    if (n < k || grid.size() == 1) return grid.front();  // too few points to hold any out

    std::vector<double> score(grid.size(), 0.0);
    Index start = 0;
    for (Index f = 0; f < k; ++f) {
      const Index len = n / k + (f < n % k ? 1 : 0);
      std::vector<Index> train;
      train.reserve(static_cast<std::size_t>(n - len));
      for (Index i = 0; i < n; ++i)
        if (i < start || i >= start + len) train.push_back(i);
      const detail::SweepIndex index(X, &train);
      // Held-out points merged like the training ones: each distinct point is scored once.
      std::vector<Index> test(static_cast<std::size_t>(len));
      for (Index i = 0; i < len; ++i) test[static_cast<std::size_t>(i)] = start + i;
      const detail::SweepIndex held_out(X, &test);
      const Points& q = held_out.sites();
      std::vector<detail::SweepIndex::Nearest> near(static_cast<std::size_t>(q.cols()));
      for (Index t = 0; t < q.cols(); ++t) near[static_cast<std::size_t>(t)] = index.nearest(q.col(t));
      for (std::size_t g = 0; g < grid.size(); ++g) {
        const double h = grid[g];
        double s = -len * log_normaliser(static_cast<double>(train.size()), h, X.rows());
        for (Index t = 0; t < q.cols(); ++t)
          s += held_out.weight(t) * index.log_kernel_sum(q.col(t), h, near[static_cast<std::size_t>(t)]);
        score[g] += s;
      }
      start += len;
    }
    std::size_t best = 0;
    for (std::size_t g = 1; g < grid.size(); ++g)
      if (score[g] > score[best]) best = g;
    for (std::size_t g = 0; g < grid.size(); ++g) cv_scores_.emplace_back(grid[g], score[g]);
    at_edge_ = best == 0 || best + 1 == grid.size();
    return grid[best];
  }

  GaussianKdeConfig config_;
  Points points_;
  double h_ = 0;
  bool at_edge_ = false;
  std::vector<std::pair<double, double>> cv_scores_;
  detail::SweepIndex index_;
};

}  // namespace dpa::learn
