// Executing plans in the PPDDL model: the exact and the Monte Carlo probability that an open-loop plan
// reaches the goal (of its actions, or of its options as the world runs them), and an FF-Replan
// executor that replans whenever the sampled outcome is not the one the plan expected. Together they
// say how far to trust a plan found in the determinization.
#pragma once

#include <cmath>
#include <cstdint>
#include <map>
#include <optional>
#include <span>
#include <variant>
#include <vector>

#include "dpa/core/error.hpp"
#include "dpa/core/random.hpp"
#include "dpa/core/types.hpp"
#include "dpa/planning/search.hpp"
#include "dpa/planning/task.hpp"

namespace dpa::planning {

// Open-loop semantics shared by every function here but the options' probability: before each step the
// goal is tested (execution stops as soon as it holds); a step whose action is not applicable fails the
// run; otherwise one outcome is drawn (or "nothing happens" with the remaining probability). The run
// succeeds when the goal holds, at the latest after the last step.

namespace detail {

// The drawn outcome of action a, or -1 for "nothing happens".
inline int draw_outcome(const Action& act, Rng& rng) {
  double u = uniform01(rng), cumulative = 0;
  for (std::size_t o = 0; o < act.outcomes.size(); ++o) {
    cumulative += act.outcomes[o].probability;
    if (u < cumulative) return static_cast<int>(o);
  }
  return -1;
}

inline void check_plan(const Task& task, const Plan& plan) {
  if (plan.outcomes.size() != plan.actions.size())
    fail("planning::simulate: the plan has {} actions but {} planned outcomes", plan.actions.size(), plan.outcomes.size());
  for (std::size_t k = 0; k < plan.actions.size(); ++k) {
    if (plan.actions[k] >= task.action_count())
      fail("planning::simulate: step {} names action {}, the task has {}", k, plan.actions[k], task.action_count());
    if (plan.outcomes[k] >= task.actions[plan.actions[k]].outcomes.size())
      fail("planning::simulate: step {} names outcome {} of action '{}', which has {}", k, plan.outcomes[k],
           task.actions[plan.actions[k]].name, task.actions[plan.actions[k]].outcomes.size());
  }
}

}  // namespace detail

struct SimulationResult {
  std::size_t trials = 0;
  std::size_t successes = 0;
  double success_rate = 0;
  double standard_error = 0;  // of success_rate, binomial
  double mean_reward = 0;     // over all runs, of the outcomes that happened
};

// Runs the plan open-loop `trials` times from the task's initial state.
inline SimulationResult simulate(const Task& task, const Plan& plan, std::size_t trials, Rng& rng) {
  detail::check_plan(task, plan);
  SimulationResult result;
  result.trials = trials;
  std::vector<Word> s(task.words());
  double reward = 0;
  for (std::size_t t = 0; t < trials; ++t) {
    s = task.init;
    bool ok = true;
    for (std::size_t k = 0; k < plan.size() && !task.is_goal(s.data()); ++k) {
      const auto a = plan.actions[k];
      if (!task.applicable(s.data(), a)) {
        ok = false;
        break;
      }
      int o = detail::draw_outcome(task.actions[a], rng);
      if (o >= 0) {
        task.apply(s.data(), a, static_cast<std::size_t>(o), s.data());
        reward += task.actions[a].outcomes[static_cast<std::size_t>(o)].reward;
      }
    }
    if (ok && task.is_goal(s.data())) ++result.successes;
  }
  if (trials > 0) {
    result.success_rate = static_cast<double>(result.successes) / static_cast<double>(trials);
    result.standard_error = std::sqrt(result.success_rate * (1 - result.success_rate) / static_cast<double>(trials));
    result.mean_reward = reward / static_cast<double>(trials);
  }
  return result;
}

// The most states the exact probability carries at once. Each is a bitset in a map node, about a
// hundred bytes for the abstraction's models, so the default bounds the belief near 100 MB; a plan
// whose outcomes are independent coin flips doubles its support with each flip and reaches it soon.
inline constexpr std::size_t default_max_belief_states = 1'000'000;

// Why an exact probability was not computed: the step at which the distribution over states first
// held more than the bound.
struct BeliefOverflow {
  std::size_t step = 0;        // 0-based step of the plan
  std::size_t max_states = 0;  // the bound that was exceeded
};

namespace detail {

// Carries the distribution over states along the plan. At step k, step_actions(s, k, actions) fills the
// actions that run in state s, each equally likely, and says what becomes of s if it fills none: true,
// the step is skipped (s stays); false, the run fails. Returns the probability of reaching the goal.
template <typename StepActions>
std::variant<double, BeliefOverflow> carry_belief(const Task& task, const Plan& plan, std::size_t max_states,
                                                  StepActions&& step_actions) {
  std::map<StateBits, double> belief{{task.init, 1.0}};
  double reached = 0;
  std::vector<Word> next(task.words());
  std::vector<std::size_t> actions;
  for (std::size_t k = 0; k <= plan.size(); ++k) {
    std::map<StateBits, double> after;
    for (const auto& [s, p] : belief) {
      if (task.is_goal(s.data())) {
        reached += p;
        continue;
      }
      if (k == plan.size()) continue;  // the plan ended short of the goal
      actions.clear();
      const bool skip_if_none = step_actions(s, k, actions);
      if (actions.empty()) {
        if (skip_if_none) after[s] += p;
        continue;
      }
      const double share = p / static_cast<double>(actions.size());
      for (std::size_t a : actions) {
        const auto& act = task.actions[a];
        for (std::size_t o = 0; o < act.outcomes.size(); ++o) {
          if (!(act.outcomes[o].probability > 0)) continue;
          task.apply(s.data(), a, o, next.data());
          after[next] += share * act.outcomes[o].probability;
        }
        if (act.noop_probability > 0) after[s] += share * act.noop_probability;
      }
      if (after.size() > max_states) return BeliefOverflow{k, max_states};
    }
    belief.swap(after);
  }
  return reached;
}

}  // namespace detail

// The exact probability that the open-loop plan succeeds, by carrying the distribution over states
// along the plan, or the step at which that distribution outgrows `max_states` (then the caller can
// estimate the probability by simulate() instead). Plans from the abstraction stay small because
// failure outcomes are absorbing and most actions have one or two outcomes.
inline std::variant<double, BeliefOverflow> try_success_probability(const Task& task, const Plan& plan,
                                                                   std::size_t max_states = default_max_belief_states) {
  detail::check_plan(task, plan);
  if (max_states == 0) fail("planning::success_probability: max_states must be >= 1");
  return detail::carry_belief(task, plan, max_states,
                              [&](const StateBits& s, std::size_t k, std::vector<std::size_t>& run) {
    if (task.applicable(s.data(), plan.actions[k])) run.push_back(plan.actions[k]);
    return false;  // an inapplicable action fails the run
  });
}

// The exact probability; a distribution over more than `max_states` states is a dpa::Error naming
// the bound (try_success_probability() reports it without throwing).
inline double success_probability(const Task& task, const Plan& plan, std::size_t max_states = default_max_belief_states) {
  const auto result = try_success_probability(task, plan, max_states);
  if (const auto* overflow = std::get_if<BeliefOverflow>(&result))
    fail("planning::success_probability: the distribution over states after step {} of the plan holds more than {} "
         "states (max_states); estimate the probability with planning::simulate instead",
         overflow->step + 1, overflow->max_states);
  return std::get<double>(result);
}

// The exact probability that the plan's options, run open-loop as the world runs them, reach the
// goal. Each step runs the plan's action where it applies; where it does not, one of the other actions
// of its option that apply (each equally likely: the model does not say which of its overlapping
// partitions holds); where none applies the option cannot start and is skipped, as options::execute_plan
// skips it. So a branch the plan's actions did not foresee still counts where the option's other
// actions carry it on. option_of[a] names action a's option. The same bound as try_success_probability.
inline std::variant<double, BeliefOverflow> try_option_success_probability(const Task& task, const Plan& plan,
                                                                          std::span<const std::size_t> option_of,
                                                                          std::size_t max_states = default_max_belief_states) {
  detail::check_plan(task, plan);
  if (max_states == 0) fail("planning::option_success_probability: max_states must be >= 1");
  if (option_of.size() != task.action_count())
    fail("planning::option_success_probability: option_of names the options of {} actions, the task has {}",
         option_of.size(), task.action_count());
  std::map<std::size_t, std::vector<std::size_t>> members;  // the actions of each of the plan's options
  for (std::size_t a : plan.actions) members.emplace(option_of[a], std::vector<std::size_t>{});
  for (std::size_t a = 0; a < option_of.size(); ++a)
    if (auto it = members.find(option_of[a]); it != members.end()) it->second.push_back(a);
  return detail::carry_belief(task, plan, max_states,
                              [&](const StateBits& s, std::size_t k, std::vector<std::size_t>& run) {
    if (task.applicable(s.data(), plan.actions[k])) run.push_back(plan.actions[k]);
    else
      for (std::size_t a : members.at(option_of[plan.actions[k]]))
        if (task.applicable(s.data(), a)) run.push_back(a);
    return true;  // an option none of whose actions applies is skipped
  });
}

// The same, with an overflow as a dpa::Error naming the bound.
inline double option_success_probability(const Task& task, const Plan& plan, std::span<const std::size_t> option_of,
                                         std::size_t max_states = default_max_belief_states) {
  const auto result = try_option_success_probability(task, plan, option_of, max_states);
  if (const auto* overflow = std::get_if<BeliefOverflow>(&result))
    fail("planning::option_success_probability: the distribution over states after step {} of the plan holds more "
         "than {} states (max_states)",
         overflow->step + 1, overflow->max_states);
  return std::get<double>(result);
}

struct ReplanConfig {
  std::size_t trials = 100;
  std::size_t max_steps = 200;    // per run: a run that takes longer fails
  std::size_t max_replans = 100;  // per run
  SearchBudget budget{100'000, 1.0};  // per (re)planning call
};

struct ReplanResult {
  std::size_t trials = 0;
  std::size_t successes = 0;
  double success_rate = 0;
  double mean_steps = 0;    // over successful runs
  double mean_replans = 0;  // over all runs (the first plan is not a replan)
  std::size_t no_plan = 0;  // runs that ended because the planner found nothing from the sampled state
};

// FF-Replan (Yoon, Fern & Givan 2007): follow the determinized plan, and replan from the current state
// whenever the outcome that happened is not the one planned. Works with any planner; one that offers
// solve_from(task, state, budget) avoids copying the task per replan.
template <typename P>
ReplanResult replan_execute(P& planner, const Task& task, const ReplanConfig& config, Rng& rng) {
  auto plan_from = [&](const StateBits& s) -> std::optional<Plan> {
    if constexpr (requires { planner.solve_from(task, s, config.budget); }) {
      return planner.solve_from(task, s, config.budget);
    } else {
      Task copy = task;
      copy.init = s;
      return planner.solve(copy, config.budget);
    }
  };
  ReplanResult result;
  result.trials = config.trials;
  std::size_t steps_of_successes = 0, replans = 0;
  StateBits s(task.words()), expected(task.words());
  for (std::size_t t = 0; t < config.trials; ++t) {
    s = task.init;
    auto plan = plan_from(s);
    if (!plan) ++result.no_plan;
    std::size_t k = 0, steps = 0, run_replans = 0;
    bool success = false;
    while (plan) {
      if (task.is_goal(s.data())) {
        success = true;
        break;
      }
      if (steps >= config.max_steps) break;
      if (k >= plan->size() || !task.applicable(s.data(), plan->actions[k])) {
        // The plan ran out without the goal: only possible after a "nothing happens" outcome.
        if (++run_replans > config.max_replans) break;
        plan = plan_from(s);
        k = 0;
        if (!plan) ++result.no_plan;
        continue;
      }
      const auto a = plan->actions[k];
      task.apply(s.data(), a, plan->outcomes[k], expected.data());
      int o = detail::draw_outcome(task.actions[a], rng);
      if (o >= 0) task.apply(s.data(), a, static_cast<std::size_t>(o), s.data());
      ++steps;
      ++k;
      if (s != expected && !task.is_goal(s.data())) {
        if (++run_replans > config.max_replans) break;
        plan = plan_from(s);
        k = 0;
        if (!plan) ++result.no_plan;
      }
    }
    replans += run_replans;
    if (success) {
      ++result.successes;
      steps_of_successes += steps;
    }
  }
  if (config.trials > 0) {
    result.success_rate = static_cast<double>(result.successes) / static_cast<double>(config.trials);
    result.mean_replans = static_cast<double>(replans) / static_cast<double>(config.trials);
  }
  if (result.successes > 0) result.mean_steps = static_cast<double>(steps_of_successes) / static_cast<double>(result.successes);
  return result;
}

}  // namespace dpa::planning
