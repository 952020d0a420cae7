#include <dpa/planning/search.hpp>

#include <algorithm>
#include <chrono>
#include <cmath>

#include <catch2/catch.hpp>

#include "planning_fixtures.hpp"

// The file's own namespace: the layer's test files compile as one translation unit.
namespace test_search {

namespace pl = dpa::planning;

namespace {

pl::Task compiled(const dpa::test::Model& m) { return pl::compile(m.domain, m.problem); }

// 2^bits reachable states, and a goal that needs (b0) and (not (b0)) at once: impossible, but the
// delete relaxation (which drops negative preconditions) cannot tell, so only search can.
dpa::test::Model counter_without_exit(int bits) {
  std::string d = "(define (domain Counter) (:predicates (done)";
  for (int i = 0; i < bits; ++i) d += " (b" + std::to_string(i) + ")";
  d += ")";
  for (int i = 0; i < bits; ++i) {
    auto b = "b" + std::to_string(i);
    d += " (:action set-" + b + " :parameters () :precondition (not (" + b + ")) :effect (" + b + "))";
    d += " (:action clear-" + b + " :parameters () :precondition (" + b + ") :effect (not (" + b + ")))";
  }
  d += " (:action finish :parameters () :precondition (and (b0) (not (b0))) :effect (done)))";
  return dpa::test::model_from_text(d, "(define (problem p) (:domain Counter) (:init) (:goal (done)))");
}

}  // namespace

TEST_CASE("On the reference model the A* plan is optimal, checked by breadth-first search", "[planning][search]") {
  auto m = dpa::test::reference_model();
  if (!m) return;
  pl::CompileOptions options;
  options.option_names = dpa::test::treasure_option_names();
  pl::Task task = pl::compile(m->domain, m->problem, options);
  auto bfs = dpa::test::shortest_plan_length(*m);
  REQUIRE(bfs);

  auto optimal = pl::DeterminizedAStar::optimal();
  auto plan = optimal.solve(task, {});
  REQUIRE(plan);
  CHECK(plan->size() == *bfs);
  CHECK(plan->cost == Approx(static_cast<double>(*bfs)));
  CHECK(dpa::test::valid_in_determinization(*m, plan->actions, plan->outcomes));
  CHECK(plan->names.size() == plan->size());
  for (auto o : plan->options) CHECK(o.has_value());
  CHECK(plan->probability > 0);
  CHECK(plan->probability <= 1);

  SECTION("the plan makes sense in the Treasure Game") {
    // It leaves the top ladder first; the key goes in the bag (symbol_28) before the bolt opens
    // (symbol_1, "bolt locked", is deleted): skills-to-symbols.md section 8.2 names both symbols.
    CHECK(plan->options.front() == 3);  // down_ladder_option
    auto first_step = [&](const std::string& fact, bool added) {
      int f = task.fact(fact);
      for (std::size_t k = 0; k < plan->size(); ++k) {
        const auto& o = task.actions[plan->actions[k]].outcomes[plan->outcomes[k]];
        const auto& list = added ? o.add : o.del;
        if (std::find(list.begin(), list.end(), f) != list.end()) return k;
      }
      return plan->size();
    };
    CHECK(first_step("symbol_28", true) < first_step("symbol_1", false));
    CHECK(first_step("symbol_1", false) < plan->size());
  }
  SECTION("the satisficing plans are valid and no shorter than the optimum") {
    for (auto planner : {pl::DeterminizedAStar::fast(), pl::DeterminizedAStar::weighted(3.0, pl::Heuristic::h_add),
                         pl::DeterminizedAStar::weighted(2.0, pl::Heuristic::h_ff)}) {
      auto fast = planner.solve(task, {});
      REQUIRE(fast);
      CHECK(dpa::test::valid_in_determinization(*m, fast->actions, fast->outcomes));
      CHECK(fast->size() >= plan->size());
    }
  }
  SECTION("the most likely plan is at least as likely as the shortest one, and Dijkstra agrees") {
    auto likely = pl::DeterminizedAStar::optimal(pl::CostModel::neg_log_probability).solve(task, {});
    REQUIRE(likely);
    CHECK(dpa::test::valid_in_determinization(*m, likely->actions, likely->outcomes));
    CHECK(likely->probability >= plan->probability * (1 - 1e-12));
    CHECK(likely->cost == Approx(-std::log(likely->probability)));
    pl::DeterminizedAStar dijkstra({pl::Algorithm::astar, pl::Heuristic::blind, pl::CostModel::neg_log_probability, 1.0});
    auto check = dijkstra.solve(task, {});
    REQUIRE(check);
    CHECK(check->cost == Approx(likely->cost).margin(1e-9));
  }
}

TEST_CASE("A plan may need a probabilistic action, and its probability is the product of its outcomes", "[planning][search]") {
  auto m = dpa::test::model_from_text(R"((define (domain Coin)
    (:predicates (notfailed) (heads) (ready))
    (:action prepare :parameters () :precondition (notfailed) :effect (ready))
    (:action flip :parameters () :precondition (and (notfailed) (ready))
      :effect (probabilistic 0.3 (heads) 0.7 (not (notfailed)))))
  )",
                                      "(define (problem p) (:domain Coin) (:init (notfailed)) (:goal (and (notfailed) (heads))))");
  for (auto planner : {pl::DeterminizedAStar::optimal(), pl::DeterminizedAStar::fast(),
                       pl::DeterminizedAStar::optimal(pl::CostModel::neg_log_probability)}) {
    auto plan = planner.solve(compiled(m), {});
    REQUIRE(plan);
    CHECK(plan->names == std::vector<std::string>{"prepare", "flip"});
    CHECK(plan->outcomes == std::vector<std::size_t>{0, 0});
    CHECK(plan->probability == Approx(0.3));
  }
}

TEST_CASE("The most-likely cost model trades length for probability", "[planning][search]") {
  auto m = dpa::test::model_from_text(R"((define (domain Two)
    (:predicates (notfailed) (a) (goal))
    (:action gamble :parameters () :precondition (notfailed) :effect (probabilistic 0.2 (goal) 0.8 (not (notfailed))))
    (:action step :parameters () :precondition (notfailed) :effect (a))
    (:action finish :parameters () :precondition (a) :effect (probabilistic 0.9 (goal) 0.1 (not (notfailed)))))
  )",
                                      "(define (problem p) (:domain Two) (:init (notfailed)) (:goal (goal)))");
  auto shortest = pl::DeterminizedAStar::optimal().solve(compiled(m), {});
  REQUIRE(shortest);
  CHECK(shortest->names == std::vector<std::string>{"gamble"});
  auto likely = pl::DeterminizedAStar::optimal(pl::CostModel::neg_log_probability).solve(compiled(m), {});
  REQUIRE(likely);
  CHECK(likely->names == std::vector<std::string>{"step", "finish"});
  CHECK(likely->probability == Approx(0.9));
}

TEST_CASE("Dead ends are avoided, and a task that only has dead ends has no plan", "[planning][search]") {
  const std::string domain = R"((define (domain Cliff)
    (:predicates (notfailed) (top) (middle) (bottom) (goal))
    (:action jump :parameters () :precondition (and (notfailed) (top)) :effect (and (bottom) (not (top)) (not (notfailed))))
    (:action climb-down :parameters () :precondition (and (notfailed) (top)) :effect (and (middle) (not (top))))
    (:action walk :parameters () :precondition (and (notfailed) (middle)) :effect (and (bottom) (not (middle))))
    (:action dig :parameters () :precondition (and (notfailed) (bottom)) :effect (goal))))";
  auto m = dpa::test::model_from_text(domain, "(define (problem p) (:domain Cliff) (:init (notfailed) (top)) (:goal (goal)))");
  for (auto planner : {pl::DeterminizedAStar::optimal(), pl::DeterminizedAStar::fast()}) {
    auto plan = planner.solve(compiled(m), {});
    REQUIRE(plan);
    CHECK(plan->names == std::vector<std::string>{"climb-down", "walk", "dig"});
  }
  // From the state after the jump nothing is applicable: the planner proves there is no plan.
  pl::Task task = compiled(m);
  pl::StateBits fallen(task.words());
  task.apply(task.init.data(), 0, 0, fallen.data());
  auto planner = pl::DeterminizedAStar::optimal();
  CHECK_FALSE(planner.solve_from(task, fallen, {}));
  CHECK(planner.last_stats().exhausted_space);
  CHECK_FALSE(planner.last_stats().budget_exhausted);
}

TEST_CASE("An unsolvable task returns no plan within the budget", "[planning][search]") {
  SECTION("the expansion budget stops the search") {
    pl::Task task = compiled(counter_without_exit(16));
    auto planner = pl::DeterminizedAStar::fast();
    CHECK_FALSE(planner.solve(task, {500, 10.0}));
    CHECK(planner.last_stats().budget_exhausted);
    CHECK_FALSE(planner.last_stats().out_of_time);  // the count bound: any machine stops here
    CHECK(planner.last_stats().expanded == 500);
  }
  SECTION("the time budget stops the search") {
    pl::Task task = compiled(counter_without_exit(40));
    auto planner = pl::DeterminizedAStar::optimal();
    auto started = std::chrono::steady_clock::now();
    CHECK_FALSE(planner.solve(task, {std::size_t(-1), 0.05}));
    double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - started).count();
    CHECK(planner.last_stats().budget_exhausted);
    CHECK(planner.last_stats().out_of_time);
    CHECK(seconds < 1.0);
  }
  SECTION("with enough budget the whole space is searched and the answer is a proof") {
    pl::Task task = compiled(counter_without_exit(8));
    auto planner = pl::DeterminizedAStar::optimal();
    CHECK_FALSE(planner.solve(task, {}));
    CHECK(planner.last_stats().exhausted_space);
    CHECK_FALSE(planner.last_stats().budget_exhausted);
    CHECK_FALSE(planner.last_stats().out_of_time);
    CHECK(planner.last_stats().expanded == 256);
  }
  SECTION("a goal the relaxation cannot reach is refused without search") {
    auto m = dpa::test::model_from_text("(define (domain U) (:predicates (a) (b)) (:action x :parameters () :effect (a)))",
                                        "(define (problem p) (:domain U) (:init) (:goal (b)))");
    auto planner = pl::DeterminizedAStar::fast();
    CHECK_FALSE(planner.solve(compiled(m), {}));
    CHECK(planner.last_stats().expanded == 0);
    CHECK(planner.last_stats().exhausted_space);
  }
}

TEST_CASE("A goal that already holds gives the empty plan", "[planning][search]") {
  auto m = dpa::test::model_from_text(
      "(define (domain G) (:predicates (notfailed) (home)) (:action leave :parameters () :effect (not (home))))",
      "(define (problem p) (:domain G) (:init (notfailed) (home)) (:goal (and (notfailed) (home))))");
  for (auto planner : {pl::DeterminizedAStar::optimal(), pl::DeterminizedAStar::fast()}) {
    auto plan = planner.solve(compiled(m), {0, 0.0});  // even with no budget at all
    REQUIRE(plan);
    CHECK(plan->empty());
    CHECK(plan->cost == 0);
    CHECK(plan->probability == 1);
  }
}

TEST_CASE("Estimates are remembered for later searches of the same task, and only of it", "[planning][search]") {
  // s -> x -> y; a second task of the same actions asks for z, which nothing adds.
  const std::string domain =
      "(define (domain M) (:predicates (s) (x) (y) (z))"
      " (:action to-x :parameters () :precondition (s) :effect (and (x) (not (s))))"
      " (:action to-y :parameters () :precondition (x) :effect (and (y) (not (x)))))";
  auto to_y = compiled(dpa::test::model_from_text(domain, "(define (problem p) (:domain M) (:init (s)) (:goal (y)))"));
  auto to_z = compiled(dpa::test::model_from_text(domain, "(define (problem p) (:domain M) (:init (s)) (:goal (z)))"));
  auto planner = pl::DeterminizedAStar::optimal();
  REQUIRE_FALSE(planner.solve(to_z, {}));  // every estimate infinite: a dead end at the start
  CHECK(planner.remembered_estimates() == 1);
  const auto plan = planner.solve(to_y, {});  // the dead-end estimate of (s) was for the other goal
  REQUIRE(plan);
  CHECK(plan->size() == 2);
  const auto remembered = planner.remembered_estimates();
  CHECK(remembered == 3);
  pl::StateBits at_x(to_y.words(), 0);
  pl::Task::set(at_x.data(), to_y.fact("x"), true);
  const auto rest = planner.solve_from(to_y, at_x, {});  // the same task from elsewhere: nothing new
  REQUIRE(rest);
  CHECK(rest->size() == 1);
  CHECK(planner.remembered_estimates() == remembered);
  CHECK(rest->stats.evaluated == 2);  // counted as evaluated all the same
}

TEST_CASE("Planner configuration is checked", "[planning][search]") {
  CHECK_THROWS_AS(pl::DeterminizedAStar::weighted(0.5), dpa::Error);
  STATIC_REQUIRE(dpa::Planner<pl::DeterminizedAStar, pl::Task, pl::SearchBudget>);
}

}  // namespace test_search
