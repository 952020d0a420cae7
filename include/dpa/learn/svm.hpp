// RbfSvm: a binary C-support vector classifier (RBF or linear kernel) trained by SMO, with Platt
// probabilities. The ProbabilisticClassifier policy of dpa (precondition and goal classifiers);
// numerically it agrees with libsvm 3.24 on the same problem.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <span>
#include <tuple>
#include <utility>
#include <vector>

#include <Eigen/Core>

#include "dpa/core/error.hpp"
#include "dpa/core/types.hpp"
#include "dpa/learn/detail/kernel_cache.hpp"
#include "dpa/learn/detail/smo.hpp"
#include "dpa/learn/detail/svm_core.hpp"

namespace dpa::learn {

struct RbfSvmConfig {
  double c = 1;       // the penalty; class k's bound is C_k = c * weight_k
  double gamma = 4;   // RBF kernel exp(-gamma |x - x'|^2)
  enum class Kernel { rbf, linear };
  Kernel kernel = Kernel::rbf;
  bool balanced = true;  // weight_k = n / (2 n_k), as scikit-learn's class_weight="balanced"
  double positive_weight = 1, negative_weight = 1;  // used when !balanced
  double tolerance = 1e-3;  // SMO stopping tolerance (libsvm -e)
  bool probability = true;  // fit Platt's sigmoid on internal cross-validation decision values
  int platt_folds = 5;
  bool shrinking = true;
  double cache_mb = 100;    // kernel row cache
};

namespace detail {

inline void check_svm_config(const RbfSvmConfig& c, const char* who) {
  if (!(c.c > 0) || !std::isfinite(c.c)) fail("{}: c = {} must be finite and > 0", who, c.c);
  if (c.kernel == RbfSvmConfig::Kernel::rbf && (!(c.gamma > 0) || !std::isfinite(c.gamma)))
    fail("{}: gamma = {} must be finite and > 0", who, c.gamma);
  if (!c.balanced && (!(c.positive_weight > 0) || !(c.negative_weight > 0)))
    fail("{}: class weights {} and {} must be > 0", who, c.positive_weight, c.negative_weight);
  if (!(c.tolerance > 0)) fail("{}: tolerance = {} must be > 0", who, c.tolerance);
  if (c.probability && c.platt_folds < 2) fail("{}: platt_folds = {} must be >= 2", who, c.platt_folds);
  if (!(c.cache_mb > 0)) fail("{}: cache_mb = {} must be > 0", who, c.cache_mb);
}

// Checks a training set and returns its labels as +-1 (1 -> +1, 0 -> -1) with the class counts.
inline std::vector<std::int8_t> check_training_set(const Points& X, const Labels& y, const char* who, Index& n_pos,
                                                   Index& n_neg) {
  if (X.cols() == 0 || X.rows() == 0) fail("{}: X is empty ({} x {})", who, X.rows(), X.cols());
  if (y.size() != X.cols()) fail("{}: {} labels for {} points (X has one point per column)", who, y.size(), X.cols());
  if (!X.allFinite()) fail("{}: X holds a NaN or infinite value", who);
  // Beyond it the kernel's squared distances overflow, and SMO would iterate on NaN to its limit.
  if (const Index j = column_beyond_magnitude(X); j >= 0)
    fail("{}: point {} holds a value of magnitude {:g}, beyond dpa::max_magnitude = {:g} (its square would overflow "
         "a double)",
         who, j, X.col(j).cwiseAbs().maxCoeff(), max_magnitude);
  std::vector<std::int8_t> out(static_cast<std::size_t>(y.size()));
  n_pos = n_neg = 0;
  for (Index i = 0; i < y.size(); ++i) {
    if (y(i) != 0 && y(i) != 1) fail("{}: label {} at index {} is not 0 or 1", who, y(i), i);
    out[static_cast<std::size_t>(i)] = y(i) == 1 ? 1 : -1;
    (y(i) == 1 ? n_pos : n_neg) += 1;
  }
  if (n_pos == 0 || n_neg == 0) fail("{}: y holds a single class (all {}); need both 0 and 1", who, y(0));
  return out;
}

inline detail::KernelKind kernel_kind(RbfSvmConfig::Kernel k) {
  return k == RbfSvmConfig::Kernel::rbf ? detail::KernelKind::rbf : detail::KernelKind::linear;
}

}  // namespace detail

class RbfSvm {
public:
  explicit RbfSvm(RbfSvmConfig config = {}) : config_(config) { detail::check_svm_config(config_, "RbfSvm"); }

  const RbfSvmConfig& config() const { return config_; }

  // Trains on X (dim x n) with labels y in {0, 1}; rng draws Platt's folds (unused without probability).
  void fit(const Points& X, const Labels& y, Rng& rng) {
    Index n_pos, n_neg;
    const auto yy = detail::check_training_set(X, y, "RbfSvm::fit", n_pos, n_neg);
    const auto [c_pos, c_neg] = class_bounds(n_pos, n_neg);
    detail::KernelCache kernel(X, detail::kernel_kind(config_.kernel), config_.gamma, config_.cache_mb);
    std::vector<Index> all(static_cast<std::size_t>(X.cols()));
    for (Index i = 0; i < X.cols(); ++i) all[static_cast<std::size_t>(i)] = i;
    const detail::SmoSettings settings{.eps = config_.tolerance, .shrinking = config_.shrinking};
    set_model(X, detail::train_sub(kernel, all, yy, c_pos, c_neg, settings), c_pos, c_neg);
    if (config_.probability) {
      std::tie(a_, b_) = detail::platt_cv(kernel, all, yy, c_pos, c_neg, config_.platt_folds, settings, rng);
      has_probability_ = true;
    }
  }

  // Saves or restores the fitted model and its configuration (core/archive.hpp).
  template <typename Archive>
  void serialize(Archive& ar) {
    ar(config_.c, config_.gamma, config_.kernel, config_.balanced, config_.positive_weight, config_.negative_weight,
       config_.tolerance, config_.probability, config_.platt_folds, config_.shrinking, config_.cache_mb);
    ar(dim_, support_, support_indices_, coef_, sv_sq_, rho_, a_, b_, c_pos_, c_neg_, has_probability_, iterations_);
    if constexpr (Archive::loading) {
      detail::check_svm_config(config_, "RbfSvm (restored)");
      if (support_.cols() != coef_.size() || sv_sq_.size() != coef_.size() || (coef_.size() && support_.rows() != dim_))
        fail("RbfSvm: restored {} support vectors of dimension {} with {} coefficients for dimension {}", support_.cols(),
             support_.rows(), coef_.size(), dim_);
    }
  }

  // Installs a model trained elsewhere (model selection trains on a shared kernel cache).
  void set_model(const Points& X, const detail::SubModel& m, double c_pos, double c_neg) {
    dim_ = X.rows();
    support_.resize(X.rows(), static_cast<Index>(m.support.size()));
    for (std::size_t s = 0; s < m.support.size(); ++s) support_.col(static_cast<Index>(s)) = X.col(m.support[s]);
    support_indices_ = m.support;
    coef_ = Eigen::Map<const Eigen::VectorXd>(m.coef.data(), static_cast<Index>(m.coef.size()));
    sv_sq_ = support_.colwise().squaredNorm().transpose();
    rho_ = m.rho;
    iterations_ = m.iterations;
    c_pos_ = c_pos, c_neg_ = c_neg;
    has_probability_ = false;
  }
  void set_sigmoid(double a, double b) { a_ = a, b_ = b, has_probability_ = true; }

  bool fitted() const { return dim_ > 0; }
  Index dim() const { return dim_; }

  // f(x) = sum_i y_i alpha_i K(x_i, x) - rho; positive means class 1.
  template <typename Derived>
  double decision_value(const Eigen::MatrixBase<Derived>& x) const {
    check_query(x.rows(), "decision_value");
    if (!x.allFinite()) fail("RbfSvm::decision_value: x holds a NaN or infinite value");
    double f = -rho_;
    for (Index s = 0; s < support_.cols(); ++s) {
      const double k = config_.kernel == RbfSvmConfig::Kernel::rbf
                           ? std::exp(-config_.gamma * (support_.col(s) - x).squaredNorm())
                           : support_.col(s).dot(x);
      f += coef_(s) * k;
    }
    return f;
  }
  double decision_value(const State& x) const { return decision_value<State>(x); }

  // One decision value per column, by blocks of kernel values (a matrix product per block).
  Eigen::VectorXd decision_values(const Points& X) const {
    check_query(X.rows(), "decision_values");
    if (!X.allFinite()) fail("RbfSvm::decision_values: X holds a NaN or infinite value");
    Eigen::VectorXd out(X.cols());
    constexpr Index block = 256;
    Eigen::MatrixXd Kb;
    for (Index start = 0; start < X.cols(); start += block) {
      const Index m = std::min(block, X.cols() - start);
      const auto Xb = X.middleCols(start, m);
      Kb.noalias() = support_.transpose() * Xb;
      if (config_.kernel == RbfSvmConfig::Kernel::rbf) {
        const Eigen::RowVectorXd xsq = Xb.colwise().squaredNorm();
        Kb = ((-2 * Kb).colwise() + sv_sq_).rowwise() + xsq;
        Kb = (-config_.gamma * Kb.array().max(0.0)).exp().matrix();
      }
      out.segment(start, m) = (coef_.transpose() * Kb).transpose().array() - rho_;
    }
    return out;
  }

  // P(y = 1 | x) from Platt's sigmoid of the decision value.
  double probability(const State& x) const {
    require_probability("probability");
    return detail::sigmoid_probability(decision_value(x), a_, b_);
  }
  Eigen::VectorXd probabilities(const Points& X) const {
    require_probability("probabilities");
    Eigen::VectorXd f = decision_values(X);
    for (Index k = 0; k < f.size(); ++k) f(k) = detail::sigmoid_probability(f(k), a_, b_);
    return f;
  }
  // Separable scores (core/concepts.hpp, ClassifierSeparable): P = g(sum_t w_t prod_G k_t(x_G)), the
  // RBF kernel of each support vector t factored over groups G of the input dimensions. 0 terms for a
  // linear kernel or a model without probabilities.
  Index term_count() const {
    return fitted() && has_probability_ && config_.kernel == RbfSvmConfig::Kernel::rbf ? coef_.size() : 0;
  }
  // exp(-gamma sum_r (V(rows[r], i) - sv_t(dims[r]))^2): support vectors x columns of V; `dims` are
  // input dimensions of the model, `rows` the rows of V that hold them.
  Eigen::MatrixXd partial_kernel(std::span<const Index> dims, const Points& V, std::span<const Index> rows) const {
    if (term_count() == 0) fail("RbfSvm::partial_kernel: the model is not an RBF model with probabilities");
    if (dims.size() != rows.size()) fail("RbfSvm::partial_kernel: {} dimensions for {} rows", dims.size(), rows.size());
    Eigen::MatrixXd D = Eigen::MatrixXd::Zero(support_.cols(), V.cols());
    for (std::size_t r = 0; r < dims.size(); ++r) {
      if (dims[r] < 0 || dims[r] >= dim_ || rows[r] < 0 || rows[r] >= V.rows())
        fail("RbfSvm::partial_kernel: dimension {} (of {}) from row {} (of {})", dims[r], dim_, rows[r], V.rows());
      const Eigen::ArrayXd sv = support_.row(dims[r]).transpose().array();
      for (Index i = 0; i < V.cols(); ++i) D.col(i).array() += (sv - V(rows[r], i)).square();
    }
    if (!D.allFinite()) fail("RbfSvm::partial_kernel: V holds a NaN or infinite value");
    return (-config_.gamma * D.array()).exp().matrix();
  }
  // The same with the rows of V as the input dimensions `vars` (ClassifierSeparable).
  Eigen::MatrixXd group_terms(std::span<const int> vars, const Points& V) const {
    std::vector<Index> dims, rows;
    for (std::size_t r = 0; r < vars.size(); ++r)
      if (vars[r] >= 0 && vars[r] < dim_) dims.push_back(vars[r]), rows.push_back(static_cast<Index>(r));
    if (dims.empty()) return Eigen::MatrixXd(0, V.cols());
    return partial_kernel(dims, V, rows);
  }
  const Eigen::VectorXd& term_weights() const { return coef_; }
  double probability_of_sum(double s) const { return detail::sigmoid_probability(s - rho_, a_, b_); }

  // The predicted class (decision value > 0), 0 or 1, per column.
  Labels predict(const Points& X) const { return (decision_values(X).array() > 0).cast<int>(); }

  const Points& support_vectors() const { return support_; }
  // Column indices of the support vectors in the training X, ascending.
  const std::vector<Index>& support_indices() const { return support_indices_; }
  // y_i alpha_i per support vector (libsvm's sv_coef).
  const Eigen::VectorXd& coefficients() const { return coef_; }
  double rho() const { return rho_; }
  double platt_a() const { return a_; }
  double platt_b() const { return b_; }
  bool has_probability() const { return has_probability_; }
  double c_positive() const { return c_pos_; }
  double c_negative() const { return c_neg_; }
  std::int64_t iterations() const { return iterations_; }

  // The per-class bounds C_k = c * weight_k for class counts n_pos, n_neg.
  std::pair<double, double> class_bounds(Index n_pos, Index n_neg) const {
    if (!config_.balanced) return {config_.c * config_.positive_weight, config_.c * config_.negative_weight};
    const double n = static_cast<double>(n_pos + n_neg);
    return {config_.c * n / (2.0 * static_cast<double>(n_pos)), config_.c * n / (2.0 * static_cast<double>(n_neg))};
  }

private:
  void check_query(Index rows, const char* what) const {
    if (!fitted()) fail("RbfSvm::{}: called before fit", what);
    if (rows != dim_) fail("RbfSvm::{}: x has dimension {}, the model {}", what, rows, dim_);
  }
  void require_probability(const char* what) const {
    if (!fitted()) fail("RbfSvm::{}: called before fit", what);
    if (!has_probability_) fail("RbfSvm::{}: the model was fitted with probability = false", what);
  }

  RbfSvmConfig config_;
  Index dim_ = 0;
  Points support_;
  std::vector<Index> support_indices_;
  Eigen::VectorXd coef_, sv_sq_;
  double rho_ = 0, a_ = 0, b_ = 0, c_pos_ = 0, c_neg_ = 0;
  bool has_probability_ = false;
  std::int64_t iterations_ = 0;
};

}  // namespace dpa::learn
