// End-to-end runs on the Treasure Game's domain 1: the skills-to-symbols pipeline on collected data,
// and the Discover-Plan-Act loop. They take tens of seconds at -O2, so their names start with
// "integration:" and the sanitizer preset leaves them out (every function they call is also
// exercised under the sanitizers by the unit tests).
#include <dpa/abstraction/abstraction.hpp>
#include <dpa/agent/discover_plan_act.hpp>
#include <dpa/agent/goal_selector.hpp>
#include <dpa/core/csv.hpp>
#include <dpa/envs/treasure_game/domains.hpp>
#include <dpa/envs/treasure_game/game.hpp>
#include <dpa/options/discovery.hpp>
#include <dpa/options/explore.hpp>
#include <dpa/planning/search.hpp>
#include <dpa/planning/task.hpp>

#include <catch2/catch.hpp>

#include <filesystem>
#include <vector>

// The file's own namespace: the layer's test files compile as one translation unit.
namespace test_treasure_game_runs {

using dpa::Rng;
using dpa::envs::TreasureGame;
namespace tg = dpa::envs::treasure_game;
namespace opt = dpa::options;

TEST_CASE("integration: collect on domain 1, write CSV, abstract, and the model's task plan reaches the goal",
          "[integration]") {
  TreasureGame game(tg::domain(1));
  Rng rng(0);
  opt::OptionSet options;
  opt::discover(game, options, {}, rng);
  opt::CollectStats stats;
  auto data = opt::collect(game, options, {.episodes = 40, .steps = 100}, rng, {}, &stats);
  INFO(stats.goals << " of 40 episodes reached the goal, " << data.transitions.size() << " transitions");
  REQUIRE(stats.goals >= 1);  // seed 0: 6 episodes (seed 3 finds none: a random walk may miss it)

  // Through the files the `abstract` example reads.
  const auto dir = std::filesystem::temp_directory_path() / "dpa_tests_treasure_game_runs";
  std::filesystem::create_directories(dir);
  dpa::csv::write_transitions(data.transitions, dir / "transitions.csv");
  dpa::csv::write_initiation(data.initiation, dir / "initiation.csv");
  auto read = dpa::csv::read_dataset(dir / "transitions.csv", dir / "initiation.csv");
  std::filesystem::remove_all(dir);

  Rng build_rng(1);
  auto model = dpa::Abstraction().build(read.initiation, read.transitions, build_rng);
  REQUIRE(model.goal_symbols());
  const auto domain = model.domain();
  const auto problem = model.problem(model.start_symbols(), *model.goal_symbols(), "task_goal");
  const auto task = dpa::planning::compile(domain, problem);
  auto plan = dpa::planning::DeterminizedAStar::most_likely().solve(task, {500'000, 10.0});
  REQUIRE(plan);
  // The shortest solution is 11 options; a learned model cannot know a shorter way.
  CHECK(plan->size() >= 11);
  std::vector<dpa::OptionId> plan_options;
  for (std::size_t a : plan->actions) plan_options.push_back(model.option_of(a));

  // Executed open-loop from a plain reset, with the game's 0.8 lever.
  int reached = 0;
  Rng run_rng(7);
  for (int run = 0; run < 20; ++run) {
    game.reset(run_rng);
    reached += opt::execute_plan(game, options, plan_options, run_rng).goal_reached;
  }
  INFO("the plan reached the goal in " << reached << " of 20 runs");
  // Measured: 17 of 20 for seed 0. Over collection seeds 0..10 the plan reached the goal in 13-18
  // of 20 runs for 6 seeds, never for 3 (effect clustering joins nearby stop positions, so a
  // lateral option's predicted stop is wrong), and one model had no plan.
  CHECK(reached >= 10);
}

TEST_CASE("integration: Discover-Plan-Act on domain 1 with goal babbling succeeds in late cycles, "
          "and its options and data only grow",
          "[integration]") {
  // The paper's protocol for domain 1 (Table 2), as the treasure_game example runs it.
  dpa::agent::DiscoverPlanActConfig config;
  config.collect.episodes = 4;
  config.collect.steps = tg::paper_dpa_steps[0];
  config.replan_runs = 5;
  dpa::agent::DiscoverPlanActType<TreasureGame, dpa::Abstraction, dpa::planning::DeterminizedAStar,
                                  dpa::agent::GoalBabbling>
      loop(TreasureGame(tg::domain(1)), dpa::Abstraction(), dpa::planning::DeterminizedAStar::most_likely(),
           dpa::agent::GoalBabbling{}, config);
  Rng rng(1);
  const auto reports = loop.run(10, rng);
  REQUIRE(reports.size() == 10);
  int late_successes = 0;
  for (std::size_t c = 0; c < reports.size(); ++c) {
    const auto& r = reports[c];
    INFO("cycle " << c + 1 << ": " << r.options << " options, " << r.transitions << " transitions, task plan "
                  << r.task_plan.size() << ", " << r.check_successes << "/" << r.check_runs);
    if (c > 0) {
      CHECK(r.options >= reports[c - 1].options);
      CHECK(r.transitions >= reports[c - 1].transitions);
      CHECK(r.initiation > reports[c - 1].initiation);
    }
    if (c >= 6) late_successes += r.success();
  }
  // Nothing is known at first: the goal has not been seen, so there is no task plan.
  CHECK_FALSE(reports.front().success());
  CHECK(late_successes >= 2);  // measured: cycles 8 to 10 succeed (12, 18, 15 of 20) for seed 1
  // A successful plan is at least as long as the shortest solution.
  for (const auto& r : reports)
    if (r.success()) CHECK(r.task_plan.size() >= 11);
}

}  // namespace test_treasure_game_runs
