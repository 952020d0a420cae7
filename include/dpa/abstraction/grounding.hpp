// Bounded search for the symbol conjunctions a classifier accepts: used to ground operator
// preconditions and to find goal symbols. Candidates per factor are pruned first, the remaining
// Cartesian product is scored in batched classifier calls, and a beam search over factors replaces
// the product when it exceeds a cap.
//
// The bound: at most F * C pruning evaluations of `prune_context` points (F factors, C candidates
// per factor), then either the full product (<= max_combinations conjunctions) or, above the cap,
// F rounds of at most beam_width * C partial conjunctions each; every conjunction costs `samples`
// classifier evaluations. Like the reference (and JAIR), samples of different factors are combined
// as if independent.
#pragma once

#include <algorithm>
#include <numeric>
#include <optional>
#include <span>
#include <vector>

#include <Eigen/Core>

#include "dpa/abstraction/common.hpp"
#include "dpa/abstraction/factors.hpp"
#include "dpa/abstraction/observation.hpp"
#include "dpa/abstraction/product_scoring.hpp"
#include "dpa/abstraction/symbols.hpp"
#include "dpa/core/error.hpp"
#include "dpa/core/types.hpp"

namespace dpa::abstraction {

struct GroundingConfig {
  double low_threshold = 0.1;    // a conjunction scoring above this becomes an action
  double high_threshold = 0.95;  // below this, the action gets a failure outcome of 1 - score
  // A candidate symbol is dropped when no pairing of its samples with the partition's own positive
  // start states (on the other factors) scores at least this (low_threshold / 2).
  double prune_threshold = 0.05;
  Index prune_context = 256;      // positive start states used for pruning and as filler
  // Support: a candidate symbol is also dropped when it holds in none of the context states (the
  // partition's own start states; for a goal, the states the goal classifier accepts), unless no
  // symbol of its factor holds in any of them. An SVM extrapolates smoothly past its data, so with no
  // negatives nearby it can accept starts well away from every one it was learned from, and plans
  // then start options where they do not work. Off by default: the reference trusts the classifier
  // everywhere.
  bool require_support = false;
  // Joint support (needs require_support): a conjunction is kept only when one context state
  // satisfies all its symbols together, on the factors that have support. Per-symbol support lets
  // a precondition pair symbols that each hold in some start state but never in the same one, a
  // combination the option may never have started from. Off by default: the reference trusts the
  // classifier's product of symbols.
  bool require_joint_support = false;
  // Support by observation (needs require_support): a candidate symbol is supported only where it is
  // the symbol observed in a context state (the most likely that holds on its factor, the observation
  // the agent plans from), not wherever its density clears its floor. Two symbols a few pixels apart
  // both hold on the states between them, and a precondition then names the one its partition never
  // started in, with the partition's outcome as if certain. Start symbols keep the density-floor
  // test: the problem's initial state asserts them wherever the reset puts the agent, while a
  // narrower symbol at the same place is what is observed there. Off by default: the reference's test.
  bool support_by_observation = false;
  Index max_combinations = 4096;  // above this product, beam search over factors
  Index beam_width = 64;
  Index batch = 64;  // conjunctions per classifier call
  // Probabilities from the data as the model observes them (observation.hpp), instead of the
  // classifier's mean over symbol samples and the partition-wide outcome frequencies: a conjunction
  // observed in at least this many of the option's recorded steps (and some of its executions)
  // succeeds with the share of those steps in which the option could start times the share of its
  // executions there that followed this partition, and ends in the symbols those executions were
  // observed to end in; the conjunctions the partition's own executions started in are actions too.
  // The classifier's score independently combines symbols whose samples it never saw together and
  // Platt's sigmoid rarely says 1 inside a region, so deterministic moves get large spurious failure
  // outcomes. 0 = off (the reference).
  Index evidence_rows = 0;
};

struct Conjunction {
  std::vector<int> symbols;  // one symbol id per factor searched, in factor order
  double score = 0;          // mean classifier probability over the assembled samples
  template <typename Archive>
  void serialize(Archive& ar) {
    ar(symbols, score);
  }
};

struct GroundingStats {
  Index candidates = 0;  // candidate symbols before pruning
  Index pruned = 0;       // dropped before the product: by score, or for lack of support
  Index unsupported = 0;  // held in no context state (require_support)
  Index jointly_unsupported = 0;  // accepted conjunctions no context state satisfies (require_joint_support)
  Index scored = 0;  // conjunctions (full or partial) scored
  bool beam = false;  // the product exceeded the cap
  template <typename Archive>
  void serialize(Archive& ar) {
    ar(candidates, pruned, unsupported, jointly_unsupported, scored, beam);
  }
  void add(const GroundingStats& o) {
    candidates += o.candidates;
    pruned += o.pruned;
    unsupported += o.unsupported;
    jointly_unsupported += o.jointly_unsupported;
    scored += o.scored;
    beam = beam || o.beam;
  }
};

// A classifier as find_conjunctions' scorer: its probabilities, and for a ClassifierSeparable one the
// product path (product_scoring.hpp), which scores combinations of symbol samples without
// assembling them.
template <typename Classifier>
struct ClassifierScorer {
  const Classifier& classifier;
  Eigen::VectorXd operator()(const Points& X) const { return classifier.probabilities(X); }
  template <typename Density>
  std::optional<Eigen::MatrixXd> combinations(const std::vector<std::vector<int>>& assignments,
                                              const std::vector<Mask>& slot_variables,
                                              const Vocabulary<Density>& vocabulary, const Points& context, Index n) const {
    if constexpr (ClassifierSeparable<Classifier>)
      return product_probabilities(classifier, assignments, slot_variables, vocabulary, context, n);
    else
      return std::nullopt;
  }
};

namespace detail {

// The probabilities (assignments x n) of the assignments' points from the scorer's product path,
// when it has one that applies.
template <typename Scorer, typename Density>
std::optional<Eigen::MatrixXd> combinations(const Scorer& scorer, const std::vector<std::vector<int>>& assignments,
                                            const std::vector<Mask>& slot_variables,
                                            const Vocabulary<Density>& vocabulary, const Points& context, Index n) {
  if constexpr (requires { scorer.combinations(assignments, slot_variables, vocabulary, context, n); })
    return scorer.combinations(assignments, slot_variables, vocabulary, context, n);
  else
    return std::nullopt;
}

// Writes symbol `s`'s samples into rows of its factor of the columns [offset, offset + n).
template <typename Density>
void put_samples(Points& X, Index offset, Index n, const Symbol<Density>& s) {
  const auto& vars = s.variables();
  const Index ns = s.samples().cols();
  for (Index i = 0; i < n; ++i)
    for (std::size_t v = 0; v < vars.size(); ++v) X(vars[v], offset + i) = s.samples()(static_cast<Index>(v), i % ns);
}

inline void put_context(Points& X, Index offset, Index n, const Points& context) {
  for (Index i = 0; i < n; ++i) X.col(offset + i) = context.col(i % context.cols());
}

// Scores assignments (each: symbol ids per factor slot, -1 = take the context's values) in batches.
template <typename Density, typename Scorer>
std::vector<double> score_assignments(const std::vector<std::vector<int>>& assignments, const Vocabulary<Density>& vocabulary,
                                      const Points& context, Index n, Index batch, const Scorer& scorer,
                                      const std::vector<Mask>& slot_variables) {
  std::vector<double> out(assignments.size());
  if (const auto p = combinations(scorer, assignments, slot_variables, vocabulary, context, n)) {
    for (std::size_t a = 0; a < assignments.size(); ++a) out[a] = p->row(static_cast<Index>(a)).mean();
    return out;
  }
  const std::size_t step = static_cast<std::size_t>(std::max<Index>(batch, 1));
  for (std::size_t start = 0; start < assignments.size(); start += step) {
    const std::size_t end = std::min(assignments.size(), start + step);
    Points X(context.rows(), static_cast<Index>(end - start) * n);
    for (std::size_t a = start; a < end; ++a) {
      const Index offset = static_cast<Index>(a - start) * n;
      put_context(X, offset, n, context);
      for (int id : assignments[a])
        if (id >= 0) put_samples(X, offset, n, vocabulary[static_cast<std::size_t>(id)]);
    }
    const Eigen::VectorXd p = scorer(X);
    if (p.size() != X.cols()) fail("grounding: the classifier returned {} probabilities for {} points", p.size(), X.cols());
    for (std::size_t a = start; a < end; ++a) out[a] = p.segment(static_cast<Index>(a - start) * n, n).mean();
  }
  return out;
}

// True when one of the `states` context columns satisfies every symbol of `symbols` that has a
// `holds` row (symbols of unsupported factors have none and are left out).
inline bool jointly_supported(std::span<const int> symbols, const std::vector<std::vector<char>>& holds, Index states) {
  for (Index c = 0; c < states; ++c) {
    bool all = true;
    for (int id : symbols) {
      const auto& h = holds[static_cast<std::size_t>(id)];
      if (!h.empty() && !h[static_cast<std::size_t>(c)]) {
        all = false;
        break;
      }
    }
    if (all) return true;
  }
  return false;
}

}  // namespace detail

// The conjunctions over `factor_ids` (one symbol per factor, candidates = the symbols on that
// factor) whose score exceeds `accept`, in enumeration order (factor order, then symbol id).
// `context`: real full-dimensional states (the positives the classifier was trained on); they
// supply the variables no searched factor covers, which the classifier does not read, so nothing
// is zero-filled. `scorer(points) -> Eigen::VectorXd` gives one probability per column. `allowed`,
// when not empty, holds one flag per symbol id: only flagged symbols are candidates (a factor with
// none then admits no conjunction).
template <typename Density, typename Scorer>
std::vector<Conjunction> find_conjunctions(const Scorer& scorer, std::span<const int> factor_ids, const FactorSet& factors,
                                           const Vocabulary<Density>& vocabulary, const Points& context, double accept,
                                           const GroundingConfig& config, GroundingStats* stats_out = nullptr,
                                           std::span<const char> allowed = {}) {
  if (!allowed.empty() && allowed.size() != vocabulary.size())
    fail("find_conjunctions: {} symbol flags for a vocabulary of {} symbols", allowed.size(), vocabulary.size());
  if (context.cols() == 0) fail("find_conjunctions: no context states");
  GroundingStats stats;
  std::vector<Conjunction> out;
  const std::size_t F = factor_ids.size();
  if (F == 0) {
    // Nothing to choose: the classifier reads no searched variable; score the context itself.
    const Eigen::VectorXd p = scorer(context);
    if (p.mean() > accept) out.push_back(Conjunction{{}, p.mean()});
    if (stats_out) stats_out->add(stats);
    return out;
  }
  Index n = -1;  // samples per conjunction
  for (const auto& s : vocabulary.symbols()) n = n < 0 ? s.samples().cols() : std::min(n, s.samples().cols());
  if (n <= 0) {
    if (stats_out) stats_out->add(stats);
    return out;
  }
  const Points prune_context = context.leftCols(std::min(context.cols(), std::max<Index>(config.prune_context, 1)));
  std::vector<Mask> slot_variables(F);
  for (std::size_t k = 0; k < F; ++k) slot_variables[k] = factors[static_cast<std::size_t>(factor_ids[k])];

  if (config.require_joint_support && !config.require_support)
    fail("GroundingConfig: require_joint_support needs require_support");
  if (config.support_by_observation && !config.require_support)
    fail("GroundingConfig: support_by_observation needs require_support");
  // The symbolic state observed in each context state (support_by_observation).
  const auto seen = config.support_by_observation ? observe_states(vocabulary, factors.size(), context)
                                                  : std::vector<std::vector<int>>{};
  // (b) pruning: a candidate survives if some pairing with a positive start state scores enough.
  std::vector<std::vector<int>> cand(F);
  // Where each supported candidate holds among the context states (require_joint_support); empty
  // for a symbol of a factor that has no support, which the joint test then leaves out.
  std::vector<std::vector<char>> holds(config.require_joint_support ? vocabulary.size() : 0);
  for (std::size_t k = 0; k < F; ++k) {
    auto all = vocabulary.on_factor(factor_ids[k]);
    if (!allowed.empty()) std::erase_if(all, [&](int id) { return !allowed[static_cast<std::size_t>(id)]; });
    stats.candidates += static_cast<Index>(all.size());
    if (config.require_support) {
      std::vector<int> observed;  // the factor's symbols observed in some context state
      for (const auto& state : seen) observed.push_back(state[static_cast<std::size_t>(factor_ids[k])]);
      std::vector<int> supported;
      for (int id : all) {
        const auto& symbol = vocabulary[static_cast<std::size_t>(id)];
        // Where the symbol holds is needed for the density-floor test and for the joint one only.
        // A start symbol is what the problem's initial state asserts wherever it holds, whatever is
        // observed there, so it keeps the density-floor test.
        const bool by_observation = config.support_by_observation && !symbol.is_start();
        const bool need_holds = !by_observation || !holds.empty();
        auto in = need_holds ? symbol.holds_in(context) : std::vector<char>{};
        const bool support = by_observation ? std::find(observed.begin(), observed.end(), id) != observed.end()
                                            : std::find(in.begin(), in.end(), char{1}) != in.end();
        if (support) {
          supported.push_back(id);
          if (!holds.empty()) holds[static_cast<std::size_t>(id)] = std::move(in);
        }
      }
      // When no symbol of the factor holds in any context state (starts the vocabulary does not
      // describe, such as a stop between two learned ones), the classifier is all there is to go
      // on: keep every candidate rather than leave the partition without an action.
      if (!supported.empty()) {
        const auto dropped = static_cast<Index>(all.size() - supported.size());
        stats.unsupported += dropped;
        stats.pruned += dropped;
        all = std::move(supported);
      }
    }
    if (all.empty()) continue;
    const Index m = prune_context.cols();
    std::vector<std::vector<int>> alone(all.size(), std::vector<int>(F, -1));
    for (std::size_t c = 0; c < all.size(); ++c) alone[c][k] = all[c];
    if (const auto p = detail::combinations(scorer, alone, slot_variables, vocabulary, prune_context, m)) {
      for (std::size_t c = 0; c < all.size(); ++c) {
        if (p->row(static_cast<Index>(c)).maxCoeff() >= config.prune_threshold) cand[k].push_back(all[c]);
        else ++stats.pruned;
      }
      continue;
    }
    Points X(context.rows(), static_cast<Index>(all.size()) * m);
    for (std::size_t c = 0; c < all.size(); ++c) {
      const Index offset = static_cast<Index>(c) * m;
      detail::put_context(X, offset, m, prune_context);
      detail::put_samples(X, offset, m, vocabulary[static_cast<std::size_t>(all[c])]);
    }
    const Eigen::VectorXd p = scorer(X);
    if (p.size() != X.cols()) fail("grounding: the classifier returned {} probabilities for {} points", p.size(), X.cols());
    for (std::size_t c = 0; c < all.size(); ++c) {
      if (p.segment(static_cast<Index>(c) * m, m).maxCoeff() >= config.prune_threshold)
        cand[k].push_back(all[c]);
      else
        ++stats.pruned;
    }
  }
  for (const auto& c : cand)
    if (c.empty()) {
      if (stats_out) stats_out->add(stats);
      return out;
    }

  double product = 1;
  for (const auto& c : cand) product *= static_cast<double>(c.size());
  std::vector<std::vector<int>> full;
  if (product <= static_cast<double>(config.max_combinations)) {
    std::vector<std::size_t> at(F, 0);
    while (true) {
      std::vector<int> a(F);
      for (std::size_t k = 0; k < F; ++k) a[k] = cand[k][at[k]];
      full.push_back(std::move(a));
      std::size_t k = F;
      while (k > 0 && ++at[k - 1] == cand[k - 1].size()) at[--k] = 0;
      if (k == 0) break;
    }
  } else {
    // (c) beam over factors: partial conjunctions are scored with the context on open factors.
    stats.beam = true;
    std::vector<std::vector<int>> beam{std::vector<int>(F, -1)};
    for (std::size_t k = 0; k < F; ++k) {
      std::vector<std::vector<int>> next;
      for (const auto& b : beam)
        for (int id : cand[k]) {
          next.push_back(b);
          next.back()[k] = id;
        }
      if (k + 1 < F && static_cast<Index>(next.size()) > config.beam_width) {
        const auto scores = detail::score_assignments(next, vocabulary, context, n, config.batch, scorer, slot_variables);
        stats.scored += static_cast<Index>(next.size());
        std::vector<std::size_t> order(next.size());
        std::iota(order.begin(), order.end(), 0);
        std::stable_sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) { return scores[a] > scores[b]; });
        order.resize(static_cast<std::size_t>(std::max<Index>(config.beam_width, 1)));
        std::sort(order.begin(), order.end());  // back to enumeration order
        std::vector<std::vector<int>> kept;
        for (auto i : order) kept.push_back(std::move(next[i]));
        next = std::move(kept);
      }
      beam = std::move(next);
    }
    full = std::move(beam);
  }
  const auto scores = detail::score_assignments(full, vocabulary, context, n, config.batch, scorer, slot_variables);
  stats.scored += static_cast<Index>(full.size());
  for (std::size_t i = 0; i < full.size(); ++i) {
    if (!(scores[i] > accept)) continue;
    if (!holds.empty() && !detail::jointly_supported(full[i], holds, context.cols())) {
      ++stats.jointly_unsupported;
      continue;
    }
    out.push_back(Conjunction{std::move(full[i]), scores[i]});
  }
  if (stats_out) stats_out->add(stats);
  return out;
}

}  // namespace dpa::abstraction
