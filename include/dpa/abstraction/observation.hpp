// The data as the model observes it: each recorded state turned into its symbolic state (per factor
// the most likely symbol that holds, the observation the agent plans from), and per option and
// partition how often each symbolic state occurred, could start the option and led to each outcome.
// Grounding estimates an action's probabilities from these counts where the data has seen its
// precondition (GroundingConfig::evidence_rows), rather than from the classifier alone.
#pragma once

#include <cstdint>
#include <map>
#include <span>
#include <vector>

#include <Eigen/Core>

#include "dpa/abstraction/factors.hpp"
#include "dpa/abstraction/partition.hpp"
#include "dpa/abstraction/symbols.hpp"
#include "dpa/core/dataset.hpp"
#include "dpa/core/types.hpp"

namespace dpa::abstraction {

// Per column of `states` (full low-level states), the symbol observed on each factor: the most
// likely symbol that holds (ties keep the lower id), -1 where none holds. One density call per symbol.
template <typename Density>
std::vector<std::vector<int>> observe_states(const Vocabulary<Density>& vocabulary, std::size_t factors,
                                             const Points& states) {
  const auto n = static_cast<std::size_t>(states.cols());
  std::vector<std::vector<int>> out(n, std::vector<int>(factors, -1));
  if (n == 0) return out;
  std::vector<double> best(n * factors, 0.0);
  for (const auto& s : vocabulary.symbols()) {
    const Eigen::VectorXd ld = s.log_densities(states);
    const auto f = static_cast<std::size_t>(s.factor());
    for (std::size_t c = 0; c < n; ++c) {
      const double v = ld(static_cast<Index>(c));
      if (v < s.log_density_floor()) continue;
      int& id = out[c][f];
      if (id < 0 || v > best[c * factors + f]) id = s.id(), best[c * factors + f] = v;
    }
  }
  return out;
}

// Symbolic states interned to small ids (the data visit far fewer than the product of the factors).
class SymbolicStates {
public:
  int intern(const std::vector<int>& s) {
    auto [it, fresh] = ids_.try_emplace(s, static_cast<int>(states_.size()));
    if (fresh) states_.push_back(s);
    return it->second;
  }
  const std::vector<int>& operator[](int id) const { return states_[static_cast<std::size_t>(id)]; }
  std::size_t size() const { return states_.size(); }

private:
  std::map<std::vector<int>, int> ids_;
  std::vector<std::vector<int>> states_;
};

// Counts of one symbolic state.
struct StateCount {
  int state = 0;
  Index count = 0;
};

// Counts of one (start, end) pair of symbolic states.
struct TransitionCount {
  int start = 0, end = 0;
  Index count = 0;
};

// What the data say about one partition, by observed symbolic state of the start state.
struct PartitionEvidence {
  const SymbolicStates* states = nullptr;
  std::vector<StateCount> feasible, infeasible;  // the option's initiation rows
  std::vector<StateCount> executed;              // the option's transitions (every partition)
  std::vector<std::vector<StateCount>> outcomes; // this partition's rows, per outcome
  std::vector<std::vector<TransitionCount>> moves;  // the same rows by (start, end) symbolic state
};

namespace detail {

inline std::vector<StateCount> to_counts(const std::map<int, Index>& m) {
  std::vector<StateCount> out;
  out.reserve(m.size());
  for (const auto& [s, n] : m) out.push_back({s, n});
  return out;
}

}  // namespace detail

// The observation of every recorded state, computed once per build.
class ObservedData {
public:
  template <typename Density>
  ObservedData(const Vocabulary<Density>& vocabulary, std::size_t factors, const TransitionData& transitions,
               const InitiationData& initiation) {
    const auto starts = observe_states(vocabulary, factors, Points(transitions.states()));
    const auto ends = observe_states(vocabulary, factors, Points(transitions.next_states()));
    transition_state_.resize(starts.size());
    transition_end_.resize(starts.size());
    for (std::size_t r = 0; r < starts.size(); ++r) {
      transition_state_[r] = states_.intern(starts[r]);
      transition_end_[r] = states_.intern(ends[r]);
    }
    // The initiation rows of one step share its state: observe each run of equal states once.
    std::vector<Index> first;
    for (Index r = 0; r < initiation.size(); ++r)
      if (first.empty() || initiation.state(r) != initiation.state(first.back())) first.push_back(r);
    Points distinct(initiation.state_dim(), static_cast<Index>(first.size()));
    for (std::size_t g = 0; g < first.size(); ++g) distinct.col(static_cast<Index>(g)) = initiation.state(first[g]);
    const auto seen = observe_states(vocabulary, factors, distinct);
    initiation_state_.resize(static_cast<std::size_t>(initiation.size()));
    std::size_t g = 0;
    int id = -1;
    for (Index r = 0; r < initiation.size(); ++r) {
      if (g < first.size() && first[g] == r) id = states_.intern(seen[g++]);
      initiation_state_[static_cast<std::size_t>(r)] = id;
    }
    for (Index r = 0; r < initiation.size(); ++r) {
      auto& table = initiation.feasible(r) ? feasible_[initiation.option(r)] : infeasible_[initiation.option(r)];
      ++table[initiation_state_[static_cast<std::size_t>(r)]];
    }
    for (Index r = 0; r < transitions.size(); ++r) ++executed_[transitions.option(r)][transition_state_[static_cast<std::size_t>(r)]];
  }

  const SymbolicStates& states() const { return states_; }
  int transition_state(Index row) const { return transition_state_[static_cast<std::size_t>(row)]; }

  PartitionEvidence evidence(const Partition& p) const {
    PartitionEvidence e;
    e.states = &states_;
    auto of = [&](const std::map<OptionId, std::map<int, Index>>& t) {
      const auto it = t.find(p.option);
      return it == t.end() ? std::vector<StateCount>{} : detail::to_counts(it->second);
    };
    e.feasible = of(feasible_);
    e.infeasible = of(infeasible_);
    e.executed = of(executed_);
    for (const auto& o : p.outcomes) {
      std::map<int, Index> m;
      std::map<std::pair<int, int>, Index> moves;
      for (Index r : o.rows) {
        ++m[transition_state(r)];
        ++moves[{transition_state(r), transition_end_[static_cast<std::size_t>(r)]}];
      }
      e.outcomes.push_back(detail::to_counts(m));
      e.moves.emplace_back();
      for (const auto& [k, n] : moves) e.moves.back().push_back({k.first, k.second, n});
    }
    return e;
  }

private:
  SymbolicStates states_;
  std::vector<int> transition_state_, transition_end_, initiation_state_;
  std::map<OptionId, std::map<int, Index>> feasible_, infeasible_, executed_;
};

}  // namespace dpa::abstraction
