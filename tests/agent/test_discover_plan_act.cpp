// The loop on a small world whose answer is known: a corridor of five cells with a switch in cell 0
// that opens a door between cells 2 and 3; the task is to reach cell 4. Policies: the abstraction
// tests' k-NN classifier (it reads every variable), the library's KDE and DBSCAN, the built-in planner.
#include <dpa/agent/discover_plan_act.hpp>

#include <catch2/catch.hpp>

#include <memory>

#include <dpa/learn/dbscan.hpp>
#include <dpa/learn/kde.hpp>

#include "abstraction/corridor.hpp"
#include "agent/switch_corridor.hpp"

// The file's own namespace: the layer's test files compile as one translation unit.
namespace test_discover_plan_act {

namespace {

using dpa::test::SwitchCorridor;

using KnnAbstraction = dpa::AbstractionType<dpa::test::KnnClassifier, dpa::learn::GaussianKde, dpa::learn::Dbscan>;
template <typename Selector>
using Loop = dpa::agent::DiscoverPlanActType<SwitchCorridor, KnnAbstraction, dpa::planning::DeterminizedAStar, Selector>;

// The target classifier: the nearest neighbour decides (the corridor has only ten distinct states,
// too few for a k = 5 vote inside an epsilon-ball).
dpa::test::KnnClassifier knn1() {
  dpa::test::KnnClassifier k;
  k.k = 1;
  return k;
}

dpa::agent::DiscoverPlanActConfig small_config() { return dpa::test::small_loop_config(); }

}  // namespace

TEST_CASE("The loop learns the switch corridor: options and data only grow, late cycles succeed", "[dpa]") {
  Loop<dpa::agent::DistanceGoalBabbling> loop(SwitchCorridor{}, KnnAbstraction{}, dpa::planning::DeterminizedAStar{},
                                              dpa::agent::DistanceGoalBabbling{}, small_config(), knn1());
  dpa::Rng rng(17);
  int observed = 0;
  auto reports = loop.run(6, rng, [&](const dpa::agent::CycleReport& r) { CHECK(r.cycle == observed++); });
  REQUIRE(reports.size() == 6);
  CHECK(observed == 6);
  for (std::size_t c = 1; c < reports.size(); ++c) {
    CHECK(reports[c].options >= reports[c - 1].options);
    CHECK(reports[c].transitions > reports[c - 1].transitions);
    CHECK(reports[c].initiation > reports[c - 1].initiation);
  }
  const auto& last = reports.back();
  INFO("model error: " << last.model_error);
  REQUIRE(last.model_built);
  CHECK(last.goal_symbols);
  CHECK_FALSE(last.goal_translated);  // the model's own goal symbols come first
  REQUIRE(last.task_plan_found);
  CHECK(last.success());
  CHECK(last.success_rate() == 1.0);  // the world is deterministic
  CHECK(last.replan_success_rate() == 1.0);
  CHECK(last.task_plan_probability > 0.5);
  // every check run is traced, and each went as the model said
  REQUIRE(last.check_traces.size() == static_cast<std::size_t>(last.check_runs));
  for (const auto& t : last.check_traces) {
    CHECK(t.failure() == dpa::agent::PlanFailure::none);
    CHECK(t.first_divergence() == -1);
    CHECK(t.steps.size() == last.task_plan.size());
  }
  // a cycle whose runs failed accounts for each of them
  for (const auto& r : reports) {
    using dpa::agent::PlanFailure;
    CHECK(r.check_failures(PlanFailure::not_initiable) + r.check_failures(PlanFailure::goal_symbols_unmet) +
              r.check_failures(PlanFailure::goal_not_implied) ==
          r.check_runs - r.check_successes);
  }
  // the plan goes through the switch: press, then walk right
  const auto plan = dpa::agent::format_plan(last.task_plan_names);
  CHECK_THAT(plan, Catch::Contains("(press,{})"));
  CHECK_THAT(plan, Catch::StartsWith("[ 1:"));
  CHECK(loop.task_problem().has_value());
  CHECK(loop.task_problem()->name == "task_goal");
  // distance babbling found targets and planned to them; every attempt without ω^EX is accounted for
  bool explored = false;
  for (const auto& r : reports) {
    explored = explored || !r.exploration_plan.empty();
    if (r.model_built)
      CHECK(r.targets_untranslated + r.targets_unsolved + r.targets_at_start ==
            r.target_attempts - (r.exploration_plan.empty() ? 0 : 1));
  }
  CHECK(explored);
}

TEST_CASE("Target attempts that give no exploration plan are counted by cause", "[dpa]") {
  // A search budget of no expansions: only a target that holds at the start is "reached".
  auto config = small_config();
  config.target_budget = {0, 2.0};
  Loop<dpa::agent::DistanceGoalBabbling> loop(SwitchCorridor{}, KnnAbstraction{}, dpa::planning::DeterminizedAStar{},
                                              dpa::agent::DistanceGoalBabbling{}, config, knn1());
  dpa::Rng rng(17);
  const auto reports = loop.run(4, rng);
  int unsolved = 0;
  for (const auto& r : reports) {
    INFO("cycle " << r.cycle + 1);
    if (!r.model_built) continue;
    CHECK(r.targets_untranslated + r.targets_unsolved + r.targets_at_start ==
          r.target_attempts - (r.exploration_plan.empty() ? 0 : 1));
    CHECK(r.exploration_plan.empty());
    CHECK(r.targets_unsolved + r.targets_at_start == r.target_attempts);  // every symbol set translates here
    CHECK(r.targets_out_of_budget == r.targets_unsolved);  // A* stopped by the budget, not by an empty frontier
    CHECK(r.searches_out_of_time == 0);                     // ... by its expansion count, not its time
    unsolved += r.targets_unsolved;
  }
  CHECK(unsolved > 0);
}

TEST_CASE("Searches stopped by a time limit are counted: such a cycle may differ on another machine", "[dpa]") {
  // No time at all, expansions unbounded: a search that has to expand anything stops at its clock.
  auto config = small_config();
  config.target_budget = {std::size_t(-1), 0.0};
  config.task_budget = {std::size_t(-1), 0.0};
  Loop<dpa::agent::DistanceGoalBabbling> loop(SwitchCorridor{}, KnnAbstraction{}, dpa::planning::DeterminizedAStar{},
                                              dpa::agent::DistanceGoalBabbling{}, config, knn1());
  dpa::Rng rng(17);
  int timed_out = 0;
  for (const auto& r : loop.run(4, rng)) {
    INFO("cycle " << r.cycle + 1);
    if (!r.model_built) continue;
    CHECK(r.targets_out_of_budget == r.targets_unsolved);
    CHECK(r.searches_out_of_time >= r.targets_unsolved);  // each unsolved target, plus the task's search
    timed_out += r.searches_out_of_time;
  }
  CHECK(timed_out > 0);
  // The defaults make the expansion count bind, so these cycles are the same on any machine.
  Loop<dpa::agent::DistanceGoalBabbling> plain(SwitchCorridor{}, KnnAbstraction{}, dpa::planning::DeterminizedAStar{},
                                               dpa::agent::DistanceGoalBabbling{}, small_config(), knn1());
  dpa::Rng rng2(17);
  for (const auto& r : plain.run(4, rng2)) CHECK(r.searches_out_of_time == 0);
}

TEST_CASE("Without goal symbols from the model, the goal states reached are translated; exploration is unchanged",
          "[dpa]") {
  // The model's goal classifier switched off: the goal can only come from translating goal states.
  dpa::AbstractionConfig no_goal;
  no_goal.goal.enabled = false;
  auto run = [&](int goal_states) {
    auto config = small_config();
    config.goal_translation_states = goal_states;
    Loop<dpa::agent::DistanceGoalBabbling> loop(SwitchCorridor{}, KnnAbstraction(no_goal), dpa::planning::DeterminizedAStar{},
                                                dpa::agent::DistanceGoalBabbling{}, config, knn1());
    dpa::Rng rng(17);
    return loop.run(6, rng);
  };
  const auto with = run(5), without = run(0);
  REQUIRE(with.size() == without.size());
  bool translated_success = false;
  for (std::size_t c = 0; c < with.size(); ++c) {
    INFO("cycle " << c + 1);
    // the translation draws from the check's stream: the agent explores exactly as without it
    CHECK(with[c].transitions == without[c].transitions);
    CHECK(with[c].symbols == without[c].symbols);
    CHECK(with[c].exploration_plan == without[c].exploration_plan);
    CHECK_FALSE(without[c].goal_symbols);
    CHECK_FALSE(without[c].success());
    CHECK(with[c].goal_translated == with[c].goal_symbols);
    translated_success = translated_success || (with[c].goal_translated && with[c].success());
  }
  CHECK(translated_success);
  const auto& last = with.back();
  REQUIRE(last.task_plan_found);
  CHECK(last.success_rate() == 1.0);
  CHECK_THAT(dpa::agent::format_plan(last.task_plan_names), Catch::Contains("(press,{})"));

  auto bad = small_config();
  bad.goal_translation_states = -1;
  CHECK_THROWS_WITH((Loop<dpa::agent::GoalBabbling>(SwitchCorridor{}, KnnAbstraction{}, dpa::planning::DeterminizedAStar{},
                                                    dpa::agent::GoalBabbling{}, bad)),
                    Catch::Contains("goal_translation_states -1"));
}

TEST_CASE("narrow_model_goal keeps the model's goal symbols, adds only what rules out non-goal states, and leaves "
          "exploration unchanged", "[dpa]") {
  struct Cycle {
    dpa::Index transitions = 0;
    std::size_t symbols = 0;
    std::vector<std::string> model_goal, task_goal;
    std::size_t admitted_by_model = 0, admitted_by_task = 0;  // non-goal end states satisfying each
  };
  auto run = [](bool narrow) {
    auto config = small_config();
    config.narrow_model_goal = narrow;
    Loop<dpa::agent::DistanceGoalBabbling> loop(SwitchCorridor{}, KnnAbstraction{}, dpa::planning::DeterminizedAStar{},
                                                dpa::agent::DistanceGoalBabbling{}, config, knn1());
    std::vector<Cycle> out;
    dpa::Rng rng(17);
    loop.run(6, rng, [&](const dpa::agent::CycleReport& r) {
      Cycle c{r.transitions, r.symbols, {}, {}, 0, 0};
      const auto& m = loop.model();
      if (m && m->goal_symbols() && loop.task_problem()) {
        const auto model_goal = *m->goal_symbols();
        std::vector<int> task_goal;
        for (const auto& lit : loop.task_problem()->goal)
          for (std::size_t id = 0; id < m->symbol_count(); ++id)
            if (m->symbol_name(static_cast<int>(id)) == lit.predicate) task_goal.push_back(static_cast<int>(id));
        for (int id : model_goal) c.model_goal.push_back(m->symbol_name(id));
        for (int id : task_goal) c.task_goal.push_back(m->symbol_name(id));
        const auto& T = loop.transitions();
        auto holds = [&](const std::vector<int>& g, dpa::Index row) {
          return std::all_of(g.begin(), g.end(), [&](int id) { return m->holds(id, T.next_state(row)); });
        };
        for (dpa::Index row = 0; row < T.size(); ++row) {
          if (T.goal(row)) continue;
          c.admitted_by_model += holds(model_goal, row);
          c.admitted_by_task += holds(task_goal, row);
        }
      }
      out.push_back(c);
      return true;
    });
    return out;
  };
  const auto on = run(true), off = run(false);
  REQUIRE(on.size() == off.size());
  bool had_goal = false;
  for (std::size_t k = 0; k < on.size(); ++k) {
    INFO("cycle " << k + 1);
    CHECK(on[k].transitions == off[k].transitions);  // the task goal is not part of exploration
    CHECK(on[k].symbols == off[k].symbols);
    CHECK(off[k].task_goal == off[k].model_goal);
    for (const auto& s : on[k].model_goal)
      CHECK(std::find(on[k].task_goal.begin(), on[k].task_goal.end(), s) != on[k].task_goal.end());
    CHECK(on[k].admitted_by_task <= on[k].admitted_by_model);
    // a symbol is added only when it rules out some non-goal state
    if (on[k].admitted_by_model == 0) CHECK(on[k].task_goal == on[k].model_goal);
    had_goal = had_goal || !on[k].model_goal.empty();
  }
  CHECK(had_goal);
}

namespace {
// The built-in planner, counting the searches it is asked for.
struct CountingPlanner {
  dpa::planning::DeterminizedAStar inner;
  std::shared_ptr<int> calls = std::make_shared<int>(0);
  std::optional<dpa::planning::Plan> solve(const dpa::planning::Task& t, const dpa::planning::SearchBudget& b) {
    ++*calls;
    return inner.solve(t, b);
  }
  std::optional<dpa::planning::Plan> solve_from(const dpa::planning::Task& t, const dpa::planning::StateBits& s,
                                                const dpa::planning::SearchBudget& b) {
    ++*calls;
    return inner.solve_from(t, s, b);
  }
  const dpa::planning::SearchStats& last_stats() const { return inner.last_stats(); }
};
}  // namespace

TEST_CASE("The closed-loop check searches once per observed state and scores as without the memo", "[dpa]") {
  using CountingLoop = dpa::agent::DiscoverPlanActType<SwitchCorridor, KnnAbstraction, CountingPlanner,
                                                       dpa::agent::DistanceGoalBabbling>;
  auto run = [](bool memoize, int& calls) {
    auto config = small_config();
    config.memoize_replans = memoize;
    config.replan_runs = 20;
    CountingPlanner planner;
    CountingLoop loop(SwitchCorridor{}, KnnAbstraction{}, planner, dpa::agent::DistanceGoalBabbling{}, config, knn1());
    dpa::Rng rng(17);
    auto reports = loop.run(6, rng);
    calls = *planner.calls;
    return reports;
  };
  int with_memo = 0, without = 0;
  const auto a = run(true, with_memo), b = run(false, without);
  REQUIRE(a.size() == b.size());
  double replans = 0;
  for (std::size_t c = 0; c < a.size(); ++c) {
    INFO("cycle " << c + 1);
    CHECK(a[c].replan_runs == b[c].replan_runs);
    CHECK(a[c].replan_successes == b[c].replan_successes);
    CHECK(a[c].mean_replans == b[c].mean_replans);
    CHECK(a[c].check_successes == b[c].check_successes);
    CHECK(a[c].transitions == b[c].transitions);
    replans += a[c].mean_replans * a[c].replan_runs;
  }
  INFO("replans " << replans << ", searches with the memo " << with_memo << ", without " << without);
  REQUIRE(replans > 0);
  CHECK(without - with_memo > 0);
  CHECK(without - with_memo < replans);  // each distinct observed state is still searched once
}

TEST_CASE("Action babbling never plans an exploration plan; the loop is reproducible", "[dpa]") {
  auto make = [] {
    return Loop<dpa::agent::ActionBabbling>(SwitchCorridor{}, KnnAbstraction{}, dpa::planning::DeterminizedAStar{},
                                            dpa::agent::ActionBabbling{}, small_config());
  };
  auto a = make(), b = make();
  dpa::Rng ra(3), rb(3);
  auto x = a.run(3, ra), y = b.run(3, rb);
  for (std::size_t c = 0; c < x.size(); ++c) {
    CHECK(x[c].exploration_plan.empty());
    CHECK(x[c].target_attempts <= 1);
    CHECK(x[c].transitions == y[c].transitions);
    CHECK(x[c].symbols == y[c].symbols);
    CHECK(x[c].task_plan == y[c].task_plan);
    CHECK(x[c].check_successes == y[c].check_successes);
  }
  CHECK_THROWS_WITH(a.run(0, ra), Catch::Contains("cycles = 0"));
}

TEST_CASE("An observer returning false stops the loop", "[dpa]") {
  Loop<dpa::agent::GoalBabbling> loop(SwitchCorridor{}, KnnAbstraction{}, dpa::planning::DeterminizedAStar{},
                                      dpa::agent::GoalBabbling{}, small_config(), knn1());
  dpa::Rng rng(1);
  auto reports = loop.run(5, rng, [](const dpa::agent::CycleReport& r) { return r.cycle < 1; });
  CHECK(reports.size() == 2);
  CHECK(loop.cycles_done() == 2);
}

TEST_CASE("Plans print in the paper's form", "[dpa]") {
  CHECK(dpa::agent::format_plan({}) == "[ ]");
  CHECK(dpa::agent::format_plan({"(go_down,{})", "(go_left,go_up)"}) == "[ 1:(go_down,{}),\n  2:(go_left,go_up) ]");
}

TEST_CASE("The loop's PPDDL action names say which option they run, by id and by name", "[dpa]") {
  Loop<dpa::agent::DistanceGoalBabbling> loop(SwitchCorridor{}, KnnAbstraction{}, dpa::planning::DeterminizedAStar{},
                                              dpa::agent::DistanceGoalBabbling{}, small_config(), knn1());
  dpa::Rng rng(17);
  loop.run(3, rng);
  REQUIRE(loop.model());
  const auto& m = *loop.model();
  REQUIRE(!m.actions().empty());
  for (std::size_t k = 0; k < m.actions().size(); ++k) {
    const std::string name = m.action_name(k);
    const dpa::OptionId option = m.option_of(k);
    INFO(name);
    CHECK(dpa::ppddl::is_name(name));
    CHECK(dpa::planning::option_from_name(name) == option);  // a plan read back from the file maps to options
    const std::string label = dpa::ppddl::to_name(loop.names_of({option}).front());  // "(right,{})" -> "right"
    CHECK(name.rfind(fmt::format("option-{}-{}-partition-", option, label), 0) == 0);
  }
}

}  // namespace test_discover_plan_act
