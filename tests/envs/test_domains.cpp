#include <dpa/envs/treasure_game/domains.hpp>
#include <dpa/envs/treasure_game/game.hpp>
#include <dpa/envs/treasure_game/map.hpp>
#include <dpa/options/search.hpp>

#include <catch2/catch.hpp>

#include <filesystem>
#include <string>

// The file's own namespace: the layer's test files compile as one translation unit.
namespace test_domains {

using dpa::Rng;
using dpa::envs::TreasureGame;
using dpa::envs::treasure_game::domain;
using dpa::envs::treasure_game::GameConfig;
using dpa::envs::treasure_game::ObjectKind;
namespace tg = dpa::envs::treasure_game;
namespace opt = dpa::options;

namespace {

// The 11 options the paper lists for domain 3 (discover-plan-act.md §3.3).
opt::OptionSet paper_options(const TreasureGame& g) {
  opt::OptionSet set;
  for (const char* name : {"(go_up,{})", "(go_down,{})", "(go_left,{})", "(go_left,go_up)", "(go_left,go_down)",
                           "(go_left,interact)", "(go_right,{})", "(go_right,go_up)", "(go_right,go_down)",
                           "(go_right,interact)", "(interact,{})"})
    set.add(opt::parse_option(g, name));
  return set;
}

// The noise-free, lever-always-flips copy of a domain that Table 2's count is taken on.
TreasureGame exact_game(int n, int step = 3, double toggle = 1.0) {
  TreasureGame g(domain(n), GameConfig{.toggle_probability = toggle, .fixed_step = step, .start_noise = false});
  Rng rng(1);
  g.reset(rng);
  return g;
}

std::size_t minimal_length(const TreasureGame& g, const opt::OptionSet& options, bool by_cell = false) {
  Rng rng(2);
  auto r = opt::shortest_plan(g, options, [by_cell](const TreasureGame& e) { return e.key(by_cell); }, rng);
  REQUIRE(r.plan.has_value());
  return r.plan->size();
}

}  // namespace

TEST_CASE("The five domains have the object counts of the paper's Table 1 on the original canvas", "[domains]") {
  const int levers[] = {1, 0, 1, 1, 3}, keys[] = {0, 1, 1, 1, 1}, bolts[] = {0, 1, 1, 1, 1};
  for (int n = 1; n <= 5; ++n) {
    INFO("domain " << n);
    auto m = domain(n);
    CHECK(m.width == 14);
    CHECK(m.height == 13);
    CHECK(m.count(ObjectKind::lever) == levers[n - 1]);
    CHECK(m.count(ObjectKind::key) == keys[n - 1]);
    CHECK(m.count(ObjectKind::bolt) == bolts[n - 1]);
    CHECK(m.count(ObjectKind::gold) == 1);
    CHECK(m.start_cy == 0);
    CHECK(m.toggle_probability == 0.8);
    TreasureGame g(m);
    CHECK(g.state_dim() == 2 + levers[n - 1] + 2 * keys[n - 1] + bolts[n - 1] + 2);
    // Every lever and bolt drives at least one door.
    for (std::size_t i = 0; i < m.objects.size(); ++i) {
      if (m.objects[i].kind != ObjectKind::lever && m.objects[i].kind != ObjectKind::bolt) continue;
      bool drives = false;
      for (const auto& l : m.links)
        drives = drives || (l.source == static_cast<int>(i) && m.objects[static_cast<std::size_t>(l.target)].kind == ObjectKind::door);
      CHECK(drives);
    }
  }
  CHECK_THROWS_AS(domain(0), dpa::Error);
  CHECK_THROWS_AS(domain(6), dpa::Error);
}

TEST_CASE("Each domain's minimal solution matches Table 2 (11, 13, 19, 15, 31 options)", "[domains]") {
  for (int n = 1; n <= 5; ++n) {
    INFO("domain " << n);
    auto g = exact_game(n);
    auto expected = static_cast<std::size_t>(tg::minimal_solution_length[n - 1]);
    // Over the paper's 11 options and over all 21 pairs the primitives allow (a superset of any
    // discovered set), on exact pixel states.
    CHECK(minimal_length(g, paper_options(g)) == expected);
    CHECK(minimal_length(g, opt::all_options(g)) == expected);
    // Merging states by cell keeps the first state found per cell, so it can lose the exact stop
    // a short plan needs (domain 2: the stop at the closed door, in the bolt's range; 14 options
    // merged) but it never finds a shorter plan than the exact search.
    const auto merged = minimal_length(g, paper_options(g), true);
    CHECK(merged >= expected);
    CHECK(merged <= expected + 1);
  }
}

TEST_CASE("The minimal solutions do not depend on the step length", "[domains]") {
  for (int n = 1; n <= 5; ++n) {
    for (int step : {2, 4}) {
      INFO("domain " << n << ", " << step << " px steps");
      auto g = exact_game(n, step);
      CHECK(minimal_length(g, paper_options(g)) == static_cast<std::size_t>(tg::minimal_solution_length[n - 1]));
    }
  }
}

TEST_CASE("Domain 4's shortcut: without the lever the key route still solves it, in 17 options", "[domains]") {
  auto stuck = exact_game(4, 3, 0.0);  // levers never flip: the shortcut's door stays closed
  CHECK(minimal_length(stuck, paper_options(stuck)) == 17);
  auto d3 = exact_game(3, 3, 0.0);  // domain 3 has no way around its lever
  Rng rng(3);
  auto r = opt::shortest_plan(d3, paper_options(d3), [](const TreasureGame& e) { return e.key(); }, rng);
  CHECK_FALSE(r.plan.has_value());
}

TEST_CASE("Each domain's hand plan reaches the goal in the noisy game", "[domains]") {
  for (int n = 1; n <= 5; ++n) {
    INFO("domain " << n);
    TreasureGame sure(domain(n), GameConfig{.toggle_probability = 1.0});
    TreasureGame game(domain(n));
    opt::OptionSet options;
    auto plan = opt::parse_plan(game, options, std::string(tg::domain_plans[n - 1]));
    CHECK(plan.size() == static_cast<std::size_t>(tg::minimal_solution_length[n - 1]));
    int sure_wins = 0, wins = 0;
    const int runs = 40;
    for (int seed = 0; seed < runs; ++seed) {
      Rng rng(static_cast<std::uint64_t>(seed));
      sure.reset(rng);
      auto r = opt::execute_plan(sure, options, plan, rng);
      sure_wins += r.goal_reached && r.skipped == 0 && r.goal_after == static_cast<int>(plan.size()) - 1;
      game.reset(rng);
      wins += opt::execute_plan(game, options, plan, rng).goal_reached;
    }
    CHECK(sure_wins == runs);  // with certain levers the plan never fails, whatever the move noise
    // With the map's 0.8 a plan with k pulls succeeds with probability 0.8^k (k = 1, 0, 1, 1, 3).
    const int pulls[] = {1, 0, 1, 1, 3};
    double p = std::pow(0.8, pulls[n - 1]);
    CHECK(wins >= static_cast<int>(runs * p * 0.6));
    if (pulls[n - 1] > 0) CHECK(wins < runs);
  }
}

TEST_CASE("Domain texts round-trip through the map format", "[domains]") {
  for (int n = 1; n <= 5; ++n) {
    auto m = domain(n);
    auto again = tg::parse_map(m.to_text(), "again");
    CHECK(again.to_text() == m.to_text());
  }
}

TEST_CASE("The gated example map reads and has domain 3's minimal solution of 19 options", "[domains][maps]") {
  const auto map = tg::load_map(std::filesystem::path(DPA_EXAMPLE_MAPS_DIR) / "gated-1.map");
  CHECK(map.count(ObjectKind::lever) == 1);
  CHECK(map.count(ObjectKind::key) == 1);
  CHECK(map.count(ObjectKind::bolt) == 1);
  TreasureGame g(map, GameConfig{.toggle_probability = 1.0, .fixed_step = 3, .start_noise = false});
  Rng rng(1);
  g.reset(rng);
  CHECK(minimal_length(g, paper_options(g)) == 19);
  CHECK(minimal_length(g, opt::all_options(g)) == 19);
}

}  // namespace test_domains
