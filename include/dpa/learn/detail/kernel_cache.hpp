// Kernel rows over one fixed point set, computed whole (a matrix-vector product and a vectorised exp)
// and kept in a least-recently-used cache of float rows, as libsvm keeps Q. One cache serves every
// sub-problem drawn from the same points (cross-validation folds, Platt's internal folds, a C grid),
// which is how model selection avoids recomputing the kernel.
#pragma once

#include <algorithm>
#include <cstdint>
#include <memory>
#include <span>
#include <vector>

#include <Eigen/Core>

#include "dpa/core/types.hpp"
#include "dpa/detail/huge_pages.hpp"

namespace dpa::learn::detail {

enum class KernelKind { rbf, linear };

class KernelCache {
public:
  // X is referenced, not copied: it must outlive the cache.
  KernelCache(const Points& X, KernelKind kind, double gamma, double cache_mb)
      : X_(&X), kind_(kind), gamma_(gamma), n_(X.cols()) {
    sq_ = X.colwise().squaredNorm().transpose();
    diag_.resize(n_);
    for (Index i = 0; i < n_; ++i) {
      // As libsvm's training kernel: exp(-g (|x|^2 + |x|^2 - 2 x.x)), which need not be exactly 1.
      const double dot = X.col(i).dot(X.col(i));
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

  // K(i, k) for every k of the point set. The last two rows returned stay valid (LRU eviction).
  const float* row(Index i) { return row(i, Coverage{}); }

  // Which entries of a row a caller needs: the cache indices `need` (empty = all). A stored row
  // computed for a set that contains them is reused; `accept` tells which stored sets do: a partial
  // row carries the token it was computed under, and the caller accepts the tokens of its own
  // sub-problem whose sets contain `need` (a complete row is always accepted).
  struct Coverage {
    std::span<const Index> need{};
    std::uint64_t full = 0;                    // a token accepted besides the range below
    std::uint64_t lo = 1, hi = 0;              // accepted token range (empty when lo > hi)
    std::uint64_t token = 0;                   // the token to store when computing a partial row
  };

  // A fresh token, greater than every one issued before.
  std::uint64_t new_token() { return ++last_token_; }

  const float* row(Index i, const Coverage& cov) {
    const auto u = static_cast<std::size_t>(i);
    const bool partial_ok = !cov.need.empty() && static_cast<Index>(cov.need.size()) * 2 < n_ && cov.token != 0;
    if (slot_of_[u] >= 0) {
      const std::uint64_t t = token_of_[static_cast<std::size_t>(slot_of_[u])];
      if (t == 0 || (!cov.need.empty() && (t == cov.full || (t >= cov.lo && t <= cov.hi)))) {
        touch(i);
        return data(slot_of_[u]);
      }
      touch(i);  // stale coverage: recompute in place
      const Index slot = slot_of_[u];
      fill(i, data(slot), slot, partial_ok ? cov : Coverage{});
      return data(slot);
    }
    Index slot;
    if (used_ < capacity_) {
      // Uninitialised: only the slots in use are ever touched (a zeroed pool costs a 100 MB memset).
      // Huge pages where granted: filling the rows page-faults far less (detail/huge_pages.hpp).
      if (!pool_) {
        pool_.reset(new float[static_cast<std::size_t>(capacity_ * n_)]);
        dpa::detail::advise_huge_pages(pool_.get(), static_cast<std::size_t>(capacity_ * n_) * sizeof(float));
      }
      slot = used_++;
      token_of_.push_back(0);
    } else {  // evict the least recently used row
      const Index victim = tail_;
      unlink(victim);
      slot = slot_of_[static_cast<std::size_t>(victim)];
      slot_of_[static_cast<std::size_t>(victim)] = -1;
    }
    slot_of_[u] = slot;
    push_front(i);
    fill(i, data(slot), slot, partial_ok ? cov : Coverage{});
    return data(slot);
  }

  // One kernel value in double precision (as libsvm's prediction path computes it).
  template <typename A, typename B>
  double value(const Eigen::MatrixBase<A>& a, const Eigen::MatrixBase<B>& b) const {
    if (kind_ == KernelKind::linear) return a.dot(b);
    return std::exp(-gamma_ * (a - b).squaredNorm());
  }

private:
  float* data(Index slot) { return pool_.get() + static_cast<std::size_t>(slot * n_); }

  void fill(Index i, float* out, Index slot, const Coverage& cov) {
    ++computed_;
    if (cov.need.empty()) {
      token_of_[static_cast<std::size_t>(slot)] = 0;
      buffer_.noalias() = X_->transpose() * X_->col(i);
      if (kind_ == KernelKind::rbf)
        buffer_ = (-gamma_ * ((sq_.array() + sq_(i)) - 2 * buffer_.array())).exp().matrix();
      Eigen::Map<Eigen::VectorXf>(out, n_) = buffer_.cast<float>();
      return;
    }
    // Only the needed entries (a shrunk active set): gathered, then one vectorised exp.
    token_of_[static_cast<std::size_t>(slot)] = cov.token;
    const Index m = static_cast<Index>(cov.need.size());
    buffer_.resize(m);
    const Index d = X_->rows();
    const double* xi = X_->col(i).data();
    for (Index k = 0; k < m; ++k) {
      const Index c = cov.need[static_cast<std::size_t>(k)];
      const double* xc = X_->col(c).data();
      double dot = 0;
      for (Index j = 0; j < d; ++j) dot += xi[j] * xc[j];
      buffer_(k) = kind_ == KernelKind::rbf ? (sq_(c) + sq_(i)) - 2 * dot : dot;
    }
    if (kind_ == KernelKind::rbf) buffer_ = (-gamma_ * buffer_.array()).exp().matrix();
    for (Index k = 0; k < m; ++k) out[cov.need[static_cast<std::size_t>(k)]] = static_cast<float>(buffer_(k));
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
  std::unique_ptr<float[]> pool_;
  std::vector<Index> slot_of_, prev_, next_;
  std::vector<std::uint64_t> token_of_;
  std::uint64_t last_token_ = 0;
  Index head_ = -1, tail_ = -1;
  std::int64_t computed_ = 0;
};

}  // namespace dpa::learn::detail
