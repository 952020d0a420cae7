// Benchmarks of the skills-to-symbols abstraction on the published Treasure Game data: partitioning,
// effects, preconditions and the whole build, each with 1 and 2 OpenMP threads. The build reports
// its per-stage wall times as counters (seconds).
#include <optional>

#ifdef _OPENMP
#include <omp.h>
#endif

#include <benchmark/benchmark.h>

#include <dpa/abstraction/abstraction.hpp>
#include <dpa/core/csv.hpp>

#include "reference_data.hpp"

namespace {

// Every parallel loop, the learners' included, runs with the benchmark's thread count.
void set_threads(benchmark::State& state) {
#ifdef _OPENMP
  omp_set_num_threads(static_cast<int>(state.range(0)));
#else
  (void)state;
#endif
}

const dpa::csv::Dataset* dataset(benchmark::State& state) {
  set_threads(state);
  static std::optional<dpa::csv::Dataset> data;
  if (!data) {
    auto dir = dpa::bench::treasure_game_data(state);
    if (!dir) return nullptr;
    data = dpa::csv::read_dataset(*dir / "transitions.csv", *dir / "initiation.csv");
  }
  return &*data;
}

void BM_Partition(benchmark::State& state) {
  const auto* d = dataset(state);
  if (!d) return;
  const dpa::learn::Dbscan dbscan;
  for (auto _ : state) {
    auto parts = dpa::abstraction::partition_all(d->transitions, dbscan, {}, nullptr, static_cast<int>(state.range(0)));
    benchmark::DoNotOptimize(parts.data());
  }
}
BENCHMARK(BM_Partition)->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond)->UseRealTime();

void BM_Effects(benchmark::State& state) {
  const auto* d = dataset(state);
  if (!d) return;
  const auto parts = dpa::abstraction::partition_all(d->transitions, dpa::learn::Dbscan{});
  const dpa::learn::GaussianKde kde;
  for (auto _ : state) {
    std::vector<std::vector<dpa::abstraction::Effect<dpa::learn::GaussianKde>>> effects(parts.size());
    dpa::abstraction::parallel_for(static_cast<dpa::Index>(parts.size()), static_cast<int>(state.range(0)), [&](dpa::Index i) {
      dpa::Rng rng(static_cast<std::uint64_t>(i));
      effects[static_cast<std::size_t>(i)] = dpa::abstraction::learn_effects(d->transitions, parts[static_cast<std::size_t>(i)], kde, rng);
    });
    benchmark::DoNotOptimize(effects.data());
  }
}
BENCHMARK(BM_Effects)->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond)->UseRealTime();

void BM_Build(benchmark::State& state) {
  const auto* d = dataset(state);
  if (!d) return;
  dpa::AbstractionConfig config;
  config.threads = static_cast<int>(state.range(0));
  dpa::abstraction::BuildReport::Timings sum;
  for (auto _ : state) {
    dpa::Rng rng(0);
    auto model = dpa::Abstraction(config).build(d->initiation, d->transitions, rng);
    const auto& t = model.report().seconds;
    sum.partition += t.partition;
    sum.precondition += t.precondition;
    sum.effect += t.effect;
    sum.symbols += t.symbols;
    sum.operators += t.operators;
    sum.goal += t.goal;
    state.counters["actions"] = static_cast<double>(model.actions().size());
    state.counters["symbols"] = static_cast<double>(model.symbol_count());
  }
  const double n = static_cast<double>(state.iterations());
  state.counters["partition_s"] = sum.partition / n;
  state.counters["precondition_s"] = sum.precondition / n;
  state.counters["effect_s"] = sum.effect / n;
  state.counters["symbols_s"] = sum.symbols / n;
  state.counters["operators_s"] = sum.operators / n;
  state.counters["goal_s"] = sum.goal / n;
}
BENCHMARK(BM_Build)->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond)->UseRealTime()->Iterations(2);

}  // namespace

BENCHMARK_MAIN();
