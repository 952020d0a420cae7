#include <dpa/planning/simulate.hpp>

#include <variant>

#include <fmt/format.h>

#include <catch2/catch.hpp>

#include "planning_fixtures.hpp"

// The file's own namespace: the layer's test files compile as one translation unit.
namespace test_simulate {

namespace pl = dpa::planning;

TEST_CASE("Monte Carlo success of the optimal reference plan matches its exact probability", "[planning][simulate]") {
  auto m = dpa::test::reference_model();
  if (!m) return;
  pl::Task task = pl::compile(m->domain, m->problem);
  auto plan = pl::DeterminizedAStar::optimal().solve(task, {});
  REQUIRE(plan);
  double exact = dpa::test::exact_success(*m, plan->actions);
  CHECK(pl::success_probability(task, *plan) == Approx(exact).margin(1e-12));
  CHECK(exact >= plan->probability - 1e-12);  // the planned trajectory is one way to succeed
  dpa::Rng rng(42);
  auto mc = pl::simulate(task, *plan, 20000, rng);
  CHECK(mc.trials == 20000);
  CHECK(std::abs(mc.success_rate - exact) <= 4 * std::sqrt(exact * (1 - exact) / 20000) + 1e-3);
  CHECK(mc.mean_reward < 0);  // every reference action costs reward

  SECTION("FF-Replan is not worse than the open-loop plan") {
    auto planner = pl::DeterminizedAStar::fast();
    dpa::Rng replan_rng(7);
    auto r = pl::replan_execute(planner, task, {200, 200, 100, {100'000, 1.0}}, replan_rng);
    CHECK(r.trials == 200);
    CHECK(r.success_rate >= exact - 4 * std::sqrt(exact * (1 - exact) / 200) - 0.02);
    CHECK(r.mean_steps >= static_cast<double>(plan->size()));
  }
}

TEST_CASE("Open-loop and replanning execution on a retry domain", "[planning][simulate]") {
  // (try) succeeds half the time and otherwise does nothing; (break) is the failure absorbing state.
  auto m = dpa::test::model_from_text(R"((define (domain Retry)
    (:predicates (notfailed) (done))
    (:action try :parameters () :precondition (notfailed) :effect (probabilistic 0.5 (done) 0.1 (not (notfailed))))))",
                                      "(define (problem p) (:domain Retry) (:init (notfailed)) (:goal (done)))");
  pl::Task task = pl::compile(m.domain, m.problem);
  auto planner = pl::DeterminizedAStar::optimal();
  auto plan = planner.solve(task, {});
  REQUIRE(plan);
  REQUIRE(plan->size() == 1);
  CHECK(pl::success_probability(task, *plan) == Approx(0.5));
  dpa::Rng rng(1);
  auto open_loop = pl::simulate(task, *plan, 4000, rng);
  CHECK(open_loop.success_rate == Approx(0.5).margin(0.04));
  // Replanning retries after "nothing happens" (prob 0.4) and stops only at success or failure:
  // P(success) = 0.5 / (0.5 + 0.1) = 5/6.
  auto replan = pl::replan_execute(planner, task, {4000, 200, 200, {1000, 1.0}}, rng);
  CHECK(replan.success_rate == Approx(5.0 / 6).margin(0.03));
  CHECK(replan.mean_replans > 0);
  CHECK(replan.no_plan > 0);  // after the failure outcome no plan exists

  // A plan of two tries, computed exactly: 0.5 + 0.4 * 0.5.
  pl::Plan twice = *plan;
  twice.actions.push_back(twice.actions[0]);
  twice.outcomes.push_back(twice.outcomes[0]);
  CHECK(pl::success_probability(task, twice) == Approx(0.7));
  CHECK(dpa::test::exact_success(m, twice.actions) == Approx(0.7));
}

TEST_CASE("Simulation refuses a plan that does not belong to the task", "[planning][simulate]") {
  auto m = dpa::test::model_from_text("(define (domain D) (:predicates (a)) (:action x :parameters () :effect (a)))",
                                      "(define (problem p) (:domain D) (:init) (:goal (a)))");
  pl::Task task = pl::compile(m.domain, m.problem);
  pl::Plan bad;
  bad.actions = {3};
  bad.outcomes = {0};
  dpa::Rng rng(0);
  CHECK_THROWS_WITH(pl::simulate(task, bad, 1, rng), Catch::Contains("step 0 names action 3"));
}

TEST_CASE("The exact success probability stops at its bound on the states it carries", "[planning][simulate]") {
  // Each action flips eight independent coins: 2^8 states after the first step, 2^16 after the second.
  std::string flips_a, flips_b, preds;
  for (int k = 0; k < 8; ++k) {
    flips_a += fmt::format(" (probabilistic 0.5 (a{}))", k);
    flips_b += fmt::format(" (probabilistic 0.5 (b{}))", k);
    preds += fmt::format(" (a{0}) (b{0})", k);
  }
  auto m = dpa::test::model_from_text(
      fmt::format("(define (domain Flips) (:predicates (one) (two){})"
                  " (:action first :parameters () :effect (and (one){}))"
                  " (:action second :parameters () :precondition (one) :effect (and (two){})))",
                  preds, flips_a, flips_b),
      "(define (problem p) (:domain Flips) (:init) (:goal (two)))");
  pl::Task task = pl::compile(m.domain, m.problem);
  auto plan = pl::DeterminizedAStar::optimal().solve(task, {});
  REQUIRE(plan);
  REQUIRE(plan->size() == 2);
  const auto within = pl::try_success_probability(task, *plan, 70'000);
  REQUIRE(std::holds_alternative<double>(within));
  CHECK(std::get<double>(within) == Approx(1.0));
  const auto beyond = pl::try_success_probability(task, *plan, 1'000);
  REQUIRE(std::holds_alternative<pl::BeliefOverflow>(beyond));
  CHECK(std::get<pl::BeliefOverflow>(beyond).step == 1);  // 256 states fit after the first step, 65,536 do not
  CHECK_THROWS_WITH(pl::success_probability(task, *plan, 1'000), Catch::Contains("more than 1000"));
  // The options' figure carries the same states here (every action is its own option) and stops alike.
  const std::vector<std::size_t> own{0, 1};
  const auto options_beyond = pl::try_option_success_probability(task, *plan, own, 1'000);
  REQUIRE(std::holds_alternative<pl::BeliefOverflow>(options_beyond));
  CHECK(std::get<pl::BeliefOverflow>(options_beyond).step == 1);
  CHECK(std::get<double>(pl::try_option_success_probability(task, *plan, own, 70'000)) == Approx(1.0));
}

TEST_CASE("The options' probability follows branches the plan's actions do not, and skips options that cannot start",
          "[planning][simulate]") {
  // Option 0: pull (the lever ends low 0.6, high 0.4). Option 1: pass, one action per lever position
  // (low: always through; high: half the time). Option 2: wait, which only the high lever allows.
  auto m = dpa::test::model_from_text(R"((define (domain Lever)
    (:predicates (start) (low) (high) (through))
    (:action pull :parameters () :precondition (start)
      :effect (and (not (start)) (probabilistic 0.6 (low) 0.4 (high))))
    (:action pass-low :parameters () :precondition (low) :effect (through))
    (:action pass-high :parameters () :precondition (high) :effect (probabilistic 0.5 (through)))
    (:action wait :parameters () :precondition (high) :effect (high))))",
                                      "(define (problem p) (:domain Lever) (:init (start)) (:goal (through)))");
  pl::Task task = pl::compile(m.domain, m.problem);
  auto id = [&](const std::string& name) {
    for (std::size_t a = 0; a < task.action_count(); ++a)
      if (task.actions[a].name == name) return a;
    FAIL("no action " << name);
    return std::size_t{0};
  };
  std::vector<std::size_t> option_of(task.action_count());
  option_of[id("pull")] = 0, option_of[id("pass-low")] = option_of[id("pass-high")] = 1, option_of[id("wait")] = 2;
  pl::Plan plan;
  plan.actions = {id("pull"), id("pass-low")};
  plan.outcomes = {0, 0};
  // The actions: only the low branch. The options: the high branch passes half the time as well.
  CHECK(pl::success_probability(task, plan) == Approx(0.6));
  CHECK(pl::option_success_probability(task, plan, option_of) == Approx(0.6 + 0.4 * 0.5));
  // With wait in between: the actions fail in both branches (wait cannot run low, pass-low cannot run
  // high); the options skip wait where the lever is low, as the world skips an option that cannot start.
  plan.actions = {id("pull"), id("wait"), id("pass-low")};
  plan.outcomes = {0, 0, 0};
  CHECK(pl::success_probability(task, plan) == Approx(0.0));
  CHECK(pl::option_success_probability(task, plan, option_of) == Approx(0.6 + 0.4 * 0.5));
  // Every action its own option: nothing carries a branch the plan's actions do not, only the skip.
  const std::vector<std::size_t> apart{0, 1, 2, 3};
  CHECK(pl::option_success_probability(task, plan, apart) == Approx(0.6));
  CHECK_THROWS_WITH(pl::option_success_probability(task, plan, std::vector<std::size_t>{0, 1}),
                    Catch::Contains("option_of names the options of 2 actions, the task has 4"));
}

}  // namespace test_simulate
