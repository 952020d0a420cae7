#include <dpa/ppddl/parser.hpp>

#include <string>

#include <catch2/catch.hpp>

// The file's own namespace: the layer's test files compile as one translation unit.
namespace test_parser {

namespace pp = dpa::ppddl;
using Catch::Contains;

namespace {

// A small valid domain; the malformed cases below each change one thing in it.
const char* const good_domain = R"(; a comment
(define (domain Door)
  (:requirements :strips :probabilistic-effects :rewards)
  (:predicates (notfailed) (closed) (open) (through))
  (:action push
    :parameters ()
    :precondition (and (notfailed) (closed))
    :effect (probabilistic 0.6 (and (open) (not (closed)) (decrease (reward) 1.5))
                           1/5 (not (notfailed))))
  (:action walk
    :parameters ()
    :precondition (and (notfailed) (open) (not (through)))
    :effect (and (through) (increase (reward) 10))))
)";

std::string replaced(std::string text, const std::string& from, const std::string& to) {
  auto at = text.find(from);
  REQUIRE(at != std::string::npos);
  text.replace(at, from.size(), to);
  return text;
}

// Where `needle` starts in `text`, as "line:column" (1-based), for messages that must point at it.
std::string position_of(const std::string& text, const std::string& needle) {
  auto at = text.find(needle);
  REQUIRE(at != std::string::npos);
  std::size_t line = 1, column = 1;
  for (std::size_t i = 0; i < at; ++i) {
    if (text[i] == '\n') {
      ++line;
      column = 1;
    } else {
      ++column;
    }
  }
  return std::to_string(line) + ":" + std::to_string(column);
}

void refuses_domain(const std::string& text, const std::string& at, const std::string& construct) {
  INFO(text);
  CHECK_THROWS_AS(pp::parse_domain(text, "bad.ppddl"), dpa::Error);
  CHECK_THROWS_WITH(pp::parse_domain(text, "bad.ppddl"),
                    Contains("bad.ppddl:" + position_of(text, at) + ":") && Contains(construct));
}

}  // namespace

TEST_CASE("The parser reads the subset: probabilistic effects, fractions, rewards, negation, comments", "[ppddl][parser]") {
  pp::Domain d = pp::parse_domain(good_domain, "door.ppddl");
  CHECK(d.name == "Door");
  CHECK(d.predicates == std::vector<std::string>{"notfailed", "closed", "open", "through"});
  REQUIRE(d.actions.size() == 2);
  const auto& push = d.actions[0];
  CHECK(push.precondition == std::vector<pp::Literal>{{"notfailed", true}, {"closed", true}});
  REQUIRE(push.outcomes.size() == 2);  // the remaining 0.2 stays implicit: nothing happens
  CHECK(push.outcomes[0].probability == Approx(0.6));
  CHECK(push.outcomes[0].add == std::vector<std::string>{"open"});
  CHECK(push.outcomes[0].del == std::vector<std::string>{"closed"});
  CHECK(*push.outcomes[0].reward == Approx(-1.5));
  CHECK(push.outcomes[1].probability == Approx(0.2));
  CHECK(push.outcomes[1].del == std::vector<std::string>{"notfailed"});
  CHECK_FALSE(push.outcomes[1].reward);
  const auto& walk = d.actions[1];
  CHECK(walk.precondition[2] == pp::Literal{"through", false});
  REQUIRE(walk.outcomes.size() == 1);
  CHECK(walk.outcomes[0].probability == 1.0);
  CHECK(*walk.outcomes[0].reward == Approx(10));
}

TEST_CASE("The parser accepts any case and whitespace and keeps the declared spelling", "[ppddl][parser]") {
  std::string text = "(DEFINE(DOMAIN d)(:PREDICATES(Ready)(done))(:ACTION Go :PARAMETERS() :PRECONDITION(READY)"
                     "\n\r\t:EFFECT(AND(Done)(NOT(ready)))))";
  pp::Domain d = pp::parse_domain(text, "caps");
  REQUIRE(d.actions.size() == 1);
  CHECK(d.actions[0].precondition == std::vector<pp::Literal>{{"Ready", true}});
  CHECK(d.actions[0].outcomes[0].add == std::vector<std::string>{"done"});
  CHECK(d.actions[0].outcomes[0].del == std::vector<std::string>{"Ready"});
  pp::Problem p = pp::parse_problem("(define (problem q) (:domain D) (:init (READY)) (:goal (and (DONE))))", "q", &d);
  CHECK(p.init == std::vector<std::string>{"Ready"});
  CHECK(p.goal == std::vector<pp::Literal>{{"done", true}});
}

TEST_CASE("Nested probabilistic effects expand to their product distribution", "[ppddl][parser]") {
  std::string text = R"((define (domain n) (:predicates (a) (b) (c))
    (:action x :parameters () :precondition ()
      :effect (probabilistic 0.5 (and (a) (probabilistic 0.5 (b) 0.25 (c))) 0.5 (c)))))";
  pp::Domain d = pp::parse_domain(text, "nested");
  const auto& o = d.actions[0].outcomes;
  REQUIRE(o.size() == 4);
  double total = 0;
  for (const auto& x : o) total += x.probability;
  CHECK(total == Approx(1.0));
  CHECK(o[0].probability == Approx(0.25));  // a, b
  CHECK(o[0].add == std::vector<std::string>{"a", "b"});
  CHECK(o[1].probability == Approx(0.125));  // a, c
  CHECK(o[2].probability == Approx(0.125));  // a alone: the inner remainder
  CHECK(o[2].add == std::vector<std::string>{"a"});
  CHECK(o[3].add == std::vector<std::string>{"c"});
  // An 'and' of two independent choices: 2 x 2 outcomes.
  std::string both = R"((define (domain n) (:predicates (a) (b))
    (:action x :parameters () :effect (and (probabilistic 0.5 (a)) (probabilistic 0.1 (b))))))";
  CHECK(pp::parse_domain(both, "and").actions[0].outcomes.size() == 4);
}

TEST_CASE("Constructs outside the subset are refused with the construct, line and column", "[ppddl][parser]") {
  const std::string g = good_domain;
  SECTION("typed parameters") {
    refuses_domain(replaced(g, ":parameters ()", ":parameters (?d - door)"), "(?d - door)", "parameters");
  }
  SECTION("a :types section") {
    refuses_domain(replaced(g, "(:predicates", "(:types door)\n  (:predicates"), "(:types", ":types");
  }
  SECTION("the typing requirement") { refuses_domain(replaced(g, ":rewards", ":typing"), ":typing", ":typing"); }
  SECTION("universal quantifier in a precondition") {
    refuses_domain(replaced(g, "(and (notfailed) (closed))", "(forall (?x) (closed))"), "(forall", "forall");
  }
  SECTION("existential quantifier") {
    refuses_domain(replaced(g, "(and (notfailed) (closed))", "(and (notfailed) (exists (?x) (closed)))"), "(exists",
                   "exists");
  }
  SECTION("disjunction") {
    refuses_domain(replaced(g, "(and (notfailed) (closed))", "(or (notfailed) (closed))"), "(or", "'or'");
  }
  SECTION("conditional effects") {
    refuses_domain(replaced(g, "(and (through) (increase (reward) 10))", "(when (open) (through))"), "(when", "when");
  }
  SECTION("predicates with arguments") {
    refuses_domain(replaced(g, "(:predicates (notfailed)", "(:predicates (notfailed ?x)"), "?x", "parameters");
  }
  SECTION("an atom with arguments in a precondition") {
    refuses_domain(replaced(g, "(and (notfailed) (closed))", "(and (notfailed) (closed d1))"), "d1", "arguments");
  }
  SECTION("a fluent other than reward") {
    refuses_domain(replaced(g, "(increase (reward) 10)", "(increase (total-cost) 10)"), "(total-cost)", "(reward)");
  }
  SECTION("a numeric expression as the reward amount") {
    refuses_domain(replaced(g, "(increase (reward) 10)", "(increase (reward) (* 2 5))"), "(* 2 5)", "number");
  }
  SECTION("an unknown action field") {
    refuses_domain(replaced(g, ":parameters ()\n    :precondition (and (notfailed) (open)", ":vars ()\n    :precondition (and (notfailed) (open)"), ":vars", ":vars");
  }
  SECTION("a durative action") {
    refuses_domain(replaced(g, "(:action walk", "(:durative-action walk"), "(:durative-action", ":durative-action");
  }
}

TEST_CASE("Broken structure is refused with its position", "[ppddl][parser]") {
  const std::string g = good_domain;
  SECTION("a truncated file") {
    std::string cut = g.substr(0, g.find("(:action walk"));
    CHECK_THROWS_WITH(pp::parse_domain(cut, "cut.ppddl"), Contains("cut.ppddl:") && Contains("end of input") &&
                                                             Contains("line 2, column 1 is not closed"));
  }
  SECTION("an extra closing parenthesis") {
    std::string extra = g + ")";
    auto line_col = std::to_string(std::count(extra.begin(), extra.end(), '\n') + 1) + ":1";
    CHECK_THROWS_WITH(pp::parse_domain(extra, "x"), Contains("x:" + line_col + ":") && Contains("unbalanced ')'"));
  }
  SECTION("an unbalanced parenthesis inside an action") {
    std::string text = replaced(g, "(not (through)))", "(not (through))");
    CHECK_THROWS_WITH(pp::parse_domain(text, "x"), Contains("not closed"));
  }
  SECTION("text after the domain") {
    refuses_domain(g + "(define (domain Two))", "(define (domain Two))", "after the end of the domain");
  }
  SECTION("an empty input") {
    CHECK_THROWS_WITH(pp::parse_domain("  ; nothing\n", "empty"), Contains("empty:2:1:") && Contains("empty"));
  }
  SECTION("no define") { refuses_domain("(domain x)", "(domain x)", "define"); }
  SECTION("a problem where a domain belongs") {
    CHECK_THROWS_WITH(pp::parse_domain("(define (problem p) (:domain D))", "p"), Contains("p:1:9:") && Contains("domain"));
  }
  SECTION("nesting beyond the limit") {
    std::string deep = "(define (domain d) (:predicates (a)) (:action x :effect " + std::string(300, '(') +
                       std::string(300, ')') + "))";
    CHECK_THROWS_WITH(pp::parse_domain(deep, "deep"), Contains("nesting deeper"));
  }
}

TEST_CASE("Semantic checks: declared predicates, unique names, probability sums", "[ppddl][parser]") {
  const std::string g = good_domain;
  SECTION("an unknown predicate in a precondition") {
    refuses_domain(replaced(g, "(and (notfailed) (closed))", "(and (notfailed) (shut))"), "shut", "unknown predicate 'shut'");
  }
  SECTION("an unknown predicate in an effect") {
    refuses_domain(replaced(g, "(and (through) (increase", "(and (beyond) (increase"), "beyond", "unknown predicate 'beyond'");
  }
  SECTION("a duplicate action") {
    refuses_domain(replaced(g, "(:action walk", "(:action PUSH"), "PUSH", "action 'PUSH' is defined twice");
  }
  SECTION("a duplicate predicate") {
    refuses_domain(replaced(g, "(through))", "(through) (open))"), "(open))", "predicate 'open' is declared twice");
  }
  SECTION("probabilities summing to more than 1") {
    refuses_domain(replaced(g, "1/5", "0.401"), "0.401", "sum to 1.001 > 1");
  }
  SECTION("a probability above 1") { refuses_domain(replaced(g, "0.6 (and", "1.5 (and"), "1.5", "outside [0, 1]"); }
  SECTION("a negative probability") { refuses_domain(replaced(g, "0.6 (and", "-0.1 (and"), "-0.1", "outside [0, 1]"); }
  SECTION("a fraction that divides by zero") { refuses_domain(replaced(g, "1/5", "1/0"), "1/0", "divides by zero"); }
  SECTION("not a probability") { refuses_domain(replaced(g, "1/5", "half"), "half", "not a probability"); }
  SECTION("a dangling probability") {
    refuses_domain(replaced(g, "1/5 (not (notfailed))", "0.2"), "(probabilistic", "pairs");
  }
  SECTION("a field given twice") {
    refuses_domain(replaced(g, ":parameters ()\n    :precondition (and (notfailed) (closed))",
                            ":parameters ()\n    :parameters ()\n    :precondition (and (notfailed) (closed))"),
                   ":parameters ()\n    :precondition (and (notfailed) (closed))", "appears twice");
  }
}

TEST_CASE("Problems: sections, unknown predicates, domain mismatch", "[ppddl][parser]") {
  pp::Domain d = pp::parse_domain(good_domain, "door.ppddl");
  const std::string p = "(define (problem open-it)\n (:domain Door)\n (:init (notfailed) (closed))\n (:goal (and (notfailed) (through))))";
  pp::Problem ok = pp::parse_problem(p, "p.ppddl", &d);
  CHECK(ok.name == "open-it");
  CHECK(ok.domain == "Door");
  CHECK(ok.init == std::vector<std::string>{"notfailed", "closed"});
  CHECK(ok.goal.size() == 2);
  auto refuses = [&](const std::string& text, const std::string& at, const std::string& construct) {
    INFO(text);
    CHECK_THROWS_WITH(pp::parse_problem(text, "p.ppddl", &d),
                      Contains("p.ppddl:" + position_of(text, at) + ":") && Contains(construct));
  };
  refuses(replaced(p, "(closed))", "(ajar))"), "ajar", "unknown predicate 'ajar'");
  refuses(replaced(p, "(:domain Door)", "(:domain Window)"), "Window", "domain 'Window'");
  refuses(replaced(p, "(:init", "(:objects d1 d2)\n (:init"), "(:objects", "objects");
  refuses(replaced(p, "(closed))", "(closed) (closed))"), "(closed))", "listed twice");
  refuses(replaced(p, "(:init (notfailed)", "(:init (= (reward) 0) (notfailed)"), "(= (reward)", "'='");
  refuses(replaced(p, "(and (notfailed) (through))", "(exists (?x) (through))"), "(exists", "exists");
  CHECK_THROWS_WITH(pp::parse_problem("(define (problem q) (:domain Door))", "q.ppddl"),
                    Contains("q.ppddl:1:1:") && Contains(":goal"));
  CHECK(pp::parse_problem(replaced(p, "(:goal", "(:metric maximize (reward))\n (:goal"), "m", &d) == ok);
  // Without a domain, names are taken as written.
  CHECK(pp::parse_problem(replaced(p, "(closed))", "(ajar))"), "free").init.back() == "ajar");
}

TEST_CASE("File readers name the file that cannot be read", "[ppddl][parser]") {
  CHECK_THROWS_WITH(pp::read_domain("/nonexistent/dir/domain.ppddl"), Contains("/nonexistent/dir/domain.ppddl") &&
                                                                         Contains("cannot open"));
}

}  // namespace test_parser
