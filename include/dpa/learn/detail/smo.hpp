// The C-SVC dual solver: sequential minimal optimisation with the second-order working-set selection
// of Fan, Chen & Lin (JMLR 2005), the shrinking heuristic and gradient reconstruction described there
// and in Chang & Lin's libsvm paper (ACM TIST 2011), on kernel rows from a KernelCache. It follows the
// published algorithm step for step (tie rules, the float kernel rows, the clipped two-variable step,
// rho from the free variables) so that its solutions agree with libsvm 3.24 to rounding.
//
//   min_a  1/2 a'Qa - e'a   s.t.  y'a = 0,  0 <= a_i <= C_i,   Q_ij = y_i y_j K(x_i, x_j)
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <span>
#include <vector>

#include "dpa/core/error.hpp"
#include "dpa/core/types.hpp"
#include "dpa/learn/detail/kernel_cache.hpp"

namespace dpa::learn::detail {

struct SmoSettings {
  double eps = 1e-3;  // stop when the maximal violating pair violates by less than this
  bool shrinking = true;
  // 0: max(10^7, 100 l), libsvm's bound. libsvm stops there with a warning and the unconverged
  // solution; here reaching it is a dpa::Error, so that a degenerate problem ends with a message that
  // names the bound instead of returning a model nobody can trust.
  std::int64_t max_iterations = 0;
};

struct SmoSolution {
  std::vector<double> alpha;  // per sub-problem point, in the order given
  double rho = 0;             // decision value f(x) = sum_i y_i alpha_i K(x_i, x) - rho
  double objective = 0;
  std::int64_t iterations = 0;
};

// Solves the dual over the points `points[k]` of the cache (k = 0..l-1) with labels y[k] in {-1, +1}
// and bounds C[k] > 0. `alpha0`, when given, is a feasible warm start (y'a = 0, inside the box).
class SmoSolver {
public:
  SmoSolution solve(KernelCache& kernel, std::span<const Index> points, std::span<const std::int8_t> y,
                    std::span<const double> C, const SmoSettings& settings,
                    std::span<const double> alpha0 = {}) {
    init(kernel, points, y, C, alpha0);
    const std::int64_t max_iter =
        settings.max_iterations > 0 ? settings.max_iterations : std::max<std::int64_t>(10000000, 100 * std::int64_t(l_));
    eps_ = settings.eps;
    unshrink_ = false;
    std::int64_t counter = std::min<Index>(l_, 1000) + 1, iter = 0;
    while (iter < max_iter) {
      if (--counter == 0) {
        counter = std::min<Index>(l_, 1000);
        if (settings.shrinking) shrink();
      }
      Index i, j;
      if (!select_working_set(i, j)) {
        // Optimal on the active set: check the whole problem before stopping.
        unshrink_all();
        if (!select_working_set(i, j)) break;
        counter = 1;  // shrink again at the next iteration
      }
      ++iter;
      step(i, j);
    }
    if (iter >= max_iter)
      fail("learn::SmoSolver: no convergence within {} iterations (SmoSettings::max_iterations) on {} points with "
           "tolerance {:g}; the kernel is degenerate for these data",
           max_iter, l_, eps_);
    SmoSolution out;
    out.iterations = iter;
    out.rho = compute_rho();
    double obj = 0;
    for (Index k = 0; k < l_; ++k) obj += alpha_[u(k)] * (G_[u(k)] - 1.0);
    out.objective = obj / 2;
    out.alpha.assign(static_cast<std::size_t>(l_), 0.0);
    for (Index k = 0; k < l_; ++k) out.alpha[static_cast<std::size_t>(sub_[u(k)])] = alpha_[u(k)];
    return out;
  }

private:
  static constexpr double kTau = 1e-12;
  enum Status : std::int8_t { lower, upper, free_ };
  static std::size_t u(Index i) { return static_cast<std::size_t>(i); }

  void init(KernelCache& kernel, std::span<const Index> points, std::span<const std::int8_t> y,
            std::span<const double> C, std::span<const double> alpha0) {
    K_ = &kernel;
    l_ = static_cast<Index>(points.size());
    active_ = l_;
    // Rows over this sub-problem's points carry full_token_ (none needed when it is the whole set).
    full_token_ = l_ == kernel.size() ? 0 : kernel.new_token();
    lo_ = std::numeric_limits<std::uint64_t>::max(), hi_ = 0;
    orig_.assign(points.begin(), points.end());
    y_.assign(y.begin(), y.end());
    C_.assign(C.begin(), C.end());
    sub_.resize(u(l_));
    QD_.resize(u(l_));
    for (Index k = 0; k < l_; ++k) {
      sub_[u(k)] = k;
      QD_[u(k)] = kernel.diag(orig_[u(k)]);
      // A NaN or inf here (a point whose squared norm overflows) would make SMO iterate to its limit.
      if (!std::isfinite(QD_[u(k)]))
        fail("learn::SmoSolver: the kernel value K(x, x) of point {} is {}; its squared norm overflows a double "
             "(coordinates beyond dpa::max_magnitude?)",
             orig_[u(k)], QD_[u(k)]);
    }
    alpha_.assign(u(l_), 0.0);
    if (!alpha0.empty()) alpha_.assign(alpha0.begin(), alpha0.end());
    status_.resize(u(l_));
    up_.resize(u(l_));
    low_.resize(u(l_));
    for (Index k = 0; k < l_; ++k) update_status(k);
    G_.assign(u(l_), -1.0);
    G_bar_.assign(u(l_), 0.0);
    for (Index i = 0; i < l_; ++i) {
      if (status_[u(i)] == lower) continue;
      const float* Ki = full_row(i);
      const double ai = alpha_[u(i)] * y_[u(i)];
      for (Index k = 0; k < l_; ++k) G_[u(k)] += y_[u(k)] * (ai * Ki[orig_[u(k)]]);
      if (status_[u(i)] == upper) {
        const double ci = C_[u(i)] * y_[u(i)];
        for (Index k = 0; k < l_; ++k) G_bar_[u(k)] += y_[u(k)] * (ci * Ki[orig_[u(k)]]);
      }
    }
  }

  void update_status(Index k) {
    const double a = alpha_[u(k)];
    status_[u(k)] = a >= C_[u(k)] ? upper : (a <= 0 ? lower : free_);
    // Membership of I_up and I_low, kept as flags because working-set selection tests them per point.
    up_[u(k)] = y_[u(k)] > 0 ? !is_upper(k) : !is_lower(k);
    low_[u(k)] = y_[u(k)] > 0 ? !is_lower(k) : !is_upper(k);
  }
  bool is_upper(Index k) const { return status_[u(k)] == upper; }
  bool is_lower(Index k) const { return status_[u(k)] == lower; }
  // I_up: alpha can move so that y_k alpha_k grows; I_low: so that it shrinks.
  bool in_up(Index k) const { return up_[u(k)] != 0; }
  bool in_low(Index k) const { return low_[u(k)] != 0; }

  // WSS 2 of Fan, Chen & Lin: i maximises -y_i G_i over I_up; j minimises the second-order decrease
  // -(b_ij^2)/a_ij over t in I_low with -y_t G_t < -y_i G_i. Ties go to the later index (>=, <=), as
  // libsvm. Returns false when the pair violates by less than eps (optimal).
  bool select_working_set(Index& out_i, Index& out_j) {
    double gmax = -std::numeric_limits<double>::infinity(), gmax2 = gmax;
    Index i = -1;
    const double* G = G_.data();
    const std::int8_t* y = y_.data();
    const std::uint8_t* up = up_.data();
    const std::uint8_t* low = low_.data();
    const Index n = active_;
    for (Index t = 0; t < n; ++t) {
      if (!up[t]) continue;
      const double v = -y[t] * G[t];
      if (v >= gmax) gmax = v, i = t;
    }
    Index j = -1;
    double best = std::numeric_limits<double>::infinity();
    const float* Ki = i >= 0 ? active_row(i) : nullptr;
    const Index* orig = orig_.data();
    const double* QD = QD_.data();
    const double qi = i >= 0 ? QD[i] : 0.0;
    for (Index t = 0; t < n; ++t) {
      if (!low[t]) continue;
      const double v = y[t] * G[t];  // = -(-y_t G_t)
      if (v >= gmax2) gmax2 = v;
      const double b = gmax + v;
      if (b > 0) {
        double a = qi + QD[t] - 2.0 * static_cast<double>(Ki[orig[t]]);
        if (a <= 0) a = kTau;
        const double obj = -(b * b) / a;
        if (obj <= best) best = obj, j = t;
      }
    }
    if (gmax + gmax2 < eps_ || j == -1) return false;
    out_i = i;
    out_j = j;
    return true;
  }

  // The analytic minimiser along the feasible line through (alpha_i, alpha_j), clipped to the box.
  void step(Index i, Index j) {
    const float* Ki = active_row(i);
    const float* Kj = active_row(j);
    const double Ci = C_[u(i)], Cj = C_[u(j)];
    const double old_i = alpha_[u(i)], old_j = alpha_[u(j)];
    double a = QD_[u(i)] + QD_[u(j)] - 2.0 * static_cast<double>(Ki[orig_[u(j)]]);
    if (a <= 0) a = kTau;
    double& ai = alpha_[u(i)];
    double& aj = alpha_[u(j)];
    if (y_[u(i)] != y_[u(j)]) {
      // a_i - a_j stays constant.
      const double delta = (-G_[u(i)] - G_[u(j)]) / a;
      const double diff = ai - aj;
      ai += delta;
      aj += delta;
      if (diff > 0) {
        if (aj < 0) aj = 0, ai = diff;
      } else if (ai < 0) {
        ai = 0, aj = -diff;
      }
      if (diff > Ci - Cj) {
        if (ai > Ci) ai = Ci, aj = Ci - diff;
      } else if (aj > Cj) {
        aj = Cj, ai = Cj + diff;
      }
    } else {
      // a_i + a_j stays constant.
      const double delta = (G_[u(i)] - G_[u(j)]) / a;
      const double sum = ai + aj;
      ai -= delta;
      aj += delta;
      if (sum > Ci) {
        if (ai > Ci) ai = Ci, aj = sum - Ci;
      } else if (aj < 0) {
        aj = 0, ai = sum;
      }
      if (sum > Cj) {
        if (aj > Cj) aj = Cj, ai = sum - Cj;
      } else if (ai < 0) {
        ai = 0, aj = sum;
      }
    }
    // G_k += Q_ki d_i + Q_kj d_j, written as y_k (y_i d_i K_ki + y_j d_j K_kj): the same products.
    const double si = (ai - old_i) * y_[u(i)], sj = (aj - old_j) * y_[u(j)];
    for (Index k = 0; k < active_; ++k) {
      const Index o = orig_[u(k)];
      G_[u(k)] += y_[u(k)] * (si * Ki[o] + sj * Kj[o]);
    }
    const bool was_upper_i = is_upper(i), was_upper_j = is_upper(j);
    update_status(i);
    update_status(j);
    // G_bar_k = sum over upper-bound t of C_t Q_kt, kept for gradient reconstruction.
    if (was_upper_i != is_upper(i)) {
      Ki = full_row(i);
      const double ci = (was_upper_i ? -Ci : Ci) * y_[u(i)];
      for (Index k = 0; k < l_; ++k) G_bar_[u(k)] += y_[u(k)] * (ci * Ki[orig_[u(k)]]);
    }
    if (was_upper_j != is_upper(j)) {
      Kj = full_row(j);
      const double cj = (was_upper_j ? -Cj : Cj) * y_[u(j)];
      for (Index k = 0; k < l_; ++k) G_bar_[u(k)] += y_[u(k)] * (cj * Kj[orig_[u(k)]]);
    }
  }

  // A bounded variable whose gradient says it would move further out of the box is set aside.
  bool can_shrink(Index k, double gmax1, double gmax2) const {
    const double g = G_[u(k)];
    if (is_upper(k)) return y_[u(k)] > 0 ? -g > gmax1 : -g > gmax2;
    if (is_lower(k)) return y_[u(k)] > 0 ? g > gmax2 : g > gmax1;
    return false;
  }

  void shrink() {
    double gmax1 = -std::numeric_limits<double>::infinity(), gmax2 = gmax1;
    for (Index k = 0; k < active_; ++k) {
      const double g = G_[u(k)];
      if (y_[u(k)] > 0) {
        if (!is_upper(k)) gmax1 = std::max(gmax1, -g);
        if (!is_lower(k)) gmax2 = std::max(gmax2, g);
      } else {
        if (!is_upper(k)) gmax2 = std::max(gmax2, -g);
        if (!is_lower(k)) gmax1 = std::max(gmax1, g);
      }
    }
    if (!unshrink_ && gmax1 + gmax2 <= eps_ * 10) {
      // Close to the end: bring everything back once, so that a variable shrunk early is rechecked.
      unshrink_ = true;
      unshrink_all();
    }
    const Index before = active_;
    for (Index k = 0; k < active_; ++k) {
      if (!can_shrink(k, gmax1, gmax2)) continue;
      --active_;
      while (active_ > k) {
        if (!can_shrink(active_, gmax1, gmax2)) {
          swap_positions(k, active_);
          break;
        }
        --active_;
      }
    }
    if (active_ < before) {
      // A smaller active set: rows computed for any active set since the last unshrink contain it.
      hi_ = K_->new_token();
      lo_ = std::min(lo_, hi_);
    }
  }

  // Rows over the active positions, and over all positions of the sub-problem.
  const float* active_row(Index pos) {
    if (active_ == l_) return full_row(pos);
    return K_->row(orig_[u(pos)], {.need = std::span<const Index>(orig_.data(), u(active_)),
                                   .full = full_token_, .lo = lo_, .hi = hi_, .token = hi_});
  }
  const float* full_row(Index pos) {
    if (full_token_ == 0) return K_->row(orig_[u(pos)]);
    return K_->row(orig_[u(pos)], {.need = std::span<const Index>(orig_.data(), u(l_)), .full = full_token_,
                                   .lo = 1, .hi = 0, .token = full_token_});
  }

  void unshrink_all() {
    reconstruct_gradient();
    active_ = l_;
    lo_ = std::numeric_limits<std::uint64_t>::max(), hi_ = 0;
  }

  void swap_positions(Index a, Index b) {
    std::swap(orig_[u(a)], orig_[u(b)]);
    std::swap(sub_[u(a)], sub_[u(b)]);
    std::swap(y_[u(a)], y_[u(b)]);
    std::swap(C_[u(a)], C_[u(b)]);
    std::swap(QD_[u(a)], QD_[u(b)]);
    std::swap(alpha_[u(a)], alpha_[u(b)]);
    std::swap(status_[u(a)], status_[u(b)]);
    std::swap(up_[u(a)], up_[u(b)]);
    std::swap(low_[u(a)], low_[u(b)]);
    std::swap(G_[u(a)], G_[u(b)]);
    std::swap(G_bar_[u(a)], G_bar_[u(b)]);
  }

  // The gradient of the shrunk variables from G_bar and the free variables.
  void reconstruct_gradient() {
    if (active_ == l_) return;
    for (Index k = active_; k < l_; ++k) G_[u(k)] = G_bar_[u(k)] - 1.0;
    Index nr_free = 0;
    for (Index k = 0; k < active_; ++k) nr_free += status_[u(k)] == free_;
    if (nr_free * l_ > 2 * active_ * (l_ - active_)) {
      for (Index i = active_; i < l_; ++i) {
        const float* Ki = active_row(i);
        for (Index k = 0; k < active_; ++k)
          if (status_[u(k)] == free_) G_[u(i)] += alpha_[u(k)] * (y_[u(i)] * y_[u(k)] * Ki[orig_[u(k)]]);
      }
    } else {
      for (Index k = 0; k < active_; ++k) {
        if (status_[u(k)] != free_) continue;
        const float* Kk = full_row(k);
        const double ak = alpha_[u(k)];
        for (Index i = active_; i < l_; ++i) G_[u(i)] += ak * (y_[u(i)] * y_[u(k)] * Kk[orig_[u(i)]]);
      }
    }
  }

  // rho = mean of y_k G_k over free variables, else the middle of the feasible interval.
  double compute_rho() const {
    double ub = std::numeric_limits<double>::infinity(), lb = -ub, sum_free = 0;
    Index nr_free = 0;
    for (Index k = 0; k < active_; ++k) {
      const double yg = y_[u(k)] * G_[u(k)];
      if (is_upper(k)) {
        if (y_[u(k)] < 0) ub = std::min(ub, yg);
        else lb = std::max(lb, yg);
      } else if (is_lower(k)) {
        if (y_[u(k)] > 0) ub = std::min(ub, yg);
        else lb = std::max(lb, yg);
      } else {
        ++nr_free;
        sum_free += yg;
      }
    }
    return nr_free > 0 ? sum_free / static_cast<double>(nr_free) : (ub + lb) / 2;
  }

  KernelCache* K_ = nullptr;
  Index l_ = 0, active_ = 0;
  double eps_ = 1e-3;
  bool unshrink_ = false;
  std::uint64_t full_token_ = 0, lo_ = 0, hi_ = 0;
  std::vector<Index> orig_, sub_;
  std::vector<std::int8_t> y_;
  std::vector<double> C_, QD_, alpha_, G_, G_bar_;
  std::vector<Status> status_;
  std::vector<std::uint8_t> up_, low_;
};

}  // namespace dpa::learn::detail
