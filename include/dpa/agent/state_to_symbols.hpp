// Translating a low-level state into symbols (as in the paper's goal translation): a classifier learns "near
// the target" against the rest of the visited states, and the best-scoring conjunction of symbols on
// the factors it reads becomes the goal of P_target (or, over every factor, a problem's init).
#pragma once

#include <algorithm>
#include <cmath>
#include <optional>
#include <utility>
#include <vector>

#include <Eigen/Core>

#include "dpa/abstraction/abstraction.hpp"
#include "dpa/abstraction/grounding.hpp"
#include "dpa/abstraction/precondition.hpp"
#include "dpa/core/concepts.hpp"
#include "dpa/core/dataset.hpp"
#include "dpa/core/error.hpp"
#include "dpa/core/types.hpp"

namespace dpa::agent {

// Which factors the conjunction must cover. A goal only needs the factors the classifier reads (a
// subset that leaves one of them out scores ~0); an init needs every factor, since a factor left
// without a symbol makes every precondition on it false.
enum class SymbolScope { classifier_factors, all_factors };

struct StateToSymbolsConfig {
  // Positives = visited states within epsilon (Euclidean, on the normalised states) of the target.
  // A wider ball scores higher (the classifier's task gets easier) but mixes neighbouring places, so
  // its goal symbols often fail to hold in the target itself: 0.05 stays within one floor of a
  // Treasure Game map (floors are ~0.08 apart in y), where 0.1 already reaches the next one.
  double epsilon = 0.05;
  // Grow epsilon by `growth` until this many positives (a rarely visited target), up to max_epsilon.
  Index min_positives = 20;
  double growth = 1.5;
  double max_epsilon = 0.5;
  // Training-set cap (positives kept when they are the minority). The target classifier is refit
  // for every attempt (up to 21 per cycle), so it gets a smaller cap than a precondition's 10,000;
  // 2,000 keeps every positive of an epsilon-ball and a dense sample of the rest.
  Index max_samples = 2000;
  // The best conjunction must score at least this, else "no target" (the loop then tries again).
  double min_score = 0.1;
  // When no conjunction over all the classifier's factors scores enough because some factor has no
  // symbol that fits the target at all, search again without those factors (the goal then leaves
  // them free). Off = the paper's procedure to the letter: such a target gets no goal.
  bool drop_unmatched_factors = true;
  // Candidates only among the symbols the model can make true from its start (producible_symbols:
  // the delete-free relaxation, so no reachable symbol is ever left out). Off = every symbol of the
  // vocabulary, the paper's procedure. A symbol learned from a partition too rare to have an action
  // (seen once in the data, so no precondition scores) is no target a plan can reach; with it in the
  // conjunction every attempt of a cycle can fail, and distance babbling, whose retries keep choosing
  // the same far states, then explores by random walk alone.
  bool producible_only = false;
  // Bounds of the conjunction search: the same pruning, product cap and beam as operator grounding.
  // m, the samples per candidate, is the symbols' own fixed sample count (SymbolConfig::samples,
  // 100 by default): scores then come from the same samples the grounding used. With
  // require_support, a factor's candidates are the symbols that hold at the target, where any does.
  abstraction::GroundingConfig search{};
};

// The result of one translation.
struct Translation {
  std::vector<int> symbols;  // symbol ids, factor order
  double score = 0;          // mean classifier probability of the assembled samples
  double epsilon = 0;        // the radius that gave enough positives
  Index positives = 0, negatives = 0;  // training set after the cap
  Mask classifier_mask;      // the variables the classifier reads
  std::vector<int> factors;  // the factors searched
  std::vector<int> dropped_factors;  // left out: no symbol on them fits the target (see the config)
  abstraction::GroundingStats search;
};

namespace detail {

// The visited states: start and end states of every transition, exact duplicates dropped (a
// state the agent stood in a thousand times would otherwise fill the training set).
inline Points visited_states(const TransitionData& t) {
  const Index n = t.size(), dim = t.state_dim();
  std::vector<Index> order(static_cast<std::size_t>(2 * n));
  for (Index i = 0; i < 2 * n; ++i) order[static_cast<std::size_t>(i)] = i;
  auto col = [&](Index i) { return i < n ? t.state(i) : t.next_state(i - n); };
  auto less = [&](Index a, Index b) {
    const auto ca = col(a), cb = col(b);
    for (Index v = 0; v < dim; ++v)
      if (ca(v) != cb(v)) return ca(v) < cb(v);
    return a < b;
  };
  std::sort(order.begin(), order.end(), less);
  std::vector<Index> keep;
  for (std::size_t k = 0; k < order.size(); ++k)
    if (k == 0 || col(order[k]) != col(order[k - 1])) keep.push_back(order[k]);
  std::sort(keep.begin(), keep.end());  // back to row order: deterministic, independent of values
  Points out(dim, static_cast<Index>(keep.size()));
  for (std::size_t k = 0; k < keep.size(); ++k) out.col(static_cast<Index>(k)) = col(keep[k]);
  return out;
}

}  // namespace detail

// Narrows a goal translated from one goal state with states known not to be goals: while some of
// `others` satisfy every symbol of `symbols`, adds the symbol that describes `goal` on a factor the
// conjunction leaves free (SymbolicModel::symbols_of) and rules out the most of them; stops when
// none rules out any. A state seen once is translated through a ball of visited states around it
// that grows until it holds enough of them, and for a goal reached once that ball can take in the
// whole way there, so the translated goal holds long before the goal itself. The goal flags the
// environment recorded say which of those states were not goals. Returns the symbols in factor order.
template <typename Model, typename Derived>
std::vector<int> exclude_non_goals(std::vector<int> symbols, const Eigen::MatrixBase<Derived>& goal, const Model& model,
                                   const Points& others) {
  if (others.rows() != goal.size())
    fail("exclude_non_goals: the goal has dimension {}, the other states {}", goal.size(), others.rows());
  auto factor_of = [&](int id) { return model.symbol(id).factor(); };
  std::vector<char> satisfied(static_cast<std::size_t>(others.cols()), 1);
  for (int id : symbols) {
    const auto h = model.symbol(id).holds_in(others);
    for (std::size_t c = 0; c < h.size(); ++c) satisfied[c] = satisfied[c] && h[c];
  }
  std::vector<std::pair<int, std::vector<char>>> free;  // candidates: (symbol, where it holds)
  for (int id : model.symbols_of(goal)) {
    const bool taken = std::any_of(symbols.begin(), symbols.end(), [&](int s) { return factor_of(s) == factor_of(id); });
    if (!taken) free.emplace_back(id, model.symbol(id).holds_in(others));
  }
  while (!free.empty()) {
    std::size_t best = 0;
    Index best_excluded = 0;
    for (std::size_t k = 0; k < free.size(); ++k) {
      Index excluded = 0;
      for (std::size_t c = 0; c < satisfied.size(); ++c) excluded += satisfied[c] && !free[k].second[c];
      if (excluded > best_excluded) best = k, best_excluded = excluded;  // ties: the first factor
    }
    if (best_excluded == 0) break;
    symbols.push_back(free[best].first);
    for (std::size_t c = 0; c < satisfied.size(); ++c) satisfied[c] = satisfied[c] && free[best].second[c];
    free.erase(free.begin() + static_cast<std::ptrdiff_t>(best));
  }
  std::stable_sort(symbols.begin(), symbols.end(), [&](int a, int b) { return factor_of(a) < factor_of(b); });
  return symbols;
}

// One flag per symbol id: the symbols the model can make true from its start symbols, ignoring
// deletes: the start symbols, then every symbol that a (non-failure) outcome adds of an action whose
// precondition symbols are all flagged, until nothing changes. This over-approximates reachability,
// so it never drops a symbol a plan could reach. Every symbol some action adds is not enough: an
// action whose precondition can never hold adds symbols no plan reaches, and a target among them has
// no plan.
template <typename Model>
std::vector<char> producible_symbols(const Model& model) {
  std::vector<char> out(model.symbol_count(), 0);
  for (int id : model.start_symbols()) out[static_cast<std::size_t>(id)] = 1;
  const auto& actions = model.actions();
  std::vector<char> fired(actions.size(), 0);
  for (bool grew = true; grew;) {
    grew = false;
    for (std::size_t a = 0; a < actions.size(); ++a) {
      if (fired[a]) continue;
      const auto& pre = actions[a].precondition;
      if (!std::all_of(pre.begin(), pre.end(), [&](int id) { return out[static_cast<std::size_t>(id)] != 0; })) continue;
      fired[a] = 1;
      for (const auto& outcome : actions[a].outcomes)
        if (!outcome.failure())
          for (int id : outcome.add) grew |= !std::exchange(out[static_cast<std::size_t>(id)], char{1});
    }
  }
  return out;
}

// The end states of `transitions` without the goal flag: at most `cap`, evenly spaced in row order.
inline Points non_goal_end_states(const TransitionData& transitions, Index cap = 5000) {
  if (cap < 1) fail("non_goal_end_states: cap {} must be >= 1", cap);
  std::vector<Index> rows;
  for (Index i = 0; i < transitions.size(); ++i)
    if (!transitions.goal(i)) rows.push_back(i);
  const auto n = static_cast<Index>(rows.size());
  const Index keep = std::min(n, cap);
  Points out(transitions.state_dim(), keep);
  for (Index k = 0; k < keep; ++k) out.col(k) = transitions.next_state(rows[static_cast<std::size_t>(k * n / keep)]);
  return out;
}

// Narrows a goal that did not come from one goal state (the model's, from its goal classifier) with
// exclude_non_goals, from the first goal-flagged end state of `transitions` in which every symbol of
// the goal holds; unchanged when there is none (DiscoverPlanActConfig::narrow_model_goal says why).
template <typename Model>
std::vector<int> narrow_goal(std::vector<int> goal, const TransitionData& transitions, const Model& model) {
  for (Index i = 0; i < transitions.size(); ++i) {
    if (!transitions.goal(i)) continue;
    const auto state = transitions.next_state(i);
    if (std::all_of(goal.begin(), goal.end(), [&](int id) { return model.holds(id, state); }))
      return exclude_non_goals(std::move(goal), state, model, non_goal_end_states(transitions));
  }
  return goal;
}

template <typename Classifier>
  requires ProbabilisticClassifier<Classifier>
class StateToSymbolsType {
public:
  explicit StateToSymbolsType(StateToSymbolsConfig config = {}, Classifier prototype = Classifier{})
      : config_(config), prototype_(std::move(prototype)) {
    if (!(config_.epsilon > 0)) fail("StateToSymbols: epsilon {} must be > 0", config_.epsilon);
    if (!(config_.growth > 1)) fail("StateToSymbols: growth {} must be > 1", config_.growth);
    if (config_.min_positives < 1) fail("StateToSymbols: min_positives {} must be >= 1", config_.min_positives);
    if (config_.max_samples < 0) fail("StateToSymbols: max_samples {} must be >= 0", config_.max_samples);
  }
  const StateToSymbolsConfig& config() const { return config_; }

  // The conjunction that best covers `target`, or nullopt: no conjunction scored min_score, or the
  // visited states cannot be split (all within the largest epsilon of the target). `visited`: the
  // states to learn from (detail::visited_states of the transitions, computed once per cycle).
  template <typename Model, typename Derived>
  std::optional<Translation> translate(const Eigen::MatrixBase<Derived>& target, const Model& model, const Points& visited,
                                       Rng& rng, SymbolScope scope = SymbolScope::classifier_factors) const {
    if (target.size() != visited.rows())
      fail("StateToSymbols: target has dimension {}, the visited states {}", target.size(), visited.rows());
    if (!target.allFinite()) fail("StateToSymbols: the target state holds a NaN or infinite value");
    if (visited.cols() == 0) fail("StateToSymbols: no visited states");
    Translation out;
    // 1. positives: the epsilon-ball, grown until it holds min_positives states.
    const Eigen::VectorXd d2 = (visited.colwise() - target.template cast<Scalar>()).colwise().squaredNorm().transpose();
    double eps = config_.epsilon;
    auto count_within = [&](double e) { return (d2.array() <= e * e).count(); };
    while (count_within(eps) < config_.min_positives && eps * config_.growth <= config_.max_epsilon) eps *= config_.growth;
    out.epsilon = eps;
    const PointsView all = PointsView(visited, 0, 0, visited.rows(), visited.cols());
    std::vector<abstraction::SampleSource> pos, neg;
    std::vector<Index> pos_cols;
    for (Index c = 0; c < visited.cols(); ++c) {
      if (d2(c) <= eps * eps) {
        pos.push_back({&all, c});
        pos_cols.push_back(c);
      } else {
        neg.push_back({&all, c});
      }
    }
    if (pos.empty() || neg.empty()) return std::nullopt;  // nothing to tell apart
    // 2. the classifier "near the target".
    abstraction::PreconditionConfig sampling;
    sampling.max_samples = config_.max_samples;
    abstraction::TrainingSet t = abstraction::make_training_set(pos, neg, sampling, rng);
    out.positives = t.positives;
    out.negatives = t.negatives;
    Classifier c = prototype_;
    c.fit(t.X, t.y, rng);
    out.classifier_mask = abstraction::classifier_mask(c, visited.rows());
    // 3. candidates: symbols on the factors the classifier reads (or on all factors).
    const auto& factors = model.factors();
    if (scope == SymbolScope::all_factors) {
      for (std::size_t f = 0; f < factors.size(); ++f) out.factors.push_back(static_cast<int>(f));
    } else {
      out.factors = factors.touching(out.classifier_mask);
    }
    // 4. the bounded subset search, scored on the ball's real states for the unsearched variables.
    const Points context = abstraction::gather(visited, pos_cols);
    const abstraction::ClassifierScorer<Classifier> scorer{c};
    const std::vector<char> allowed = candidate_symbols(target, model, out.factors);
    auto search = [&](const std::vector<int>& fs) {
      return abstraction::find_conjunctions(scorer, fs, factors, model.vocabulary(), context, config_.min_score - 1e-12,
                                            config_.search, &out.search, allowed);
    };
    auto found = search(out.factors);
    if (found.empty() && config_.drop_unmatched_factors && out.factors.size() > 1) {
      // A factor none of whose symbols fits the target (a lever pulled too rarely to have become a
      // symbol yet) would veto every conjunction; leave it out and ask for the rest of the target.
      std::vector<int> kept;
      for (int f : out.factors) {
        abstraction::GroundingStats one;
        const std::vector<int> single{f};
        abstraction::find_conjunctions(scorer, single, factors, model.vocabulary(), context, 1.0, config_.search, &one,
                                       allowed);
        if (one.candidates > one.pruned) kept.push_back(f);
        else out.dropped_factors.push_back(f);
      }
      if (!kept.empty() && kept.size() < out.factors.size()) {
        out.factors = kept;
        found = search(out.factors);
      }
    }
    if (found.empty()) return std::nullopt;
    auto best = std::max_element(found.begin(), found.end(),
                                 [](const auto& a, const auto& b) { return a.score < b.score; });  // ties: first
    out.symbols = best->symbols;
    out.score = best->score;
    return out;
  }

  // Convenience: learns from the transitions' visited states.
  template <typename Model, typename Derived>
  std::optional<Translation> translate(const Eigen::MatrixBase<Derived>& target, const Model& model,
                                       const TransitionData& transitions, Rng& rng,
                                       SymbolScope scope = SymbolScope::classifier_factors) const {
    return translate(target, model, detail::visited_states(transitions), rng, scope);
  }

private:
  // One flag per symbol, or none (every symbol): producible_only's symbols and, under the search's
  // support rule, on each factor where one of them holds at the target, only those. The ball grows
  // until it holds min_positives states and then reaches neighbouring floors, so a symbol holding in
  // one of its states is no evidence that it describes the target; the target itself is.
  template <typename Model, typename Derived>
  std::vector<char> candidate_symbols(const Eigen::MatrixBase<Derived>& target, const Model& model,
                                      const std::vector<int>& searched) const {
    std::vector<char> out = config_.producible_only ? producible_symbols(model) : std::vector<char>{};
    if (!config_.search.require_support) return out;
    if (out.empty()) out.assign(model.symbol_count(), 1);
    const State at = target.template cast<Scalar>();
    for (int f : searched) {
      std::vector<int> holding;
      for (int id : model.vocabulary().on_factor(f))
        if (out[static_cast<std::size_t>(id)] && model.vocabulary()[static_cast<std::size_t>(id)].holds(at)) holding.push_back(id);
      if (holding.empty()) continue;  // nothing describes the target there: the ball decides
      for (int id : model.vocabulary().on_factor(f)) out[static_cast<std::size_t>(id)] = 0;
      for (int id : holding) out[static_cast<std::size_t>(id)] = 1;
    }
    return out;
  }

  StateToSymbolsConfig config_;
  Classifier prototype_;
};

}  // namespace dpa::agent
