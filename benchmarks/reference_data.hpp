// Where benchmarks find the published reference dataset ($DPA_REFERENCE_DATA, else ../shared/data).
#pragma once

#include <cstdlib>
#include <filesystem>
#include <optional>

#include <benchmark/benchmark.h>

namespace dpa::bench {

inline std::optional<std::filesystem::path> treasure_game_data(benchmark::State& state) {
  std::filesystem::path root = DPA_REFERENCE_DATA_DIR;
  if (const char* env = std::getenv("DPA_REFERENCE_DATA"); env && *env) root = env;
  auto dir = root / "s2s-treasure-game";
  if (std::filesystem::exists(dir / "transitions.csv")) return dir;
  state.SkipWithError(("reference dataset absent at " + dir.string() + " (set DPA_REFERENCE_DATA)").c_str());
  return std::nullopt;
}

}  // namespace dpa::bench
