// Goal selectors (intrinsic motivation, the paper's goal babbling): each cycle the agent asks one for a
// low-level target state; a plan to it (ω^EX) pushes the next cycle's exploration towards that state.
// Action babbling never proposes one; goal babbling picks a visited state; distance babbling the far
// one; novelty babbling one holding the symbols (pairs of them) the agent has seen least.
#pragma once

#include <algorithm>
#include <cmath>
#include <limits>
#include <map>
#include <optional>
#include <span>
#include <utility>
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
// Strehl & Littman's MBIE-EB and Bellemare et al.'s pseudo-counts, over conjunctions of the model's
// symbols instead of states, as width-based novelty counts tuples of atoms). A conjunction's count is
// the number of recorded end states in which the model observes all its symbols; the target is an
// end state holding the least visited one (ties drawn uniformly), conjunctions made only of start
// symbols never count. Raw distance says a corridor's far end is worth more than a pulled lever a few
// cells away; a count says the lever's new position, held in three states of thousands, is the
// frontier, and once it has been reached often the next rarest thing is. Within one cycle each
// further call (the loop retries when a target has no plan) moves on to the next rarest conjunction.
// The argmax of any decreasing bonus of the count (1/sqrt(n), 1/n) is the same, so the one setting
// is the conjunctions' size.
struct NoveltyGoalBabblingConfig {
  // 2: pairs of symbols on different factors. A symbol of the goal state that has been carried
  // about (the gold in the bag) stops being rare on its own, while "the gold on this floor" is new
  // on each floor climbed with it, and "the gold at the start" is the goal. 1: single symbols.
  int width = 2;
};

class NoveltyGoalBabbling {
public:
  static constexpr bool wants_symbols = true;

  explicit NoveltyGoalBabbling(NoveltyGoalBabblingConfig config = {}) : config_(config) {
    if (config_.width != 1 && config_.width != 2)
      fail("NoveltyGoalBabbling: width {} must be 1 (single symbols) or 2 (pairs)", config_.width);
  }
  const NoveltyGoalBabblingConfig& config() const { return config_; }

  std::optional<State> select(const Experience& e, Rng& rng) {
    const auto& t = e.transitions;
    if (e.end_symbols.size() != static_cast<std::size_t>(t.size()))
      fail("NoveltyGoalBabbling: {} observed end states for {} transitions (the loop must pass the model's view)",
           e.end_symbols.size(), t.size());
    if (t.size() == 0) return std::nullopt;
    if (t.size() != data_size_) {  // a new cycle: forget the conjunctions tried in the last one
      data_size_ = t.size();
      tried_.clear();
    }
    auto is_start = [&](int id) {
      return std::find(e.start_symbols.begin(), e.start_symbols.end(), id) != e.start_symbols.end();
    };
    // Counts of the conjunctions held in each end state, keyed (a, b) with a < b; a single symbol
    // is (a, -1).
    std::map<Key, Index> counts;
    for (const auto& row : e.end_symbols) for_each_key(row, is_start, [&](Key k) { ++counts[k]; });
    // The rarest conjunction not yet tried (ties drawn uniformly), then the rows whose end states hold it.
    std::vector<Key> rarest;
    Index least = std::numeric_limits<Index>::max();
    for (const auto& [key, n] : counts) {
      if (std::find(tried_.begin(), tried_.end(), key) != tried_.end() || n > least) continue;
      if (n < least) rarest.clear();
      least = n;
      rarest.push_back(key);
    }
    if (rarest.empty()) return std::nullopt;
    const Key chosen = rarest[static_cast<std::size_t>(uniform_below(rng, rarest.size()))];
    tried_.push_back(chosen);
    std::vector<Index> rows;
    for (Index r = 0; r < t.size(); ++r) {
      const auto& row = e.end_symbols[static_cast<std::size_t>(r)];
      auto has = [&](int id) { return std::find(row.begin(), row.end(), id) != row.end(); };
      if (has(chosen.first) && (chosen.second < 0 || has(chosen.second))) rows.push_back(r);
    }
    const Index pick = rows[static_cast<std::size_t>(uniform_below(rng, rows.size()))];
    return State(t.next_state(pick));
  }

  // Saves or restores the conjunctions tried in the current cycle (checkpoints, core/archive.hpp).
  template <typename Archive>
  void serialize(Archive& ar) {
    std::vector<int> flat;
    for (const auto& [a, b] : tried_) flat.insert(flat.end(), {a, b});
    ar(config_.width, data_size_, flat);
    if (config_.width != 1 && config_.width != 2) fail("NoveltyGoalBabbling: restored width {} is not 1 or 2", config_.width);
    if (flat.size() % 2 != 0) fail("NoveltyGoalBabbling: a saved list of {} symbol ids is not one of pairs", flat.size());
    tried_.clear();
    for (std::size_t i = 0; i < flat.size(); i += 2) tried_.emplace_back(flat[i], flat[i + 1]);
  }

private:
  using Key = std::pair<int, int>;

  // Calls f with every conjunction an end state holds that is not made of start symbols only.
  template <typename IsStart, typename F>
  void for_each_key(const std::vector<int>& row, const IsStart& is_start, F&& f) const {
    for (std::size_t i = 0; i < row.size(); ++i) {
      if (row[i] < 0) continue;
      if (config_.width == 1) {
        if (!is_start(row[i])) f(Key{row[i], -1});
        continue;
      }
      for (std::size_t j = i + 1; j < row.size(); ++j)
        if (row[j] >= 0 && row[j] != row[i] && !(is_start(row[i]) && is_start(row[j])))
          f(Key{std::min(row[i], row[j]), std::max(row[i], row[j])});
    }
  }

  NoveltyGoalBabblingConfig config_;
  Index data_size_ = -1;
  std::vector<Key> tried_;
};

static_assert(GoalSelector<ActionBabbling, Experience>);
static_assert(GoalSelector<GoalBabbling, Experience>);
static_assert(GoalSelector<DistanceGoalBabbling, Experience>);
static_assert(GoalSelector<NoveltyGoalBabbling, Experience>);
static_assert(SymbolicSelector<NoveltyGoalBabbling> && !SymbolicSelector<DistanceGoalBabbling>);

}  // namespace dpa::agent
