// Precondition learning: a probabilistic classifier per partition, trained on the partition's start
// states (positives) against the option's infeasible initiation states and the start states of the
// option's other partitions (negatives), under a sample cap that keeps all positives when they are
// the minority. With PreconditionConfig::separate_feasibility, two classifiers instead: one per option
// (can it start here: its feasible against its infeasible initiation rows) and one per partition
// (which partition follows: its starts against its siblings'), whose product is the precondition.
#pragma once

#include <algorithm>
#include <cmath>
#include <iterator>
#include <memory>
#include <optional>
#include <span>
#include <utility>
#include <vector>

#include <Eigen/Core>

#include "dpa/abstraction/common.hpp"
#include "dpa/abstraction/partition.hpp"
#include "dpa/core/concepts.hpp"
#include "dpa/core/dataset.hpp"
#include "dpa/core/error.hpp"
#include "dpa/core/types.hpp"

namespace dpa::abstraction {

struct PreconditionConfig {
  // Cap on positives + negatives per classifier (the reference's 10,000; 0 = no cap).
  Index max_samples = 10000;
  // Add the start states of the option's other partitions as negatives (the reference's default).
  bool augment_negatives = true;
  // Below the cap's share, keep every positive and draw only negatives. With false, the reference's
  // rule: keep all positives only below `few_positives`, else keep the class ratio.
  bool keep_minority_positives = true;
  Index few_positives = 100;
  // Settings reuse across builds (the loop rebuilds on data that only grows). When build() is given
  // the previous model, a partition that matches one of it (same option, `reuse_overlap` of the rows
  // each had in the old data in common) and whose positive and negative candidates grew by at most
  // `reuse_growth` since its settings were last searched is fitted with those settings
  // (ClassifierReusesSettings: the variables and (C, gamma)), skipping the selection and the grid. 0 = off
  // (every build searches, as the reference does). A partition that outgrew the bound searches
  // again, so the settings follow the data in steps of that size.
  double reuse_growth = 0;
  double reuse_overlap = 0.95;
  // With reuse, keep the previous fit's probability calibration as well (ClassifierReusesCalibration: Platt's
  // sigmoid), so that a reused fit is one SMO solve on the current data instead of six. Off by
  // default: the decision values of the refitted SVM are calibrated by a sigmoid of older data.
  bool reuse_sigmoid = false;
  // Incremental builds: a partition that continues one of the previous build's keeps that
  // precondition unchanged (no fit) when the previous classifier already labels what it has not
  // seen right, on at least this share of those positives and, separately, of those negatives. What
  // it has not seen: the rows added since that build, and the rows that moved into or out of the
  // partition. 0 = off (every precondition is fitted again); at most `keep_check_rows` of each class
  // are checked, drawn from the partition's stream.
  double keep_agreement = 0;
  Index keep_check_rows = 2000;
  // Each precondition reads whole factors: the classifier is handed the build's factors
  // (ClassifierTakesVariableGroups) and reads every variable of a factor it selects one of. The
  // symbols a precondition is grounded in are over whole factors anyway. Off: the reference, whose
  // selection may keep one variable of a factor, on which distinct situations can lie close. A
  // classifier without the hook reads what it selects, as with this off.
  bool whole_factors = false;
  // Learn whether the option can start apart from which of its partitions then follows: a
  // classifier per option on all its initiation rows (feasible against infeasible) and one per
  // partition on the option's starts (its own against its siblings'); the precondition is their
  // product. One classifier for both questions cannot use the feasible rows where the option was
  // not run (no partition owns them), so it refuses states at the edge of the ones it was run from.
  // Off: the reference's one classifier per partition.
  bool separate_feasibility = false;
};

inline void check_precondition_config(const PreconditionConfig& c) {
  if (!(c.reuse_growth >= 0) || !std::isfinite(c.reuse_growth))
    fail("PreconditionConfig: reuse_growth {} must be finite and >= 0", c.reuse_growth);
  if (!(c.reuse_overlap > 0 && c.reuse_overlap <= 1))
    fail("PreconditionConfig: reuse_overlap {} must be in (0, 1]", c.reuse_overlap);
  if (!(c.keep_agreement >= 0 && c.keep_agreement <= 1))
    fail("PreconditionConfig: keep_agreement {} must be in [0, 1]", c.keep_agreement);
  if (c.keep_agreement > 0 && c.keep_check_rows < 1)
    fail("PreconditionConfig: keep_check_rows {} must be >= 1 with keep_agreement", c.keep_check_rows);
  if (c.reuse_sigmoid && !(c.reuse_growth > 0))
    fail("PreconditionConfig: reuse_sigmoid needs reuse_growth > 0 (nothing is reused without it)");
}

// A labelled training set: positives first, then negatives (labels 1, 0).
struct TrainingSet {
  Points X;
  Labels y;
  Index positives = 0;
  Index negatives = 0;
};

// Picks rows under the cap (PreconditionConfig::max_samples and keep_minority_positives), then
// copies them once. `pos_source`/`neg_source` give, for each candidate, the matrix and column it
// comes from.
struct SampleSource {
  const PointsView* points;
  Index column;
};

inline TrainingSet make_training_set(const std::vector<SampleSource>& pos, const std::vector<SampleSource>& neg,
                                     const PreconditionConfig& config, Rng& rng) {
  const auto np = static_cast<Index>(pos.size());
  const auto nn = static_cast<Index>(neg.size());
  Index keep_p = np, keep_n = nn;
  if (config.max_samples > 0 && np + nn > config.max_samples) {
    const Index cap = config.max_samples;
    const bool keep_all_pos = config.keep_minority_positives ? np <= nn : np < config.few_positives;
    if (keep_all_pos && np < cap) {
      keep_n = cap - np;
    } else if (keep_all_pos) {  // positives alone exceed the cap: halve it between the classes
      keep_n = std::min(nn, cap / 2);
      keep_p = cap - keep_n;
    } else {
      keep_n = static_cast<Index>(std::llround(static_cast<double>(cap) * static_cast<double>(nn) /
                                               static_cast<double>(np + nn)));
      keep_p = cap - keep_n;
    }
  }
  const auto pick_p = sample_without_replacement(np, keep_p, rng);
  const auto pick_n = sample_without_replacement(nn, keep_n, rng);
  const Index dim = pos.empty() ? (neg.empty() ? 0 : neg[0].points->rows()) : pos[0].points->rows();
  TrainingSet t;
  t.positives = static_cast<Index>(pick_p.size());
  t.negatives = static_cast<Index>(pick_n.size());
  t.X.resize(dim, t.positives + t.negatives);
  t.y.resize(t.positives + t.negatives);
  Index c = 0;
  for (Index i : pick_p) {
    const auto& s = pos[static_cast<std::size_t>(i)];
    t.X.col(c) = s.points->col(s.column);
    t.y(c++) = 1;
  }
  for (Index i : pick_n) {
    const auto& s = neg[static_cast<std::size_t>(i)];
    t.X.col(c) = s.points->col(s.column);
    t.y(c++) = 0;
  }
  return t;
}

// The learned precondition of one partition. When the option was never infeasible and has no
// other partition there is nothing to tell apart: the precondition is then "always" (empty mask,
// probability 1), documented rather than an error, because such an option runs everywhere seen.
// With PreconditionConfig::separate_feasibility it is the product of its own classifier (which
// partition) and its option's feasibility, a Precondition shared by the option's partitions.
template <typename Classifier>
  requires ProbabilisticClassifier<Classifier>
class Precondition {
public:
  Precondition() = default;
  Precondition(Classifier classifier, Mask mask, Index positives, Index negatives)
      : classifier_(std::move(classifier)), mask_(std::move(mask)), positives_(positives), negatives_(negatives) {}
  static Precondition always(Index positives) {
    Precondition p;
    p.positives_ = positives;
    return p;
  }

  bool is_always() const { return !classifier_.has_value() && !(feasibility_ && !feasibility_->is_always()); }
  // Whether the classifier was fitted with a previous build's settings (no search), and the
  // candidate counts (positives, negatives before the cap) when its settings were last searched.
  bool reused_settings() const { return reused_; }
  // Whether it is the previous build's precondition, kept unchanged (PreconditionConfig::keep_agreement).
  bool kept() const { return kept_; }
  void set_kept() { kept_ = true; }
  Index searched_positives() const { return searched_positives_; }
  Index searched_negatives() const { return searched_negatives_; }
  void set_search_origin(Index positives, Index negatives, bool reused) {
    searched_positives_ = positives, searched_negatives_ = negatives, reused_ = reused;
  }
  // The state variables the precondition reads, its feasibility's included (sorted); empty for "always".
  const Mask& mask() const { return feasibility_ ? joint_mask_ : mask_; }
  // Its own classifier (null: its own part is "always"), and the option's feasibility it is
  // multiplied by (null: none learned apart).
  const Classifier* classifier() const { return classifier_ ? &*classifier_ : nullptr; }
  const Precondition* feasibility() const { return feasibility_.get(); }
  void set_feasibility(std::shared_ptr<const Precondition> f) {
    feasibility_ = std::move(f);
    joint_mask_.clear();
    if (!feasibility_) return;
    const Mask& other = feasibility_->mask();
    std::set_union(mask_.begin(), mask_.end(), other.begin(), other.end(), std::back_inserter(joint_mask_));
  }
  Index positives() const { return positives_; }  // training set sizes after the cap
  Index negatives() const { return negatives_; }

  template <typename Derived>
  double probability(const Eigen::MatrixBase<Derived>& state) const {
    const double own = classifier_ ? classifier_->probability(State(state)) : 1.0;
    return feasibility_ ? own * feasibility_->probability(state) : own;
  }
  // Saves or restores it; a classifier is restored into a copy of `prototype` (core/archive.hpp).
  template <typename Archive>
  void serialize(Archive& ar, const Classifier& prototype) {
    bool fitted = classifier_.has_value();
    ar(fitted);
    if constexpr (Archive::loading) {
      if (fitted) classifier_.emplace(prototype);
      else classifier_.reset();
    }
    if (fitted) ar(*classifier_);
    ar(mask_, positives_, negatives_, searched_positives_, searched_negatives_, reused_, kept_);
  }
  Eigen::VectorXd probabilities(const Points& states) const {
    Eigen::VectorXd p = own_probabilities(states);
    if (feasibility_) p.array() *= feasibility_->probabilities(states).array();
    return p;
  }
  // Its own classifier's alone, without the feasibility.
  Eigen::VectorXd own_probabilities(const Points& states) const {
    if (!classifier_) return Eigen::VectorXd::Ones(states.cols());
    Eigen::VectorXd p = classifier_->probabilities(states);
    if (p.size() != states.cols())
      fail("Precondition: the classifier returned {} probabilities for {} points", p.size(), states.cols());
    return p;
  }

private:
  std::optional<Classifier> classifier_;
  Mask mask_;
  std::shared_ptr<const Precondition> feasibility_;  // not saved: the model saves and relinks it
  Mask joint_mask_;
  Index positives_ = 0, negatives_ = 0;
  Index searched_positives_ = 0, searched_negatives_ = 0;
  bool reused_ = false;
  bool kept_ = false;
};

// The mask a fitted classifier reads: its features() when it has them, else every variable.
template <typename Classifier>
Mask classifier_mask(const Classifier& c, Index state_dim) {
  Mask mask;
  if constexpr (ClassifierFeatures<Classifier>) {
    for (int v : c.features()) mask.push_back(v);
    std::sort(mask.begin(), mask.end());
    mask.erase(std::unique(mask.begin(), mask.end()), mask.end());
    for (int v : mask)
      if (v < 0 || v >= state_dim) fail("Precondition: the classifier selected variable {} of {}", v, state_dim);
  } else {
    for (Index v = 0; v < state_dim; ++v) mask.push_back(static_cast<int>(v));
  }
  return mask;
}

// The partition of the previous build that `now` continues: among `before` (the previous build's
// partitions of the same option), the one sharing the most rows with it, if those shared rows are at
// least `overlap` of its rows and of the rows `now` has among the first `rows_before` (the previous
// build's data). Rows are compared by index, so the previous data must be a prefix of this data.
inline std::optional<std::size_t> continued_partition(const Partition& now, std::span<const Partition> before,
                                                      Index rows_before, double overlap) {
  const auto rows = now.rows();
  const auto old_end = std::lower_bound(rows.begin(), rows.end(), rows_before);
  const auto old_rows = static_cast<double>(old_end - rows.begin());
  if (old_rows == 0) return std::nullopt;
  std::optional<std::size_t> best;
  std::size_t best_shared = 0;
  for (std::size_t j = 0; j < before.size(); ++j) {
    if (before[j].option != now.option) continue;
    const auto theirs = before[j].rows();
    std::size_t shared = 0;
    for (auto a = rows.begin(), b = theirs.begin(); a != old_end && b != theirs.end();) {
      if (*a < *b) ++a;
      else if (*b < *a) ++b;
      else ++shared, ++a, ++b;
    }
    if (shared > best_shared) best_shared = shared, best = j;
  }
  if (!best) return std::nullopt;
  const auto shared = static_cast<double>(best_shared);
  if (shared < overlap * old_rows || shared < overlap * static_cast<double>(before[*best].size())) return std::nullopt;
  return best;
}

// What the previous build learned for the partition a new one continues (continued_partition), and
// how much data that build had: the first `transitions` and `initiation` rows of the current data.
template <typename Classifier>
struct PreviousFit {
  const Precondition<Classifier>* precondition = nullptr;
  const Partition* partition = nullptr;
  Index transitions = 0, initiation = 0;
};

namespace detail {

// The share of `rows` (at most `cap` of them, drawn from rng) that `p` labels as `label`
// (probability >= 0.5 for label 1); 1 when there are none.
template <typename Classifier>
double agreement(const Precondition<Classifier>& p, const std::vector<SampleSource>& rows, bool label, Index cap,
                 Rng& rng) {
  if (rows.empty()) return 1.0;
  const auto pick = sample_without_replacement(static_cast<Index>(rows.size()), cap, rng);
  Points X(rows[0].points->rows(), static_cast<Index>(pick.size()));
  for (std::size_t c = 0; c < pick.size(); ++c) {
    const auto& s = rows[static_cast<std::size_t>(pick[c])];
    X.col(static_cast<Index>(c)) = s.points->col(s.column);
  }
  const Eigen::VectorXd prob = p.own_probabilities(X);
  const Index right = label ? (prob.array() >= 0.5).count() : (prob.array() < 0.5).count();
  return static_cast<double>(right) / static_cast<double>(pick.size());
}

}  // namespace detail

namespace detail {

// Fits one classifier on `pos` against `neg` (none: "always"), or keeps `previous` unchanged when it
// labels the rows it has not seen (`unseen_pos`, `unseen_neg`) right under keep_agreement, or fits it
// with the previous settings under reuse_growth.
template <typename Classifier>
Precondition<Classifier> fit_precondition(const std::vector<SampleSource>& pos, const std::vector<SampleSource>& neg,
                                          const std::vector<SampleSource>& unseen_pos,
                                          const std::vector<SampleSource>& unseen_neg, Index state_dim,
                                          const Classifier& prototype, const PreconditionConfig& config, Rng& rng,
                                          const Precondition<Classifier>* previous, bool previous_known) {
  const auto np = static_cast<Index>(pos.size()), nn = static_cast<Index>(neg.size());
  if (neg.empty()) return Precondition<Classifier>::always(np);
  if (config.keep_agreement > 0 && previous && previous->classifier() && previous_known) {
    const double need = config.keep_agreement;
    if (agreement(*previous, unseen_pos, true, config.keep_check_rows, rng) >= need &&
        agreement(*previous, unseen_neg, false, config.keep_check_rows, rng) >= need) {
      Precondition<Classifier> kept = *previous;
      kept.set_feasibility(nullptr);
      kept.set_kept();
      return kept;
    }
  }
  TrainingSet t = make_training_set(pos, neg, config, rng);
  Classifier c = prototype;
  bool reused = false;
  if constexpr (ClassifierReusesSettings<Classifier>) {
    const double g = 1 + config.reuse_growth;
    reused = config.reuse_growth > 0 && previous && previous->classifier() &&
             static_cast<double>(np) <= g * static_cast<double>(previous->searched_positives()) &&
             static_cast<double>(nn) <= g * static_cast<double>(previous->searched_negatives());
    if (reused) {
      if constexpr (ClassifierReusesCalibration<Classifier>) {
        if (config.reuse_sigmoid) c.fit_with(previous->classifier()->calibrated_settings(), t.X, t.y, rng);
        else c.fit_with(previous->classifier()->settings(), t.X, t.y, rng);
      } else {
        c.fit_with(previous->classifier()->settings(), t.X, t.y, rng);
      }
    }
  }
  if (!reused) c.fit(t.X, t.y, rng);
  Mask mask = classifier_mask(c, state_dim);
  Precondition<Classifier> out(std::move(c), std::move(mask), t.positives, t.negatives);
  if (reused)
    out.set_search_origin(previous->searched_positives(), previous->searched_negatives(), true);
  else
    out.set_search_origin(np, nn, false);
  return out;
}

}  // namespace detail

// Learns the precondition of `partitions[which]`; `partitions` are all partitions of its option.
// `previous`: what the previous build learned for the partition this one continues (or nothing);
// kept under PreconditionConfig::keep_agreement, else its settings are reused under reuse_growth
// when the classifier satisfies ClassifierReusesSettings. Under separate_feasibility this is the
// partition's own part only (its starts against its siblings'); learn_feasibility gives the rest.
template <typename Classifier>
  requires ProbabilisticClassifier<Classifier>
Precondition<Classifier> learn_precondition(const TransitionData& transitions, const InitiationData& initiation,
                                            std::span<const Partition> partitions, std::size_t which,
                                            const Classifier& prototype, const PreconditionConfig& config, Rng& rng,
                                            const PreviousFit<Classifier>& previous_fit = {}) {
  if (which >= partitions.size()) fail("learn_precondition: partition {} of {}", which, partitions.size());
  const Partition& part = partitions[which];
  if (initiation.state_dim() != transitions.state_dim())
    fail("learn_precondition: initiation data has dimension {}, transitions {}", initiation.state_dim(),
         transitions.state_dim());
  const bool infeasible_negatives = !config.separate_feasibility;
  const PointsView starts = transitions.states();
  const PointsView init_states = initiation.states();
  std::vector<SampleSource> pos, neg;
  for (Index r : part.rows()) pos.push_back({&starts, r});
  if (pos.empty()) fail("learn_precondition: option {} partition {} has no rows", part.option, part.index);
  if (infeasible_negatives)
    for (Index r : initiation.rows_of(part.option))
      if (!initiation.feasible(r)) neg.push_back({&init_states, r});
  if (config.augment_negatives)
    for (const auto& other : partitions) {
      if (&other == &part) continue;
      if (other.option != part.option) fail("learn_precondition: partitions of options {} and {} mixed", part.option, other.option);
      for (Index r : other.rows()) neg.push_back({&starts, r});
    }
  // What the previous classifier has not seen: rows moved in or new (positives); new infeasible
  // starts, and rows new to or moved out of the partition into its siblings (negatives).
  std::vector<SampleSource> unseen_pos, unseen_neg;
  const bool known = previous_fit.precondition && previous_fit.partition;
  if (config.keep_agreement > 0 && known && !neg.empty()) {
    const auto before = previous_fit.partition->rows();
    const auto was_here = [&](Index r) { return std::binary_search(before.begin(), before.end(), r); };
    for (Index r : part.rows())
      if (!was_here(r)) unseen_pos.push_back({&starts, r});
    if (infeasible_negatives)
      for (Index r : initiation.rows_of(part.option))
        if (r >= previous_fit.initiation && !initiation.feasible(r)) unseen_neg.push_back({&init_states, r});
    if (config.augment_negatives)
      for (const auto& other : partitions)
        if (&other != &part)
          for (Index r : other.rows())
            if (r >= previous_fit.transitions || was_here(r)) unseen_neg.push_back({&starts, r});
  }
  return detail::fit_precondition(pos, neg, unseen_pos, unseen_neg, transitions.state_dim(), prototype, config, rng,
                                  previous_fit.precondition, known);
}

// PreconditionConfig::separate_feasibility: whether `option` can start, from all its initiation rows
// (feasible against infeasible; without feasible rows, its transitions' starts are the positives).
// `previous`: the previous build's feasibility of the option and the initiation rows it had.
template <typename Classifier>
  requires ProbabilisticClassifier<Classifier>
Precondition<Classifier> learn_feasibility(const TransitionData& transitions, const InitiationData& initiation,
                                           OptionId option, const Classifier& prototype,
                                           const PreconditionConfig& config, Rng& rng,
                                           const Precondition<Classifier>* previous = nullptr,
                                           Index previous_initiation = 0) {
  if (initiation.state_dim() != transitions.state_dim())
    fail("learn_feasibility: initiation data has dimension {}, transitions {}", initiation.state_dim(),
         transitions.state_dim());
  const PointsView init_states = initiation.states();
  std::vector<SampleSource> pos, neg, unseen_pos, unseen_neg;
  for (Index r : initiation.rows_of(option)) {
    const bool fresh = previous && config.keep_agreement > 0 && r >= previous_initiation;  // for the keep check
    (initiation.feasible(r) ? pos : neg).push_back({&init_states, r});
    if (fresh) (initiation.feasible(r) ? unseen_pos : unseen_neg).push_back({&init_states, r});
  }
  const PointsView starts = transitions.states();
  if (pos.empty())
    for (Index r : transitions.rows_of(option)) pos.push_back({&starts, r});
  if (pos.empty()) fail("learn_feasibility: option {} has no feasible initiation row and no transition", option);
  return detail::fit_precondition(pos, neg, unseen_pos, unseen_neg, transitions.state_dim(), prototype, config, rng,
                                  previous, previous != nullptr);
}

}  // namespace dpa::abstraction
