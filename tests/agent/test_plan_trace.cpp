// trace_plan on a corridor of five cells with a switch in cell 0 that opens a door between cells 2
// and 3, through a hand-written model whose symbols and preconditions are known, so every trace
// below is worked out by hand.
#include <dpa/agent/plan_trace.hpp>

#include <catch2/catch.hpp>

#include "agent/switch_corridor.hpp"

// The file's own namespace: the layer's test files compile as one translation unit.
namespace test_plan_trace {

namespace {

using dpa::test::SwitchCorridor;

enum Symbol { switch_on, at_goal, at_start };

// Options 0, 1, 2: (left,{}), (right,{}), (press,{}). Actions 0: right from anywhere; 1: press at
// the start; 2: right with the switch on.
struct CorridorModel {
  struct Action {
    dpa::OptionId option;
    std::vector<int> precondition;
  };
  std::vector<Action> actions{{1, {}}, {2, {at_start}}, {1, {switch_on}}};
  dpa::OptionId option_of(std::size_t a) const { return actions.at(a).option; }
  const Action& action(std::size_t a) const { return actions.at(a); }
  bool holds(int id, const dpa::State& s) const {
    if (id == switch_on) return s(1) == 1.0;
    if (id == at_goal) return s(0) == 1.0;
    return s(0) == 0.0;
  }
  std::string symbol_name(int id) const { return "symbol_" + std::to_string(id); }
};

dpa::options::OptionSet corridor_options() {
  dpa::options::OptionSet set;
  for (int p = 0; p < 3; ++p) set.add({p, std::nullopt});
  return set;
}

dpa::agent::PlanTrace trace(const std::vector<std::size_t>& actions, const std::vector<int>& goal) {
  SwitchCorridor env;
  dpa::Rng rng(3);
  env.reset(rng);
  return dpa::agent::trace_plan(env, corridor_options(), CorridorModel{}, actions, goal, rng, 100);
}

}  // namespace

TEST_CASE("A plan that works in the world traces as reaching the goal, nothing parted", "[plan_trace]") {
  const auto t = trace({1, 2}, {at_goal});
  CHECK(t.goal_reached);
  CHECK(t.failure() == dpa::agent::PlanFailure::none);
  CHECK(t.first_divergence() == -1);
  REQUIRE(t.steps.size() == 2);
  CHECK(t.steps[0].option == 2);
  CHECK(t.steps[1].state(1) == 1.0);  // the switch is on when the walk starts
  CHECK(t.unmet_goal.empty());
  CHECK(t.final_state(0) == 1.0);
}

TEST_CASE("Each way a plan fails in the world is told apart", "[plan_trace]") {
  using dpa::agent::PlanFailure;
  SECTION("an option that cannot start: the walk stops at the closed door, the second walk is skipped") {
    const auto t = trace({0, 2}, {at_goal});
    CHECK(t.failure() == PlanFailure::not_initiable);
    REQUIRE(t.steps.size() == 2);
    CHECK(t.steps[0].started);
    CHECK(t.steps[0].unmet.empty());
    CHECK_FALSE(t.steps[1].started);
    CHECK(t.steps[1].unmet == std::vector<int>{switch_on});
    CHECK(t.steps[1].state(0) == 0.5);
    CHECK(t.first_divergence() == 1);
    CHECK(t.first_skipped() == 1);
    CHECK(t.unmet_goal == std::vector<int>{at_goal});
  }
  SECTION("an option that starts although its precondition does not hold, and ends short of the goal") {
    const auto t = trace({2}, {at_goal});
    CHECK(t.failure() == PlanFailure::goal_symbols_unmet);
    REQUIRE(t.steps.size() == 1);
    CHECK(t.steps[0].started);
    CHECK(t.steps[0].unmet == std::vector<int>{switch_on});
    CHECK(t.first_divergence() == 0);
    CHECK(t.first_skipped() == -1);
  }
  SECTION("goal symbols that hold without the goal") {
    const auto t = trace({1}, {switch_on});
    CHECK(t.failure() == PlanFailure::goal_not_implied);
    CHECK(t.unmet_goal.empty());
    CHECK(t.first_divergence() == -1);
  }
}

TEST_CASE("Tracing draws what an untraced execution draws: the same runs, the same Rng afterwards", "[plan_trace]") {
  const auto options = corridor_options();
  // Two walks right with the switch off: a slip past the closed door (from cell 1 to 3) decides
  // whether the goal is reached, so the runs differ by seed.
  int reached = 0;
  for (std::uint64_t seed = 1; seed <= 20; ++seed) {
    SwitchCorridor plain{.slippery = true}, traced{.slippery = true};
    dpa::Rng r1(seed), r2(seed);
    plain.reset(r1);
    traced.reset(r2);
    const auto result = dpa::options::execute_plan(plain, options, {1, 1}, r1, 100);
    const auto t = dpa::agent::trace_plan(traced, options, CorridorModel{}, {0, 0}, {at_goal}, r2, 100);
    CHECK(result.goal_reached == t.goal_reached);
    CHECK(plain.x == traced.x);
    CHECK(r1() == r2());
    reached += t.goal_reached;
  }
  CHECK(reached > 0);
  CHECK(reached < 20);
}

TEST_CASE("A trace prints one line per option and how the run ended", "[plan_trace]") {
  const auto t = trace({0, 2}, {at_goal});
  const std::vector<std::string> names{"(left,{})", "(right,{})", "(press,{})"};
  const auto text = dpa::agent::format_trace(t, CorridorModel{}, names);
  CHECK_THAT(text, Catch::Contains("1 (right,{})"));
  CHECK_THAT(text, Catch::Contains("from [0.500 0.000] skipped (could not start); precondition not holding: symbol_0"));
  CHECK_THAT(text, Catch::Contains("end at [0.500 0.000]: an option could not start; goal symbols not holding: symbol_1"));
}

}  // namespace test_plan_trace
