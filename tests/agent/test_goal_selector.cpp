#include <dpa/agent/goal_selector.hpp>

#include <map>
#include <set>

#include <catch2/catch.hpp>

// The file's own namespace: the layer's test files compile as one translation unit.
namespace test_goal_selector {

namespace {

// A hand-built history on a 2-D plane: one episode from the reset state (0, 0) that walks along
// the x axis to (0.5, 0) and then up to (0.5, 0.2); the farthest start state from the reset is
// (0.5, 0.1), the farthest end state (0.5, 0.2).
dpa::TransitionData history() {
  dpa::TransitionData t(2);
  dpa::State reset(2);
  reset << 0, 0;
  t.begin_episode(0, reset);
  const double xs[] = {0.0, 0.1, 0.2, 0.3, 0.4, 0.5, 0.5, 0.5};
  const double ys[] = {0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.1, 0.2};
  for (int k = 0; k < 7; ++k) {
    dpa::State s(2), n(2);
    s << xs[k], ys[k];
    n << xs[k + 1], ys[k + 1];
    t.append(k % 2, s, n, -1.0, 0);
  }
  return t;
}

dpa::State point(double x, double y) {
  dpa::State s(2);
  s << x, y;
  return s;
}

}  // namespace

TEST_CASE("Action babbling never proposes a target", "[goal_selector]") {
  auto t = history();
  dpa::Rng rng(1);
  dpa::agent::ActionBabbling ab;
  for (int i = 0; i < 5; ++i) CHECK_FALSE(ab.select({t}, rng).has_value());
}

TEST_CASE("Goal babbling draws start states uniformly, end states only when asked", "[goal_selector]") {
  auto t = history();
  dpa::Rng rng(7);
  dpa::agent::GoalBabbling gb;
  std::map<std::pair<double, double>, int> counts;
  const int draws = 6000;
  for (int i = 0; i < draws; ++i) {
    auto s = gb.select({t}, rng);
    REQUIRE(s);
    counts[{(*s)(0), (*s)(1)}]++;
  }
  // exactly the seven start states, each about 1/7 of the draws (binomial sd ≈ 27)
  REQUIRE(counts.size() == 7);
  for (const auto& [state, c] : counts) {
    CHECK(c > draws / 7 - 140);
    CHECK(c < draws / 7 + 140);
  }
  CHECK(counts.count({0.5, 0.2}) == 0);

  dpa::agent::GoalBabbling both({.visited = dpa::agent::VisitedStates::start_and_end});
  bool saw_end_only_state = false;
  for (int i = 0; i < 500 && !saw_end_only_state; ++i) saw_end_only_state = (*both.select({t}, rng))(1) > 0.15;
  CHECK(saw_end_only_state);
}

TEST_CASE("Goal babbling and distance babbling return nothing without experience", "[goal_selector]") {
  dpa::TransitionData empty(2);
  dpa::Rng rng(3);
  CHECK_FALSE(dpa::agent::GoalBabbling{}.select({empty}, rng));
  CHECK_FALSE(dpa::agent::DistanceGoalBabbling{}.select({empty}, rng));
}

TEST_CASE("Distance babbling with sigma = 0 picks the farthest visited state", "[goal_selector]") {
  auto t = history();
  dpa::Rng rng(11);
  dpa::agent::DistanceGoalBabbling db({.sigma = 0});
  auto s = db.select({t}, rng);
  REQUIRE(s);
  CHECK(s->isApprox(point(0.5, 0.1)));

  // from an explicit origin at the far end, the reset state (0, 0) is the farthest
  auto back = db.select({t, point(0.5, 0.1)}, rng);
  REQUIRE(back);
  CHECK(back->isApprox(point(0, 0)));

  dpa::agent::DistanceGoalBabbling db_ends({.sigma = 0, .visited = dpa::agent::VisitedStates::start_and_end});
  CHECK(db_ends.select({t}, rng)->isApprox(point(0.5, 0.2)));
}

TEST_CASE("Distance babbling's noise varies the pick among far states only", "[goal_selector]") {
  auto t = history();
  dpa::agent::DistanceGoalBabbling db;  // sigma = 0.1
  REQUIRE(db.config().sigma == 0.1);
  dpa::Rng rng(5);
  std::set<std::pair<double, double>> picked;
  int near = 0, far = 0;
  const int draws = 1000;
  for (int i = 0; i < draws; ++i) {
    auto s = db.select({t}, rng);
    REQUIRE(s);
    picked.insert({(*s)(0), (*s)(1)});
    near += (*s)(0) <= 0.1;
    far += (*s)(0) >= 0.4;
  }
  // The noise spreads the pick over the far states; a near state (x <= 0.1) needs a 4σ draw to win.
  CHECK(picked.size() >= 2);
  CHECK(near < draws / 100);
  CHECK(far > draws * 8 / 10);
  // a large sigma swamps the distances: the reset-side states get picked too (DB -> GB)
  dpa::agent::DistanceGoalBabbling wild({.sigma = 1.0});
  bool near_picked = false;
  for (int i = 0; i < 300 && !near_picked; ++i) near_picked = (*wild.select({t}, rng))(0) <= 0.1;
  CHECK(near_picked);
}

TEST_CASE("Distance babbling is reproducible for a seed and rejects bad settings", "[goal_selector]") {
  auto t = history();
  dpa::agent::DistanceGoalBabbling db;
  dpa::Rng a(42), b(42);
  for (int i = 0; i < 20; ++i) CHECK(*db.select({t}, a) == *db.select({t}, b));
  CHECK_THROWS_AS(dpa::agent::DistanceGoalBabbling({.sigma = -1}), dpa::Error);
  CHECK_THROWS_WITH(db.select({t, dpa::State::Zero(3)}, a), Catch::Contains("dimension 3"));
}

namespace {

// A history of end states seen through a model: state (x, y), every walk from the reset, and the
// symbols the model observes at each end state (one per factor); the reset's symbols are start[].
struct SeenHistory {
  dpa::TransitionData t{2};
  std::vector<std::vector<int>> ends;
  std::vector<int> start{0, 3};
  dpa::State reset;
  explicit SeenHistory(dpa::State reset_state) : reset(std::move(reset_state)) { t.begin_episode(0, reset); }
  void add(double x, double y, std::vector<int> symbols, int times) {
    for (int k = 0; k < times; ++k) {
      t.append(0, reset, point(x, y), -1.0, 0);
      ends.push_back(symbols);
    }
  }
  dpa::agent::Experience experience() const { return {t, std::nullopt, ends, start}; }
};

// A gated corridor: state (x, lever), reset at x = 0.9 with the lever down (0.1). Fifty walks ended
// at the corridor's far end (0.0, 0.1), ten at the lever (0.8, 0.1), and one pull of the lever
// succeeded once (0.8, 0.6), the state that opens the way on. Symbols: x at 0.9 (0, start), 0.0 (1),
// 0.8 (2); lever down (3, start), up (4).
struct Gated : SeenHistory {
  Gated() : SeenHistory(point(0.9, 0.1)) {
    add(0.0, 0.1, {1, 3}, 50);
    add(0.8, 0.1, {2, 3}, 10);
    add(0.8, 0.6, {2, 4}, 1);
  }
};

}  // namespace

TEST_CASE("Novelty babbling picks the rarest symbol where raw distance picks the corridor's end", "[goal_selector]") {
  const Gated g;
  dpa::Rng rng(3);
  // Distance babbling (without noise, the farthest state): the far end, 0.9 away; the pulled lever is 0.51 away.
  dpa::agent::DistanceGoalBabbling db({.sigma = 0, .visited = dpa::agent::VisitedStates::start_and_end});
  const auto far = db.select(g.experience(), rng);
  REQUIRE(far);
  CHECK((*far - point(0.0, 0.1)).norm() < 1e-12);
  // Novelty babbling: x at 0.8 with the lever up (held in 1 end state of 61) is the rarest pair.
  dpa::agent::NoveltyGoalBabbling nb;
  const auto lever = nb.select(g.experience(), rng);
  REQUIRE(lever);
  CHECK((*lever - point(0.8, 0.6)).norm() < 1e-12);
  // Retries in the same cycle move on: x at 0.8 with the lever down (10 states), then the far end
  // (50), then only pairs of start symbols are left, which never count.
  const auto next = nb.select(g.experience(), rng);
  REQUIRE(next);
  CHECK((*next)(0) == Approx(0.8));
  const auto third = nb.select(g.experience(), rng);
  REQUIRE(third);
  CHECK((*third - point(0.0, 0.1)).norm() < 1e-12);
  CHECK_FALSE(nb.select(g.experience(), rng).has_value());
}

TEST_CASE("Novelty babbling: a new cycle starts from the rarest symbol again; a missing view is an error", "[goal_selector]") {
  Gated g;
  dpa::Rng rng(3);
  dpa::agent::NoveltyGoalBabbling nb;
  CHECK((*nb.select(g.experience(), rng) - point(0.8, 0.6)).norm() < 1e-12);
  CHECK((*nb.select(g.experience(), rng) - point(0.8, 0.1)).norm() < 1e-12);
  // The next cycle: more data (the lever pulled thirty times more); the pairs tried in the last
  // cycle count again, and x at 0.8 with the lever down (10 states) is now rarer than with it up (31).
  for (int k = 0; k < 30; ++k) {
    g.t.append(0, point(0.9, 0.1), point(0.8, 0.6), -1.0, 0);
    g.ends.push_back({2, 4});
  }
  CHECK((*nb.select(g.experience(), rng) - point(0.8, 0.1)).norm() < 1e-12);
  // Counting single symbols, the lever up (31 states) is still rarer than x at 0.8 (41).
  dpa::agent::NoveltyGoalBabbling singles({.width = 1});
  CHECK((*singles.select(g.experience(), rng) - point(0.8, 0.6)).norm() < 1e-12);
  // The view must cover every transition.
  const dpa::agent::Experience partial{g.t, std::nullopt, std::span(g.ends).first(3), g.start};
  CHECK_THROWS_AS(nb.select(partial, rng), dpa::Error);
}

namespace {

// The gold carried home, seen through a model: state (x, gold), reset at x = 0.9 without the gold.
// Symbols: x at 0.9 (0, start), 0.0 (1, where the gold lies), 0.5 (2); gold not held (3, start),
// held (4). The gold has been carried about at the far end (20 end states) and in the middle (5);
// twice it came home (0.9, 1), the goal.
struct Carried : SeenHistory {
  Carried() : SeenHistory(point(0.9, 0.0)) {
    add(0.5, 0.0, {2, 3}, 40);
    add(0.0, 0.0, {1, 3}, 10);
    add(0.0, 1.0, {1, 4}, 20);
    add(0.5, 1.0, {2, 4}, 5);
    add(0.9, 1.0, {0, 4}, 2);
    add(0.9, 0.0, {0, 3}, 30);  // back home without it: start symbols only, never counted
  }
};

}  // namespace

TEST_CASE("Novelty babbling counts pairs of symbols: the gold at home is rare where the gold alone is not", "[goal_selector]") {
  const Carried c;
  dpa::Rng rng(11);
  // Pairs: gold held at the start position (2 end states) is the rarest, then gold held in the
  // middle (5), then the far end without it (10).
  dpa::agent::NoveltyGoalBabbling pairs;
  CHECK(pairs.config().width == 2);
  CHECK((*pairs.select(c.experience(), rng) - point(0.9, 1.0)).norm() < 1e-12);
  CHECK((*pairs.select(c.experience(), rng) - point(0.5, 1.0)).norm() < 1e-12);
  CHECK((*pairs.select(c.experience(), rng) - point(0.0, 0.0)).norm() < 1e-12);
  // Single symbols: the gold (27 end states) is the rarest non-start symbol, and the target is any
  // of its 27 end states, so home is drawn about 2 times in 27.
  int home = 0;
  const int draws = 270;
  for (int k = 0; k < draws; ++k) {
    dpa::agent::NoveltyGoalBabbling singles({.width = 1});
    const auto s = singles.select(c.experience(), rng);
    REQUIRE(s);
    CHECK((*s)(1) == Approx(1.0));
    home += (*s)(0) == Approx(0.9);
  }
  CHECK(home > 0);
  CHECK(home < draws / 4);
  CHECK_THROWS_WITH(dpa::agent::NoveltyGoalBabbling({.width = 3}), Catch::Contains("width 3"));
}

}  // namespace test_goal_selector
