// The pieces of C-SVC training shared by RbfSvm and the model selection of PreconditionSvm: a binary
// sub-problem over points of one KernelCache (so folds and grids share kernel rows), its decision
// values on other points of the same cache, and Platt's sigmoid fitted by the Newton method with
// backtracking of Lin, Lin & Weng (Machine Learning 2007).
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <span>
#include <vector>

#include "dpa/core/types.hpp"
#include "dpa/learn/detail/kernel_cache.hpp"
#include "dpa/core/random.hpp"
#include "dpa/learn/detail/smo.hpp"

namespace dpa::learn::detail {

// A trained binary model in terms of point indices of the cache it was trained on.
struct SubModel {
  std::vector<Index> support;  // cache indices, ascending
  std::vector<double> coef;    // y_i alpha_i per support vector
  double rho = 0;
  std::int64_t iterations = 0;
  std::vector<double> alpha;   // per training point (in the order given), for warm starts
};

// Trains on entries (cache point, label +-1, bound C): a cache point may appear more than once (a
// merged duplicate carries its multiplicity in C; a point seen with both labels appears twice). The
// solver sees the positive entries first, then the negative ones, each in the given order: libsvm
// groups its training set by class this way, and the order decides ties in working-set selection, so
// the same order gives the same path (and the same solution to rounding). A single-class set gives an
// empty model whose decision is the class sign (libsvm's convention inside Platt's folds).
inline SubModel train_entries(KernelCache& kernel, std::span<const Index> points, std::span<const std::int8_t> y,
                              std::span<const double> C, const SmoSettings& settings,
                              std::span<const double> warm_alpha = {}) {
  const std::size_t l = points.size();
  std::vector<std::size_t> order;
  order.reserve(l);
  for (int cls : {1, -1})
    for (std::size_t k = 0; k < l; ++k)
      if (y[k] == cls) order.push_back(k);
  const std::size_t n_pos = static_cast<std::size_t>(std::count(y.begin(), y.end(), std::int8_t{1}));
  SubModel m;
  m.alpha.assign(l, 0.0);
  if (n_pos == 0 || n_pos == l) {
    m.rho = n_pos > 0 ? -1.0 : 1.0;
    return m;
  }
  std::vector<Index> pts(l);
  std::vector<std::int8_t> yy(l);
  std::vector<double> CC(l), alpha0;
  for (std::size_t r = 0; r < l; ++r) pts[r] = points[order[r]], yy[r] = y[order[r]], CC[r] = C[order[r]];
  if (!warm_alpha.empty()) {
    alpha0.resize(l);
    for (std::size_t r = 0; r < l; ++r) alpha0[r] = std::clamp(warm_alpha[order[r]], 0.0, CC[r]);
  }
  SmoSolver solver;
  SmoSolution s = solver.solve(kernel, pts, yy, CC, settings, alpha0);
  m.rho = s.rho;
  m.iterations = s.iterations;
  std::vector<std::pair<Index, double>> sv;
  for (std::size_t r = 0; r < l; ++r) {
    m.alpha[order[r]] = s.alpha[r];
    if (s.alpha[r] > 0) sv.emplace_back(pts[r], yy[r] * s.alpha[r]);
  }
  std::sort(sv.begin(), sv.end());
  for (auto& [i, c] : sv) {
    if (!m.support.empty() && m.support.back() == i) m.coef.back() += c;  // one point, both labels
    else m.support.push_back(i), m.coef.push_back(c);
  }
  return m;
}

// Trains on the distinct cache points `train` with labels y (per cache point, +-1) and per-class bounds.
inline SubModel train_sub(KernelCache& kernel, std::span<const Index> train, std::span<const std::int8_t> y,
                          double c_pos, double c_neg, const SmoSettings& settings,
                          std::span<const double> warm_alpha = {}) {
  std::vector<std::int8_t> yy(train.size());
  std::vector<double> C(train.size());
  for (std::size_t k = 0; k < train.size(); ++k) {
    yy[k] = y[static_cast<std::size_t>(train[k])];
    C[k] = yy[k] > 0 ? c_pos : c_neg;
  }
  return train_entries(kernel, train, yy, C, settings, warm_alpha);
}

// Decision values of a sub-model on cache points, from the cached rows of its support vectors.
inline std::vector<double> sub_decisions(KernelCache& kernel, const SubModel& m, std::span<const Index> test) {
  std::vector<double> out(test.size(), -m.rho);
  for (std::size_t s = 0; s < m.support.size(); ++s) {
    const float* row = kernel.row(m.support[s]);
    const double c = m.coef[s];
    for (std::size_t t = 0; t < test.size(); ++t) out[t] += c * row[test[t]];
  }
  return out;
}

// P(y = 1 | f) = 1 / (1 + exp(A f + B)), evaluated without overflow.
inline double sigmoid_probability(double f, double A, double B) {
  const double z = A * f + B;
  return z >= 0 ? std::exp(-z) / (1.0 + std::exp(-z)) : 1.0 / (1.0 + std::exp(z));
}

// Fits A, B of Platt's sigmoid to decision values f and labels (+-1) by minimising the regularised
// cross-entropy with targets (N+ + 1)/(N+ + 2) and 1/(N- + 2) (Platt 2000), with the Newton method and
// backtracking line search of Lin, Lin & Weng (2007, Algorithm 1).
inline std::pair<double, double> fit_sigmoid(std::span<const double> f, std::span<const std::int8_t> y) {
  double n_pos = 0, n_neg = 0;
  for (auto v : y) (v > 0 ? n_pos : n_neg) += 1;
  const double hi = (n_pos + 1) / (n_pos + 2), lo = 1 / (n_neg + 2);
  const std::size_t n = f.size();
  std::vector<double> t(n);
  for (std::size_t i = 0; i < n; ++i) t[i] = y[i] > 0 ? hi : lo;
  auto objective = [&](double A, double B) {
    double v = 0;
    for (std::size_t i = 0; i < n; ++i) {
      const double z = f[i] * A + B;
      v += z >= 0 ? t[i] * z + std::log1p(std::exp(-z)) : (t[i] - 1) * z + std::log1p(std::exp(z));
    }
    return v;
  };
  const int max_iter = 100;
  const double min_step = 1e-10, sigma = 1e-12, eps = 1e-5;
  double A = 0, B = std::log((n_neg + 1) / (n_pos + 1));
  double fval = objective(A, B);
  for (int iter = 0; iter < max_iter; ++iter) {
    // Gradient and Hessian (plus sigma I, which keeps it positive definite).
    double h11 = sigma, h22 = sigma, h21 = 0, g1 = 0, g2 = 0;
    for (std::size_t i = 0; i < n; ++i) {
      const double z = f[i] * A + B;
      double p, q;  // p = P(y=1), q = 1 - p
      if (z >= 0) {
        const double e = std::exp(-z);
        p = e / (1 + e), q = 1 / (1 + e);
      } else {
        const double e = std::exp(z);
        p = 1 / (1 + e), q = e / (1 + e);
      }
      const double d2 = p * q;
      h11 += f[i] * f[i] * d2;
      h22 += d2;
      h21 += f[i] * d2;
      const double d1 = t[i] - p;
      g1 += f[i] * d1;
      g2 += d1;
    }
    if (std::abs(g1) < eps && std::abs(g2) < eps) break;
    const double det = h11 * h22 - h21 * h21;
    const double dA = -(h22 * g1 - h21 * g2) / det, dB = -(-h21 * g1 + h11 * g2) / det;
    const double gd = g1 * dA + g2 * dB;
    double step = 1;
    while (step >= min_step) {
      const double nA = A + step * dA, nB = B + step * dB, nf = objective(nA, nB);
      if (nf < fval + 1e-4 * step * gd) {  // sufficient decrease
        A = nA, B = nB, fval = nf;
        break;
      }
      step /= 2;
    }
    if (step < min_step) break;  // the line search failed: keep the last iterate
  }
  return {A, B};
}

// Platt's decision values by k-fold cross-validation over the cache points `points` (folds of a
// permutation drawn from rng, as libsvm draws them from rand()), then the sigmoid.
inline std::pair<double, double> platt_cv(KernelCache& kernel, std::span<const Index> points,
                                          std::span<const std::int8_t> y, double c_pos, double c_neg, int folds,
                                          const SmoSettings& settings, Rng& rng) {
  const std::size_t l = points.size();
  std::vector<std::size_t> perm(l);
  for (std::size_t i = 0; i < l; ++i) perm[i] = i;
  dpa::shuffle(perm, rng);
  std::vector<double> dec(l, 0.0);
  const std::size_t k = static_cast<std::size_t>(folds);
  for (std::size_t f = 0; f < k; ++f) {
    const std::size_t begin = f * l / k, end = (f + 1) * l / k;
    std::vector<Index> train, test;
    for (std::size_t r = 0; r < l; ++r) (r >= begin && r < end ? test : train).push_back(points[perm[r]]);
    if (test.empty()) continue;
    const SubModel m = train_sub(kernel, train, y, c_pos, c_neg, settings);
    const auto d = sub_decisions(kernel, m, test);
    for (std::size_t r = begin; r < end; ++r) dec[perm[r]] = d[r - begin];
  }
  std::vector<std::int8_t> yy(l);
  for (std::size_t i = 0; i < l; ++i) yy[i] = y[static_cast<std::size_t>(points[i])];
  return fit_sigmoid(dec, yy);
}

}  // namespace dpa::learn::detail
