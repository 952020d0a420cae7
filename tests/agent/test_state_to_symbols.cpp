// State to symbols on the abstraction tests' corridor (exact cell values, so the right answer is
// known): a target's symbols hold in the target, an init translation over all factors gives the
// start symbols, and the bounds and errors behave.
#include <dpa/agent/state_to_symbols.hpp>

#include <catch2/catch.hpp>

#include <dpa/learn/dbscan.hpp>
#include <dpa/learn/kde.hpp>

#include "abstraction/corridor.hpp"

// The file's own namespace: the layer's test files compile as one translation unit.
namespace test_state_to_symbols {

using dpa::State;
using KnnAbstraction = dpa::AbstractionType<dpa::test::KnnClassifier, dpa::learn::GaussianKde, dpa::learn::Dbscan>;
using Translator = dpa::agent::StateToSymbolsType<dpa::test::KnnClassifier>;

namespace {

struct World {
  dpa::TransitionData td;
  dpa::InitiationData id;
  KnnAbstraction::Model model;
};

const World& world() {
  static const World built = [] {
    World w;
    dpa::test::Corridor::generate(w.td, w.id, 200, 20, 11);
    dpa::Rng rng(5);
    w.model = KnnAbstraction().build(w.id, w.td, rng);
    return w;
  }();
  return built;
}

// The nearest neighbour decides: exact corridor states score 1 or 0.
dpa::test::KnnClassifier knn1() {
  dpa::test::KnnClassifier k;
  k.k = 1;
  return k;
}

}  // namespace

TEST_CASE("Visited states are the transitions' start and end states without duplicates", "[state_to_symbols]") {
  const auto v = dpa::agent::detail::visited_states(world().td);
  // the corridor has five distinct states: (0.1|0.5|0.9, closed|open) minus (0.9, closed)
  CHECK(v.cols() == 5);
  CHECK(v.rows() == 2);
}

TEST_CASE("A target's symbols hold in the target and nowhere else that was visited", "[state_to_symbols]") {
  const auto& w = world();
  Translator translate({}, knn1());
  const auto visited = dpa::agent::detail::visited_states(w.td);
  for (const State& target : {State{{0.5, 1.0}}, State{{0.9, 1.0}}, State{{0.5, 0.0}}}) {
    dpa::Rng rng(3);
    auto t = translate.translate(target, w.model, visited, rng);
    REQUIRE(t);
    CHECK(t->score > 0.9);
    CHECK(t->epsilon > 0.1);  // one distinct state per ball: epsilon grew towards max_epsilon
    CHECK(t->positives >= 1);
    REQUIRE(t->symbols.size() == 2);  // k-NN reads both variables: one symbol per factor
    for (int s : t->symbols) CHECK(w.model.holds(s, target));
    // the conjunction holds in no other visited state
    for (dpa::Index c = 0; c < visited.cols(); ++c) {
      if (visited.col(c) == target) continue;
      bool all = true;
      for (int s : t->symbols) all = all && w.model.holds(s, visited.col(c));
      CHECK_FALSE(all);
    }
  }
}

TEST_CASE("Under the support rule a translation describes the target itself, not its ball's neighbours",
          "[state_to_symbols]") {
  const auto& w = world();
  // A ball allowed to grow past the corridor's cell spacing (0.4) holds the neighbouring cells too,
  // and their symbols score as well as the target's own: the first in enumeration order wins.
  Translator ball({.max_epsilon = 0.6}, knn1());
  Translator described({.max_epsilon = 0.6, .search = {.require_support = true}}, knn1());
  const auto visited = dpa::agent::detail::visited_states(w.td);
  int wrong_without = 0;
  for (const State& target : {State{{0.5, 1.0}}, State{{0.9, 1.0}}, State{{0.5, 0.0}}, State{{0.1, 1.0}}}) {
    dpa::Rng a(3), b(3);
    const auto loose = ball.translate(target, w.model, visited, a);
    const auto held = described.translate(target, w.model, visited, b);
    REQUIRE(loose);
    REQUIRE(held);
    CHECK(loose->epsilon > 0.4);
    for (int s : loose->symbols) wrong_without += !w.model.holds(s, target);
    for (int s : held->symbols) CHECK(w.model.holds(s, target));
  }
  CHECK(wrong_without > 0);  // the premise: without the rule some translation missed its target
}

TEST_CASE("The reset state translated over all factors gives the start symbols", "[state_to_symbols]") {
  const auto& w = world();
  Translator translate({}, knn1());
  dpa::Rng rng(9);
  auto t = translate.translate(State{{0.1, 0.0}}, w.model, w.td, rng, dpa::agent::SymbolScope::all_factors);
  REQUIRE(t);
  CHECK(t->factors.size() == w.model.factors().size());
  CHECK(t->symbols == w.model.start_symbols());
  for (int s : t->symbols) CHECK(w.model.holds(s, State{{0.1, 0.0}}));
}

TEST_CASE("Translation is reproducible, refuses bad input and says when nothing fits", "[state_to_symbols]") {
  const auto& w = world();
  Translator translate({}, knn1());
  dpa::Rng a(1), b(1);
  CHECK(translate.translate(State{{0.5, 1.0}}, w.model, w.td, a)->symbols ==
        translate.translate(State{{0.5, 1.0}}, w.model, w.td, b)->symbols);
  CHECK_THROWS_WITH(translate.translate(State{{0.5}}, w.model, w.td, a), Catch::Contains("dimension 1"));
  CHECK_THROWS_WITH(translate.translate(State{{0.5, NAN}}, w.model, w.td, a), Catch::Contains("NaN"));
  CHECK_THROWS_WITH(Translator({.epsilon = 0}), Catch::Contains("epsilon"));
  // a ball that holds every visited state leaves nothing to learn against
  Translator everything({.epsilon = 5, .max_epsilon = 5}, knn1());
  CHECK_FALSE(everything.translate(State{{0.5, 1.0}}, w.model, w.td, a));
  // an unreachable score threshold gives "no target"
  Translator strict({.min_score = 1.5}, knn1());
  CHECK_FALSE(strict.translate(State{{0.5, 1.0}}, w.model, w.td, a));
}

TEST_CASE("A factor with no symbol that fits the target is left out of the goal, unless asked not to",
          "[state_to_symbols]") {
  const auto& w = world();
  // A model that never saw the door change (only "right" rows): its door factor has the start
  // symbol "closed" alone, so no door symbol fits a target behind the open door.
  dpa::TransitionData rights(2);
  rights.begin_episode(0, State{{0.1, 0.0}});
  for (dpa::Index r = 0; r < w.td.size(); ++r)
    if (w.td.option(r) == 0) rights.append(0, w.td.state(r), w.td.next_state(r), w.td.reward(r), w.td.episode(r));
  dpa::Rng build(5);
  const auto model = KnnAbstraction().build(w.id, rights, build);
  REQUIRE(model.factors().size() == 2);
  const int door = model.factors().factor_of(1);
  const auto visited = dpa::agent::detail::visited_states(w.td);  // all visited states, door open too
  const State target{{0.9, 1.0}};
  Translator lenient({}, knn1());
  dpa::Rng rng(4);
  auto t = lenient.translate(target, model, visited, rng);
  REQUIRE(t);
  CHECK(t->dropped_factors == std::vector<int>{door});
  REQUIRE(t->symbols.size() == 1);
  CHECK(model.symbol(t->symbols[0]).factor() == model.factors().factor_of(0));
  CHECK(model.holds(t->symbols[0], target));
  Translator strict({.drop_unmatched_factors = false}, knn1());
  CHECK_FALSE(strict.translate(target, model, visited, rng));
}

TEST_CASE("A goal is narrowed by the goal state's symbols until no state known not to be a goal satisfies it",
          "[state_to_symbols]") {
  const auto& w = world();
  const auto& m = w.model;
  const State goal{{0.9, 1.0}};
  const int x = m.factors().factor_of(0), door = m.factors().factor_of(1);
  const auto described = m.symbols_of(goal);
  REQUIRE(described.size() == 2);
  auto on = [&](int factor) {
    for (int id : described)
      if (m.symbol(id).factor() == factor) return id;
    FAIL("no symbol of factor " << factor << " describes the goal");
    return -1;
  };
  const int open = on(door), at_end = on(x);
  // "door open" alone also holds at x = 0.1 and 0.5 behind the open door: the x of the goal joins.
  dpa::Points others(2, 4);
  others << 0.1, 0.5, 0.1, 0.5, 0.0, 0.0, 1.0, 1.0;
  const auto narrowed = dpa::agent::exclude_non_goals({open}, goal, m, others);
  REQUIRE(narrowed.size() == 2);
  CHECK(narrowed[static_cast<std::size_t>(x < door ? 0 : 1)] == at_end);  // factor order
  for (int s : narrowed) CHECK(m.holds(s, goal));
  // Nothing to rule out (the other states already violate the goal): unchanged.
  dpa::Points closed(2, 2);
  closed << 0.1, 0.5, 0.0, 0.0;
  CHECK(dpa::agent::exclude_non_goals({open}, goal, m, closed) == std::vector<int>{open});
  // A non-goal state that looks exactly like the goal cannot be ruled out: nothing is added for it.
  dpa::Points same(2, 1);
  same << 0.9, 1.0;
  CHECK(dpa::agent::exclude_non_goals({open}, goal, m, same) == std::vector<int>{open});
  CHECK_THROWS_WITH(dpa::agent::exclude_non_goals({open}, State{{0.9}}, m, others), Catch::Contains("dimension 1"));
}

TEST_CASE("narrow_goal narrows from the first goal state in which the goal holds; non_goal_end_states", "[state_to_symbols]") {
  const auto& m = world().model;
  const int x = m.factors().factor_of(0), door = m.factors().factor_of(1);
  const State goal_state{{0.9, 1.0}};
  int open = -1, at_end = -1;
  for (int id : m.symbols_of(goal_state)) (m.symbol(id).factor() == door ? open : at_end) = id;
  REQUIRE(open >= 0);
  REQUIRE(at_end >= 0);
  // Row 0: a goal-flagged end state with the door closed, where "door open" does not hold (skipped);
  // row 1: the goal state; rows 2-3: non-goal end states behind the open door, which the goal admits.
  dpa::TransitionData t(2);
  const State start{{0.1, 0.0}};
  t.append(0, start, State{{0.5, 0.0}}, -1, 0, false, true);
  t.append(0, start, goal_state, -1, 0, false, true);
  t.append(0, start, State{{0.1, 1.0}}, -1);
  t.append(0, start, State{{0.5, 1.0}}, -1);
  const auto others = dpa::agent::non_goal_end_states(t);
  REQUIRE(others.cols() == 2);
  CHECK(others.col(0) == State{{0.1, 1.0}});
  CHECK(others.col(1) == State{{0.5, 1.0}});
  CHECK(dpa::agent::non_goal_end_states(t, 1).cols() == 1);
  CHECK_THROWS_WITH(dpa::agent::non_goal_end_states(t, 0), Catch::Contains("cap 0"));

  const auto narrowed = dpa::agent::narrow_goal({open}, t, m);
  REQUIRE(narrowed.size() == 2);
  CHECK(narrowed[static_cast<std::size_t>(x < door ? 0 : 1)] == at_end);  // the goal state's x joins
  // No goal-flagged end state satisfies the goal: nothing to narrow from.
  dpa::TransitionData none(2);
  none.append(0, start, State{{0.5, 0.0}}, -1, 0, false, true);
  none.append(0, start, State{{0.1, 1.0}}, -1);
  CHECK(dpa::agent::narrow_goal({open}, none, m) == std::vector<int>{open});
}

namespace {

// The corridor model as the translator sees it, with its grounded actions hidden: only the start
// symbols are then producible.
struct WithoutActions {
  const KnnAbstraction::Model* model;
  const auto& factors() const { return model->factors(); }
  const auto& vocabulary() const { return model->vocabulary(); }
  std::size_t symbol_count() const { return model->symbol_count(); }
  const std::vector<int>& start_symbols() const { return model->start_symbols(); }
  const std::vector<dpa::abstraction::GroundedAction>& actions() const { return none; }
  std::vector<dpa::abstraction::GroundedAction> none;
};

// A model reduced to what producible_symbols reads: six symbols, symbol 0 true at the start.
struct ActionsOnly {
  std::vector<dpa::abstraction::GroundedAction> list;
  std::size_t symbol_count() const { return 6; }
  std::vector<int> start_symbols() const { return {0}; }
  const std::vector<dpa::abstraction::GroundedAction>& actions() const { return list; }
};

dpa::abstraction::GroundedAction action(std::vector<int> precondition, std::vector<int> add, int outcome = 0) {
  dpa::abstraction::GroundedAction a;
  a.precondition = std::move(precondition);
  dpa::abstraction::GroundedOutcome o;
  o.outcome = outcome;
  o.probability = 1;
  o.add = std::move(add);
  a.outcomes.push_back(o);
  return a;
}

}  // namespace

TEST_CASE("With producible_only, targets translate only into symbols the model can make true", "[state_to_symbols]") {
  const auto& w = world();
  // producible: the start symbols and every symbol an action's outcome adds
  const auto flags = dpa::agent::producible_symbols(w.model);
  REQUIRE(flags.size() == w.model.symbol_count());
  for (int s : w.model.start_symbols()) CHECK(flags[static_cast<std::size_t>(s)]);
  int produced = 0;
  for (std::size_t id = 0; id < flags.size(); ++id) {
    bool added = false;
    for (const auto& a : w.model.actions())
      for (const auto& o : a.outcomes) added = added || std::count(o.add.begin(), o.add.end(), int(id)) > 0;
    const bool start = std::count(w.model.start_symbols().begin(), w.model.start_symbols().end(), int(id)) > 0;
    CHECK(bool(flags[id]) == (added || start));  // in the corridor every action can be reached
    produced += added && !start;
  }
  CHECK(produced > 0);  // the corridor's moves and the switch make symbols beyond the start

  // Reached from the start, not merely added. Symbol 0 is the start. The first action listed adds
  // 2 but needs 1, which only the second action adds, so a single pass over the actions would miss
  // 2. Symbol 4 needs 3, which no action adds; 5 comes only from a failure outcome (a failed state
  // is no goal).
  ActionsOnly chain{{action({1}, {2}), action({0}, {1}), action({3}, {4}), action({0}, {5}, -1)}};
  CHECK(dpa::agent::producible_symbols(chain) == std::vector<char>{1, 1, 1, 0, 0, 0});

  Translator open({}, knn1()), producible({.producible_only = true}, knn1());
  const auto visited = dpa::agent::detail::visited_states(w.td);
  const State behind_door{{0.9, 1.0}};
  // every corridor symbol is producible, so the restriction changes nothing there
  dpa::Rng a(3), b(3);
  REQUIRE(open.translate(behind_door, w.model, visited, a));
  CHECK(producible.translate(behind_door, w.model, visited, b)->symbols ==
        open.translate(behind_door, w.model, visited, a = dpa::Rng(3))->symbols);
  // without actions only the start symbols are producible: the far target has none that fits,
  // while the start state still translates into the start symbols
  const WithoutActions bare{&w.model, {}};
  CHECK(open.translate(behind_door, bare, visited, a));
  CHECK_FALSE(producible.translate(behind_door, bare, visited, b));
  auto at_start = producible.translate(State{{0.1, 0.0}}, bare, visited, b, dpa::agent::SymbolScope::all_factors);
  REQUIRE(at_start);
  CHECK(at_start->symbols == w.model.start_symbols());
}

}  // namespace test_state_to_symbols
