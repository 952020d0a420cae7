// Where the tests find the published reference dataset: $DPA_REFERENCE_DATA, else the shared folder
// beside the checkout. Tests that need it skip with a message when it is absent (a fresh clone has none).
#pragma once

#include <cstdlib>
#include <filesystem>
#include <optional>
#include <string>

#include <catch2/catch.hpp>

namespace dpa::test {

inline std::filesystem::path reference_data_root() {
  if (const char* env = std::getenv("DPA_REFERENCE_DATA"); env && *env) return env;
  return DPA_REFERENCE_DATA_DIR;
}

// The folder of the Treasure Game run, or nullopt (after a WARN that says why the test is skipped).
inline std::optional<std::filesystem::path> treasure_game_data() {
  auto dir = reference_data_root() / "s2s-treasure-game";
  if (std::filesystem::exists(dir / "transitions.csv") && std::filesystem::exists(dir / "initiation.csv")) return dir;
  WARN("SKIPPED: the reference dataset is absent at " << dir.string()
                                                      << " (set DPA_REFERENCE_DATA to the folder that holds s2s-treasure-game/)");
  return std::nullopt;
}

}  // namespace dpa::test
