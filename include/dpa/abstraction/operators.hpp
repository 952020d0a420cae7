// Operator grounding: each partition becomes one PPDDL action per accepted conjunction of
// precondition symbols, with a failure outcome when the conjunction scores below the high
// threshold, and per outcome its add symbols, the deletes that keep one symbol true per factor,
// and its mean reward.
#pragma once

#include <algorithm>
#include <cmath>
#include <limits>
#include <map>
#include <optional>
#include <span>
#include <vector>

#include "dpa/abstraction/effect.hpp"
#include "dpa/abstraction/factors.hpp"
#include "dpa/abstraction/grounding.hpp"
#include "dpa/abstraction/observation.hpp"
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
  template <typename Archive>
  void serialize(Archive& ar) {
    ar(outcome, probability, add, del, reward);
  }
};

struct GroundedAction {
  int id = -1;  // position in the domain's action list (the name's trailing index)
  OptionId option = 0;
  int partition = -1;           // index into the model's partitions
  int partition_in_option = 0;  // Partition::index
  std::vector<int> precondition;  // symbol ids, factor order (notfailed is implied)
  double score = 1;               // the classifier's mean probability on the precondition's samples
  std::vector<GroundedOutcome> outcomes;  // the failure outcome first, when present
  template <typename Archive>
  void serialize(Archive& ar) {
    ar(id, option, partition, partition_in_option, precondition, score, outcomes);
  }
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

// What the data say about a conjunction of one partition, where they observed it
// (GroundingConfig::evidence_rows): the states of the option's recorded steps and executions in
// which every symbol of the conjunction was the one observed on its factor.
struct ObservedOutcomes {
  // The share of those steps in which the option could start, times the share of its executions
  // there that followed this partition: the chance that the action does what it says.
  double success = 0;
  struct End {
    std::size_t outcome;    // the partition's outcome
    std::vector<int> add;   // the symbols its executions were observed to end in, per changed factor
    double share;           // of this partition's executions there
  };
  std::vector<End> ends;
  // The option never ran there: `success` is the share of steps it could start in, the outcomes
  // are the partition's own (and its classifier's score bounds the success).
  bool unknown_outcomes = false;
};

namespace detail {

// Whether observed symbolic state `state` has symbols[k] on factors[k] for every k.
inline bool observed_in(const PartitionEvidence& e, int state, std::span<const int> factors, std::span<const int> symbols) {
  const auto& s = (*e.states)[state];
  for (std::size_t k = 0; k < factors.size(); ++k)
    if (s[static_cast<std::size_t>(factors[k])] != symbols[k]) return false;
  return true;
}

// The factor (outside `factors`) whose observed symbol best explains where a conjunction of the
// partition works and where not: its steps grouped by that symbol, the success share of each group,
// and the weighted Bernoulli variance sum_g n_g p_g (1 - p_g) against the conjunction's own n p (1 - p).
// Returns the factor and its groups (symbol, steps) when the split removes at least half the variance
// and leaves two or more groups of at least `min_rows` steps; nullopt otherwise.
inline std::optional<std::pair<int, std::vector<int>>> explaining_factor(const PartitionEvidence& e, std::size_t factor_count,
                                                                          std::span<const int> factors,
                                                                          std::span<const int> symbols, Index min_rows) {
  struct Group {
    double feasible = 0, steps = 0, executed = 0, mine = 0;
    double success() const { return executed > 0 ? feasible / steps * mine / executed : 0.0; }
  };
  auto variance = [](double n, double p) { return n * p * (1 - p); };
  std::optional<std::pair<int, std::vector<int>>> best;
  double best_variance = 0;
  for (std::size_t g = 0; g < factor_count; ++g) {
    if (std::find(factors.begin(), factors.end(), static_cast<int>(g)) != factors.end()) continue;
    std::map<int, Group> groups;
    auto add = [&](const std::vector<StateCount>& counts, double Group::*field) {
      for (const auto& sc : counts)
        if (observed_in(e, sc.state, factors, symbols))
          groups[(*e.states)[sc.state][g]].*field += static_cast<double>(sc.count);
    };
    add(e.feasible, &Group::feasible);
    add(e.infeasible, &Group::steps);
    add(e.executed, &Group::executed);
    for (const auto& moves : e.moves)
      for (const auto& mv : moves)
        if (observed_in(e, mv.start, factors, symbols)) groups[(*e.states)[mv.start][g]].mine += static_cast<double>(mv.count);
    Group total;
    double split = 0;
    std::vector<int> kept;
    for (auto& [symbol, grp] : groups) {
      grp.steps += grp.feasible;
      total.feasible += grp.feasible, total.steps += grp.steps, total.executed += grp.executed, total.mine += grp.mine;
      split += variance(grp.steps, grp.success());
      if (symbol >= 0 && grp.steps >= static_cast<double>(min_rows)) kept.push_back(symbol);
    }
    if (kept.size() < 2) continue;
    const double before = variance(total.steps, total.success());
    if (split <= before / 2 && (!best || split < best_variance)) best = {{static_cast<int>(g), kept}}, best_variance = split;
  }
  return best;
}

}  // namespace detail

// Nullopt when fewer than `min_rows` recorded steps matched.
// `pre_factors`: the conjunction's factors, one symbol each in `symbols`. An end factor observed
// without a symbol keeps the outcome's own add symbol.
template <typename Density>
std::optional<ObservedOutcomes> observed_outcomes(const PartitionEvidence& evidence, std::span<const int> pre_factors,
                                                  std::span<const int> symbols, const FactorSet& factors,
                                                  const std::vector<Effect<Density>>& effects,
                                                  const std::vector<std::vector<int>>& add_lists, Index min_rows) {
  auto matches = [&](int state) { return detail::observed_in(evidence, state, pre_factors, symbols); };
  auto total = [&](const std::vector<StateCount>& counts) {
    Index n = 0;
    for (const auto& sc : counts) n += matches(sc.state) ? sc.count : 0;
    return n;
  };
  const Index feasible = total(evidence.feasible), steps = feasible + total(evidence.infeasible);
  if (steps < std::max<Index>(min_rows, 1)) return std::nullopt;
  ObservedOutcomes out;
  const double can_start = static_cast<double>(feasible) / static_cast<double>(steps);
  const Index executed = total(evidence.executed);
  if (executed == 0) {  // it could start there but never ran: no outcome to go by
    out.success = can_start;
    out.unknown_outcomes = true;
    return out;
  }
  // The partition's executions by (outcome, observed end symbols on its changed factors), those
  // that started in the conjunction and all of them.
  using End = std::pair<std::size_t, std::vector<int>>;
  std::map<End, double> here, everywhere;
  double mine = 0, all = 0;
  for (std::size_t j = 0; j < evidence.moves.size(); ++j) {
    const auto changed = factors.cover(effects[j].mask);
    for (const auto& mv : evidence.moves[j]) {
      const auto& end = (*evidence.states)[mv.end];
      std::vector<int> add(changed.size());
      for (std::size_t k = 0; k < changed.size(); ++k) {
        const int seen = end[static_cast<std::size_t>(changed[k])];
        add[k] = seen >= 0 ? seen : add_lists[j][k];
      }
      const auto n = static_cast<double>(mv.count);
      all += n;
      if (matches(mv.start)) here[{j, add}] += n, mine += n;
      everywhere[{j, std::move(add)}] += n;
    }
  }
  out.success = can_start * mine / static_cast<double>(executed);
  // One pseudo-execution spread as the partition's own ends everywhere (a Dirichlet prior): a few
  // executions that all went one way (a lever that toggled three times of three) make no certainty.
  constexpr double prior = 1;
  for (const auto& [key, n] : everywhere) {
    const auto it = here.find(key);
    const double count = (it == here.end() ? 0.0 : it->second) + prior * n / all;
    out.ends.push_back({key.first, key.second, count / (mine + prior)});
  }
  return out;
}

// A precondition as find_conjunctions' scorer: the product of its own classifier and its option's
// feasibility (PreconditionConfig::separate_feasibility), each through its product path when both
// have one.
template <typename Classifier>
struct PreconditionScorer {
  const Precondition<Classifier>& precondition;
  Eigen::VectorXd operator()(const Points& X) const { return precondition.probabilities(X); }
  template <typename Density>
  std::optional<Eigen::MatrixXd> combinations(const std::vector<std::vector<int>>& assignments,
                                              const std::vector<Mask>& slot_variables,
                                              const Vocabulary<Density>& vocabulary, const Points& context, Index n) const {
    std::optional<Eigen::MatrixXd> out;
    for (const Precondition<Classifier>* part : {&precondition, precondition.feasibility()}) {
      if (!part || !part->classifier()) continue;
      auto p = ClassifierScorer<Classifier>{*part->classifier()}.combinations(assignments, slot_variables, vocabulary,
                                                                             context, n);
      if (!p) return std::nullopt;
      if (out) out->array() *= p->array();
      else out = std::move(p);
    }
    return out;
  }
};

// The actions of one partition (ids unset; the model numbers them in canonical order).
// `add_lists[j]`: the symbols outcome j asserts (add_effect_symbols). `context`: the partition's
// positive start states (full dimension). `evidence`: the data as the model observes them
// (observation.hpp), used when GroundingConfig::evidence_rows > 0: a conjunction the data observed
// takes its probabilities and outcomes from them, and every conjunction the partition's own
// executions started in is an action too; elsewhere the classifier's score and the partition-wide
// outcome frequencies hold.
template <typename Classifier, typename Density>
std::vector<GroundedAction> ground_partition(const Partition& partition, int partition_position,
                                             const Precondition<Classifier>& precondition,
                                             const std::vector<Effect<Density>>& effects,
                                             const std::vector<std::vector<int>>& add_lists, const FactorSet& factors,
                                             const Vocabulary<Density>& vocabulary, const Points& context,
                                             const GroundingConfig& config, GroundingStats* stats = nullptr,
                                             const PartitionEvidence* evidence = nullptr) {
  if (effects.size() != partition.outcomes.size() || add_lists.size() != effects.size())
    fail("ground_partition: option {} partition {}: {} outcomes, {} effects, {} add lists", partition.option,
         partition.index, partition.outcomes.size(), effects.size(), add_lists.size());
  if (!(config.low_threshold >= 0 && config.low_threshold < config.high_threshold && config.high_threshold <= 1))
    fail("GroundingConfig: thresholds must satisfy 0 <= low ({}) < high ({}) <= 1", config.low_threshold,
         config.high_threshold);
  const bool observed = evidence && config.evidence_rows > 0;
  if (observed && evidence->moves.size() != effects.size())
    fail("ground_partition: option {} partition {}: evidence for {} outcomes, {} effects", partition.option,
         partition.index, evidence->moves.size(), effects.size());
  std::vector<Conjunction> accepted;
  std::vector<int> pre_factors;
  if (precondition.is_always()) {
    accepted.push_back(Conjunction{{}, 1.0});
  } else {
    pre_factors = factors.touching(precondition.mask());
    const PreconditionScorer<Classifier> scorer{precondition};
    accepted = find_conjunctions(scorer, pre_factors, factors, vocabulary, context, config.low_threshold, config, stats);
    if (observed) {
      // The conjunctions the partition's executions started in, on the precondition's factors (a
      // NaN score: the classifier did not accept them, only the data can).
      for (const auto& moves : evidence->moves)
        for (const auto& mv : moves) {
          const auto& s = (*evidence->states)[mv.start];
          std::vector<int> c;
          for (int f : pre_factors) c.push_back(s[static_cast<std::size_t>(f)]);
          if (std::find(c.begin(), c.end(), -1) != c.end()) continue;
          if (std::none_of(accepted.begin(), accepted.end(), [&](const Conjunction& a) { return a.symbols == c; }))
            accepted.push_back(Conjunction{std::move(c), std::numeric_limits<double>::quiet_NaN()});
        }
    }
  }
  // Conjunctions to ground, in order; one the data saw work only sometimes is split on the factor
  // that explains when (detail::explaining_factor) and grounded as its parts instead: a symbol of
  // that factor the data saw with it by its own counts, the others by the conjunction's.
  struct Candidate {
    std::vector<int> factors, symbols;  // factors ascending, one symbol each
    double score;                       // the classifier's (NaN: it did not accept the conjunction)
    std::optional<ObservedOutcomes> inherited{};  // what the data said of the conjunction it refines
  };
  std::vector<Candidate> work;
  for (auto& c : accepted) work.push_back({pre_factors, std::move(c.symbols), c.score});
  std::vector<GroundedAction> out;
  for (std::size_t w = 0; w < work.size(); ++w) {
    const Candidate c = work[w];
    auto data = observed ? observed_outcomes(*evidence, c.factors, c.symbols, factors, effects, add_lists,
                                             config.evidence_rows)
                         : std::nullopt;
    if (!data && c.inherited) data = c.inherited;
    const double score = !data ? c.score
                         : data->unknown_outcomes ? std::min(data->success, std::isnan(c.score) ? 0.0 : c.score)
                                                  : data->success;
    if (!(score > config.low_threshold)) continue;  // hardly ever works there (NaN: never seen enough)
    if (observed && data && !data->unknown_outcomes && !c.inherited && score < config.high_threshold)
      if (const auto split = detail::explaining_factor(*evidence, factors.size(), c.factors, c.symbols, config.evidence_rows)) {
        const int g = split->first;
        const auto at = static_cast<std::size_t>(std::lower_bound(c.factors.begin(), c.factors.end(), g) - c.factors.begin());
        for (int symbol : vocabulary.on_factor(g)) {
          Candidate part{c.factors, c.symbols, c.score};
          part.factors.insert(part.factors.begin() + static_cast<std::ptrdiff_t>(at), g);
          part.symbols.insert(part.symbols.begin() + static_cast<std::ptrdiff_t>(at), symbol);
          const bool seen = std::find(split->second.begin(), split->second.end(), symbol) != split->second.end();
          if (!seen) part.inherited = data;
          work.push_back(std::move(part));
        }
        continue;
      }
    GroundedAction a;
    a.option = partition.option;
    a.partition = partition_position;
    a.partition_in_option = partition.index;
    a.precondition = c.symbols;
    a.score = score;
    const double remaining = score < config.high_threshold ? score : 1.0;
    if (score < config.high_threshold) {
      GroundedOutcome fail_outcome;
      fail_outcome.probability = 1 - score;
      a.outcomes.push_back(std::move(fail_outcome));
    }
    auto add_outcome = [&](std::size_t j, std::span<const int> add, double share) {
      GroundedOutcome o;
      o.outcome = static_cast<int>(j);
      o.probability = share * remaining;
      o.reward = effects[j].reward;
      outcome_literals(factors, vocabulary, effects[j], add, c.factors, c.symbols, o);
      // Outcomes of the same literals (two outcomes observed to end alike) are one.
      auto same = std::find_if(a.outcomes.begin(), a.outcomes.end(),
                               [&](const GroundedOutcome& x) { return !x.failure() && x.add == o.add && x.del == o.del; });
      // (Shares that sum to one can round above it: 9/28 + 18/28 + 1/28 is 1 + 2^-52.)
      if (same != a.outcomes.end()) same->probability = std::min(1.0, same->probability + o.probability);
      else a.outcomes.push_back(std::move(o));
    };
    if (data && !data->unknown_outcomes) {
      for (const auto& e : data->ends) add_outcome(e.outcome, e.add, e.share);
    } else {
      for (std::size_t j = 0; j < effects.size(); ++j) add_outcome(j, add_lists[j], effects[j].probability);
    }
    out.push_back(std::move(a));
  }
  return out;
}

}  // namespace dpa::abstraction
