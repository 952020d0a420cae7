// Precondition classifiers: the reference's backward-then-forward selection of state variables,
// scored by cross-validated balanced accuracy instead of accuracy (so that a rare class counts),
// optionally widened by the variables that resolve label conflicts (conflict_features.hpp,
// off by default), then (C, gamma) re-tuned on the chosen variables and a Platt-calibrated RbfSvm fitted.
// PreconditionSvm is a ProbabilisticClassifier over the full state; it looks only at its features.
#pragma once

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <limits>
#include <map>
#include <memory>
#include <optional>
#include <span>
#include <utility>
#include <vector>

#include <Eigen/Core>

#include "dpa/core/error.hpp"
#include "dpa/core/types.hpp"
#include "dpa/core/random.hpp"
#include "dpa/learn/conflict_features.hpp"
#include "dpa/learn/detail/kernel_cache.hpp"
#include "dpa/learn/detail/svm_core.hpp"
#include "dpa/learn/model_selection.hpp"
#include "dpa/learn/svm.hpp"

namespace dpa::learn {

struct PreconditionSvmConfig {
  std::vector<double> c_grid{1, 3, 5, 7, 9, 11, 13, 15};
  std::vector<double> gamma_grid{4, 6, 8, 10, 12, 14, 16, 18, 20};
  int folds = 3;                     // stratified, unshuffled (the reference's splitter)
  double removal_threshold = 0.02;   // keep a variable whose removal costs more than this
  double addition_threshold = 0.001; // add a variable that gains more than this
  bool select_features = true;       // false: use every variable
  // After the selection, add the variables that resolve label conflicts among the selected ones
  // (conflict_features.hpp): what a variable that matters only in a small region needs. Off by
  // default: the reference has no such pass.
  bool resolve_conflicts = false;
  ConflictConfig conflicts{};
  int platt_folds = 5;
  // How the search is made fast. The exhaustive search of the reference is coarse_samples = 0,
  // tune_samples = 0, coarse_stride = 1, warm_start = false; the defaults keep its cross-validated
  // balanced accuracy within 0.01 on the reference data (benchmarks/bench_learn.cpp measures both).
  Index coarse_samples = 500;  // stratified subsample for the all-variable search and the selection (0 = all)
  // Stratified subsample for the (C, gamma) grid on the selected variables (0 = all). The final model
  // and Platt's sigmoid are still fitted on all the data. The grid is most of a precondition's cost
  // (up to about 100 SMO runs against 6), so a subsample cuts it severalfold; the chosen (C, gamma)
  // may differ from the exhaustive search's at nearly the same score (bench_learn compares them).
  Index tune_samples = 2000;
  int coarse_stride = 3;        // the all-variable search uses every k-th value of each grid
  bool warm_start = true;       // start each C from the solution of the previous C (same gamma, same fold)
  double tolerance = 1e-3;
  double cache_mb = 100;        // per gamma

  // The reference's rules (the default-constructed config) and the programs' (conflict resolution
  // on), to go with abstraction::AbstractionConfig::reference() and recommended().
  static PreconditionSvmConfig reference() { return {}; }
  static PreconditionSvmConfig recommended() {
    PreconditionSvmConfig c;
    c.resolve_conflicts = true;
    return c;
  }
};

namespace detail {

// Cross-validation of an RBF SVC on the variables `features` of (X, y), on distinct points: identical
// states with the same label are one SVM variable whose bound is multiplied by its count (the dual is
// the same problem), so quantised states cost what their distinct values cost. Kernel rows are
// cached per gamma over all distinct points and shared by the folds and the C values.
class SvmCrossValidation {
public:
  SvmCrossValidation(const Points& X, const Labels& y, std::span<const int> features, int folds,
                     const PreconditionSvmConfig& config)
      : config_(config) {
    const Index n = X.cols();
    // Distinct columns over the features, by sorting.
    Points Y(static_cast<Index>(features.size()), n);
    for (std::size_t a = 0; a < features.size(); ++a) Y.row(static_cast<Index>(a)) = X.row(features[a]);
    std::vector<Index> idx(static_cast<std::size_t>(n));
    for (Index i = 0; i < n; ++i) idx[static_cast<std::size_t>(i)] = i;
    std::sort(idx.begin(), idx.end(), [&](Index a, Index b) {
      for (Index j = 0; j < Y.rows(); ++j)
        if (Y(j, a) != Y(j, b)) return Y(j, a) < Y(j, b);
      return a < b;
    });
    id_.assign(static_cast<std::size_t>(n), 0);
    std::vector<Index> first;
    for (std::size_t r = 0; r < idx.size(); ++r) {
      if (r == 0 || (Y.col(idx[r]).array() != Y.col(idx[r - 1]).array()).any()) first.push_back(idx[r]);
      id_[static_cast<std::size_t>(idx[r])] = static_cast<Index>(first.size() - 1);
    }
    U_.resize(Y.rows(), static_cast<Index>(first.size()));
    for (std::size_t s = 0; s < first.size(); ++s) U_.col(static_cast<Index>(s)) = Y.col(first[s]);
    y_.resize(static_cast<std::size_t>(n));
    for (Index i = 0; i < n; ++i) y_[static_cast<std::size_t>(i)] = y(i) == 1 ? 1 : -1;
    // folds = 0: no fold plans (for training on all the data only); score() then refuses.
    if (folds > 0)
      for (const auto& f : stratified_kfold(y, folds)) plans_.push_back({entries(f.train), entries(f.test)});
  }

  const Points& distinct_points() const { return U_; }
  Index distinct_id(Index column) const { return id_[static_cast<std::size_t>(column)]; }

  // Aggregated (distinct point, label) entries of some columns, with their counts.
  struct Entries {
    std::vector<Index> point;
    std::vector<std::int8_t> y;
    std::vector<double> count;
    double n_pos = 0, n_neg = 0;
  };
  Entries entries(std::span<const Index> columns) const {
    std::map<std::pair<Index, int>, double> agg;
    for (Index c : columns) agg[{id_[static_cast<std::size_t>(c)], y_[static_cast<std::size_t>(c)]}] += 1;
    Entries e;
    for (const auto& [key, cnt] : agg) {
      e.point.push_back(key.first);
      e.y.push_back(static_cast<std::int8_t>(key.second));
      e.count.push_back(cnt);
      (key.second > 0 ? e.n_pos : e.n_neg) += cnt;
    }
    return e;
  }

  // The cache of one gamma, created on first use. Lookups of existing caches only read the map, so
  // threads may share it once every gamma they use has been created.
  KernelCache& kernel(double gamma) {
    if (auto it = caches_.find(gamma); it != caches_.end()) return *it->second;
    auto& k = caches_[gamma];
    k = std::make_unique<KernelCache>(U_, KernelKind::rbf, gamma, config_.cache_mb);
    return *k;
  }

  // Balanced bounds of the entries (n / (2 n_class) per unit of count) times C.
  static std::vector<double> bounds(const Entries& e, double c) {
    const double n = e.n_pos + e.n_neg;
    const double wp = e.n_pos > 0 ? n / (2 * e.n_pos) : 1, wn = e.n_neg > 0 ? n / (2 * e.n_neg) : 1;
    std::vector<double> C(e.point.size());
    for (std::size_t k = 0; k < C.size(); ++k) C[k] = c * (e.y[k] > 0 ? wp : wn) * e.count[k];
    return C;
  }

  SubModel train(KernelCache& kernel, const Entries& e, double c, std::span<const double> warm = {}) const {
    const auto C = bounds(e, c);
    return train_entries(kernel, e.point, e.y, C, {.eps = config_.tolerance}, warm);
  }

  // Per-fold warm starts for one gamma: the alphas at the previous C and that C.
  struct Warm {
    std::vector<std::vector<double>> alpha;
    double c = 0;
  };

  // Mean over folds of the balanced accuracy at (c, gamma). Must be called for one gamma from one
  // thread at a time (the gamma's cache and warm start are not shared).
  double score(double c, double gamma, Warm* warm = nullptr) {
    if (plans_.empty()) fail("SvmCrossValidation::score: built without folds");
    KernelCache& K = kernel(gamma);
    double total = 0;
    if (warm && warm->alpha.size() != plans_.size()) warm->alpha.assign(plans_.size(), {});
    for (std::size_t f = 0; f < plans_.size(); ++f) {
      const auto& plan = plans_[f];
      std::vector<double> start;
      if (warm && !warm->alpha[f].empty()) {
        // Scaling by C/C_prev keeps y'a = 0 and the box: a feasible start near the new optimum.
        start = warm->alpha[f];
        for (auto& a : start) a *= c / warm->c;
      }
      SubModel m = train(K, plan.train, c, start);
      if (warm) warm->alpha[f] = std::move(m.alpha);
      const auto dec = sub_decisions(K, m, plan.test.point);
      double right_pos = 0, right_neg = 0;
      for (std::size_t k = 0; k < dec.size(); ++k) {
        const bool positive = dec[k] > 0;
        if (plan.test.y[k] > 0 && positive) right_pos += plan.test.count[k];
        if (plan.test.y[k] < 0 && !positive) right_neg += plan.test.count[k];
      }
      double recall_sum = 0;
      int classes = 0;
      if (plan.test.n_pos > 0) recall_sum += right_pos / plan.test.n_pos, ++classes;
      if (plan.test.n_neg > 0) recall_sum += right_neg / plan.test.n_neg, ++classes;
      total += recall_sum / classes;
    }
    if (warm) warm->c = c;
    return total / static_cast<double>(plans_.size());
  }

private:
  struct Plan {
    Entries train, test;
  };
  const PreconditionSvmConfig& config_;
  Points U_;
  std::vector<Index> id_;
  std::vector<std::int8_t> y_;
  std::vector<Plan> plans_;
  std::map<double, std::unique_ptr<KernelCache>> caches_;
};

struct GridChoice {
  double c = 0, gamma = 0, score = -1;
  int evaluated = 0;
};

// Scores of grid points, keyed by (C index, gamma index): the map's order is the reference's order
// (C outer, gamma inner), in which ties go to the first point.
using GridScores = std::map<std::pair<std::size_t, std::size_t>, double>;

// Scores the sub-grid cis x gis that `scores` lacks, row by row in C order, each row in parallel over
// gamma (with warm starts along C per gamma). Stops after a row that reaches balanced accuracy 1, which
// no later point can beat.
inline void score_grid(SvmCrossValidation& cv, const std::vector<double>& cs, const std::vector<double>& gammas,
                       const std::vector<std::size_t>& cis, const std::vector<std::size_t>& gis, bool warm_start,
                       GridScores& scores) {
  for (std::size_t g : gis) cv.kernel(gammas[g]);  // create the caches before the threads share the map
  std::vector<SvmCrossValidation::Warm> warm(gis.size());
  for (std::size_t ci : cis) {
    std::vector<double> row(gis.size(), -1);
    parallel_for(gis.size(), [&](std::size_t k) {
      if (scores.count({ci, gis[k]})) return;
      row[k] = cv.score(cs[ci], gammas[gis[k]], warm_start ? &warm[k] : nullptr);
    });
    bool perfect = false;
    for (std::size_t k = 0; k < gis.size(); ++k) {
      if (row[k] >= 0) scores[{ci, gis[k]}] = row[k];
      perfect = perfect || scores[{ci, gis[k]}] >= 1.0;
    }
    if (perfect) break;
  }
}

inline GridChoice best_of(const GridScores& scores, const std::vector<double>& cs, const std::vector<double>& gammas) {
  GridChoice best;
  for (const auto& [key, s] : scores) {
    ++best.evaluated;
    if (s > best.score) best.score = s, best.c = cs[key.first], best.gamma = gammas[key.second];
  }
  return best;
}

inline std::vector<std::size_t> index_range(std::size_t from, std::size_t to, std::size_t step) {
  std::vector<std::size_t> out;
  for (std::size_t i = from; i <= to; i += step) out.push_back(i);
  return out;
}

// The (C, gamma) grid search. stride 1: every point. stride s > 1: every s-th value of each grid, then,
// when `refine`, every point within s-1 steps of the best of those (the balanced-accuracy surface is
// smooth in log C and gamma, so the optimum lies near the best coarse point).
inline GridChoice grid_search_svm(SvmCrossValidation& cv, const std::vector<double>& cs,
                                  const std::vector<double>& gammas, int stride, bool refine, bool warm_start) {
  const std::size_t s = static_cast<std::size_t>(std::max(stride, 1));
  GridScores scores;
  score_grid(cv, cs, gammas, index_range(0, cs.size() - 1, s), index_range(0, gammas.size() - 1, s), warm_start, scores);
  if (s > 1 && refine) {
    const auto coarse = best_of(scores, cs, gammas);
    const auto ci = static_cast<std::size_t>(std::find(cs.begin(), cs.end(), coarse.c) - cs.begin());
    const auto gi = static_cast<std::size_t>(std::find(gammas.begin(), gammas.end(), coarse.gamma) - gammas.begin());
    score_grid(cv, cs, gammas, index_range(ci >= s - 1 ? ci - (s - 1) : 0, std::min(cs.size() - 1, ci + s - 1), 1),
               index_range(gi >= s - 1 ? gi - (s - 1) : 0, std::min(gammas.size() - 1, gi + s - 1), 1), warm_start,
               scores);
  }
  return best_of(scores, cs, gammas);
}

}  // namespace detail

class PreconditionSvm {
public:
  explicit PreconditionSvm(PreconditionSvmConfig config = {}) : config_(std::move(config)) {
    if (config_.c_grid.empty() || config_.gamma_grid.empty()) fail("PreconditionSvm: the C and gamma grids must not be empty");
    for (double c : config_.c_grid)
      if (!(c > 0) || !std::isfinite(c)) fail("PreconditionSvm: C grid value {} must be finite and > 0", c);
    for (double g : config_.gamma_grid)
      if (!(g > 0) || !std::isfinite(g)) fail("PreconditionSvm: gamma grid value {} must be finite and > 0", g);
    if (config_.folds < 2) fail("PreconditionSvm: folds = {} must be >= 2", config_.folds);
    if (config_.platt_folds < 2) fail("PreconditionSvm: platt_folds = {} must be >= 2", config_.platt_folds);
    if (config_.coarse_samples < 0) fail("PreconditionSvm: coarse_samples = {} must be >= 0", config_.coarse_samples);
    if (config_.tune_samples < 0) fail("PreconditionSvm: tune_samples = {} must be >= 0", config_.tune_samples);
    if (config_.resolve_conflicts) check_conflict_config(config_.conflicts);
  }

  const PreconditionSvmConfig& config() const { return config_; }

  // Saves or restores what a fit learned; the configuration is the prototype's (restore into a copy of it).
  template <typename Archive>
  void serialize(Archive& ar) {
    ar(dim_, features_, conflicts_.conflict_cells, conflicts_.conflict_points, conflicts_.added, c_, gamma_, cv_score_);
    ar(seconds_.select, seconds_.conflicts, seconds_.tune, seconds_.final, svm_);
  }

  // Wall seconds of the last fit's phases, for profiling the precondition stage.
  struct FitSeconds {
    double select = 0, conflicts = 0, tune = 0, final = 0;
  };

  // X: the full state (dim x n); y in {0, 1}. rng draws the coarse subsample and Platt's folds.
  void fit(const Points& X, const Labels& y, Rng& rng) {
    using clock = std::chrono::steady_clock;
    auto since = [](clock::time_point t0) { return std::chrono::duration<double>(clock::now() - t0).count(); };
    seconds_ = {};
    Index n_pos, n_neg;
    const auto yy = detail::check_training_set(X, y, "PreconditionSvm::fit", n_pos, n_neg);
    (void)yy;
    if (std::min(n_pos, n_neg) < 1 || X.cols() < config_.folds)
      fail("PreconditionSvm::fit: {} points cannot fill {} folds", X.cols(), config_.folds);
    dim_ = X.rows();
    conflicts_ = {};
    std::vector<int> all(static_cast<std::size_t>(dim_));
    for (int j = 0; j < static_cast<int>(dim_); ++j) all[static_cast<std::size_t>(j)] = j;

    features_ = all;
    auto t0 = clock::now();
    if (config_.select_features && dim_ > 1) {
      // The selection runs on a stratified subsample (the coarse search); the final tuning on all data.
      const auto coarse = subsample_above(X, y, config_.coarse_samples, rng);
      features_ = coarse ? select(coarse->first, coarse->second, all) : select(X, y, all);
    }
    seconds_.select = since(t0);
    t0 = clock::now();
    if (config_.resolve_conflicts && dim_ > 1) {
      Rng shuffles(rng());  // one draw, so the later draws do not depend on how many shuffles ran
      features_ = resolve_label_conflicts(X, y, features_, config_.conflicts, shuffles, &conflicts_);
    }
    features_ = whole_groups(features_);
    seconds_.conflicts = since(t0);
    t0 = clock::now();

    // The grid on a subsample when there is one; the all-data cross-validation then serves only the
    // final fit, which needs its kernel cache and distinct points but no folds.
    const auto sample = subsample_above(X, y, config_.tune_samples, rng);
    detail::SvmCrossValidation cv(X, y, features_, sample ? 0 : config_.folds, config_);
    std::optional<detail::SvmCrossValidation> tune;
    if (sample) tune.emplace(sample->first, sample->second, features_, config_.folds, config_);
    const auto choice = detail::grid_search_svm(sample ? *tune : cv, config_.c_grid, config_.gamma_grid,
                                                config_.coarse_stride, true, config_.warm_start);
    c_ = choice.c, gamma_ = choice.gamma, cv_score_ = choice.score;
    tune.reset();  // its kernel caches
    seconds_.tune = since(t0);
    t0 = clock::now();
    fit_final(cv, X, y, rng);
    seconds_.final = since(t0);
  }

  // What a fit chose: the variables and (C, gamma), and Platt's sigmoid f -> 1 / (1 + exp(A f + B))
  // when it is to be kept (NaN: fit_with fits a new one on cross-validation folds).
  struct Settings {
    std::vector<int> features;
    double c = 0, gamma = 0;
    double platt_a = std::numeric_limits<double>::quiet_NaN(), platt_b = std::numeric_limits<double>::quiet_NaN();
  };
  Settings settings() const {
    if (dim_ == 0) fail("PreconditionSvm::settings: called before fit");
    return {features_, c_, gamma_};
  }
  // The same with the fitted sigmoid, for a refit that keeps the calibration as well.
  Settings calibrated_settings() const {
    Settings s = settings();
    s.platt_a = svm_.platt_a(), s.platt_b = svm_.platt_b();
    return s;
  }
  // Fits with settings chosen earlier (by a fit on similar data): no selection and no grid, only
  // the final model and, unless the settings carry one, Platt's sigmoid on platt_folds folds (five
  // more SMO solves, most of a large fit's cost). The abstraction reuses a partition's settings
  // from the previous cycle this way (PreconditionConfig::reuse_growth, reuse_sigmoid).
  // cv_balanced_accuracy() is then NaN: nothing was scored.
  void fit_with(const Settings& s, const Points& X, const Labels& y, Rng& rng) {
    using clock = std::chrono::steady_clock;
    Index n_pos, n_neg;
    (void)detail::check_training_set(X, y, "PreconditionSvm::fit_with", n_pos, n_neg);
    if (std::min(n_pos, n_neg) < 1) fail("PreconditionSvm::fit_with: the training set has a single class");
    if (s.features.empty()) fail("PreconditionSvm::fit_with: the settings select no variable");
    for (std::size_t a = 0; a < s.features.size(); ++a)
      if (s.features[a] < 0 || s.features[a] >= X.rows() || (a > 0 && s.features[a] <= s.features[a - 1]))
        fail("PreconditionSvm::fit_with: feature {} is not an ascending variable of {}", s.features[a], X.rows());
    if (!(s.c > 0) || !std::isfinite(s.c) || !(s.gamma > 0) || !std::isfinite(s.gamma))
      fail("PreconditionSvm::fit_with: C = {} and gamma = {} must be finite and > 0", s.c, s.gamma);
    const bool keep_sigmoid = !std::isnan(s.platt_a) || !std::isnan(s.platt_b);
    if (keep_sigmoid && !(std::isfinite(s.platt_a) && std::isfinite(s.platt_b)))
      fail("PreconditionSvm::fit_with: Platt's sigmoid A = {}, B = {} must both be finite (or both NaN: fit one)",
           s.platt_a, s.platt_b);
    const auto t0 = clock::now();
    seconds_ = {};
    dim_ = X.rows();
    conflicts_ = {};
    features_ = whole_groups(s.features);
    c_ = s.c, gamma_ = s.gamma, cv_score_ = std::numeric_limits<double>::quiet_NaN();
    detail::SvmCrossValidation cv(X, y, features_, 0, config_);
    if (keep_sigmoid) fit_final(cv, X, y, rng, std::pair{s.platt_a, s.platt_b});
    else fit_final(cv, X, y, rng);
    seconds_.final = std::chrono::duration<double>(clock::now() - t0).count();
  }
  const FitSeconds& fit_seconds() const { return seconds_; }

  // Variables that belong together (the abstraction hands its factors; ClassifierTakesVariableGroups):
  // the model then reads every variable of a group one of whose variables was selected. One variable
  // can stand for its group in the selection's scores, but not in the kernel: two situations may lie
  // close on it and far apart on the others (a key in place and a used key share an x, not a y).
  // Disjoint groups of distinct variables; checked against the data's dimension at fit. Empty: none.
  void set_variable_groups(std::vector<std::vector<int>> groups) {
    std::vector<int> seen;
    for (const auto& g : groups)
      for (int v : g) {
        if (v < 0) fail("PreconditionSvm::set_variable_groups: variable {} is negative", v);
        if (std::find(seen.begin(), seen.end(), v) != seen.end())
          fail("PreconditionSvm::set_variable_groups: variable {} is in two groups (or twice in one)", v);
        seen.push_back(v);
      }
    groups_ = std::move(groups);
  }
  const std::vector<std::vector<int>>& variable_groups() const { return groups_; }

  // The selected state variables, ascending.
  const std::vector<int>& features() const { return features_; }
  double c() const { return c_; }
  double gamma() const { return gamma_; }
  // The chosen model's mean cross-validated balanced accuracy on the tuning data (all the data when
  // it has at most tune_samples points, else the stratified subsample the grid ran on).
  double cv_balanced_accuracy() const { return cv_score_; }
  const RbfSvm& classifier() const { return svm_; }
  Index dim() const { return dim_; }
  // What the conflict pass found (empty unless config().resolve_conflicts).
  const ConflictReport& conflicts() const { return conflicts_; }

  double probability(const State& x) const {
    check(x.rows(), "probability");
    State v(static_cast<Index>(features_.size()));
    for (std::size_t a = 0; a < features_.size(); ++a) v(static_cast<Index>(a)) = x(features_[a]);
    return svm_.probability(v);
  }
  Eigen::VectorXd probabilities(const Points& X) const {
    check(X.rows(), "probabilities");
    return svm_.probabilities(project(X));
  }
  Eigen::VectorXd decision_values(const Points& X) const {
    check(X.rows(), "decision_values");
    return svm_.decision_values(project(X));
  }

  // Separable scores (ClassifierSeparable): the SVM's kernel factored over groups of state variables.
  Index term_count() const { return dim_ > 0 ? svm_.term_count() : 0; }
  Eigen::MatrixXd group_terms(std::span<const int> vars, const Points& V) const {
    if (static_cast<Index>(vars.size()) != V.rows())
      fail("PreconditionSvm::group_terms: {} variables for {} rows", vars.size(), V.rows());
    std::vector<Index> dims, rows;
    for (std::size_t a = 0; a < features_.size(); ++a)
      if (auto at = std::find(vars.begin(), vars.end(), features_[a]); at != vars.end())
        dims.push_back(static_cast<Index>(a)), rows.push_back(static_cast<Index>(at - vars.begin()));
    if (dims.empty()) return Eigen::MatrixXd(0, V.cols());
    return svm_.partial_kernel(dims, V, rows);
  }
  const Eigen::VectorXd& term_weights() const { return svm_.term_weights(); }
  double probability_of_sum(double s) const { return svm_.probability_of_sum(s); }

private:
  void check(Index rows, const char* what) const {
    if (dim_ == 0) fail("PreconditionSvm::{}: called before fit", what);
    if (rows != dim_) fail("PreconditionSvm::{}: x has dimension {}, the classifier was fitted on {}", what, rows, dim_);
  }
  Points project(const Points& X) const {
    Points P(static_cast<Index>(features_.size()), X.cols());
    for (std::size_t a = 0; a < features_.size(); ++a) P.row(static_cast<Index>(a)) = X.row(features_[a]);
    return P;
  }

  // stratified_subsample(X, y, samples) when X has more than samples > 0 columns, else nothing (use X).
  static std::optional<std::pair<Points, Labels>> subsample_above(const Points& X, const Labels& y, Index samples, Rng& rng) {
    if (samples <= 0 || X.cols() <= samples) return std::nullopt;
    return stratified_subsample(X, y, samples, rng);
  }

  // About `samples` columns with each class in proportion (at least min(n_class, 100) of each), drawn
  // uniformly without replacement, kept in input order (the unshuffled folds depend on it).
  static std::pair<Points, Labels> stratified_subsample(const Points& X, const Labels& y, Index samples, Rng& rng) {
    std::vector<Index> pos, neg;
    for (Index i = 0; i < y.size(); ++i) (y(i) == 1 ? pos : neg).push_back(i);
    const double n = static_cast<double>(y.size());
    auto take = [&](std::vector<Index>& v) {
      const Index want = std::min<Index>(static_cast<Index>(v.size()),
                                         std::max<Index>(std::min<Index>(static_cast<Index>(v.size()), 100),
                                                         static_cast<Index>(std::llround(double(samples) * double(v.size()) / n))));
      dpa::shuffle(v, rng);
      v.resize(static_cast<std::size_t>(want));
    };
    take(pos);
    take(neg);
    std::vector<Index> keep = pos;
    keep.insert(keep.end(), neg.begin(), neg.end());
    std::sort(keep.begin(), keep.end());
    Points Xs(X.rows(), static_cast<Index>(keep.size()));
    Labels ys(static_cast<Index>(keep.size()));
    for (std::size_t k = 0; k < keep.size(); ++k) Xs.col(static_cast<Index>(k)) = X.col(keep[k]), ys(static_cast<Index>(k)) = y(keep[k]);
    return {Xs, ys};
  }

  // The reference's selection with balanced accuracy: (C*, gamma*) from a (coarse) grid on all
  // variables, a backward pass that keeps each variable whose removal costs more than
  // removal_threshold, the best single variable if none was kept, then one forward pass adding
  // variables that gain more than addition_threshold (stopping at a perfect score).
  std::vector<int> select(const Points& X, const Labels& y, const std::vector<int>& all) {
    detail::SvmCrossValidation full(X, y, all, config_.folds, config_);
    const auto coarse = detail::grid_search_svm(full, config_.c_grid, config_.gamma_grid, config_.coarse_stride,
                                                false, config_.warm_start);
    const double total = coarse.score, c = coarse.c, gamma = coarse.gamma;
    auto score_of = [&](const std::vector<int>& vars) {
      detail::SvmCrossValidation cv(X, y, vars, config_.folds, config_);
      return cv.score(c, gamma);
    };
    const std::size_t d = all.size();
    std::vector<double> without(d);
    detail::parallel_for(d, [&](std::size_t m) {
      std::vector<int> vars;
      for (int v : all)
        if (v != static_cast<int>(m)) vars.push_back(v);
      without[m] = score_of(vars);
    });
    std::vector<int> mask;
    for (std::size_t m = 0; m < d; ++m)
      if (total - without[m] > config_.removal_threshold) mask.push_back(static_cast<int>(m));
    if (mask.empty()) {
      std::vector<double> single(d);
      detail::parallel_for(d, [&](std::size_t m) { single[m] = score_of({static_cast<int>(m)}); });
      mask.push_back(static_cast<int>(std::max_element(single.begin(), single.end()) - single.begin()));
    }
    double latest = score_of(mask);
    for (int m : all) {
      if (latest >= 1.0) break;
      if (std::find(mask.begin(), mask.end(), m) != mask.end()) continue;
      std::vector<int> vars = mask;
      vars.push_back(m);
      std::sort(vars.begin(), vars.end());
      const double sc = score_of(vars);
      if (sc - latest > config_.addition_threshold) mask = vars, latest = sc;
    }
    std::sort(mask.begin(), mask.end());
    return mask;
  }

  // The final model on all data at (c_, gamma_), on distinct points, with Platt's sigmoid from
  // platt_folds folds of a permutation drawn from rng, or the given one (rng is then not drawn from).
  void fit_final(detail::SvmCrossValidation& cv, const Points& X, const Labels& y, Rng& rng,
                 std::optional<std::pair<double, double>> sigmoid = std::nullopt) {
    const Index n = X.cols();
    detail::KernelCache& K = cv.kernel(gamma_);
    std::vector<Index> cols(static_cast<std::size_t>(n));
    for (Index i = 0; i < n; ++i) cols[static_cast<std::size_t>(i)] = i;
    const auto everything = cv.entries(cols);
    const detail::SubModel model = cv.train(K, everything, c_);
    if (!sigmoid) sigmoid = platt_on_folds(cv, K, y, rng);
    svm_ = RbfSvm({.c = c_, .gamma = gamma_, .platt_folds = config_.platt_folds, .cache_mb = config_.cache_mb});
    const double wp = double(n) / (2.0 * everything.n_pos), wn = double(n) / (2.0 * everything.n_neg);
    svm_.set_model(cv.distinct_points(), model, c_ * wp, c_ * wn);
    svm_.set_sigmoid(sigmoid->first, sigmoid->second);
  }

  // Platt's sigmoid fitted on out-of-fold decision values.
  std::pair<double, double> platt_on_folds(detail::SvmCrossValidation& cv, detail::KernelCache& K, const Labels& y,
                                           Rng& rng) {
    const Index n = y.size();
    std::vector<std::size_t> perm(static_cast<std::size_t>(n));
    for (std::size_t i = 0; i < perm.size(); ++i) perm[i] = i;
    dpa::shuffle(perm, rng);
    std::vector<double> dec(static_cast<std::size_t>(n), 0.0);
    const std::size_t l = perm.size(), k = static_cast<std::size_t>(config_.platt_folds);
    for (std::size_t f = 0; f < k; ++f) {
      const std::size_t begin = f * l / k, end = (f + 1) * l / k;
      std::vector<Index> train, test;
      for (std::size_t r = 0; r < l; ++r) (r >= begin && r < end ? test : train).push_back(static_cast<Index>(perm[r]));
      if (test.empty()) continue;
      const detail::SubModel m = cv.train(K, cv.entries(train), c_);
      std::vector<Index> ids(test.size());
      for (std::size_t t = 0; t < test.size(); ++t) ids[t] = cv.distinct_id(test[t]);
      const auto d = detail::sub_decisions(K, m, ids);
      for (std::size_t t = 0; t < test.size(); ++t) dec[static_cast<std::size_t>(test[t])] = d[t];
    }
    std::vector<std::int8_t> labels(static_cast<std::size_t>(n));
    for (Index i = 0; i < n; ++i) labels[static_cast<std::size_t>(i)] = y(i) == 1 ? 1 : -1;
    const auto [A, B] = detail::fit_sigmoid(dec, labels);
    return {A, B};
  }

  // `features` with every variable of each group it meets, ascending.
  std::vector<int> whole_groups(std::vector<int> features) const {
    for (const auto& g : groups_)
      for (int v : g)
        if (v >= dim_) fail("PreconditionSvm: variable group names variable {} of a {}-variable state", v, dim_);
    const std::vector<int> chosen = features;
    for (const auto& g : groups_)
      if (std::any_of(g.begin(), g.end(), [&](int v) { return std::find(chosen.begin(), chosen.end(), v) != chosen.end(); }))
        features.insert(features.end(), g.begin(), g.end());
    std::sort(features.begin(), features.end());
    features.erase(std::unique(features.begin(), features.end()), features.end());
    return features;
  }

  PreconditionSvmConfig config_;
  std::vector<std::vector<int>> groups_;
  Index dim_ = 0;
  std::vector<int> features_;
  ConflictReport conflicts_;
  double c_ = 0, gamma_ = 0, cv_score_ = 0;
  FitSeconds seconds_;
  RbfSvm svm_;
};

}  // namespace dpa::learn
