// Where an open-loop execution of a task plan parted from the model: the loop's check runs ω^g in
// the world (options::execute_plan) and, beside the success count, records before every option
// whether it could start and which symbols of its action's precondition did not hold in the state
// it met, then whether the goal symbols held at the end. A failed run thereby says whether an
// option could not start (the world was not where the model put it), the plan ran but ended short
// of its goal symbols, or the goal symbols held and the world's goal did not (the goal symbols do
// not imply the goal).
#pragma once

#include <cstddef>
#include <string>
#include <vector>

#include <fmt/format.h>

#include "dpa/core/concepts.hpp"
#include "dpa/core/types.hpp"
#include "dpa/options/option.hpp"

namespace dpa::agent {

// One option of the plan as the world met it.
struct TraceStep {
  std::size_t action = 0;  // the model's action
  OptionId option = 0;
  bool started = false;    // false: the option could not start and execution skipped it
  std::vector<int> unmet;  // the action's precondition symbols that did not hold before it
  State state;             // the low-level state before it
};

enum class PlanFailure {
  none,                // the goal was reached
  not_initiable,       // some option of the plan could not start
  goal_symbols_unmet,  // every option ran, but some goal symbol did not hold at the end
  goal_not_implied,    // the goal symbols held at the end, the world's goal did not
};

inline const char* failure_name(PlanFailure f) {
  switch (f) {
    case PlanFailure::none:
      return "reached the goal";
    case PlanFailure::not_initiable:
      return "an option could not start";
    case PlanFailure::goal_symbols_unmet:
      return "ended without the goal symbols";
    case PlanFailure::goal_not_implied:
      return "the goal symbols held, the goal did not";
  }
  return "?";
}

struct PlanTrace {
  std::vector<TraceStep> steps;  // up to the option after which the goal held, or the whole plan
  bool goal_reached = false;
  std::vector<int> unmet_goal;  // goal symbols that did not hold at the end
  State final_state;

  // The first step whose precondition symbols did not all hold, or whose option could not start
  // (the model's prediction broke there or earlier); -1 when none did.
  int first_divergence() const {
    for (std::size_t k = 0; k < steps.size(); ++k)
      if (!steps[k].started || !steps[k].unmet.empty()) return static_cast<int>(k);
    return -1;
  }
  int first_skipped() const {
    for (std::size_t k = 0; k < steps.size(); ++k)
      if (!steps[k].started) return static_cast<int>(k);
    return -1;
  }
  PlanFailure failure() const {
    if (goal_reached) return PlanFailure::none;
    if (first_skipped() >= 0) return PlanFailure::not_initiable;
    return unmet_goal.empty() ? PlanFailure::goal_not_implied : PlanFailure::goal_symbols_unmet;
  }
};

// Runs `actions` (the model's action indices) open-loop from the environment's current state,
// exactly as options::execute_plan with stop_at_goal (the same random draws, so a traced check
// scores what an untraced one would), and traces it. `goal_symbols`: the task's goal symbol ids.
template <Environment Env, typename Model>
PlanTrace trace_plan(Env& env, const options::OptionSet& options, const Model& m,
                     const std::vector<std::size_t>& actions, const std::vector<int>& goal_symbols, Rng& rng,
                     int max_steps) {
  std::vector<OptionId> plan;
  plan.reserve(actions.size());
  for (std::size_t a : actions) plan.push_back(m.option_of(a));
  PlanTrace trace;
  const auto result =
      options::execute_plan(env, options, plan, rng, max_steps, true, [&](std::size_t k, bool can_start) {
        TraceStep step{actions[k], plan[k], can_start, {}, env.state()};
        for (int id : m.action(actions[k]).precondition)
          if (!m.holds(id, step.state)) step.unmet.push_back(id);
        trace.steps.push_back(std::move(step));
      });
  trace.goal_reached = result.goal_reached;
  trace.final_state = env.state();
  for (int id : goal_symbols)
    if (!m.holds(id, trace.final_state)) trace.unmet_goal.push_back(id);
  return trace;
}

// The trace as text, one line per option and the state it met, then how the run ended:
// "  7 (go_left,{})   from [0.410 0.830] skipped (could not start); precondition not holding: symbol_3".
// `option_names[id]` names option `id`.
template <typename Model>
std::string format_trace(const PlanTrace& trace, const Model& m, const std::vector<std::string>& option_names) {
  auto names = [&](const std::vector<int>& ids) {
    std::vector<std::string> out;
    for (int id : ids) out.push_back(m.symbol_name(id));
    return fmt::format("{}", fmt::join(out, ", "));
  };
  std::string out;
  for (std::size_t k = 0; k < trace.steps.size(); ++k) {
    const auto& s = trace.steps[k];
    const auto option = static_cast<std::size_t>(s.option);
    out += fmt::format("{:>3} {:<24} from [{:.3f}] {}{}\n", k + 1,
                       option < option_names.size() ? option_names[option] : "?",
                       fmt::join(s.state.begin(), s.state.end(), " "), s.started ? "ran" : "skipped (could not start)",
                       s.unmet.empty() ? "" : "; precondition not holding: " + names(s.unmet));
  }
  out += fmt::format("end at [{:.3f}]: {}{}\n", fmt::join(trace.final_state.begin(), trace.final_state.end(), " "),
                     failure_name(trace.failure()),
                     trace.unmet_goal.empty() ? "" : "; goal symbols not holding: " + names(trace.unmet_goal));
  return out;
}

}  // namespace dpa::agent
