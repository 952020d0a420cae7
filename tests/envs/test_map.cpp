#include <dpa/envs/treasure_game/map.hpp>

#include <catch2/catch.hpp>

#include <string>

// The file's own namespace: the layer's test files compile as one translation unit.
namespace test_map {

using dpa::envs::treasure_game::Map;
using dpa::envs::treasure_game::ObjectKind;
using dpa::envs::treasure_game::parse_map;
using dpa::envs::treasure_game::Tile;

namespace {

const char* const small_map = R"(# a comment
name small
toggle_probability 0.5
[grid]
///L////
/....../
//////L/
//////L/
/....../
////////
[objects]
lever 1 1 up
key 2 4
bolt 4 4 locked
gold 5 1
door 3 1 closed
[links]
lever 0 up -> door 0 closed
lever 0 down -> door 0 open
bolt 0 unlocked -> door 0 open
)";

// The message of the dpa::Error thrown by parsing `text`, or "" if it parses.
std::string error_of(const std::string& text) {
  try {
    parse_map(text, "test.map");
  } catch (const dpa::Error& e) {
    return e.what();
  }
  return "";
}

std::string with_grid_line(int row, const std::string& replacement) {
  std::string text = small_map;
  auto pos = text.find("[grid]\n") + 7;
  for (int r = 0; r < row; ++r) pos = text.find('\n', pos) + 1;
  auto end = text.find('\n', pos);
  return text.replace(pos, end - pos, replacement);
}

}  // namespace

TEST_CASE("A map text parses into grid, objects and links", "[map]") {
  Map m = parse_map(small_map, "small");
  CHECK(m.name == "small");
  CHECK(m.toggle_probability == 0.5);
  CHECK(m.width == 8);
  CHECK(m.height == 6);
  CHECK(m.tile(3, 0) == Tile::ladder);
  CHECK(m.tile(0, 0) == Tile::wall);
  CHECK(m.tile(1, 1) == Tile::open);
  CHECK(m.tile(-1, 0) == Tile::wall);  // outside the grid reads as wall
  CHECK(m.start_cx == 3);
  CHECK(m.start_cy == 0);
  REQUIRE(m.objects.size() == 5);
  CHECK(m.objects[0].kind == ObjectKind::lever);
  CHECK(m.objects[0].value);
  CHECK(m.objects[4].kind == ObjectKind::door);
  CHECK(m.objects[4].kind_index == 0);
  CHECK(m.count(ObjectKind::door) == 1);
  REQUIRE(m.links.size() == 3);
  CHECK(m.links[2].source == 2);
  CHECK_FALSE(m.links[2].source_value);
  CHECK(m.links[2].target == 4);
  CHECK_FALSE(m.links[2].target_value);
}

TEST_CASE("to_text writes a map that parses back to the same map", "[map]") {
  Map m = parse_map(small_map, "small");
  Map again = parse_map(m.to_text(), "again");
  CHECK(again.to_text() == m.to_text());
  CHECK(again.tiles == m.tiles);
  CHECK(again.links.size() == m.links.size());
}

TEST_CASE("The reference spelling (handle, True/False, six-word links) is accepted", "[map]") {
  std::string text = R"([grid]
////L/////////
/          ///
//////////L///
/    /////L///
/            /
//////////////
[objects]
door 9 1 True
handle 1 1 True
handle 12 4 False
gold 11 4
[links]
handle 0 True door 0 True
handle 1 False handle 0 True
)";
  Map m = parse_map(text, "reference");
  CHECK(m.count(ObjectKind::lever) == 2);
  CHECK(m.objects[0].value);  // closed
  CHECK(m.links[1].source == 2);
  CHECK(m.links[1].target == 1);
}

TEST_CASE("Map errors name the input, the line, the column and the fault", "[map]") {
  // Line numbers: the grid starts on line 5 of small_map.
  SECTION("unknown character") {
    auto e = error_of(with_grid_line(1, "/..x.../"));
    CHECK(e.find("test.map:6:4:") != std::string::npos);
    CHECK(e.find("unknown grid character 'x'") != std::string::npos);
  }
  SECTION("ragged row") {
    auto e = error_of(with_grid_line(2, "//////L"));
    CHECK(e.find("test.map:7:") != std::string::npos);
    CHECK(e.find("7 characters") != std::string::npos);
  }
  SECTION("object on a wall") {
    std::string text = small_map;
    text.replace(text.find("key 2 4"), 7, "key 2 3");
    auto e = error_of(text);
    CHECK(e.find("test.map:13:") != std::string::npos);
    CHECK(e.find("on a wall") != std::string::npos);
  }
  SECTION("link to a missing door") {
    std::string text = small_map;
    text.replace(text.find("bolt 0 unlocked -> door 0"), 25, "bolt 0 unlocked -> door 3");
    auto e = error_of(text);
    CHECK(e.find("test.map:20:") != std::string::npos);
    CHECK(e.find("missing door 3") != std::string::npos);
  }
  SECTION("unreachable start: the first open cell is not a ladder on row 0") {
    auto e = error_of(with_grid_line(0, "///.////"));
    CHECK(e.find("unreachable start") != std::string::npos);
    CHECK(e.find("test.map:5:4:") != std::string::npos);
  }
  SECTION("an object no path reaches") {
    auto e = error_of(with_grid_line(2, "////////"));  // removes the ladder between the floors
    CHECK(e.find("unreachable") != std::string::npos);
  }
  SECTION("bad values and words") {
    std::string text = small_map;
    text.replace(text.find("lever 1 1 up"), 12, "lever 1 1 open");
    CHECK(error_of(text).find("'open' is not a lever state") != std::string::npos);
    text = small_map;
    text.replace(text.find("gold 5 1"), 8, "gold 5 x");
    CHECK(error_of(text).find("'x' is not a number") != std::string::npos);
    text = small_map;
    text.replace(text.find("gold 5 1"), 8, "gold 50 1");
    CHECK(error_of(text).find("outside the 8 x 6 grid") != std::string::npos);
    CHECK(error_of("[grid]\n").find("no [grid]") != std::string::npos);
  }
  SECTION("a map file that does not exist") {
    CHECK_THROWS_AS(dpa::envs::treasure_game::load_map("/nonexistent/dpa.map"), dpa::Error);
  }
}

}  // namespace test_map
