// The whole pipeline on the synthetic corridor with policies chosen in the test (a k-NN classifier
// that reads every variable), its exact expected domain, and the bad inputs of the issue.
#include <dpa/abstraction/abstraction.hpp>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <set>

#include <catch2/catch.hpp>

#include <dpa/abstraction/describe.hpp>
#include <dpa/learn/dbscan.hpp>
#include <dpa/learn/kde.hpp>
#include <dpa/ppddl/writer.hpp>

#include "corridor.hpp"

// The file's own namespace: the layer's test files compile as one translation unit.
namespace test_pipeline {

using dpa::State;
using dpa::Index;
using KnnAbstraction = dpa::AbstractionType<dpa::test::KnnClassifier, dpa::learn::GaussianKde, dpa::learn::Dbscan>;

namespace {

struct CorridorModel {
  dpa::TransitionData td;
  dpa::InitiationData id;
  KnnAbstraction::Model model;
};

const CorridorModel& corridor_model() {
  static const CorridorModel built = [] {
    CorridorModel c;
    dpa::test::Corridor::generate(c.td, c.id, 200, 20, 11);
    dpa::Rng rng(5);
    dpa::AbstractionConfig config;
    config.option_names = {"right", "toggle"};
    config.domain_name = "Corridor";
    c.model = KnnAbstraction(config).build(c.id, c.td, rng);
    return c;
  }();
  return built;
}

// The symbol of a model on factor f whose samples centre on `value` (the corridor's values are exact).
template <typename Model>
int symbol_at(const Model& m, int factor, double value) {
  for (std::size_t s = 0; s < m.symbol_count(); ++s)
    if (m.symbol(static_cast<int>(s)).factor() == factor && std::abs(m.symbol(static_cast<int>(s)).mean()(0) - value) < 0.01)
      return static_cast<int>(s);
  return -1;
}

}  // namespace

TEST_CASE("pipeline: the corridor gives its exact domain", "[abstraction][pipeline]") {
  const auto& c = corridor_model();
  const auto& m = c.model;
  REQUIRE(m.partitions().size() == 4);
  REQUIRE(m.factors().size() == 2);
  CHECK(m.factors()[0] == dpa::Mask{0});
  CHECK(m.factors()[1] == dpa::Mask{1});
  // x at 0.1 (start), 0.5, 0.9; door closed (start), open.
  REQUIRE(m.symbol_count() == 5);
  const int x0 = symbol_at(m, 0, 0.1), x1 = symbol_at(m, 0, 0.5), x2 = symbol_at(m, 0, 0.9);
  const int closed = symbol_at(m, 1, 0.0), open = symbol_at(m, 1, 1.0);
  REQUIRE(std::set<int>{x0, x1, x2, closed, open}.size() == 5);
  REQUIRE(x0 >= 0);
  REQUIRE(x1 >= 0);
  REQUIRE(x2 >= 0);
  REQUIRE(closed >= 0);
  REQUIRE(open >= 0);
  CHECK(m.start_symbols() == std::vector<int>{x0, closed});

  // The k-NN classifier reads both variables, so "right" from cell 0 is grounded once per door state.
  struct Expected {
    std::string option;
    std::vector<int> pre, add, del;
  };
  const std::vector<Expected> expected{
      {"right", {x0, closed}, {x1}, {x0}},
      {"right", {x0, open}, {x1}, {x0}},
      {"right", {x1, open}, {x2}, {x1}},
      {"toggle", {x0, closed}, {open}, {closed}},
      {"toggle", {x0, open}, {closed}, {open}},
  };
  REQUIRE(m.actions().size() == expected.size());
  std::vector<bool> seen(expected.size(), false);
  for (std::size_t k = 0; k < m.actions().size(); ++k) {
    const auto& a = m.action(k);
    REQUIRE(a.outcomes.size() == 1);  // the k-NN scores 1 on every valid conjunction
    const auto& o = a.outcomes[0];
    CHECK_FALSE(o.failure());
    for (std::size_t e = 0; e < expected.size(); ++e)
      if (m.option_name(a.option) == expected[e].option && a.precondition == expected[e].pre && o.add == expected[e].add &&
          o.del == expected[e].del)
        seen[e] = true;
    CHECK(*o.reward == Approx(a.option == 0 ? -1.0 : -2.0));
  }
  for (std::size_t e = 0; e < expected.size(); ++e) CHECK(seen[e]);

  // The goal (reaching cell 2) is x at 0.9 with the door open.
  REQUIRE(m.goal_symbols().has_value());
  CHECK(*m.goal_symbols() == std::vector<int>{x2, open});

  // Groundings: states hold their symbols.
  CHECK(m.holds(x0, State{{0.1, 0.0}}));
  CHECK_FALSE(m.holds(x0, State{{0.5, 0.0}}));
  CHECK(m.symbols_of(State{{0.9, 1.0}}) == std::vector<int>{x2, open});
  CHECK_THROWS_AS(m.holds(x0, State{{0.1}}), dpa::Error);
  // The batched test agrees with the one-state test, column by column.
  dpa::Points grid(2, 11);
  for (Index c = 0; c < 11; ++c) grid.col(c) = State{{0.1 * static_cast<double>(c), 0.0}};
  const auto in = m.symbol(x0).holds_in(grid);
  REQUIRE(in.size() == 11);
  for (Index c = 0; c < 11; ++c) CHECK(static_cast<bool>(in[static_cast<std::size_t>(c)]) == m.symbol(x0).holds(grid.col(c)));
  CHECK(in[1]);
  CHECK_FALSE(in[5]);

  // The text: names, notfailed, and a problem from the start and goal symbols.
  const auto text = dpa::ppddl::to_text(m.domain());
  CHECK_THAT(text, Catch::Contains("(:action right-partition-0-0"));
  CHECK_THAT(text, Catch::Contains("(:action toggle-partition-1-4"));
  const auto problem = dpa::ppddl::to_text(m.problem());
  CHECK_THAT(problem, Catch::Contains(fmt::format("(and (notfailed) (symbol_{}) (symbol_{}))", x2, open)));
}

TEST_CASE("pipeline: describe_model lists every factor, symbol, partition, action and the goal", "[abstraction][pipeline]") {
  const auto& m = corridor_model().model;
  const std::string text = dpa::abstraction::describe_model(m);
  auto lines_starting = [&](const std::string& prefix) {
    std::size_t count = 0, at = 0;
    while ((at = text.find("\n" + prefix, at)) != std::string::npos) ++count, ++at;
    return count + (text.rfind(prefix, 0) == 0 ? 1 : 0);
  };
  CHECK(text.rfind(fmt::format("factors {}\n", m.factors().size()), 0) == 0);
  CHECK(lines_starting("  factor ") == m.factors().size());
  CHECK(lines_starting("  symbol_") == m.symbol_count());
  CHECK(lines_starting("  partition ") == m.partitions().size());
  CHECK(lines_starting("  right-partition-") + lines_starting("  toggle-partition-") == m.actions().size());
  // Factor 0 is the x variable alone; the start symbols are marked as such.
  CHECK(text.find("  factor 0 variables [0] symbols ") != std::string::npos);
  CHECK(dpa::abstraction::mask_text({0, 3, 4}) == "[0,3,4]");
  CHECK(dpa::abstraction::mask_text({}) == "[]");
  std::size_t starts = 0;
  for (std::size_t at = 0; (at = text.find(" start\n", at)) != std::string::npos; ++at) ++starts;
  CHECK(starts == m.start_symbols().size());
  const auto goal_symbols = m.goal_symbols();  // returned by value: keep it alive for the loop
  REQUIRE(goal_symbols);
  std::string goal = "goal";
  for (int s : *goal_symbols) goal += fmt::format(" symbol_{}", s);
  CHECK(text.find("\n" + goal + " score ") != std::string::npos);
}

TEST_CASE("pipeline: the same seed gives the same text with 1 and 2 threads", "[abstraction][pipeline]") {
  const auto& c = corridor_model();
  dpa::AbstractionConfig config;
  config.option_names = {"right", "toggle"};
  config.domain_name = "Corridor";
  config.threads = 1;
  dpa::Rng r1(5), r2(5);
  auto one = KnnAbstraction(config).build(c.id, c.td, r1);
  config.threads = 2;
  auto two = KnnAbstraction(config).build(c.id, c.td, r2);
  CHECK(dpa::ppddl::to_text(one.domain()) == dpa::ppddl::to_text(two.domain()));
  CHECK(dpa::ppddl::to_text(one.domain()) == dpa::ppddl::to_text(c.model.domain()));
}

namespace {
// The k-NN classifier with the variable-groups hook: it keeps the groups it is handed.
struct GroupedKnn : dpa::test::KnnClassifier {
  std::vector<std::vector<int>> groups;
  bool handed = false;
  void set_variable_groups(std::vector<std::vector<int>> g) { groups = std::move(g), handed = true; }
};
}  // namespace

TEST_CASE("pipeline: with whole_factors each precondition's classifier is handed the build's factors",
          "[abstraction][pipeline]") {
  STATIC_REQUIRE(dpa::ClassifierTakesVariableGroups<GroupedKnn>);
  const auto& c = corridor_model();
  dpa::AbstractionConfig config;
  config.option_names = {"right", "toggle"};
  for (bool whole : {false, true}) {
    config.precondition.whole_factors = whole;
    dpa::Rng rng(5);
    const auto m = dpa::AbstractionType<GroupedKnn, dpa::learn::GaussianKde, dpa::learn::Dbscan>(config).build(c.id, c.td, rng);
    REQUIRE(m.factors().size() == 2);
    Index fitted = 0;
    for (std::size_t p = 0; p < m.partitions().size(); ++p) {
      const auto* k = m.precondition(p).classifier();
      if (!k) continue;
      ++fitted;
      CHECK(k->handed == whole);
      if (whole) CHECK(k->groups == m.factors().factors());
    }
    CHECK(fitted >= 2);
    // The factors are those of the model's effects, whichever way the classifier reads them.
    CHECK(m.factors()[0] == dpa::Mask{0});
    CHECK(m.factors()[1] == dpa::Mask{1});
  }
}

TEST_CASE("pipeline: interchangeable symbols leave the corridor's three cells and its door apart", "[abstraction][pipeline]") {
  // Every cell is a place an option tells from the others, so turning the merge on changes nothing.
  const auto& c = corridor_model();
  dpa::AbstractionConfig config;
  config.option_names = {"right", "toggle"};
  dpa::Rng a(5), b(5);
  const auto off = KnnAbstraction(config).build(c.id, c.td, a);
  config.symbols.interchangeable_tolerance = 0.1;
  const auto on = KnnAbstraction(config).build(c.id, c.td, b);
  CHECK(on.symbol_count() == off.symbol_count());
  CHECK(dpa::ppddl::to_text(on.domain()) == dpa::ppddl::to_text(off.domain()));
}

TEST_CASE("pipeline: bad inputs are errors that say what is wrong", "[abstraction][pipeline]") {
  const auto& c = corridor_model();
  KnnAbstraction abstraction;
  dpa::Rng rng(1);
  SECTION("empty transition data") {
    CHECK_THROWS_WITH(abstraction.build(c.id, dpa::TransitionData(2), rng), Catch::Contains("transition data is empty"));
  }
  SECTION("empty initiation data") {
    CHECK_THROWS_WITH(abstraction.build(dpa::InitiationData(2), c.td, rng), Catch::Contains("initiation data is empty"));
  }
  SECTION("state dimension mismatch") {
    dpa::InitiationData id3(3);
    id3.append(State{{0.1, 0.0, 0.0}}, 0, true);
    CHECK_THROWS_WITH(abstraction.build(id3, c.td, rng), Catch::Contains("dimension 3"));
  }
  SECTION("a symbol coverage outside (0, 1]") {
    dpa::AbstractionConfig config;
    config.symbols.coverage = 1.5;
    CHECK_THROWS_WITH(KnnAbstraction(config), Catch::Contains("coverage 1.5"));
    config.symbols.coverage = std::nan("");
    CHECK_THROWS_WITH(KnnAbstraction(config), Catch::Contains("must be in (0, 1]"));
  }
  SECTION("an interchangeable tolerance that is negative or not finite, or no context") {
    dpa::AbstractionConfig config;
    config.symbols.interchangeable_tolerance = -0.1;
    CHECK_THROWS_WITH(KnnAbstraction(config), Catch::Contains("interchangeable_tolerance -0.1"));
    config.symbols.interchangeable_tolerance = std::nan("");
    CHECK_THROWS_WITH(KnnAbstraction(config), Catch::Contains("must be finite and >= 0"));
    config.symbols.interchangeable_tolerance = 0.1;
    config.symbols.interchangeable_context = 0;
    CHECK_THROWS_WITH(KnnAbstraction(config), Catch::Contains("interchangeable_context 0"));
  }
  SECTION("negative evidence rows") {
    dpa::AbstractionConfig config;
    config.grounding.evidence_rows = -1;
    CHECK_THROWS_WITH(KnnAbstraction(config), Catch::Contains("evidence_rows -1"));
  }
  SECTION("every mask empty") {
    dpa::TransitionData still(2);
    for (int i = 0; i < 10; ++i) still.append(0, State{{0.1, 0.0}}, State{{0.1, 0.0}}, -1);
    CHECK_THROWS_WITH(abstraction.build(c.id, still, rng), Catch::Contains("changed no variable"));
  }
  SECTION("an option with no transitions is skipped: no partition, no action") {
    dpa::InitiationData id = c.id;
    id.append(State{{0.1, 0.0}}, 7, false);
    auto m = abstraction.build(id, c.td, rng);
    for (const auto& p : m.partitions()) CHECK(p.option != 7);
  }
  SECTION("a single-class precondition problem: an option never infeasible has the precondition 'always'") {
    dpa::TransitionData td(1);
    dpa::InitiationData id(1);
    td.begin_episode(0, State{{0.1}});
    for (int i = 0; i < 20; ++i) {
      td.append(0, State{{0.1}}, State{{0.5}}, -1, 0);
      id.append(State{{0.1}}, 0, true);
    }
    auto m = abstraction.build(id, td, rng);
    REQUIRE(m.partitions().size() == 1);
    CHECK(m.precondition(0).is_always());
    REQUIRE(m.actions().size() == 1);
    CHECK(m.action(0).precondition.empty());
    CHECK_FALSE(m.goal_symbols().has_value());  // no goal-flagged row: a typed "no goal"
    CHECK_THROWS_WITH(m.problem(), Catch::Contains("no goal"));
  }
}

#ifdef _OPENMP
namespace {
// The k-NN classifier, recording the widest OpenMP team its fit could have opened.
struct TeamRecordingKnn : dpa::test::KnnClassifier {
  static inline std::atomic<int> widest{0};
  void fit(const dpa::Points& points, const dpa::Labels& labels, dpa::Rng& rng) {
    const int now = dpa::ThreadLimit::current();
    int seen = widest.load();
    while (now > seen && !widest.compare_exchange_weak(seen, now)) {
    }
    KnnClassifier::fit(points, labels, rng);
  }
};
}  // namespace

TEST_CASE("pipeline: config.threads bounds the learners' own loops too", "[abstraction][pipeline][threads]") {
  const dpa::ThreadLimit wide(4);  // the default team a learner would open without the bound
  dpa::TransitionData td;
  dpa::InitiationData id;
  dpa::test::Corridor::generate(td, id, 200, 20, 11);
  dpa::AbstractionConfig config;
  for (int threads : {1, 2}) {
    TeamRecordingKnn::widest = 0;
    config.threads = threads;
    dpa::Rng rng(5);
    dpa::AbstractionType<TeamRecordingKnn, dpa::learn::GaussianKde, dpa::learn::Dbscan>(config).build(id, td, rng);
    CHECK(TeamRecordingKnn::widest.load() == threads);
  }
  CHECK(dpa::ThreadLimit::current() == 4);  // restored after the build
}
#endif

}  // namespace test_pipeline
