// Model fidelity: how well a synthesized model predicts data it has never seen. The loop scores the
// previous cycle's model on each cycle's new initiation rows and transitions before they join the
// dataset (prequential evaluation), and checks whether ω^EX, replayed at the start of collection,
// ended where its target symbols hold. Every figure reads the world through the model's own
// observation function (SymbolicModel::symbols_of: per factor, the most likely symbol that holds),
// the one the closed-loop executor plans from.
#pragma once

#include <algorithm>
#include <cmath>
#include <concepts>
#include <limits>
#include <set>
#include <span>
#include <utility>
#include <vector>

#include <Eigen/Core>

#include "dpa/core/dataset.hpp"
#include "dpa/core/error.hpp"
#include "dpa/core/types.hpp"

namespace dpa::agent {

// A probability the model gives an observation is floored at this before its logarithm, so that
// one observation the model rules out costs ln(1e-3) = -6.9 rather than -infinity.
inline constexpr double fidelity_probability_floor = 1e-3;

struct ModelFidelity {
  bool scored = false;  // false: no previous model (the first cycle, or its build failed)
  // Preconditions, over the new initiation rows of options the model knew: "some action of the
  // option is applicable in the row's symbolic state" against the world's "the option can start".
  Index initiation_rows = 0;
  Index feasible_rows = 0, feasible_predicted = 0;      // true positives among the feasible rows
  Index infeasible_rows = 0, infeasible_predicted = 0;  // false positives among the infeasible rows
  // Why feasible rows were missed, for a model that exposes its partitions' preconditions
  // (`causes_known`): no precondition classifier of the option scores 0.5 there (refused), or one
  // does but no grounded action's symbols hold in the row's symbolic state (ungrounded).
  bool causes_known = false;
  Index feasible_refused = 0, feasible_ungrounded = 0;
  // Effects, over the new transitions of options the model knew.
  Index transitions = 0;
  Index transitions_grounded = 0;  // whose symbolic start state grounds an action of their option
  double log_probability_sum = 0;  // sum over the grounded ones of ln P(observed end symbols)
  Index top1_hits = 0;             // the most likely predicted symbolic state was the observed one
  Index impossible = 0;            // the observed end symbols had probability 0 in the model
  // The other top-1 misses: the model's most likely prediction (ties included) was that the option
  // fails to run, or another outcome. impossible + these two = transitions_grounded - top1_hits.
  Index failure_favoured = 0, other_favoured = 0;
  // The same figures for the transitions whose option the data the model was learned from never
  // executed from their symbolic start state (score_model's `learned_from`, or the model's own record
  // of them): there the model has only its classifiers' generalization and the partitions' own
  // outcomes to go by. `novel_known`: whether either told which starts those were.
  bool novel_known = false;
  Index novel_transitions = 0, novel_grounded = 0, novel_top1_hits = 0, novel_impossible = 0;
  double novel_log_probability_sum = 0;

  static double ratio(Index a, Index b) {
    return b > 0 ? static_cast<double>(a) / static_cast<double>(b) : std::numeric_limits<double>::quiet_NaN();
  }
  double precondition_recall() const { return ratio(feasible_predicted, feasible_rows); }
  double precondition_specificity() const { return ratio(infeasible_rows - infeasible_predicted, infeasible_rows); }
  // The mean of recall and specificity; NaN unless both classes occurred.
  double precondition_balanced_accuracy() const { return (precondition_recall() + precondition_specificity()) / 2; }
  // Shares of the feasible rows missed for each cause; NaN when the causes are not known.
  double refused_fraction() const {
    return causes_known ? ratio(feasible_refused, feasible_rows) : std::numeric_limits<double>::quiet_NaN();
  }
  double ungrounded_fraction() const {
    return causes_known ? ratio(feasible_ungrounded, feasible_rows) : std::numeric_limits<double>::quiet_NaN();
  }
  double grounded_fraction() const { return ratio(transitions_grounded, transitions); }
  double effect_mean_log_probability() const {
    return transitions_grounded > 0 ? log_probability_sum / static_cast<double>(transitions_grounded)
                                    : std::numeric_limits<double>::quiet_NaN();
  }
  double effect_top1_accuracy() const { return ratio(top1_hits, transitions_grounded); }
  double novel_top1_accuracy() const { return ratio(novel_top1_hits, novel_grounded); }
  // The share of the grounded transitions that start where the learned data never ran the option.
  double novel_grounded_fraction() const {
    return novel_known ? ratio(novel_grounded, transitions_grounded) : std::numeric_limits<double>::quiet_NaN();
  }
  double novel_mean_log_probability() const {
    return novel_grounded > 0 ? novel_log_probability_sum / static_cast<double>(novel_grounded)
                              : std::numeric_limits<double>::quiet_NaN();
  }
};

// Whether ω^EX carried the agent to its target: per collection episode that replayed it, whether
// every target symbol held where the replay ended, and how far that end lies from the episode's
// reset state (distance babbling is only as good as the plans that carry it to the frontier).
struct ExplorationReach {
  int replays = 0;
  int reached = 0;
  double distance_sum = 0;         // ‖end − reset‖ summed over the replays
  double target_distance = std::numeric_limits<double>::quiet_NaN();  // ‖target − origin‖ of the selector
  double reached_fraction() const { return ModelFidelity::ratio(reached, replays); }
  double mean_distance() const {
    return replays > 0 ? distance_sum / replays : std::numeric_limits<double>::quiet_NaN();
  }
};

// The symbolic state of each column of `states` as the model observes it: per factor the most likely
// symbol that holds (ties keep the lower id), in factor order, exactly as SymbolicModel::symbols_of,
// with one density call per symbol for the whole batch.
template <typename Model>
std::vector<std::vector<int>> symbolic_states(const Model& m, const Points& states) {
  const auto n = static_cast<std::size_t>(states.cols());
  std::vector<std::vector<int>> out(n);
  if (n == 0) return out;
  std::vector<Eigen::VectorXd> ld(m.symbol_count());
  for (std::size_t s = 0; s < ld.size(); ++s) ld[s] = m.symbol(static_cast<int>(s)).log_densities(states);
  for (std::size_t f = 0; f < m.factors().size(); ++f) {
    const auto ids = m.vocabulary().on_factor(static_cast<int>(f));
    for (std::size_t c = 0; c < n; ++c) {
      int best = -1;
      double best_ld = 0;
      for (int id : ids) {
        const double v = ld[static_cast<std::size_t>(id)](static_cast<Index>(c));
        if (v >= m.symbol(id).log_density_floor() && (best < 0 || v > best_ld)) best = id, best_ld = v;
      }
      if (best >= 0) out[c].push_back(best);
    }
  }
  return out;
}

namespace detail {

// One flag per symbol id.
inline std::vector<char> symbol_flags(std::span<const int> symbols, std::size_t count) {
  std::vector<char> f(count, 0);
  for (int s : symbols) f[static_cast<std::size_t>(s)] = 1;
  return f;
}

// Whether a model exposes its partitions and their preconditions (SymbolicModel does).
template <typename Model>
concept ExposesPreconditions = requires(const Model& m, std::size_t p, const Points& states) {
  { m.partitions()[p].option } -> std::convertible_to<OptionId>;
  { m.precondition(p).probabilities(states) } -> std::convertible_to<Eigen::VectorXd>;
};

// A model that records which symbolic states its data ran each option from (SymbolicModel::executed_from).
template <typename Model>
concept RecordsExecutedStarts = requires(const Model& m, OptionId o, const std::vector<int>& symbols) {
  { m.executed_from(o, symbols) } -> std::convertible_to<bool>;
};

template <typename Action>
bool applicable(const Action& a, const std::vector<char>& state) {
  return std::all_of(a.precondition.begin(), a.precondition.end(),
                     [&](int s) { return state[static_cast<std::size_t>(s)] != 0; });
}

// The symbolic state after a (non-failure) outcome, as sorted symbol ids.
template <typename Outcome>
std::vector<int> apply_outcome(std::span<const int> state, const Outcome& o) {
  std::vector<int> next;
  for (int s : state)
    if (!std::binary_search(o.del.begin(), o.del.end(), s)) next.push_back(s);
  next.insert(next.end(), o.add.begin(), o.add.end());
  std::sort(next.begin(), next.end());
  next.erase(std::unique(next.begin(), next.end()), next.end());
  return next;
}

// Columns of `states` grouped by equal consecutive values: the initiation rows of one step share
// one state, so each distinct run is observed once. Returns, per column, the index of its group
// and fills `distinct` with one column per group.
inline std::vector<Index> consecutive_groups(const PointsView& states, Points& distinct) {
  std::vector<Index> group(static_cast<std::size_t>(states.cols()));
  std::vector<Index> firsts;
  for (Index c = 0; c < states.cols(); ++c) {
    if (firsts.empty() || states.col(c) != states.col(firsts.back())) firsts.push_back(c);
    group[static_cast<std::size_t>(c)] = static_cast<Index>(firsts.size()) - 1;
  }
  distinct.resize(states.rows(), static_cast<Index>(firsts.size()));
  for (std::size_t g = 0; g < firsts.size(); ++g) distinct.col(static_cast<Index>(g)) = states.col(firsts[g]);
  return group;
}

}  // namespace detail

// Scores `m` on data it was not built from. Rows of options with ids >= `known_options` (found after
// the model was built) are left out. The effect prediction for a transition combines the option's
// actions applicable in its symbolic start state: each action's non-failure outcomes are the chance
// that the world follows its partition, and one execution follows one partition, so their masses
// add (scaled down to 1 where they exceed it, as classifier scores of overlapping partitions can);
// what is left predicts "failed", which no observed transition is. With `learned_from` (the
// transitions the model was built from), the effect figures are split out for novel starts too.
// A model with detail::ExposesPreconditions also has its missed feasible rows sorted by cause.
template <typename Model>
ModelFidelity score_model(const Model& m, const InitiationData& initiation, const TransitionData& transitions,
                          OptionId known_options, const TransitionData* learned_from = nullptr) {
  if (initiation.size() > 0 && transitions.size() > 0 && initiation.state_dim() != transitions.state_dim())
    fail("score_model: initiation states have dimension {}, transition states {}", initiation.state_dim(),
         transitions.state_dim());
  ModelFidelity out;
  out.scored = true;
  std::vector<std::vector<std::size_t>> by_option(static_cast<std::size_t>(std::max<OptionId>(known_options, 0)));
  for (std::size_t k = 0; k < m.actions().size(); ++k) {
    const OptionId o = m.option_of(k);
    if (o >= 0 && o < known_options) by_option[static_cast<std::size_t>(o)].push_back(k);
  }
  const std::size_t symbols = m.symbol_count();
  auto known = [&](OptionId o) { return o >= 0 && o < known_options; };

  // Preconditions.
  if (initiation.size() > 0) {
    Points distinct;
    const auto group = detail::consecutive_groups(initiation.states(), distinct);
    const auto observed = symbolic_states(m, distinct);
    std::vector<std::vector<char>> flags(observed.size());
    for (std::size_t g = 0; g < observed.size(); ++g) flags[g] = detail::symbol_flags(observed[g], symbols);
    // Per option, the distinct states of its missed feasible rows.
    std::vector<std::vector<Index>> missed(static_cast<std::size_t>(std::max<OptionId>(known_options, 0)));
    for (Index r = 0; r < initiation.size(); ++r) {
      const OptionId o = initiation.option(r);
      if (!known(o)) continue;
      const Index g = group[static_cast<std::size_t>(r)];
      const auto& state = flags[static_cast<std::size_t>(g)];
      const auto& acts = by_option[static_cast<std::size_t>(o)];
      const bool predicted =
          std::any_of(acts.begin(), acts.end(), [&](std::size_t k) { return detail::applicable(m.action(k), state); });
      ++out.initiation_rows;
      if (initiation.feasible(r)) {
        ++out.feasible_rows;
        out.feasible_predicted += predicted;
        if (!predicted) missed[static_cast<std::size_t>(o)].push_back(g);
      } else {
        ++out.infeasible_rows;
        out.infeasible_predicted += predicted;
      }
    }
    // Why: the highest probability the option's partitions' classifiers give each missed state.
    if constexpr (detail::ExposesPreconditions<Model>) {
      for (std::size_t o = 0; o < missed.size(); ++o) {
        if (missed[o].empty()) continue;
        Points states(distinct.rows(), static_cast<Index>(missed[o].size()));
        for (std::size_t k = 0; k < missed[o].size(); ++k) states.col(static_cast<Index>(k)) = distinct.col(missed[o][k]);
        Eigen::VectorXd best = Eigen::VectorXd::Zero(states.cols());
        for (std::size_t p = 0; p < m.partitions().size(); ++p)
          if (m.partitions()[p].option == static_cast<OptionId>(o)) best = best.cwiseMax(m.precondition(p).probabilities(states));
        out.feasible_ungrounded += (best.array() >= 0.5).count();
        out.feasible_refused += (best.array() < 0.5).count();
      }
    }
  }
  out.causes_known = detail::ExposesPreconditions<Model>;
  out.novel_known = learned_from != nullptr || detail::RecordsExecutedStarts<Model>;

  // Effects.
  if (transitions.size() > 0) {
    // The (option, sorted symbolic start state) pairs the learned data executed.
    std::set<std::pair<OptionId, std::vector<int>>> executed;
    if (learned_from) {
      if (learned_from->state_dim() != transitions.state_dim())
        fail("score_model: the learned-from transitions have {} state variables, the scored ones {}",
             learned_from->state_dim(), transitions.state_dim());
      auto seen = symbolic_states(m, Points(learned_from->states()));
      for (Index r = 0; r < learned_from->size(); ++r) {
        auto& s = seen[static_cast<std::size_t>(r)];
        std::sort(s.begin(), s.end());
        executed.emplace(learned_from->option(r), std::move(s));
      }
    }
    const auto starts = symbolic_states(m, Points(transitions.states()));
    const auto ends = symbolic_states(m, Points(transitions.next_states()));
    for (Index r = 0; r < transitions.size(); ++r) {
      const OptionId o = transitions.option(r);
      if (!known(o)) continue;
      ++out.transitions;
      auto start = starts[static_cast<std::size_t>(r)];
      const auto flags = detail::symbol_flags(start, symbols);
      std::sort(start.begin(), start.end());
      bool novel = false;
      if (learned_from) novel = !executed.contains({o, start});
      else if constexpr (detail::RecordsExecutedStarts<Model>) novel = !m.executed_from(o, start);
      out.novel_transitions += novel;
      std::vector<std::size_t> acts;
      for (std::size_t k : by_option[static_cast<std::size_t>(o)])
        if (detail::applicable(m.action(k), flags)) acts.push_back(k);
      if (acts.empty()) continue;
      ++out.transitions_grounded;
      auto end = ends[static_cast<std::size_t>(r)];
      std::sort(end.begin(), end.end());
      // The predicted distribution over next symbolic states (failure as one state of its own).
      std::vector<std::pair<std::vector<int>, double>> predicted;
      double mass = 0;
      for (std::size_t k : acts)
        for (const auto& outcome : m.action(k).outcomes) {
          if (outcome.failure()) continue;
          mass += outcome.probability;
          auto next = detail::apply_outcome(start, outcome);
          auto it = std::find_if(predicted.begin(), predicted.end(), [&](const auto& p) { return p.first == next; });
          if (it == predicted.end()) predicted.emplace_back(std::move(next), outcome.probability);
          else it->second += outcome.probability;
        }
      if (mass > 1)
        for (auto& p : predicted) p.second /= mass;
      const double failed = std::max(0.0, 1 - mass);
      double p_observed = 0, best_other = failed;
      for (const auto& [next, p] : predicted) {
        if (next == end) p_observed = p;
        else best_other = std::max(best_other, p);
      }
      // A tie with another outcome is not a hit: the model could not say which would happen.
      const bool hit = p_observed > 0 && p_observed > best_other;
      const double log_p = std::log(std::max(p_observed, fidelity_probability_floor));
      out.top1_hits += hit;
      out.impossible += !(p_observed > 0);
      if (!hit && p_observed > 0) (failed >= best_other ? out.failure_favoured : out.other_favoured) += 1;
      out.log_probability_sum += log_p;
      if (novel) {
        ++out.novel_grounded;
        out.novel_top1_hits += hit;
        out.novel_impossible += !(p_observed > 0);
        out.novel_log_probability_sum += log_p;
      }
    }
  }
  return out;
}

}  // namespace dpa::agent
