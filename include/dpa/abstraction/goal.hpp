// Goal symbols (skills-to-symbols §9, with §13.5 and §13.12): a classifier separates goal-flagged
// next states from all others, and the best-scoring conjunction of symbols on its factors becomes
// the goal, but only above a minimum score; otherwise the result says "no goal".
#pragma once

#include <algorithm>
#include <optional>
#include <vector>

#include "dpa/abstraction/common.hpp"
#include "dpa/abstraction/factors.hpp"
#include "dpa/abstraction/grounding.hpp"
#include "dpa/abstraction/precondition.hpp"
#include "dpa/abstraction/symbols.hpp"
#include "dpa/core/concepts.hpp"
#include "dpa/core/dataset.hpp"
#include "dpa/core/error.hpp"
#include "dpa/core/types.hpp"

namespace dpa::abstraction {

struct GoalConfig {
  bool enabled = true;
  double min_score = 0.1;  // the best conjunction must score at least this to be used (§13.12)
  // Sample cap for the goal classifier; every positive is kept when they are the minority (§13.5).
  PreconditionConfig sampling{};
};

// The goal classifier and the states it was trained to accept (the search's context).
template <typename Classifier>
  requires ProbabilisticClassifier<Classifier>
struct GoalClassifier {
  Precondition<Classifier> classifier;
  Points positives;  // goal-flagged next states (full dimension)
};

// Nullopt when there is nothing to learn: no goal-flagged row, or every row is goal-flagged.
template <typename Classifier>
  requires ProbabilisticClassifier<Classifier>
std::optional<GoalClassifier<Classifier>> learn_goal_classifier(const TransitionData& transitions, const Classifier& prototype,
                                                                const GoalConfig& config, Rng& rng) {
  if (!config.enabled) return std::nullopt;
  const PointsView ends = transitions.next_states();
  std::vector<SampleSource> pos, neg;
  std::vector<Index> pos_rows;
  for (Index r = 0; r < transitions.size(); ++r) {
    if (transitions.goal(r)) {
      pos.push_back({&ends, r});
      pos_rows.push_back(r);
    } else {
      neg.push_back({&ends, r});
    }
  }
  if (pos.empty() || neg.empty()) return std::nullopt;
  TrainingSet t = make_training_set(pos, neg, config.sampling, rng);
  Classifier c = prototype;
  c.fit(t.X, t.y, rng);
  Mask mask = classifier_mask(c, transitions.state_dim());
  return GoalClassifier<Classifier>{Precondition<Classifier>(std::move(c), std::move(mask), t.positives, t.negatives),
                                    gather(ends, pos_rows)};
}

// The best conjunction on the goal classifier's factors, if it scores at least min_score.
template <typename Classifier, typename Density>
std::optional<Conjunction> find_goal_symbols(const GoalClassifier<Classifier>& goal, const FactorSet& factors,
                                             const Vocabulary<Density>& vocabulary, const GoalConfig& config,
                                             const GroundingConfig& grounding, SearchStats* stats = nullptr) {
  const auto fs = factors.touching(goal.classifier.mask());
  auto scorer = [&](const Points& X) { return goal.classifier.probabilities(X); };
  auto all = find_conjunctions(scorer, fs, factors, vocabulary, goal.positives, config.min_score - 1e-12, grounding, stats);
  if (all.empty()) return std::nullopt;
  // argmax; ties keep the first in enumeration order
  auto best = std::max_element(all.begin(), all.end(), [](const Conjunction& a, const Conjunction& b) { return a.score < b.score; });
  return *best;
}

}  // namespace dpa::abstraction
