#include <dpa/options/option.hpp>

#include <dpa/envs/treasure_game/domains.hpp>
#include <dpa/envs/treasure_game/game.hpp>

#include <catch2/catch.hpp>

// The file's own namespace: the layer's test files compile as one translation unit.
namespace test_option {

using dpa::Rng;
using dpa::options::Option;
using dpa::options::OptionSet;
namespace opt = dpa::options;

namespace {

// A line 0..10: left and right move one cell; "flag" is available on cells 0, 4 and 8. No
// available_mask() and no one_shot(): the options layer must fall back to available(i).
struct Line {
  int x = 0;
  dpa::Index state_dim() const { return 1; }
  int primitive_count() const { return 3; }
  std::string primitive_name(int i) const { return i == 0 ? "left" : i == 1 ? "right" : "flag"; }
  dpa::State reset(Rng&) { x = 0; return state(); }
  dpa::State state() const { return dpa::State::Constant(1, x); }
  bool available(int i) const { return i == 0 ? x > 0 : i == 1 ? x < 10 : x % 4 == 0; }
  dpa::Scalar step(int i, Rng&) {
    if (i == 0 && x > 0) --x;
    if (i == 1 && x < 10) ++x;
    return -1;
  }
  bool goal_reached() const { return x == 10; }
};
enum { left = 0, right = 1, flag = 2 };

}  // namespace

TEST_CASE("An option stops on a rising edge of a_t, not on an a_t available at the start", "[option]") {
  Line env;
  Rng rng(1);
  auto r = opt::execute(env, Option{right, flag}, rng);
  CHECK(r.executed);
  CHECK(env.x == 4);  // flag held at 0, went away, came back at 4
  CHECK(r.steps == 4);
  CHECK(r.reward == -4);
  CHECK(r.start(0) == 0);
  CHECK(r.end(0) == 4);
  opt::execute(env, Option{right, flag}, rng);
  CHECK(env.x == 8);
  r = opt::execute(env, Option{right, std::nullopt}, rng);
  CHECK(env.x == 10);  // until a_p is no longer available
  CHECK(r.steps == 2);
  CHECK_FALSE(r.capped);
}

TEST_CASE("An option that cannot start does nothing; the step cap ends long runs", "[option]") {
  Line env;
  Rng rng(2);
  auto r = opt::execute(env, Option{left, std::nullopt}, rng);
  CHECK_FALSE(r.executed);
  CHECK(r.steps == 0);
  CHECK(env.x == 0);
  CHECK_FALSE(opt::can_execute(env, Option{left, std::nullopt}));
  CHECK(opt::can_execute(env, Option{right, left}));
  r = opt::execute(env, Option{right, std::nullopt}, rng, 3);
  CHECK(r.steps == 3);
  CHECK(r.capped);
  CHECK(env.x == 3);
  env.x = 0;
  opt::execute(env, Option{right, left}, rng);
  CHECK(env.x == 1);  // left appears after the first step
}

TEST_CASE("Option names follow the paper; names parse back", "[option]") {
  Line env;
  CHECK(Option{right, flag}.name(env) == "(right,flag)");
  CHECK(Option{left, std::nullopt}.name(env) == "(left,{})");
  CHECK(opt::parse_option(env, "(right,flag)") == Option{right, flag});
  CHECK(opt::parse_option(env, "(left,{})") == Option{left, std::nullopt});
  CHECK_THROWS_AS(opt::parse_option(env, "(up,{})"), dpa::Error);
  CHECK_THROWS_AS(opt::parse_option(env, "left,{}"), dpa::Error);
}

TEST_CASE("OptionSet is append-only and returns the existing id for a duplicate", "[option]") {
  OptionSet set;
  CHECK(set.add({right, flag}) == 0);
  CHECK(set.add({left, std::nullopt}) == 1);
  CHECK(set.add({right, flag}) == 0);
  CHECK(set.size() == 2);
  CHECK(set.find({left, std::nullopt}) == 1);
  CHECK_FALSE(set.find({left, flag}).has_value());
  CHECK(set[1] == Option{left, std::nullopt});
  CHECK_THROWS_AS(set.at(2), dpa::Error);
  OptionSet other{{left, flag}, {right, flag}};
  CHECK(set.merge(other) == 1);
  CHECK(set.size() == 3);
  CHECK(set[2] == Option{left, flag});
  Line env;
  CHECK(opt::all_options(env).size() == 9);  // 3 x (2 terminators + {})
}

TEST_CASE("Treasure Game options: interact acts once, lateral options stop at events", "[option]") {
  using dpa::envs::TreasureGame;
  TreasureGame g(dpa::envs::treasure_game::domain(1),
                 {.toggle_probability = 1.0, .fixed_step = 3, .start_noise = false});
  Rng rng(3);
  g.reset(rng);
  CHECK(opt::all_options(g).size() == 21);
  auto r = opt::execute(g, opt::parse_option(g, "(go_down,{})"), rng);
  CHECK(g.cell_y() == 1);
  CHECK(r.reward == -r.steps);
  opt::execute(g, opt::parse_option(g, "(go_left,interact)"), rng);
  REQUIRE(g.available(TreasureGame::interact));
  CHECK(g.x() - (1 * 48 + 24) < 36);  // stopped as the lever came into range, before the wall
  CHECK(g.x() - (1 * 48 + 24) >= 33);
  r = opt::execute(g, opt::parse_option(g, "(interact,go_left)"), rng);
  CHECK(r.steps == 1);  // one-shot, whatever a_t says
  CHECK(g.value(0));
  CHECK(g.available(TreasureGame::interact));  // still in range: a repeating option would pull again
}

TEST_CASE("execute_plan skips options that cannot run and reports the goal", "[option]") {
  using dpa::envs::TreasureGame;
  TreasureGame g(dpa::envs::treasure_game::domain(1), {.toggle_probability = 1.0});
  Rng rng(4);
  g.reset(rng);
  OptionSet set;
  auto plan = opt::parse_plan(g, set, "(go_up,{}) " + std::string(dpa::envs::treasure_game::domain_plans[0]));
  auto r = opt::execute_plan(g, set, plan, rng);
  CHECK(r.skipped == 1);  // go_up at home is not available
  CHECK(r.executed == 11);
  CHECK(r.goal_reached);
  CHECK(r.goal_after == 11);
  CHECK(r.reward == -r.primitive_steps);
}

}  // namespace test_option
