#include <dpa/options/discovery.hpp>

#include <dpa/envs/treasure_game/domains.hpp>
#include <dpa/envs/treasure_game/game.hpp>

#include <catch2/catch.hpp>

// The file's own namespace: the layer's test files compile as one translation unit.
namespace test_discovery {

using dpa::Rng;
using dpa::envs::TreasureGame;
using dpa::options::DiscoveryBudget;
using dpa::options::DiscoveryConfig;
using dpa::options::DiscoveryStats;
using dpa::options::OptionSet;
namespace opt = dpa::options;
namespace tg = dpa::envs::treasure_game;

namespace {

OptionSet paper_options(const TreasureGame& g) {
  OptionSet set;
  for (const char* name : {"(go_up,{})", "(go_down,{})", "(go_left,{})", "(go_left,go_up)", "(go_left,go_down)",
                           "(go_left,interact)", "(go_right,{})", "(go_right,go_up)", "(go_right,go_down)",
                           "(go_right,interact)", "(interact,{})"})
    set.add(opt::parse_option(g, name));
  return set;
}

int found_of(const OptionSet& found, const OptionSet& wanted) {
  int n = 0;
  for (const auto& o : wanted) n += found.find(o).has_value();
  return n;
}

}  // namespace

TEST_CASE("Discovery on domain 3 (d_eps 1, d_steps 200) finds most of the paper's 11 options", "[discovery]") {
  TreasureGame g(tg::domain(3));
  auto paper = paper_options(g);
  int total = 0;
  OptionSet all_seen;
  const int seeds = 8;
  for (int seed = 0; seed < seeds; ++seed) {
    Rng rng(static_cast<std::uint64_t>(seed));
    OptionSet set;
    DiscoveryStats st;
    int added = opt::discover(g, set, DiscoveryConfig{.episodes = 1, .steps = 200}, rng, {}, &st);
    CHECK(added == static_cast<int>(set.size()));
    CHECK(st.selections == 200);
    int found = found_of(set, paper);
    INFO("seed " << seed << ": " << found << " of 11");
    CHECK(found >= 6);  // measured: 6 to 11 over seeds 0..19 (mean 9.8); 6 only for seed 7
    total += found;
    all_seen.merge(set);
    for (const auto& o : set) {
      CHECK(o.terminator != o.primitive);
      if (o.primitive == TreasureGame::interact) CHECK_FALSE(o.terminator.has_value());
    }
  }
  CHECK(total >= 9 * seeds);  // seeds 0..7: 75
  CHECK(found_of(all_seen, paper) == 11);
}

TEST_CASE("Discovery is deterministic for a seed and keeps the ids it handed out", "[discovery]") {
  TreasureGame g(tg::domain(2));
  auto run = [&](std::uint64_t seed) {
    Rng rng(seed);
    OptionSet set;
    opt::discover(g, set, DiscoveryConfig{.episodes = 1, .steps = 60}, rng);
    return set.names(g);
  };
  CHECK(run(5) == run(5));
  Rng rng(6);
  OptionSet set;
  opt::discover(g, set, DiscoveryConfig{.episodes = 1, .steps = 30}, rng);
  auto first = set.names(g);
  opt::discover(g, set, DiscoveryConfig{.episodes = 2, .steps = 100}, rng);
  auto second = set.names(g);
  REQUIRE(second.size() >= first.size());
  CHECK(std::equal(first.begin(), first.end(), second.begin()));  // append-only
}

TEST_CASE("Discovery executes the exploration plan first and can count primitive steps", "[discovery]") {
  TreasureGame g(tg::domain(3), {.toggle_probability = 1.0});
  OptionSet set;
  // Down to the middle floor: the plan's options are in the set before discovery runs.
  auto plan = opt::parse_plan(g, set, "(go_down,{}) (go_left,interact) (interact,{}) (go_right,go_down) (go_down,{}) (go_up,{})");
  const auto before = set.size();
  Rng rng(7);
  DiscoveryStats st;
  opt::discover(g, set, DiscoveryConfig{.episodes = 2, .steps = 150, .budget = DiscoveryBudget::primitive_steps}, rng,
                plan, &st);
  CHECK(st.plan_executed + st.plan_skipped == 2 * static_cast<int>(plan.size()));
  CHECK(st.plan_executed >= 2 * 5);
  CHECK(set.size() >= before);
  // Without a plan, the primitive-step budget is spent exactly (nothing in domain 3 blocks every move).
  DiscoveryStats walk;
  OptionSet fresh;
  opt::discover(g, fresh, DiscoveryConfig{.episodes = 2, .steps = 150, .budget = DiscoveryBudget::primitive_steps}, rng,
                {}, &walk);
  CHECK(walk.primitive_steps == 2 * 150);
  CHECK(walk.selections < 2 * 150);
  CHECK_THROWS_AS(opt::discover(g, set, DiscoveryConfig{}, rng, {99}), dpa::Error);
  CHECK_THROWS_AS(opt::discover(g, set, DiscoveryConfig{.steps = -1}, rng), dpa::Error);
}

}  // namespace test_discovery
