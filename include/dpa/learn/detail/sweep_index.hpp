// Sums of Gaussian kernels over a point set, cut off where the terms no longer change the sum.
// The points are merged into weighted distinct sites and sorted along their widest coordinate; a query
// finds its nearest site by an outward sweep and then adds only the sites whose kernel is within
// exp(-kCutoff) of the nearest one's, so a small bandwidth costs a few terms and the result is exact to
// rounding (never -inf: the nearest term is always kept, in log space).
#pragma once

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>
#include <vector>

#include "dpa/core/types.hpp"

namespace dpa::learn::detail {

class SweepIndex {
public:
  // exp(-37) ~ 8.5e-17: a dropped term changes the sum by less than one ulp per site.
  static constexpr double kCutoff = 37.0;

  SweepIndex() = default;

  // Sites of the columns `cols` of X (all columns when empty).
  explicit SweepIndex(const Points& X, const std::vector<Index>* cols = nullptr) {
    std::vector<Index> idx;
    if (cols) idx = *cols;
    else {
      idx.resize(static_cast<std::size_t>(X.cols()));
      std::iota(idx.begin(), idx.end(), Index{0});
    }
    const Index d = X.rows();
    dim_ = d;
    if (idx.empty() || d == 0) return;
    double widest = -1;
    for (Index j = 0; j < d; ++j) {
      double lo = std::numeric_limits<double>::infinity(), hi = -lo;
      for (Index i : idx) lo = std::min(lo, X(j, i)), hi = std::max(hi, X(j, i));
      if (hi - lo > widest) widest = hi - lo, axis_ = j;
    }
    std::sort(idx.begin(), idx.end(), [&](Index a, Index b) {
      if (X(axis_, a) != X(axis_, b)) return X(axis_, a) < X(axis_, b);
      for (Index j = 0; j < d; ++j)
        if (X(j, a) != X(j, b)) return X(j, a) < X(j, b);
      return a < b;
    });
    std::vector<Index> first;
    for (std::size_t r = 0; r < idx.size(); ++r) {
      if (r == 0 || (X.col(idx[r]).array() != X.col(idx[r - 1]).array()).any()) {
        first.push_back(idx[r]);
        weight_.push_back(0);
      }
      weight_.back() += 1;
    }
    sites_.resize(d, static_cast<Index>(first.size()));
    key_.resize(first.size());
    for (std::size_t s = 0; s < first.size(); ++s) {
      sites_.col(static_cast<Index>(s)) = X.col(first[s]);
      key_[s] = X(axis_, first[s]);
    }
    total_ = static_cast<double>(idx.size());
  }

  Index site_count() const { return sites_.cols(); }
  const Points& sites() const { return sites_; }
  double weight(Index s) const { return weight_[static_cast<std::size_t>(s)]; }
  double total_weight() const { return total_; }

  // Where a query starts its sweep and its squared distance to the nearest site (independent of the
  // bandwidth, so cross-validation computes it once per held-out point).
  struct Nearest {
    std::size_t pos = 0;
    double d2 = std::numeric_limits<double>::infinity();
  };

  template <typename Col>
  Nearest nearest(const Col& q) const {
    Nearest best;
    const std::size_t m = key_.size();
    if (m == 0) return best;
    const double qa = q(axis_);
    best.pos = static_cast<std::size_t>(std::lower_bound(key_.begin(), key_.end(), qa) - key_.begin());
    // Outward in both directions until the axis gap alone exceeds the best distance.
    for (std::size_t s = best.pos; s < m; ++s) {
      const double gap = key_[s] - qa;
      if (gap * gap > best.d2) break;
      best.d2 = std::min(best.d2, dist2(q, s));
    }
    for (std::size_t s = best.pos; s-- > 0;) {
      const double gap = qa - key_[s];
      if (gap * gap > best.d2) break;
      best.d2 = std::min(best.d2, dist2(q, s));
    }
    return best;
  }

  // log sum_s w_s exp(-|q - x_s|^2 / (2 h^2)).
  template <typename Col>
  double log_kernel_sum(const Col& q, double h, const Nearest& near) const {
    if (key_.empty()) return -std::numeric_limits<double>::infinity();
    const double inv = 1.0 / (2 * h * h);
    const double reach = near.d2 + kCutoff / inv;  // largest squared distance worth a term
    const double qa = q(axis_);
    const std::size_t m = key_.size();
    double sum = 0;
    for (std::size_t s = near.pos; s < m; ++s) {
      const double gap = key_[s] - qa;
      if (gap * gap > reach) break;
      const double d2 = dist2(q, s);
      if (d2 <= reach) sum += weight_[s] * std::exp(-(d2 - near.d2) * inv);
    }
    for (std::size_t s = near.pos; s-- > 0;) {
      const double gap = qa - key_[s];
      if (gap * gap > reach) break;
      const double d2 = dist2(q, s);
      if (d2 <= reach) sum += weight_[s] * std::exp(-(d2 - near.d2) * inv);
    }
    return std::log(sum) - near.d2 * inv;
  }

  template <typename Col>
  double log_kernel_sum(const Col& q, double h) const {
    return log_kernel_sum(q, h, nearest(q));
  }

private:
  template <typename Col>
  double dist2(const Col& q, std::size_t s) const {
    double d2 = 0;
    for (Index j = 0; j < dim_; ++j) {
      const double diff = q(j) - sites_(j, static_cast<Index>(s));
      d2 += diff * diff;
    }
    return d2;
  }

  Index dim_ = 0, axis_ = 0;
  Points sites_;
  std::vector<double> key_;
  std::vector<double> weight_;
  double total_ = 0;
};

}  // namespace dpa::learn::detail
