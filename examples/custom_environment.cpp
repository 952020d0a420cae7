// custom_environment: the Discover-Plan-Act loop on an environment of your own, with dpa's default
// policies. A corridor of eight cells; a switch in cell 0 opens the door between cells 4 and 5; the
// task is to reach cell 7. Any type with these eight members is an Environment (core/concepts.hpp).
//   custom_environment [--cycles 6] [--seed 1]
#include <CLI/CLI.hpp>
#include <fmt/format.h>

#include <dpa/abstraction/abstraction.hpp>
#include <dpa/agent/discover_plan_act.hpp>
#include <dpa/agent/goal_selector.hpp>
#include <dpa/planning/search.hpp>

#include "program_io.hpp"

struct SwitchCorridor {
  enum { left, right, press };
  int x = 0;
  bool open = false;

  dpa::Index state_dim() const { return 2; }
  int primitive_count() const { return 3; }
  std::string primitive_name(int i) const { return i == left ? "left" : i == right ? "right" : "press"; }
  bool one_shot(int i) const { return i == press; }  // optional: pressing is one step, not repeated
  dpa::State reset(dpa::Rng&) {
    x = 0;
    open = false;
    return state();
  }
  // Normalised to [0, 1], as the default learners' settings expect.
  dpa::State state() const { return dpa::State{{x / 7.0, open ? 1.0 : 0.0}}; }
  bool available(int i) const {
    if (i == left) return x > 0;
    if (i == right) return x < 7 && (x != 4 || open);
    return x == 0;
  }
  dpa::Scalar step(int i, dpa::Rng&) {
    if (i == left) --x;
    else if (i == right) ++x;
    else open = !open;
    return -1;
  }
  bool goal_reached() const { return x == 7; }
};
static_assert(dpa::check_environment<SwitchCorridor>());

int run(int argc, char** argv) {
  CLI::App app{"Discover-Plan-Act on a user-defined corridor with a switch and a door"};
  int cycles = 6;
  std::uint64_t seed = 1;
  app.add_option("--cycles", cycles, "cycles");
  app.add_option("--seed", seed, "seed");
  CLI11_PARSE(app, argc, argv);
  dpa_examples::require_at_least("--cycles", cycles, 1);
  {
    dpa::agent::DiscoverPlanActConfig config;
    config.discovery.steps = 40;  // a small world needs little exploration
    config.collect.episodes = 4;
    config.collect.steps = 30;
    dpa::agent::DiscoverPlanActType<SwitchCorridor, dpa::Abstraction, dpa::planning::DeterminizedAStar,
                                    dpa::agent::DistanceGoalBabbling>
        loop(SwitchCorridor{}, dpa::Abstraction{}, dpa::planning::DeterminizedAStar{}, dpa::agent::DistanceGoalBabbling{},
             config);
    dpa::Rng rng(seed);
    loop.run(cycles, rng, [](const dpa::agent::CycleReport& r) {
      fmt::print("cycle {}: {} options, {} transitions, {} symbols, {} actions, exploration plan {}, task plan {}, "
                 "success {}/{}\n",
                 r.cycle + 1, r.options, r.transitions, r.symbols, r.actions, r.exploration_plan.size(),
                 r.task_plan_found ? std::to_string(r.task_plan.size()) : "none", r.check_successes, r.check_runs);
    });
    if (loop.task_plan().empty()) {
      fmt::print("no task plan yet: try more cycles\n");
      return 2;
    }
    fmt::print("\ntask plan:\n{}\n", dpa::agent::format_plan(loop.names_of(loop.task_plan())));
    return 0;
  }
}

int main(int argc, char** argv) {
  return dpa_examples::guarded_main("custom_environment", [&] { return run(argc, argv); });
}
