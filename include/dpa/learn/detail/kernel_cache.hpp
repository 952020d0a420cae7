// Kernel rows over one fixed point set, computed whole (a matrix-vector product and a vectorised exp)
// and kept in a least-recently-used cache of float rows, as libsvm keeps Q. One cache serves every
// sub-problem drawn from the same points (cross-validation folds, Platt's internal folds, a C grid),
// which is how model selection avoids recomputing the kernel.
#pragma once

#include <algorithm>
#include <cstdint>
#include <vector>

#include <Eigen/Core>

#include "dpa/core/types.hpp"

namespace dpa::learn::detail {

enum class KernelKind { rbf, linear };

class KernelCache {
public:
  // X is referenced, not copied: it must outlive the cache.
  KernelCache(const Points& X, KernelKind kind, double gamma, double cache_mb)
      : X_(&X), kind_(kind), gamma_(gamma), n_(X.cols()) {
    sq_.resize(n_);
    diag_.resize(n_);
    for (Index i = 0; i < n_; ++i) {
      double dot = 0;
      for (Index j = 0; j < X.rows(); ++j) dot += X(j, i) * X(j, i);
      sq_(i) = dot;
      // As libsvm's training kernel: exp(-g (|x|^2 + |x|^2 - 2 x.x)) = 1 here.
      diag_(i) = kind_ == KernelKind::rbf ? std::exp(-gamma_ * (sq_(i) + sq_(i) - 2 * dot)) : dot;
    }
    const double bytes = cache_mb * 1024.0 * 1024.0;
    const double row_bytes = static_cast<double>(std::max<Index>(n_, 1)) * sizeof(float);
    capacity_ = static_cast<Index>(std::clamp(bytes / row_bytes, 2.0, static_cast<double>(std::max<Index>(n_, 2))));
    slot_of_.assign(static_cast<std::size_t>(n_), -1);
    prev_.assign(static_cast<std::size_t>(n_), -1);
    next_.assign(static_cast<std::size_t>(n_), -1);
  }

  Index size() const { return n_; }
  KernelKind kind() const { return kind_; }
  double gamma() const { return gamma_; }
  const Points& points() const { return *X_; }
  double diag(Index i) const { return diag_(i); }
  std::int64_t rows_computed() const { return computed_; }

  // K(i, k) for every k of the point set. The pointer stays valid until the next call of row().
  const float* row(Index i) {
    const auto u = static_cast<std::size_t>(i);
    if (slot_of_[u] >= 0) {
      touch(i);
      return data(slot_of_[u]);
    }
    Index slot;
    if (used_ < capacity_) {
      if (pool_.empty()) pool_.resize(static_cast<std::size_t>(capacity_ * n_));
      slot = used_++;
      slot_row_.push_back(i);
    } else {  // evict the least recently used row
      const Index victim = tail_;
      unlink(victim);
      slot = slot_of_[static_cast<std::size_t>(victim)];
      slot_of_[static_cast<std::size_t>(victim)] = -1;
      slot_row_[static_cast<std::size_t>(slot)] = i;
    }
    slot_of_[u] = slot;
    push_front(i);
    compute(i, data(slot));
    return data(slot);
  }

  // One kernel value in double precision (as libsvm's prediction path computes it).
  template <typename A, typename B>
  double value(const Eigen::MatrixBase<A>& a, const Eigen::MatrixBase<B>& b) const {
    if (kind_ == KernelKind::linear) return a.dot(b);
    return std::exp(-gamma_ * (a - b).squaredNorm());
  }

private:
  float* data(Index slot) { return pool_.data() + static_cast<std::size_t>(slot * n_); }

  void compute(Index i, float* out) {
    ++computed_;
    // Dot products summed in coordinate order, as libsvm sums them, so that the float rows match its
    // rows bit for bit in the common case (a different order moves the solver's path at near-ties).
    const Index d = X_->rows();
    const double* xi = X_->col(i).data();
    buffer_.resize(n_);
    for (Index k = 0; k < n_; ++k) {
      const double* xk = X_->col(k).data();
      double dot = 0;
      for (Index j = 0; j < d; ++j) dot += xi[j] * xk[j];
      buffer_(k) = dot;
    }
    if (kind_ == KernelKind::rbf)
      buffer_ = (-gamma_ * ((sq_.array() + sq_(i)) - 2 * buffer_.array())).exp().matrix();
    Eigen::Map<Eigen::VectorXf>(out, n_) = buffer_.cast<float>();
  }

  void unlink(Index i) {
    const auto u = static_cast<std::size_t>(i);
    if (prev_[u] >= 0) next_[static_cast<std::size_t>(prev_[u])] = next_[u];
    else head_ = next_[u];
    if (next_[u] >= 0) prev_[static_cast<std::size_t>(next_[u])] = prev_[u];
    else tail_ = prev_[u];
    prev_[u] = next_[u] = -1;
  }
  void push_front(Index i) {
    const auto u = static_cast<std::size_t>(i);
    prev_[u] = -1;
    next_[u] = head_;
    if (head_ >= 0) prev_[static_cast<std::size_t>(head_)] = i;
    head_ = i;
    if (tail_ < 0) tail_ = i;
  }
  void touch(Index i) {
    if (head_ == i) return;
    unlink(i);
    push_front(i);
  }

  const Points* X_;
  KernelKind kind_;
  double gamma_;
  Index n_;
  Eigen::VectorXd sq_, diag_, buffer_;
  Index capacity_ = 0, used_ = 0;
  std::vector<float> pool_;
  std::vector<Index> slot_of_, slot_row_, prev_, next_;
  Index head_ = -1, tail_ = -1;
  std::int64_t computed_ = 0;
};

}  // namespace dpa::learn::detail
