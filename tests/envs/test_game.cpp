#include <dpa/envs/treasure_game/game.hpp>

#include <catch2/catch.hpp>

#include <cmath>
#include <map>

// The file's own namespace: the layer's test files compile as one translation unit.
namespace test_game {

using dpa::Rng;
using dpa::envs::TreasureGame;
using dpa::envs::treasure_game::GameConfig;
using dpa::envs::treasure_game::ItemPlace;
using dpa::envs::treasure_game::parse_map;

namespace {

// A test level: home (3,0); floor 1 (row 1) with a lever and a door; a ladder (6, 2-3) down to floor 2
// (row 4) with the key and a hole (2, 5-6) into floor 3 (row 7) with the bolt, a second door and the gold.
const char* const lab = R"([grid]
///L//////
/......../
//////L///
//////L///
/......../
//.///////
//.///////
/......../
//////////
[objects]
lever 1 1 down
key 8 4
bolt 5 7 locked
gold 7 7
door 5 1 closed
door 6 7 closed
[links]
lever 0 up -> door 0 open
lever 0 down -> door 0 closed
bolt 0 unlocked -> door 1 open
)";
enum : int { lever = 0, key = 1, bolt = 2, gold = 3, door0 = 4, door1 = 5 };

TreasureGame exact(const char* text = lab, double toggle = 1.0, int step = 4) {
  TreasureGame g(parse_map(text, "lab"), GameConfig{.toggle_probability = toggle, .fixed_step = step, .start_noise = false});
  Rng rng(1);
  g.reset(rng);
  return g;
}

// Steps primitive p while it is available (at most `cap` steps); returns the steps taken.
int hold(TreasureGame& g, int p, Rng& rng, int cap = 1000) {
  int n = 0;
  while (g.available(p) && n < cap) {
    g.step(p, rng);
    ++n;
  }
  return n;
}

}  // namespace

TEST_CASE("TreasureGame satisfies the Environment concept", "[game]") {
  STATIC_REQUIRE(dpa::Environment<TreasureGame>);
  STATIC_REQUIRE(dpa::check_environment<TreasureGame>());
  auto g = exact();
  CHECK(g.primitive_count() == 5);
  CHECK(g.primitive_name(0) == "go_up");
  CHECK(g.primitive_name(4) == "interact");
  CHECK_THROWS_AS(g.primitive_name(5), dpa::Error);
  CHECK_THROWS_AS(TreasureGame(parse_map(lab, "lab"), GameConfig{.fixed_step = 7}), dpa::Error);
}

TEST_CASE("The state vector follows the objects in file order, normalised by the world size", "[game]") {
  auto g = exact();
  REQUIRE(g.state_dim() == 2 + 1 + 2 + 1 + 2);  // player, lever angle, key xy, bolt, gold xy
  auto s = g.state();
  CHECK(s(0) == Approx((3 * 48 + 24) / 480.0));
  CHECK(s(1) == 0.0);
  CHECK(s(2) <= 0.15);  // lever down: angle in [0, 0.15]
  CHECK(s(3) == Approx(8 * 48 / 480.0));
  CHECK(s(4) == Approx(4 * 48 / 432.0));
  CHECK(s(5) == 1.0);  // bolt locked (the reference's 1 = locked)
  CHECK(s(6) == Approx(7 * 48 / 480.0));
  CHECK(s(7) == Approx(7 * 48 / 432.0));
}

TEST_CASE("The reference default map gives the reference's 9-dimensional start state", "[game]") {
  const char* text = R"([grid]
////L/////////
/          ///
//////////L///
/    /////L///
/            /
/////   //////
/     /      /
///L//////////
/  L         /
/  L      ////
/  L     /////
/       //////
//////////////
[objects]
door 9 1 True
door 9 4 False
door 10 8 True
handle 1 1 True
handle 12 4 False
key 1 4
bolt 1 11 True
gold 12 8
[links]
handle 0 True door 0 True
handle 0 False door 0 False
handle 0 True door 1 False
handle 0 False door 1 True
handle 0 True handle 1 False
handle 0 False handle 1 True
handle 1 False door 0 True
handle 1 True door 0 False
handle 1 False door 1 False
handle 1 True door 1 True
handle 1 False handle 0 True
handle 1 True handle 0 False
bolt 0 True door 2 True
bolt 0 False door 2 False
)";
  TreasureGame g(parse_map(text, "default"), GameConfig{.toggle_probability = 1.0, .start_noise = false});
  Rng rng(3);
  auto s = g.reset(rng);
  REQUIRE(g.state_dim() == 9);
  CHECK(g.x() == 4 * 48 + 24);
  CHECK(s(4) == Approx(0.0714).margin(1e-4));
  CHECK(s(5) == Approx(0.3077).margin(1e-4));
  CHECK(s(6) == 1.0);
  CHECK(s(7) == Approx(0.8571).margin(1e-4));
  CHECK(s(8) == Approx(0.6154).margin(1e-4));
  // The coupled levers: pulling lever 0 (up -> down) raises lever 1, opens door 0, closes door 1.
  g.place_player(1 * 48 + 24, 48);
  REQUIRE(g.interact_target() == 3);
  g.step(TreasureGame::interact, rng);
  CHECK_FALSE(g.value(3));
  CHECK(g.value(4));
  CHECK_FALSE(g.value(0));
  CHECK(g.value(1));
}

TEST_CASE("Reset puts the player on the home ladder with the reference's start noise", "[game]") {
  TreasureGame g(parse_map(lab, "lab"));
  Rng rng(11);
  double sum_x = 0;
  int high = 0;
  const int n = 4000;
  for (int i = 0; i < n; ++i) {
    g.reset(rng);
    CHECK((g.x() >= 168 - 9 && g.x() <= 168 + 9));
    CHECK((g.y() >= 0 && g.y() <= 6));
    sum_x += g.x();
    high += g.y() >= 2;
  }
  CHECK(sum_x / n == Approx(168).margin(0.25));
  CHECK(high > n * 0.08);  // the reference measured P(y >= 2) ~ 0.14
  CHECK(high < n * 0.20);
}

TEST_CASE("Ladders: climbing down and up stops where the ladder ends", "[game]") {
  auto g = exact(lab, 1.0, 3);
  Rng rng(2);
  // At home: below is the ladder, above is the top of the world.
  CHECK(g.available(TreasureGame::go_down));
  CHECK_FALSE(g.available(TreasureGame::go_up));
  int y0 = g.y();
  g.step(TreasureGame::go_down, rng);
  CHECK(g.y() == y0 + 3);  // fixed 3 px steps move exactly 3 px
  hold(g, TreasureGame::go_down, rng);
  CHECK((g.y() >= 48 && g.y() <= 51));  // on floor 1, feet in the floor's top pixels
  CHECK(g.cell_y() == 1);
  CHECK(g.available(TreasureGame::go_up));
  CHECK_FALSE(g.can_fall());
  // Down the two-row shaft at column 6, then back up.
  g.place_player(6 * 48 + 24, 48);
  REQUIRE(g.available(TreasureGame::go_down));
  hold(g, TreasureGame::go_down, rng);
  CHECK((g.y() >= 192 && g.y() <= 195));  // the reference measured 193 one floor down
  CHECK(g.cell_y() == 4);
  CHECK_FALSE(g.available(TreasureGame::go_down));
  REQUIRE(g.available(TreasureGame::go_up));
  hold(g, TreasureGame::go_up, rng);
  CHECK((g.y() >= 48 && g.y() <= 51));  // the reference measured 50
  // An off-centre climb: only the right probe touches the shaft, the body overlaps the wall.
  g.place_player(6 * 48 - 12, 48);
  CHECK(g.available(TreasureGame::go_down));
  g.place_player(6 * 48 - 13, 48);
  CHECK_FALSE(g.available(TreasureGame::go_down));
  g.place_player(6 * 48 - 12, 48);
  hold(g, TreasureGame::go_down, rng);
  CHECK(g.cell_y() == 4);
  // Back home: the climb ends at y <= 1 and the goal needs the gold as well.
  g.place_player(3 * 48 + 24, 48);
  hold(g, TreasureGame::go_up, rng);
  CHECK(g.y() <= 1);
  CHECK(g.y() >= -2);
  CHECK_FALSE(g.goal_reached());
}

TEST_CASE("Walls and closed doors block sideways moves 16 px ahead; open doors do not", "[game]") {
  auto g = exact();  // 4 px steps
  Rng rng(3);
  g.place_player(168, 48);
  hold(g, TreasureGame::go_right, rng);
  CHECK(g.x() == 224);  // door 0 at column 5 (x 240..287): blocked once x + 16 >= 240
  CHECK_FALSE(g.can_go_right());
  CHECK(g.can_go_left());
  g.set_value(door0, false, rng);
  CHECK(g.can_go_right());
  hold(g, TreasureGame::go_right, rng);
  CHECK(g.x() == 416);  // the wall at column 9 (x 432..): 416 + 16 = 432
  hold(g, TreasureGame::go_left, rng);
  CHECK(g.x() == 60);  // the wall at column 0: at 60 the probe 60 - 16 = 44 is in it
  // A move that is not available does nothing (but still costs a step).
  CHECK(g.step(TreasureGame::go_left, rng) == -1.0);
  CHECK(g.x() == 60);
}

TEST_CASE("Falling off a ledge lands 2 px above the floor below", "[game]") {
  auto g = exact();
  Rng rng(4);
  g.place_player(100, 193);  // floor 2, left of the hole at column 2 (x 96..143)
  CHECK_FALSE(g.can_fall());  // x - 10 is still over the floor
  g.step(TreasureGame::go_right, rng);
  g.step(TreasureGame::go_right, rng);
  CHECK(g.x() == 108);
  CHECK(g.can_fall());
  for (int i = 0; i < 60 && g.can_fall(); ++i) g.step(TreasureGame::go_up, rng);  // unavailable: gravity only
  CHECK(g.y() == 7 * 48 + 48 - 50);  // floor 3's floor top is 384
  CHECK(g.cell_y() == 7);
  CHECK_FALSE(g.can_fall());
}

TEST_CASE("Interact: lever range 36 px, toggling and its doors; a failed pull only moves the handle", "[game]") {
  auto g = exact();
  Rng rng(5);
  g.place_player(108, 48);  // lever centre x 72: 36 px away is out of range (strict)
  CHECK_FALSE(g.available(TreasureGame::interact));
  g.place_player(107, 48);
  REQUIRE(g.available(TreasureGame::interact));
  g.step(TreasureGame::interact, rng);
  CHECK(g.value(lever));
  CHECK(g.angle(lever) >= 0.85);
  CHECK_FALSE(g.value(door0));  // lever up opens door 0
  g.step(TreasureGame::interact, rng);
  CHECK_FALSE(g.value(lever));
  CHECK(g.value(door0));

  auto stuck = exact(lab, 0.0);
  stuck.place_player(80, 48);
  double before = stuck.angle(lever);
  stuck.step(TreasureGame::interact, rng);
  CHECK_FALSE(stuck.value(lever));
  CHECK(stuck.value(door0));
  CHECK(stuck.angle(lever) != before);
  CHECK(stuck.angle(lever) <= 0.15);

  // The default 0.8: about four pulls in five flip the lever.
  TreasureGame noisy(parse_map(lab, "lab"), GameConfig{.toggle_probability = 0.8, .start_noise = false});
  noisy.reset(rng);
  noisy.place_player(80, 48);
  int flips = 0;
  for (int i = 0; i < 2000; ++i) {
    bool v = noisy.value(lever);
    noisy.step(TreasureGame::interact, rng);
    flips += noisy.value(lever) != v;
  }
  CHECK(flips > 1520);
  CHECK(flips < 1680);
}

TEST_CASE("Interact picks up the key and gold; the bolt needs the key and opens its door", "[game]") {
  auto g = exact();
  Rng rng(6);
  const int dim = 8;
  REQUIRE(g.state_dim() == dim);
  g.place_player(8 * 48 + 24 - 24, 193);  // key centre (408, 216), player centre (384, 217): 24.02 px
  CHECK_FALSE(g.available(TreasureGame::interact));
  g.place_player(8 * 48 + 24 - 23, 193);
  REQUIRE(g.available(TreasureGame::interact));
  g.step(TreasureGame::interact, rng);
  CHECK(g.place(key) == ItemPlace::bag);
  CHECK(g.object_x(key) == 9 * 48);  // first bag slot: bottom-right cell
  CHECK(g.object_y(key) == 8 * 48);
  CHECK_FALSE(g.available(TreasureGame::interact));  // nothing left in range

  g.place_player(5 * 48 + 24, 334);  // at the bolt, key in the bag
  REQUIRE(g.available(TreasureGame::interact));
  g.step(TreasureGame::interact, rng);
  CHECK_FALSE(g.value(bolt));
  CHECK(g.state()(5) == 0.0);
  CHECK(g.place(key) == ItemPlace::used);
  CHECK(g.object_x(key) == -48);
  CHECK(g.bag().empty());
  CHECK_FALSE(g.value(door1));  // the bolt opened the door in front of the gold
  CHECK_FALSE(g.available(TreasureGame::interact));  // an open bolt is not a target

  g.place_player(7 * 48 + 24, 334);
  g.step(TreasureGame::interact, rng);
  CHECK(g.place(gold) == ItemPlace::bag);
  CHECK(g.object_x(gold) == 9 * 48);  // the key left the bag, so the gold takes the first slot
  CHECK_FALSE(g.goal_reached());
  g.place_player(168, 23);
  CHECK(g.goal_reached());  // body centre on row 0
  g.place_player(168, 24);
  CHECK_FALSE(g.goal_reached());

  auto fresh = exact();
  fresh.place_player(5 * 48 + 24, 334);
  CHECK_FALSE(fresh.available(TreasureGame::interact));  // no key, no bolt
}

TEST_CASE("Interact acts on the nearest object in range", "[game]") {
  const char* two = R"([grid]
//L/////
/....../
////////
[objects]
lever 1 1 up
key 2 1
gold 5 1
)";
  auto g = exact(two);
  Rng rng(7);
  g.place_player(100, 48);  // lever 28 px away, key 20 px away
  CHECK(g.interact_target() == 1);
  g.place_player(90, 48);  // lever 18 px, key 30 px (out of range)
  CHECK(g.interact_target() == 0);
  g.place_player(100, 48);
  g.step(TreasureGame::interact, rng);
  CHECK(g.place(1) == ItemPlace::bag);
  CHECK(g.value(0));  // the lever was not pulled
}

TEST_CASE("Noisy moves are 2, 3 or 4 px with probability 1/4, 1/2, 1/4", "[game]") {
  TreasureGame g(parse_map(lab, "lab"), GameConfig{.start_noise = false});
  Rng rng(8);
  g.reset(rng);
  std::map<int, int> counts;
  const int n = 8000;
  for (int i = 0; i < n; ++i) {
    g.place_player(100, 193);
    g.step(TreasureGame::go_right, rng);
    ++counts[g.x() - 100];
  }
  REQUIRE(counts.size() == 3);
  CHECK(counts[2] / double(n) == Approx(0.25).margin(0.02));
  CHECK(counts[3] / double(n) == Approx(0.50).margin(0.02));
  CHECK(counts[4] / double(n) == Approx(0.25).margin(0.02));
}

TEST_CASE("The same seed gives the same episode; another seed another", "[game]") {
  auto run = [](std::uint64_t seed) {
    TreasureGame g(parse_map(lab, "lab"));
    Rng rng(seed);
    g.reset(rng);
    std::vector<double> trace;
    for (int t = 0; t < 3000; ++t) {
      std::vector<int> avail;
      for (int p = 0; p < 5; ++p)
        if (g.available(p)) avail.push_back(p);
      if (avail.empty()) break;
      g.step(avail[rng() % avail.size()], rng);
      auto s = g.state();
      trace.insert(trace.end(), s.data(), s.data() + s.size());
    }
    return trace;
  };
  auto a = run(42), b = run(42), c = run(43);
  CHECK(a == b);
  CHECK(a != c);
}

TEST_CASE("available_mask agrees with available()", "[game]") {
  TreasureGame g(parse_map(lab, "lab"));
  Rng rng(9);
  g.reset(rng);
  for (int t = 0; t < 2000; ++t) {
    std::uint32_t mask = 0;
    for (int p = 0; p < 5; ++p) mask |= g.available(p) ? 1u << p : 0u;
    REQUIRE(mask == g.available_mask());
    if (mask == 0) break;
    int p;
    do p = static_cast<int>(rng() % 5); while (!(mask >> p & 1));
    g.step(p, rng);
  }
}

}  // namespace test_game
