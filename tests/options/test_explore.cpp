#include <dpa/options/explore.hpp>

#include <dpa/core/csv.hpp>
#include <dpa/envs/treasure_game/domains.hpp>
#include <dpa/envs/treasure_game/game.hpp>
#include <dpa/options/discovery.hpp>

#include <catch2/catch.hpp>

#include <filesystem>

// The file's own namespace: the layer's test files compile as one translation unit.
namespace test_explore {

using dpa::Index;
using dpa::Rng;
using dpa::envs::TreasureGame;
using dpa::options::CollectConfig;
using dpa::options::CollectStats;
using dpa::options::OptionSet;
namespace opt = dpa::options;
namespace tg = dpa::envs::treasure_game;

namespace {

OptionSet discovered(TreasureGame g, std::uint64_t seed) {
  Rng rng(seed);
  OptionSet set;
  opt::discover(g, set, {.episodes = 1, .steps = 200}, rng);
  return set;
}

}  // namespace

TEST_CASE("Collect_Data gives consistent tables", "[explore]") {
  TreasureGame g(tg::domain(3));
  auto options = discovered(g, 1);
  const auto n = static_cast<Index>(options.size());
  Rng rng(2);
  CollectStats st;
  auto [init, trans] = opt::collect(g, options, CollectConfig{.episodes = 4, .steps = 150}, rng, {}, &st);
  REQUIRE(trans.size() > 0);
  CHECK(trans.size() == st.executions - st.unchanged);
  CHECK(st.executions <= 4 * 150);
  CHECK(init.size() == trans.size() * n);  // one initiation row per known option per recorded state
  CHECK(trans.initial_states().cols() == 4);
  CHECK(trans.initial_state_episodes()[3] == 3);
  int done = 0;
  for (Index r = 0; r < trans.size(); ++r) {
    INFO("row " << r);
    CHECK_FALSE(trans.mask(r).empty());
    CHECK(trans.reward(r) <= -1);
    CHECK(trans.reward(r) == std::floor(trans.reward(r)));
    // The initiation block of this row: same state, each option once, the executed one feasible.
    for (Index k = 0; k < n; ++k) {
      Index row = r * n + k;
      REQUIRE(init.option(row) == static_cast<dpa::OptionId>(k));
      CHECK(init.state(row) == trans.state(r));
    }
    CHECK(init.feasible(r * n + trans.option(r)));
    // Options with the same primitive share their initiation set.
    for (Index k = 0; k < n; ++k)
      for (Index j = 0; j < n; ++j)
        if (options[static_cast<dpa::OptionId>(k)].primitive == options[static_cast<dpa::OptionId>(j)].primitive)
          CHECK(init.feasible(r * n + k) == init.feasible(r * n + j));
    // O' at s' is the feasible set of the next recorded state when the walk continued from s'.
    if (r + 1 < trans.size() && trans.episode(r + 1) == trans.episode(r) && trans.state(r + 1) == trans.next_state(r)) {
      std::vector<dpa::OptionId> feasible_next;
      for (Index k = 0; k < n; ++k)
        if (init.feasible((r + 1) * n + k)) feasible_next.push_back(static_cast<dpa::OptionId>(k));
      auto next = trans.next_options(r);
      CHECK(std::vector<dpa::OptionId>(next.begin(), next.end()) == feasible_next);
    }
    done += trans.done(r);
    if (trans.done(r) && r + 1 < trans.size()) CHECK(trans.episode(r + 1) != trans.episode(r));
  }
  CHECK(done == 4);
}

TEST_CASE("Collect_Data with the exploration plan records and flags the plan's rows", "[explore]") {
  TreasureGame g(tg::domain(1), {.toggle_probability = 1.0});
  OptionSet options;
  auto plan = opt::parse_plan(g, options, std::string(tg::domain_plans[0]));
  options.merge(discovered(g, 3));
  Rng rng(4);
  CollectStats st;
  auto data = opt::collect(g, options, CollectConfig{.episodes = 3, .steps = 20}, rng, plan, &st);
  // The plan solves domain 1, and the goal ends each episode.
  CHECK(st.goals == 3);
  CHECK(st.plan_rows.size() == 3 * plan.size());
  CHECK(data.transitions.size() == static_cast<Index>(3 * plan.size()));
  for (Index r = 0; r < data.transitions.size(); ++r) {
    bool last_of_episode = (r + 1) % static_cast<Index>(plan.size()) == 0;
    CHECK(data.transitions.goal(r) == last_of_episode);
    CHECK(data.transitions.done(r) == last_of_episode);
  }
  // Without recording the plan, only the walk is recorded; with stop_at_goal off the walk goes on.
  CollectStats walk;
  auto more = opt::collect(g, options, CollectConfig{.episodes = 2, .steps = 20, .record_plan = false, .stop_at_goal = false},
                           rng, plan, &walk);
  CHECK(walk.plan_rows.empty());
  CHECK(more.transitions.size() > 0);
  CHECK(more.transitions.size() <= 2 * 20);
}

TEST_CASE("Collect_Data is deterministic, and its tables survive a CSV round trip", "[explore]") {
  TreasureGame g(tg::domain(2));
  auto options = discovered(g, 5);
  auto run = [&](std::uint64_t seed) {
    Rng rng(seed);
    return opt::collect(g, options, CollectConfig{.episodes = 2, .steps = 50}, rng);
  };
  auto a = run(9), b = run(9);
  REQUIRE(a.transitions.size() == b.transitions.size());
  CHECK(a.transitions.states() == b.transitions.states());
  CHECK(a.transitions.next_states() == b.transitions.next_states());

  auto dir = std::filesystem::temp_directory_path() / "dpa_tests_explore";
  std::filesystem::create_directories(dir);
  dpa::csv::write_transitions(a.transitions, dir / "transitions.csv");
  dpa::csv::write_initiation(a.initiation, dir / "initiation.csv");
  auto t = dpa::csv::read_transitions(dir / "transitions.csv");
  auto i = dpa::csv::read_initiation(dir / "initiation.csv");
  CHECK(t.size() == a.transitions.size());
  CHECK(i.size() == a.initiation.size());
  CHECK((t.states() - a.transitions.states()).cwiseAbs().maxCoeff() < 1e-12);
  CHECK(t.distinct_masks().size() == a.transitions.distinct_masks().size());
  std::filesystem::remove_all(dir);
}

TEST_CASE("Collect_Data rejects an empty option set and bad plan ids", "[explore]") {
  TreasureGame g(tg::domain(1));
  Rng rng(1);
  CHECK_THROWS_AS(opt::collect(g, OptionSet{}, CollectConfig{}, rng), dpa::Error);
  auto options = discovered(g, 1);
  CHECK_THROWS_AS(opt::collect(g, options, CollectConfig{}, rng, {1000}), dpa::Error);
}

}  // namespace test_explore
