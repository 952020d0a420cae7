// Goal symbols: a classifier separates goal-flagged next states from all others, and the
// best-scoring conjunction of symbols on its factors becomes the goal, but only above a minimum
// score; otherwise the result says "no goal". Then goal completion (ours): factors that every goal
// state has changed from the start in the same way join the goal (see
// GoalConfig::complete_min_positives).
#pragma once

#include <algorithm>
#include <limits>
#include <optional>
#include <span>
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
  double min_score = 0.1;  // the best conjunction must score at least this to be used
  // Sample cap for the goal classifier; every positive is kept when they are the minority.
  PreconditionConfig sampling{};
  // Goal completion, from this many goal-flagged states on (0 = off, the paper's goal). The
  // classifier's variable selection keeps a minimal set that separates the goal states seen so far,
  // and of redundant variables it keeps one, so the goal can leave out a change every goal state
  // shares and plans then reach it without that change. So each factor outside the conjunction on
  // which no goal state holds the start symbol and some symbol holds in all of them adds that symbol
  // (of several, the one with the highest mean log density there). Too few goal states make every
  // factor look constant, hence the minimum.
  int complete_min_positives = 3;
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

// Goal completion (GoalConfig::complete_min_positives): `goal` gains, for each factor it lacks, the
// symbol that holds in every goal state when the start symbol holds in none; symbols stay in factor
// order. start_symbols: one per factor, in factor order.
template <typename Density>
void complete_goal(Conjunction& goal, const Points& positives, std::span<const int> start_symbols,
                   const FactorSet& factors, const Vocabulary<Density>& vocabulary, const GoalConfig& config) {
  if (config.complete_min_positives <= 0 || positives.cols() < config.complete_min_positives) return;
  if (start_symbols.size() != factors.size())
    fail("complete_goal: {} start symbols for {} factors", start_symbols.size(), factors.size());
  // In how many goal states a symbol holds.
  auto holding = [&](const Symbol<Density>& s) {
    const auto h = s.holds_in(positives);
    return static_cast<Index>(std::count_if(h.begin(), h.end(), [](char c) { return c != 0; }));
  };
  std::vector<bool> present(factors.size(), false);
  for (int s : goal.symbols) present[static_cast<std::size_t>(vocabulary[static_cast<std::size_t>(s)].factor())] = true;
  for (std::size_t f = 0; f < factors.size(); ++f) {
    if (present[f] || holding(vocabulary[static_cast<std::size_t>(start_symbols[f])]) > 0) continue;
    int best = -1;
    double best_density = -std::numeric_limits<double>::infinity();
    for (int id : vocabulary.on_factor(static_cast<int>(f))) {
      const auto& s = vocabulary[static_cast<std::size_t>(id)];
      if (holding(s) < positives.cols()) continue;
      const double d = s.log_densities(positives).mean();
      if (d > best_density) best_density = d, best = id;  // ties keep the lowest id
    }
    if (best >= 0) goal.symbols.push_back(best);
  }
  std::sort(goal.symbols.begin(), goal.symbols.end(), [&](int a, int b) {
    return vocabulary[static_cast<std::size_t>(a)].factor() < vocabulary[static_cast<std::size_t>(b)].factor();
  });
}

// The best conjunction on the goal classifier's factors, if it scores at least min_score, completed
// by complete_goal (start_symbols: one per factor, in factor order; empty skips the completion).
template <typename Classifier, typename Density>
std::optional<Conjunction> find_goal_symbols(const GoalClassifier<Classifier>& goal, const FactorSet& factors,
                                             const Vocabulary<Density>& vocabulary, const GoalConfig& config,
                                             const GroundingConfig& grounding, GroundingStats* stats = nullptr,
                                             std::span<const int> start_symbols = {}) {
  const auto fs = factors.touching(goal.classifier.mask());
  auto scorer = [&](const Points& X) { return goal.classifier.probabilities(X); };
  auto all = find_conjunctions(scorer, fs, factors, vocabulary, goal.positives, config.min_score - 1e-12, grounding, stats);
  if (all.empty()) return std::nullopt;
  // argmax; ties keep the first in enumeration order
  auto best = std::max_element(all.begin(), all.end(), [](const Conjunction& a, const Conjunction& b) { return a.score < b.score; });
  Conjunction out = *best;
  if (!start_symbols.empty()) complete_goal(out, goal.positives, start_symbols, factors, vocabulary, config);
  return out;
}

}  // namespace dpa::abstraction
