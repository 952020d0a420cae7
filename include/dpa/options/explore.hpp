// Collect_Data of the Discover-Plan-Act paper: episodes of random option executions (after the
// exploration plan), recorded as initiation rows (s, o, f(s, o)) for every known option and
// transition rows (s, o, r, s', g, mask, O') for every execution that changed the state.
#pragma once

#include <cmath>
#include <cstdint>
#include <vector>

#include "dpa/core/concepts.hpp"
#include "dpa/core/dataset.hpp"
#include "dpa/core/error.hpp"
#include "dpa/core/random.hpp"
#include "dpa/core/types.hpp"
#include "dpa/options/option.hpp"

namespace dpa::options {

struct CollectConfig {
  int episodes = 4;    // dpa_eps
  int steps = 150;     // dpa_steps: option executions per episode (the exploration plan not counted)
  int max_steps = default_max_steps;  // tau_max of one option execution
  // Record the exploration plan's executions too (they are real transitions). They do not count
  // towards `steps`; CollectStats::plan_rows lists them.
  bool record_plan = true;
  // End an episode once the task goal holds (the game is over; nothing after it is the task's).
  bool stop_at_goal = true;
  std::int64_t first_episode = 0;  // episode ids are first_episode, first_episode + 1, ...
  Scalar mask_tolerance = default_mask_tolerance;
};

struct CollectedData {
  InitiationData initiation;
  TransitionData transitions;
};

struct CollectStats {
  int executions = 0;              // option executions, plan included
  int unchanged = 0;               // executions that left the state as it was (not recorded)
  int plan_skipped = 0;            // plan options that could not run when their turn came
  int goals = 0;                   // episodes that reached the task goal
  std::int64_t primitive_steps = 0;
  std::vector<Index> plan_rows;    // transition rows that came from the exploration plan
  // Per episode that replayed a non-empty exploration plan: its reset state and the state the
  // replay ended in (where the plan carried the agent before the random walk).
  std::vector<State> plan_starts, plan_ends;
};

// Runs the episodes. Every transition row's initial state is recorded with begin_episode() right
// after reset, so the datasets know the true reset states. `done` is set on the last row of each
// episode. Throws dpa::Error if the option set is empty or a plan id is not in it.
template <Environment Env>
CollectedData collect(Env& env, const OptionSet& options, const CollectConfig& config, Rng& rng,
                      const std::vector<OptionId>& exploration_plan = {}, CollectStats* stats = nullptr) {
  detail::check_primitive_count(env);
  if (options.empty()) fail("collect: the option set is empty (discover options first)");
  if (config.episodes < 0 || config.steps < 0 || config.max_steps < 1)
    fail("collect: episodes ({}) and steps ({}) must be >= 0 and max_steps ({}) >= 1", config.episodes, config.steps,
         config.max_steps);
  for (OptionId id : exploration_plan) options.at(id);
  CollectStats local;
  CollectStats& st = stats ? *stats : local;

  const Index dim = env.state_dim();
  const auto n_options = static_cast<Index>(options.size());
  CollectedData out{InitiationData(dim), TransitionData(dim, config.mask_tolerance)};
  const auto expected = static_cast<Index>(config.episodes) * (config.steps + static_cast<Index>(exploration_plan.size()));
  out.transitions.reserve(expected);
  out.initiation.reserve(expected * n_options);

  // The primitive of each option, to answer f(s, o) for all options from one availability mask.
  std::vector<OptionId> ids(static_cast<std::size_t>(n_options));
  std::vector<std::uint64_t> needs(static_cast<std::size_t>(n_options));
  for (OptionId id = 0; id < static_cast<OptionId>(n_options); ++id) {
    ids[static_cast<std::size_t>(id)] = id;
    needs[static_cast<std::size_t>(id)] = std::uint64_t{1} << options[id].primitive;
  }
  std::vector<std::uint8_t> feasible(static_cast<std::size_t>(n_options));
  std::vector<OptionId> executable, next_executable;
  Points block(dim, n_options);

  auto executable_under = [&](std::uint64_t avail, std::vector<OptionId>& list) {
    list.clear();
    for (std::size_t k = 0; k < needs.size(); ++k)
      if (avail & needs[k]) list.push_back(static_cast<OptionId>(k));
  };

  struct Pending {
    bool valid = false;
    OptionId option = 0;
    State s, s_next;
    Scalar reward = 0;
    bool goal = false;
    bool from_plan = false;
    std::vector<OptionId> next;
  } pending;
  std::int64_t episode = config.first_episode;
  auto flush = [&](bool done) {
    if (!pending.valid) return;
    if (pending.from_plan) st.plan_rows.push_back(out.transitions.size());
    out.transitions.append(pending.option, pending.s, pending.s_next, pending.reward, episode, done, pending.goal,
                           pending.next);
    pending.valid = false;
  };

  // Executes one option from the current state and records it if it changed something.
  auto step = [&](OptionId id, bool from_plan) {
    const std::uint64_t avail = detail::available_mask(env);
    State s = env.state();
    Scalar reward = 0;
    st.primitive_steps += run(env, options[id], rng, config.max_steps, &reward, nullptr);
    ++st.executions;
    State s_next = env.state();
    bool changed = false;
    for (Index i = 0; i < dim && !changed; ++i) changed = std::abs(s_next(i) - s(i)) > config.mask_tolerance;
    if (!changed) { ++st.unchanged; return; }
    flush(false);
    for (std::size_t k = 0; k < needs.size(); ++k) feasible[k] = (avail & needs[k]) ? 1 : 0;
    block.colwise() = s;
    out.initiation.append(block, ids, feasible);
    executable_under(detail::available_mask(env), next_executable);
    pending.valid = true;
    pending.option = id;
    pending.s = std::move(s);
    pending.s_next = std::move(s_next);
    pending.reward = reward;
    pending.goal = env.goal_reached();
    pending.from_plan = from_plan;
    pending.next = next_executable;
  };

  for (int ep = 0; ep < config.episodes; ++ep, ++episode) {
    State start = env.reset(rng);
    out.transitions.begin_episode(episode, start);
    bool over = false;
    for (OptionId id : exploration_plan) {
      if (!can_execute(env, options[id])) { ++st.plan_skipped; continue; }
      if (config.record_plan) {
        step(id, true);
      } else {
        st.primitive_steps += run(env, options[id], rng, config.max_steps, nullptr, nullptr);
        ++st.executions;
      }
      if (config.stop_at_goal && env.goal_reached()) { over = true; break; }
    }
    if (!exploration_plan.empty()) {
      st.plan_starts.push_back(start);
      st.plan_ends.push_back(env.state());
    }
    for (int t = 0; t < config.steps && !over; ++t) {
      executable_under(detail::available_mask(env), executable);
      if (executable.empty()) break;
      OptionId id = executable[static_cast<std::size_t>(uniform_below(rng, executable.size()))];
      step(id, false);
      over = config.stop_at_goal && env.goal_reached();
    }
    if (env.goal_reached()) ++st.goals;
    flush(true);
  }
  return out;
}

}  // namespace dpa::options
