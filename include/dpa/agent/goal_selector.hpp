// Goal selectors (intrinsic motivation, the paper's goal babbling): each cycle the agent asks one for a
// low-level target state; a plan to it (ω^EX) pushes the next cycle's exploration towards that state.
// Action babbling never proposes one; goal babbling picks a visited state; distance babbling the far
// one; novelty babbling one holding the symbol the agent has seen least.
#pragma once

#include <algorithm>
#include <cmath>
#include <limits>
#include <optional>
#include <span>
#include <vector>

#include "dpa/core/concepts.hpp"
#include "dpa/core/dataset.hpp"
#include "dpa/core/error.hpp"
#include "dpa/core/random.hpp"
#include "dpa/core/types.hpp"

namespace dpa::agent {

// What a selector sees: everything the agent has experienced so far. A view, never a copy: the
// loop builds one per cycle over its accumulated data.
struct Experience {
  const TransitionData& transitions;
  // s_init of η(s). Empty = the mean of the recorded reset states (transitions.initial_states()),
  // which is the reset state itself when resets are deterministic; the published driver's "first
  // row of the table" is the reset state only by accident of its row order.
  std::optional<State> initial_state{};
  // The current model's view, for selectors that value symbolic situations (SymbolicSelector): per
  // transition row the symbol observed on each factor of its end state (-1 where none holds), and
  // the start symbols (one per factor). Empty for the others.
  std::span<const std::vector<int>> end_symbols{};
  std::span<const int> start_symbols{};
};

// A selector that reads Experience::end_symbols declares `static constexpr bool wants_symbols = true`
// (dpa::GoalSelectorWantsSymbols); the loop then observes every end state with the model first.
template <typename G>
concept SymbolicSelector = GoalSelectorWantsSymbols<G>;

// Which recorded states count as "visited": the published selectors draw from the start states of
// the transitions (a state the agent stood in and chose an option from, so it lies inside some
// initiation set); end states add the frontier states nothing has started from yet.
enum class VisitedStates { start, start_and_end };

namespace detail {

inline Index visited_count(const TransitionData& t, VisitedStates which) {
  return which == VisitedStates::start ? t.size() : 2 * t.size();
}

inline StateView visited_state(const TransitionData& t, VisitedStates which, Index k) {
  if (which == VisitedStates::start || k < t.size()) return t.state(k);
  return t.next_state(k - t.size());
}

inline State origin_of(const Experience& e) {
  const auto& t = e.transitions;
  if (e.initial_state) {
    if (e.initial_state->size() != t.state_dim())
      fail("DistanceGoalBabbling: initial state has dimension {}, the transitions {}", e.initial_state->size(),
           t.state_dim());
    return *e.initial_state;
  }
  const PointsView resets = t.initial_states();
  if (resets.cols() > 0) return resets.rowwise().mean();
  return t.state(0);  // unreachable through TransitionData::append (it records one), kept for safety
}

}  // namespace detail

// AB: the baseline random walk. No target, so no ω^EX and every cycle explores from the reset state.
struct ActionBabbling {
  std::optional<State> select(const Experience&, Rng&) const { return std::nullopt; }
  // Nothing to save between cycles (checkpoints, core/archive.hpp): it keeps no state of its own.
  template <typename Archive>
  void serialize(Archive&) {}
};

// GB: a visited state drawn uniformly (the published driver: one transition row, its start state).
struct GoalBabblingConfig {
  VisitedStates visited = VisitedStates::start;
};

class GoalBabbling {
public:
  explicit GoalBabbling(GoalBabblingConfig config = {}) : config_(config) {}
  const GoalBabblingConfig& config() const { return config_; }
  // Nothing to save between cycles (checkpoints, core/archive.hpp): it keeps no state of its own.
  template <typename Archive>
  void serialize(Archive&) {}

  std::optional<State> select(const Experience& e, Rng& rng) const {
    const Index n = detail::visited_count(e.transitions, config_.visited);
    if (n == 0) return std::nullopt;
    const auto pick = static_cast<Index>(uniform_below(rng, static_cast<std::uint64_t>(n)));
    return State(detail::visited_state(e.transitions, config_.visited, pick));
  }

private:
  GoalBabblingConfig config_;
};

// DB: argmax over visited s of η(s) = ‖s_init − s + Z‖₂, Z ~ N(0, σ² I) drawn fresh for every state.
//
// Default σ = 0.1 per dimension, the published driver's value, not the paper's N(0, 1): the states are
// normalised to about [0, 1], so with σ = 1 the noise norm (≈ √D ≈ 3 in the Treasure Game's 9-D
// states) is several times the largest real distance (≈ 1.5) and the argmax is decided by the noise,
// i.e. DB degenerates into goal babbling. σ = 0.1 (≈ 67 px in x) only breaks ties between states at
// nearly the same distance, so repeated calls (the loop's retries after "no plan") still propose
// different far-away states. σ = 0 is the deterministic farthest state.
struct DistanceGoalBabblingConfig {
  double sigma = 0.1;
  VisitedStates visited = VisitedStates::start;
};

class DistanceGoalBabbling {
public:
  explicit DistanceGoalBabbling(DistanceGoalBabblingConfig config = {}) : config_(config) {
    if (!(config_.sigma >= 0) || !std::isfinite(config_.sigma))
      fail("DistanceGoalBabbling: sigma {} must be finite and >= 0", config_.sigma);
  }
  const DistanceGoalBabblingConfig& config() const { return config_; }
  // Nothing to save between cycles (checkpoints, core/archive.hpp): it keeps no state of its own.
  template <typename Archive>
  void serialize(Archive&) {}

  std::optional<State> select(const Experience& e, Rng& rng) const {
    const auto& t = e.transitions;
    const Index n = detail::visited_count(t, config_.visited);
    if (n == 0) return std::nullopt;
    const State origin = detail::origin_of(e);
    PolarNormal noise(0.0, 1.0);
    State diff(t.state_dim());
    Index best = 0;
    double best_d = -1;
    for (Index k = 0; k < n; ++k) {
      diff = origin - detail::visited_state(t, config_.visited, k);
      // Draws are skipped entirely for σ = 0 so that the result is exactly the farthest state.
      if (config_.sigma > 0)
        for (Index i = 0; i < diff.size(); ++i) diff(i) += config_.sigma * noise(rng);
      const double d = diff.squaredNorm();  // same argmax as the norm
      if (d > best_d) {  // strict: ties keep the earliest row
        best_d = d;
        best = k;
      }
    }
    return State(detail::visited_state(t, config_.visited, best));
  }

private:
  DistanceGoalBabblingConfig config_;
};

// NB: novelty babbling, count-based exploration at the symbolic level (the visit counts of
// Strehl & Littman's MBIE-EB and Bellemare et al.'s pseudo-counts, over the model's symbols instead
// of states). Each symbol's count is the number of recorded end states in which the model observes
// it; the target is an end state holding the least visited symbol that is not a start symbol (ties
// drawn uniformly). Raw distance says a corridor's far end is worth more than a pulled lever a few
// cells away; a count says the lever's new position, held in three states of thousands, is the
// frontier, and once it has been reached often the next rarest thing is. Within one cycle each
// further call (the loop retries when a target has no plan) moves on to the next rarest symbol.
// No setting: the argmax of any decreasing bonus of the count (1/sqrt(n), 1/n) is the same.
class NoveltyGoalBabbling {
public:
  static constexpr bool wants_symbols = true;

  std::optional<State> select(const Experience& e, Rng& rng) {
    const auto& t = e.transitions;
    if (e.end_symbols.size() != static_cast<std::size_t>(t.size()))
      fail("NoveltyGoalBabbling: {} observed end states for {} transitions (the loop must pass the model's view)",
           e.end_symbols.size(), t.size());
    if (t.size() == 0) return std::nullopt;
    if (t.size() != data_size_) {  // a new cycle: forget the symbols tried in the last one
      data_size_ = t.size();
      tried_.clear();
    }
    std::vector<Index> counts;
    for (const auto& row : e.end_symbols)
      for (int id : row)
        if (id >= 0) {
          if (static_cast<std::size_t>(id) >= counts.size()) counts.resize(static_cast<std::size_t>(id) + 1, 0);
          ++counts[static_cast<std::size_t>(id)];
        }
    auto excluded = [&](int id) {
      return std::find(e.start_symbols.begin(), e.start_symbols.end(), id) != e.start_symbols.end() ||
             std::find(tried_.begin(), tried_.end(), id) != tried_.end();
    };
    // The rarest symbol not yet tried, then the rows whose end states hold it.
    int rarest = -1;
    for (std::size_t id = 0; id < counts.size(); ++id)
      if (counts[id] > 0 && !excluded(static_cast<int>(id)) &&
          (rarest < 0 || counts[id] < counts[static_cast<std::size_t>(rarest)]))
        rarest = static_cast<int>(id);
    if (rarest < 0) return std::nullopt;
    tried_.push_back(rarest);
    std::vector<Index> rows;
    for (Index r = 0; r < t.size(); ++r) {
      const auto& row = e.end_symbols[static_cast<std::size_t>(r)];
      if (std::find(row.begin(), row.end(), rarest) != row.end()) rows.push_back(r);
    }
    const Index pick = rows[static_cast<std::size_t>(uniform_below(rng, rows.size()))];
    return State(t.next_state(pick));
  }

  // Saves or restores the symbols tried in the current cycle (checkpoints, core/archive.hpp).
  template <typename Archive>
  void serialize(Archive& ar) {
    ar(data_size_, tried_);
  }

private:
  Index data_size_ = -1;
  std::vector<int> tried_;
};

static_assert(GoalSelector<ActionBabbling, Experience>);
static_assert(GoalSelector<GoalBabbling, Experience>);
static_assert(GoalSelector<DistanceGoalBabbling, Experience>);
static_assert(GoalSelector<NoveltyGoalBabbling, Experience>);
static_assert(SymbolicSelector<NoveltyGoalBabbling> && !SymbolicSelector<DistanceGoalBabbling>);

}  // namespace dpa::agent
