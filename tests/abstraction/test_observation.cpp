// The data as the model observes them (abstraction/observation.hpp) and grounding from them
// (GroundingConfig::evidence_rows), on the corridor of corridor.hpp with a classifier that knows
// nothing (0.5 everywhere): the classifier alone then grounds every conjunction with a failure of
// one half, the observed data give the corridor's five deterministic actions.
#include <dpa/abstraction/observation.hpp>

#include <catch2/catch.hpp>

#include <cmath>
#include <set>

#include <dpa/abstraction/abstraction.hpp>
#include <dpa/learn/dbscan.hpp>
#include <dpa/learn/kde.hpp>

#include "corridor.hpp"

// The file's own namespace: the layer's test files compile as one translation unit.
namespace test_observation {

using dpa::State;

namespace {

// P(y = 1 | x) = 0.5 wherever x is: a precondition that says nothing.
struct Unsure {
  dpa::Index dim = 0;
  void fit(const dpa::Points& X, const dpa::Labels&, dpa::Rng&) { dim = X.rows(); }
  double probability(const State&) const { return 0.5; }
  Eigen::VectorXd probabilities(const dpa::Points& X) const { return Eigen::VectorXd::Constant(X.cols(), 0.5); }
};
using UnsureAbstraction = dpa::AbstractionType<Unsure, dpa::learn::GaussianKde, dpa::learn::Dbscan>;

struct Built {
  dpa::TransitionData td;
  dpa::InitiationData id;
};

const Built& corridor() {
  static const Built b = [] {
    Built c;
    dpa::test::Corridor::generate(c.td, c.id, 200, 20, 11);
    return c;
  }();
  return b;
}

UnsureAbstraction::Model build(dpa::Index evidence_rows, bool require_support = false) {
  dpa::AbstractionConfig config;
  config.grounding.evidence_rows = evidence_rows;
  config.grounding.require_support = require_support;
  config.option_names = {"right", "toggle"};
  dpa::Rng rng(5);
  return UnsureAbstraction(config).build(corridor().id, corridor().td, rng);
}

template <typename Model>
int symbol_at(const Model& m, int factor, double value) {
  for (std::size_t s = 0; s < m.symbol_count(); ++s)
    if (m.symbol(static_cast<int>(s)).factor() == factor && std::abs(m.symbol(static_cast<int>(s)).mean()(0) - value) < 0.01)
      return static_cast<int>(s);
  return -1;
}

}  // namespace

TEST_CASE("observation: each state's symbol per factor, -1 where none holds, as symbols_of says", "[abstraction][observation]") {
  const auto m = build(0);
  const int x0 = symbol_at(m, 0, 0.1), x1 = symbol_at(m, 0, 0.5), open = symbol_at(m, 1, 1.0);
  REQUIRE(x0 >= 0);
  REQUIRE(x1 >= 0);
  REQUIRE(open >= 0);
  dpa::Points states(2, 3);
  states << 0.1, 0.5, 0.3, 1.0, 1.0, 1.0;
  const auto seen = dpa::abstraction::observe_states(m.vocabulary(), m.factors().size(), states);
  REQUIRE(seen.size() == 3);
  CHECK(seen[0] == std::vector<int>{x0, open});
  CHECK(seen[1] == std::vector<int>{x1, open});
  CHECK(seen[2] == std::vector<int>{-1, open});  // x = 0.3 lies between the cells: no symbol there
  for (dpa::Index c = 0; c < 2; ++c) CHECK(m.symbols_of(states.col(c)) == seen[static_cast<std::size_t>(c)]);
}

TEST_CASE("observation: the classifier alone grounds every conjunction, with a failure of one half", "[abstraction][observation]") {
  const auto m = build(0);
  // Four partitions (right from cell 0, right from cell 1, toggle closed -> open, open -> closed), each
  // grounded on all 3 x 2 conjunctions of the two factors' symbols.
  CHECK(m.actions().size() == 24);
  for (const auto& a : m.actions()) {
    REQUIRE(a.outcomes.size() == 2);
    CHECK(a.outcomes[0].failure());
    CHECK(a.outcomes[0].probability == Approx(0.5));
  }
}

TEST_CASE("observation: grounded from the data, the corridor's actions are its five deterministic moves", "[abstraction][observation]") {
  // With support required (as the programs do), the classifier proposes only the symbols of each
  // partition's own start states; the data then say how each conjunction went.
  const auto m = build(2, true);
  const int x0 = symbol_at(m, 0, 0.1), x1 = symbol_at(m, 0, 0.5), x2 = symbol_at(m, 0, 0.9);
  const int closed = symbol_at(m, 1, 0.0), open = symbol_at(m, 1, 1.0);
  REQUIRE(std::set<int>{x0, x1, x2, closed, open}.size() == 5);
  struct Move {
    std::string option;
    std::vector<int> pre, add;
  };
  const std::vector<Move> world{{"right", {x0, closed}, {x1}},
                                {"right", {x0, open}, {x1}},
                                {"right", {x1, open}, {x2}},
                                {"toggle", {x0, closed}, {open}},
                                {"toggle", {x0, open}, {closed}}};
  REQUIRE(m.actions().size() == world.size());
  std::vector<bool> seen(world.size(), false);
  for (const auto& a : m.actions()) {
    INFO(m.option_name(a.option) << " from " << a.precondition[0] << "," << a.precondition[1]);
    CHECK(a.score == Approx(1.0));  // every one of them always worked where it was tried
    REQUIRE(a.outcomes.size() == 1);
    CHECK_FALSE(a.outcomes[0].failure());
    CHECK(a.outcomes[0].probability == Approx(1.0));
    for (std::size_t k = 0; k < world.size(); ++k)
      if (m.option_name(a.option) == world[k].option && a.precondition == world[k].pre && a.outcomes[0].add == world[k].add)
        seen[k] = true;
  }
  for (std::size_t k = 0; k < world.size(); ++k) CHECK(seen[k]);
}

TEST_CASE("observation: a partition's counts by observed symbolic state", "[abstraction][observation]") {
  const auto m = build(0);
  const auto& c = corridor();
  const dpa::abstraction::ObservedData observed(m.vocabulary(), m.factors().size(), c.td, c.id);
  // Every recorded step is one of the corridor's five visited symbolic states.
  CHECK(observed.states().size() == 5);
  const auto e = observed.evidence(m.partitions()[0]);
  dpa::Index rows = 0, feasible = 0, executed = 0;
  for (const auto& moves : e.moves)
    for (const auto& mv : moves) rows += mv.count;
  for (const auto& sc : e.feasible) feasible += sc.count;
  for (const auto& sc : e.executed) executed += sc.count;
  CHECK(rows == m.partitions()[0].size());
  const auto right = c.td.rows_of(0);
  CHECK(executed == static_cast<dpa::Index>(right.size()));
  dpa::Index feasible_rows = 0;
  for (dpa::Index r : c.id.rows_of(0)) feasible_rows += c.id.feasible(r);
  CHECK(feasible == feasible_rows);
}

namespace {

// Two floors (y = 0 and 1) of two cells (x = 0.1 and 0.5): "left" runs from x = 0.5 on floor 0 only
// (a wall on floor 1), "right" from x = 0.1 on both, "climb" swaps the floor anywhere. A precondition
// classifier that reads only x (and knows nothing) cannot say where left works; the data can.
struct XOnly {
  dpa::Index dim = 0;
  void fit(const dpa::Points& X, const dpa::Labels&, dpa::Rng&) { dim = X.rows(); }
  double probability(const State&) const { return 0.5; }
  Eigen::VectorXd probabilities(const dpa::Points& X) const { return Eigen::VectorXd::Constant(X.cols(), 0.5); }
  std::vector<int> features() const { return {0}; }
};
using XOnlyAbstraction = dpa::AbstractionType<XOnly, dpa::learn::GaussianKde, dpa::learn::Dbscan>;

void two_floors(dpa::TransitionData& td, dpa::InitiationData& id, int episodes, int steps, std::uint64_t seed) {
  dpa::Rng rng(seed);
  td = dpa::TransitionData(2);
  id = dpa::InitiationData(2);
  for (int e = 0; e < episodes; ++e) {
    double x = 0.1, y = 0;
    td.begin_episode(e, State{{x, y}});
    for (int t = 0; t < steps; ++t) {
      const bool can[3] = {x == 0.5 && y == 0, x == 0.1, true};
      std::vector<int> ok;
      for (int o = 0; o < 3; ++o) {
        id.append(State{{x, y}}, o, can[o]);
        if (can[o]) ok.push_back(o);
      }
      const int o = ok[dpa::uniform_index(rng, ok.size())];
      const State s{{x, y}};
      if (o == 0) x = 0.1;
      if (o == 1) x = 0.5;
      if (o == 2) y = 1 - y;
      td.append(o, s, State{{x, y}}, -1, e);
    }
  }
}

}  // namespace

TEST_CASE("observation: a conjunction that works only sometimes is split on the factor that says when", "[abstraction][observation]") {
  dpa::TransitionData td;
  dpa::InitiationData id;
  two_floors(td, id, 40, 20, 3);
  dpa::AbstractionConfig config;
  config.option_names = {"left", "right", "climb"};
  config.grounding.evidence_rows = 2;
  dpa::Rng rng(1);
  const auto m = XOnlyAbstraction(config).build(id, td, rng);
  REQUIRE(m.factors().size() == 2);
  const int x_left = symbol_at(m, 0, 0.5), y_ground = symbol_at(m, 1, 0.0);
  REQUIRE(x_left >= 0);
  REQUIRE(y_ground >= 0);
  // The classifier reads x alone, so "left at x = 0.5" held on both floors; the data split it on the
  // floor: on the ground floor left always works, on the upper floor never (no action).
  std::vector<const dpa::abstraction::GroundedAction*> left;
  for (const auto& a : m.actions())
    if (m.option_name(a.option) == "left") left.push_back(&a);
  REQUIRE(left.size() == 1);
  CHECK(left[0]->precondition == std::vector<int>{x_left, y_ground});
  CHECK(left[0]->score == Approx(1.0));
  REQUIRE(left[0]->outcomes.size() == 1);
  CHECK_FALSE(left[0]->outcomes[0].failure());
  // Without the data, the classifier's half-certain action holds on both floors.
  config.grounding.evidence_rows = 0;
  dpa::Rng again(1);
  const auto coarse = XOnlyAbstraction(config).build(id, td, again);
  int coarse_left = 0;
  for (const auto& a : coarse.actions())
    if (coarse.option_name(a.option) == "left") {
      ++coarse_left;
      CHECK(a.precondition.size() == 1);
      CHECK(a.outcomes[0].failure());
    }
  CHECK(coarse_left >= 1);
}

}  // namespace test_observation
