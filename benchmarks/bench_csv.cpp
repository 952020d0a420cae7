// Loading the published reference dataset (both CSV files), reported as time and MB/s.
#include <benchmark/benchmark.h>

#include <dpa/core/csv.hpp>

#include "reference_data.hpp"

static void BM_ReadReferenceDataset(benchmark::State& state) {
  auto dir = dpa::bench::treasure_game_data(state);
  if (!dir) return;
  auto t = *dir / "transitions.csv", i = *dir / "initiation.csv";
  auto bytes = std::filesystem::file_size(t) + std::filesystem::file_size(i);
  for (auto _ : state) {
    auto data = dpa::csv::read_dataset(t, i);
    benchmark::DoNotOptimize(data.transitions.size());
  }
  state.SetBytesProcessed(static_cast<std::int64_t>(state.iterations() * bytes));
}
BENCHMARK(BM_ReadReferenceDataset)->Unit(benchmark::kMillisecond)->MinTime(2.0);

static void BM_ReadTransitions(benchmark::State& state) {
  auto dir = dpa::bench::treasure_game_data(state);
  if (!dir) return;
  auto t = *dir / "transitions.csv";
  for (auto _ : state) benchmark::DoNotOptimize(dpa::csv::read_transitions(t).size());
  state.SetBytesProcessed(static_cast<std::int64_t>(state.iterations() * std::filesystem::file_size(t)));
}
BENCHMARK(BM_ReadTransitions)->Unit(benchmark::kMillisecond);

static void BM_ReadInitiation(benchmark::State& state) {
  auto dir = dpa::bench::treasure_game_data(state);
  if (!dir) return;
  auto i = *dir / "initiation.csv";
  for (auto _ : state) benchmark::DoNotOptimize(dpa::csv::read_initiation(i).size());
  state.SetBytesProcessed(static_cast<std::int64_t>(state.iterations() * std::filesystem::file_size(i)));
}
BENCHMARK(BM_ReadInitiation)->Unit(benchmark::kMillisecond);

BENCHMARK_MAIN();
