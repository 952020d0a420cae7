// Operator grounding (skills-to-symbols §8): each partition becomes one PPDDL action per accepted
// conjunction of precondition symbols, with a failure outcome when the conjunction scores below the
// high threshold, and per outcome its add symbols, the deletes that keep one symbol true per
// factor (§13.13), and its mean reward.
#pragma once

#include <algorithm>
#include <optional>
#include <span>
#include <vector>

#include "dpa/abstraction/effect.hpp"
#include "dpa/abstraction/factors.hpp"
#include "dpa/abstraction/grounding.hpp"
#include "dpa/abstraction/precondition.hpp"
#include "dpa/abstraction/symbols.hpp"
#include "dpa/core/error.hpp"
#include "dpa/core/types.hpp"

namespace dpa::abstraction {

struct GroundedOutcome {
  int outcome = -1;  // the partition's outcome index; -1 = the failure outcome (not notfailed)
  double probability = 0;  // full precision; the writer rounds so that the printed values sum to 1
  std::vector<int> add;    // symbol ids, factor order
  std::vector<int> del;    // symbol ids, ascending
  std::optional<double> reward;
  bool failure() const { return outcome < 0; }
};

struct GroundedAction {
  int id = -1;  // position in the domain's action list (the name's trailing index)
  OptionId option = 0;
  int partition = -1;           // index into the model's partitions
  int partition_in_option = 0;  // Partition::index
  std::vector<int> precondition;  // symbol ids, factor order (notfailed is implied)
  double score = 1;               // the classifier's mean probability on the precondition's samples
  std::vector<GroundedOutcome> outcomes;  // the failure outcome first, when present
};

// The add and delete lists of outcome `effect` for an action whose precondition names `pre_symbols`
// on `pre_factors`: on each factor the outcome changes, its add symbol becomes the only true one.
// A precondition factor deletes the symbol the action named (the only one true there); any other
// changed factor deletes every other symbol on it, since the action does not know which was true.
template <typename Density>
void outcome_literals(const FactorSet& factors, const Vocabulary<Density>& vocabulary, const Effect<Density>& effect,
                      std::span<const int> add_list, std::span<const int> pre_factors, std::span<const int> pre_symbols,
                      GroundedOutcome& out) {
  const auto changed = factors.cover(effect.mask);
  if (changed.size() != add_list.size())
    fail("outcome_literals: an outcome changes {} factors but asserts {} symbols (each changed factor needs one)",
         changed.size(), add_list.size());
  out.add.assign(add_list.begin(), add_list.end());
  for (std::size_t k = 0; k < changed.size(); ++k) {
    const int f = changed[k];
    const int added = add_list[k];
    if (vocabulary[static_cast<std::size_t>(added)].factor() != f)
      fail("outcome_literals: symbol {} asserted on factor {} lies on factor {}", added, f,
           vocabulary[static_cast<std::size_t>(added)].factor());
    auto at = std::find(pre_factors.begin(), pre_factors.end(), f);
    if (at != pre_factors.end()) {
      const int named = pre_symbols[static_cast<std::size_t>(at - pre_factors.begin())];
      if (named != added) out.del.push_back(named);
    } else {
      for (int s : vocabulary.on_factor(f))
        if (s != added) out.del.push_back(s);
    }
  }
  std::sort(out.del.begin(), out.del.end());
}

// Per outcome j of a conjunction's action: how many of `outcome_starts[j]` (start states of the
// outcome's rows, full dimension) satisfy every symbol of the conjunction. `holds` caches, per
// symbol id, which of those states it holds in.
template <typename Density>
std::vector<Index> covered_rows(const std::vector<int>& symbols, const Vocabulary<Density>& vocabulary,
                                const std::vector<Points>& outcome_starts,
                                std::vector<std::vector<std::vector<char>>>& holds) {
  std::vector<Index> counts(outcome_starts.size(), 0);
  for (int id : symbols) {
    auto& h = holds[static_cast<std::size_t>(id)];
    if (!h.empty()) continue;
    for (const Points& starts : outcome_starts) h.push_back(vocabulary[static_cast<std::size_t>(id)].holds_in(starts));
  }
  for (std::size_t j = 0; j < outcome_starts.size(); ++j)
    for (Index c = 0; c < outcome_starts[j].cols(); ++c) {
      bool all = true;
      for (int id : symbols) all = all && holds[static_cast<std::size_t>(id)][j][static_cast<std::size_t>(c)];
      counts[j] += all;
    }
  return counts;
}

// The actions of one partition (ids unset; the model numbers them in canonical order).
// `add_lists[j]`: the symbols outcome j asserts (add_effect_symbols). `context`: the partition's
// positive start states (full dimension). `outcome_starts[j]`: start states of outcome j's rows
// (GroundingConfig::condition_outcomes; empty = partition-wide outcome probabilities).
template <typename Classifier, typename Density>
std::vector<GroundedAction> ground_partition(const Partition& partition, int partition_position,
                                             const Precondition<Classifier>& precondition,
                                             const std::vector<Effect<Density>>& effects,
                                             const std::vector<std::vector<int>>& add_lists, const FactorSet& factors,
                                             const Vocabulary<Density>& vocabulary, const Points& context,
                                             const GroundingConfig& config, SearchStats* stats = nullptr,
                                             const std::vector<Points>& outcome_starts = {}) {
  if (effects.size() != partition.outcomes.size() || add_lists.size() != effects.size())
    fail("ground_partition: option {} partition {}: {} outcomes, {} effects, {} add lists", partition.option,
         partition.index, partition.outcomes.size(), effects.size(), add_lists.size());
  if (!(config.low_threshold >= 0 && config.low_threshold < config.high_threshold && config.high_threshold <= 1))
    fail("GroundingConfig: thresholds must satisfy 0 <= low ({}) < high ({}) <= 1", config.low_threshold,
         config.high_threshold);
  std::vector<Conjunction> accepted;
  std::vector<int> pre_factors;
  if (precondition.is_always()) {
    accepted.push_back(Conjunction{{}, 1.0});
  } else {
    pre_factors = factors.touching(precondition.mask());
    auto scorer = [&](const Points& X) { return precondition.probabilities(X); };
    accepted = find_conjunctions(scorer, pre_factors, factors, vocabulary, context, config.low_threshold, config, stats);
  }
  const bool conditioned = !outcome_starts.empty() && effects.size() > 1;
  if (!outcome_starts.empty() && outcome_starts.size() != effects.size())
    fail("ground_partition: option {} partition {}: start states for {} outcomes, {} effects", partition.option,
         partition.index, outcome_starts.size(), effects.size());
  std::vector<std::vector<std::vector<char>>> holds(conditioned ? vocabulary.size() : 0);
  std::vector<GroundedAction> out;
  for (auto& c : accepted) {
    // The outcome mix where this precondition holds; the partition's own when no row lies there
    // (a conjunction that generalises beyond the data).
    std::vector<double> mix(effects.size());
    for (std::size_t j = 0; j < effects.size(); ++j) mix[j] = effects[j].probability;
    if (conditioned && !c.symbols.empty()) {
      const auto counts = covered_rows(c.symbols, vocabulary, outcome_starts, holds);
      Index covered = 0;
      for (Index n : counts) covered += n;
      if (covered > 0)
        for (std::size_t j = 0; j < effects.size(); ++j) mix[j] = static_cast<double>(counts[j]) / static_cast<double>(covered);
    }
    GroundedAction a;
    a.option = partition.option;
    a.partition = partition_position;
    a.partition_in_option = partition.index;
    a.precondition = c.symbols;
    a.score = c.score;
    double remaining = 1;
    if (c.score < config.high_threshold) {
      remaining = c.score;
      GroundedOutcome fail_outcome;
      fail_outcome.probability = 1 - c.score;
      a.outcomes.push_back(std::move(fail_outcome));
    }
    for (std::size_t j = 0; j < effects.size(); ++j) {
      if (!(mix[j] > 0)) continue;  // never happened where this precondition holds
      GroundedOutcome o;
      o.outcome = static_cast<int>(j);
      o.probability = mix[j] * remaining;
      o.reward = effects[j].reward;
      outcome_literals(factors, vocabulary, effects[j], add_lists[j], pre_factors, c.symbols, o);
      a.outcomes.push_back(std::move(o));
    }
    out.push_back(std::move(a));
  }
  return out;
}

}  // namespace dpa::abstraction
