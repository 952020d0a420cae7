#include <dpa/envs/treasure_game/render.hpp>

#include <dpa/envs/treasure_game/domains.hpp>
#include <dpa/options/option.hpp>

#include <catch2/catch.hpp>

#include <string>

// The file's own namespace: the layer's test files compile as one translation unit.
namespace test_render {

using dpa::Rng;
using dpa::envs::TreasureGame;
namespace tg = dpa::envs::treasure_game;
namespace opt = dpa::options;

namespace {
std::size_t count(const std::string& s, const std::string& needle) {
  std::size_t n = 0;
  for (auto p = s.find(needle); p != std::string::npos; p = s.find(needle, p + 1)) ++n;
  return n;
}
}  // namespace

TEST_CASE("ASCII shows the grid, the objects and the player", "[render]") {
  auto text = tg::ascii(tg::domain(1));
  INFO(text);
  // Row 0: the player on the home ladder; row 1: the lever (down); row 4: gold and the closed door.
  CHECK(text.rfind("//@///////////\n/v   /////////\n", 0) == 0);
  CHECK(text.find("////L/////////\n/$D  /////////\n") != std::string::npos);  // shaft foot, gold, door
  CHECK(text.find("player x=120 y=0 cell=(2, 0) bag=0\n") != std::string::npos);
}

TEST_CASE("The map SVG has the canvas of the grid and one shape per object", "[render]") {
  auto m = tg::domain(3);
  auto s = tg::render(m).str();
  CHECK(s.find("width=\"672\" height=\"624\"") != std::string::npos);
  CHECK(s.find("<title>domain-3</title>") != std::string::npos);
  CHECK(count(s, "<title>door ") == 2);
  CHECK(count(s, "<title>lever ") == 1);
  CHECK(count(s, "<title>bolt ") == 1);
  CHECK(count(s, "rx=\"5\"") == 1);  // the player
  CHECK(count(s, "<svg x=") == 2);   // key and gold
}

TEST_CASE("A state vector decodes to the snapshot of the game that produced it", "[render]") {
  TreasureGame g(tg::domain(5), {.toggle_probability = 1.0});
  Rng rng(3);
  g.reset(rng);
  opt::OptionSet options;
  auto plan = opt::parse_plan(g, options, std::string(tg::domain_plans[4]));
  for (std::size_t k = 0; k < plan.size(); ++k) {
    opt::execute(g, options[plan[k]], rng);
    auto a = tg::snapshot(g);
    auto b = tg::snapshot_of_state(g.map(), g.state());
    INFO("after option " << k << "\n" << tg::ascii(g));
    CHECK(a.x == b.x);
    CHECK(a.y == b.y);
    for (std::size_t i = 0; i < a.objects.size(); ++i) {
      CHECK(a.objects[i].value == b.objects[i].value);  // doors recomputed through the links
      CHECK(a.objects[i].x == b.objects[i].x);
      CHECK(a.objects[i].y == b.objects[i].y);
      CHECK(a.objects[i].place == b.objects[i].place);
    }
  }
  CHECK(g.goal_reached());
  CHECK_THROWS_AS(tg::snapshot_of_state(g.map(), dpa::State::Zero(3)), dpa::Error);
}

TEST_CASE("Sample overlays draw one faint player per state", "[render]") {
  TreasureGame g(tg::domain(2));
  Rng rng(4);
  dpa::Points states(g.state_dim(), 3);
  for (int j = 0; j < 3; ++j) {
    g.reset(rng);
    states.col(j) = g.state();
  }
  auto s = tg::render_samples(g.map(), states).str();
  CHECK(count(s, "rx=\"5\"") == 3);
  CHECK(count(s, "opacity=\"0.5\"") == 3);
  CHECK(count(s, "opacity=\"0.3333333333333333\"") == 3);
}

TEST_CASE("A recorded run animates with one value per kept frame and shows its labels", "[render]") {
  tg::RecordingGame g(TreasureGame(tg::domain(1), {.toggle_probability = 1.0}));
  Rng rng(5);
  g.reset(rng);
  g.clear();
  opt::OptionSet options;
  auto plan = opt::parse_plan(g, options, std::string(tg::domain_plans[0]));
  int steps = 0;
  for (auto id : plan) {
    g.label(options[id].name(g));
    steps += opt::execute(g, options[id], rng).steps;
  }
  REQUIRE(g.goal_reached());
  CHECK(g.frames().size() == static_cast<std::size_t>(steps) + 1);
  CHECK(g.labels().size() == plan.size());
  auto s = tg::render_animation(g.map(), g.frames(), g.labels(), {.stride = 2}).str();
  auto kept = (g.frames().size() + 1) / 2 + ((g.frames().size() - 1) % 2 ? 1 : 0);
  auto start = s.find("<animate attributeName=\"x\" values=\"");
  REQUIRE(start != std::string::npos);
  auto values = s.substr(start, s.find('"', start + 36) - start);
  CHECK(count(values, ";") + 1 == kept);
  CHECK(count(s, "(go_down,{})") == 2);
  CHECK(s.find("keyTimes=") != std::string::npos);
  CHECK_THROWS_AS(tg::render_animation(g.map(), std::span<const tg::Snapshot>{}), dpa::Error);
}

}  // namespace test_render
