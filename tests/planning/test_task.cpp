#include <dpa/planning/task.hpp>

#include <catch2/catch.hpp>

#include "planning_fixtures.hpp"

// The file's own namespace: the layer's test files compile as one translation unit.
namespace test_task {

namespace pl = dpa::planning;
using Catch::Contains;

namespace {
const char* const door = R"((define (domain Door)
  (:predicates (notfailed) (closed) (open))
  (:action option-3-partition-1-0 :parameters ()
    :precondition (and (notfailed) (closed) (not (open)))
    :effect (probabilistic 0.75 (and (open) (not (closed)) (decrease (reward) 2)) 0.125 (not (notfailed))))
  (:action shut_option-partition-0-1 :parameters () :precondition (open) :effect (and (closed) (not (open)))))
)";
const char* const door_problem = "(define (problem p) (:domain Door) (:init (notfailed) (closed)) (:goal (and (open) (not (closed)))))";
}  // namespace

TEST_CASE("compile: facts as bits, masks, probabilities, rewards and the no-op remainder", "[planning][task]") {
  auto m = dpa::test::model_from_text(door, door_problem);
  pl::Task task = pl::compile(m.domain, m.problem);
  REQUIRE(task.fact_count() == 3);
  CHECK(task.words() == 1);
  const int notfailed = task.fact("notfailed"), closed = task.fact("closed"), open = task.fact("open");
  CHECK(pl::Task::test(task.init.data(), notfailed));
  CHECK(pl::Task::test(task.init.data(), closed));
  CHECK_FALSE(pl::Task::test(task.init.data(), open));
  CHECK_FALSE(task.is_goal(task.init.data()));
  REQUIRE(task.action_count() == 2);
  const auto& push = task.actions[0];
  CHECK(push.option == 3);
  CHECK(push.partition == 1);
  CHECK(push.noop_probability == Approx(0.125));
  CHECK(push.outcomes[0].reward == Approx(-2));
  CHECK(task.applicable(task.init.data(), 0));
  CHECK_FALSE(task.applicable(task.init.data(), 1));
  pl::StateBits s(task.words());
  task.apply(task.init.data(), 0, 0, s.data());
  CHECK(task.true_facts(s) == std::vector<std::string>{"notfailed", "open"});
  CHECK(task.is_goal(s.data()));
  CHECK_FALSE(task.applicable(s.data(), 0));  // the negative precondition (not (open))
  task.apply(task.init.data(), 0, 1, s.data());
  CHECK(task.true_facts(s) == std::vector<std::string>{"closed"});
}

TEST_CASE("Option ids come from the DPA name form, from option names, or from the caller", "[planning][task]") {
  CHECK(pl::option_from_name("option-10-partition-3-715") == 10);
  CHECK(pl::option_from_name("option-0-partition-0-0") == 0);
  CHECK_FALSE(pl::option_from_name("go_left_option-partition-0-12"));
  CHECK_FALSE(pl::option_from_name("option-x-partition-1-2"));
  CHECK_FALSE(pl::option_from_name("option-12x"));
  auto m = dpa::test::model_from_text(door, door_problem);
  CHECK_FALSE(pl::compile(m.domain, m.problem).actions[1].option);
  pl::CompileOptions named;
  named.option_names = {"open_option", "shut_option"};
  CHECK(pl::compile(m.domain, m.problem, named).actions[1].option == 1);
  pl::CompileOptions mapped;
  mapped.option_of_action = {{"option-3-partition-1-0", 7}};
  CHECK(pl::compile(m.domain, m.problem, mapped).actions[0].option == 7);
}

TEST_CASE("The reference domain compiles with every action linked to one of its nine options", "[planning][task]") {
  auto m = dpa::test::reference_model();
  if (!m) return;
  pl::CompileOptions options;
  options.option_names = dpa::test::treasure_option_names();
  pl::Task task = pl::compile(m->domain, m->problem, options);
  CHECK(task.fact_count() == 31);
  CHECK(task.action_count() == 372);
  std::vector<int> per_option(9, 0);
  for (const auto& a : task.actions) {
    REQUIRE(a.option);
    ++per_option[static_cast<std::size_t>(*a.option)];
  }
  CHECK(per_option == std::vector<int>{135, 109, 25, 28, 23, 19, 7, 10, 16});  // as published
}

TEST_CASE("compile refuses a problem that does not fit its domain", "[planning][task]") {
  auto m = dpa::test::model_from_text(door, door_problem);
  auto p = m.problem;
  p.domain = "Window";
  CHECK_THROWS_WITH(pl::compile(m.domain, p), Contains("problem 'p'") && Contains("'Window'"));
  p = m.problem;
  p.goal.push_back({"ajar", true});
  CHECK_THROWS_WITH(pl::compile(m.domain, p), Contains(":goal") && Contains("'ajar'"));
  auto d = m.domain;
  d.actions[1].outcomes[0].add.push_back("ajar");
  CHECK_THROWS_WITH(pl::compile(d, m.problem), Contains("action 'shut_option-partition-0-1'") && Contains("'ajar'"));
  d = m.domain;
  d.actions[0].outcomes[0].probability = 0.95;
  CHECK_THROWS_WITH(pl::compile(d, m.problem), Contains("sum to"));
}

}  // namespace test_task
