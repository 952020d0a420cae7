// The five built-in domains of the Discover-Plan-Act paper (Table 1: levers / keys / bolts 1/0/0,
// 0/1/1, 1/1/1, 1/1/1 with a shortcut, 3/1/1). The paper publishes only their tables, so these maps
// are designed to meet them; their minimal solutions are 11, 13, 19, 15 and 31 options (Table 2).
#pragma once

#include <string>
#include <string_view>

#include "dpa/core/error.hpp"
#include "dpa/envs/treasure_game/map.hpp"

namespace dpa::envs::treasure_game {

// All five share the 14 x 13 canvas of the original game (unused areas solid wall), so normalised
// coordinates mean the same everywhere. Floors are one open row separated by two wall rows: with a
// single wall row the 50 px gravity probe of a player climbing off-centre can reach the open rows on
// both sides at once and the climb oscillates forever. Every connection is a ladder (no jump).
//
//   domain 1  lever on the top floor opens the door in front of the treasure. Small on purpose (the
//             paper's "small-sized" domain, which random walks of 4 x 50 options solve): a first
//             design with 12-cell corridors had the same 11-option solution, but random 50-option
//             episodes never reached its goal (0 of 1,200), this one in 26 of 1,200.
//   domain 2  key on the top floor; the bolt below opens the treasure's door. Small for the same
//             reason (random 50-option episodes: 14 of 1,200 reach the goal, 0 with long corridors).
//   domain 3  lever (top floor) opens the middle floor's door; key at the middle floor's left end;
//             bolt and treasure on the bottom floor. Compact as well: random 150-option episodes
//             reach the goal in 19 of 1,200 (the 12-cell-corridor first design: 0 of 1,200).
//   domain 4  domain 3's plan on wide floors, plus a shortcut: a ladder from the middle floor to the treasure's side,
//             behind a lever-driven door, so the key route (17 options) is not the shortest (15).
//   domain 5  lever B (top) opens the door to lever A; lever A opens the way to the key room; the
//             bolt opens the treasure's door and closes the way back; lever C next to the treasure
//             opens the way home on the right.

inline constexpr std::string_view domain_texts[5] = {
R"map(name domain-1
[grid]
//L///////////
/..../////////
////L/////////
////L/////////
/..../////////
//////////////
//////////////
//////////////
//////////////
//////////////
//////////////
//////////////
//////////////
[objects]
lever 1 1 down
gold 1 4
door 2 4 closed
[links]
lever 0 up -> door 0 open
lever 0 down -> door 0 closed
)map",
R"map(name domain-2
[grid]
///L//////////
/.....////////
/////L////////
/////L////////
/.....////////
//////////////
//////////////
//////////////
//////////////
//////////////
//////////////
//////////////
//////////////
[objects]
key 1 1
bolt 3 4 locked
gold 1 4
door 2 4 closed
[links]
bolt 0 unlocked -> door 0 open
)map",
R"map(name domain-3
[grid]
//L///////////
/.....////////
/////L////////
/////L////////
/.....////////
///L//////////
///L//////////
/......///////
//////////////
//////////////
//////////////
//////////////
//////////////
[objects]
lever 1 1 down
key 1 4
bolt 4 7 locked
gold 6 7
door 4 4 closed
door 5 7 closed
[links]
lever 0 up -> door 0 open
lever 0 down -> door 0 closed
bolt 0 unlocked -> door 1 open
)map",
R"map(name domain-4
[grid]
//////L///////
/............/
/////////L////
/////////L////
/............/
////L///////L/
////L///////L/
/............/
//////////////
//////////////
//////////////
//////////////
//////////////
[objects]
lever 2 1 down
key 1 4
bolt 5 7 locked
gold 8 7
door 7 7 closed
door 10 7 closed
[links]
lever 0 up -> door 1 open
lever 0 down -> door 1 closed
bolt 0 unlocked -> door 0 open
)map",
R"map(name domain-5
[grid]
///////L//////
/............/
/////L//////L/
/////L//////L/
/......../.../
/L//////L/L///
/L//////L/L///
/.../..../.../
/////L//////L/
/////L//////L/
/............/
//////////////
//////////////
[objects]
lever 1 1 down
lever 9 1 down
lever 10 10 down
key 3 7
bolt 7 10 locked
gold 9 10
door 3 4 closed
door 3 1 closed
door 8 10 closed
door 6 4 open
door 11 10 closed
[links]
lever 0 up -> door 0 open
lever 0 down -> door 0 closed
lever 1 up -> door 1 open
lever 1 down -> door 1 closed
lever 2 up -> door 4 open
lever 2 down -> door 4 closed
bolt 0 unlocked -> door 2 open
bolt 0 unlocked -> door 3 closed
)map",
};

// The minimal solution length of each domain in options (Table 2 of the paper).
inline constexpr int minimal_solution_length[5] = {11, 13, 19, 15, 31};

// Collect_Data episode length per domain (dpa_steps of Table 2; dpa_eps = 4 for all).
inline constexpr int paper_dpa_steps[5] = {50, 50, 150, 200, 800};

// A shortest hand plan of each domain, in option names (what the option-level search finds).
inline constexpr std::string_view domain_plans[5] = {
    "(go_down,{}) (go_left,{}) (interact,{}) (go_right,{}) (go_down,{}) (go_left,{}) (interact,{}) (go_right,{}) (go_up,{}) (go_left,go_up) (go_up,{})",
    "(go_down,{}) (go_left,{}) (interact,{}) (go_right,{}) (go_down,{}) (go_left,{}) (interact,{}) (go_left,{}) (interact,{}) (go_right,{}) (go_up,{}) (go_left,go_up) (go_up,{})",
    "(go_down,{}) (go_left,{}) (interact,{}) (go_right,{}) (go_down,{}) (go_left,{}) (interact,{}) (go_right,{}) (go_left,go_down) (go_down,{}) (interact,{}) (go_right,{}) (interact,{}) (go_left,go_up) (go_up,{}) (go_right,{}) (go_up,{}) (go_left,go_up) (go_up,{})",
    "(go_down,{}) (go_left,interact) (interact,{}) (go_right,go_down) (go_down,{}) (go_right,{}) (go_down,{}) (go_left,{}) (interact,{}) (go_right,{}) (go_up,{}) (go_left,go_up) (go_up,{}) (go_left,go_up) (go_up,{})",
    "(go_down,{}) (go_right,interact) (interact,{}) (go_left,{}) (interact,{}) (go_right,go_down) (go_down,{}) (go_left,{}) (go_down,{}) (go_right,{}) (interact,{}) (go_left,{}) (go_up,{}) (go_right,{}) (go_down,{}) (go_left,{}) (go_down,{}) (go_right,{}) (interact,{}) (go_right,interact) (interact,{}) (go_right,{}) (interact,{}) (go_right,{}) (go_up,{}) (go_left,{}) (go_up,{}) (go_right,{}) (go_up,{}) (go_left,go_up) (go_up,{})",
};

inline std::string_view domain_text(int n) {
  if (n < 1 || n > 5) fail("treasure_game::domain: there are five domains (1..5), not {}", n);
  return domain_texts[n - 1];
}

// The built-in domain n (1..5).
inline Map domain(int n) { return parse_map(domain_text(n), "domain " + std::to_string(n)); }

}  // namespace dpa::envs::treasure_game
