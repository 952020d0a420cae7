// The Treasure Game's speed: primitive steps (the original Python game runs ~90,000 per second),
// option executions, and one Collect_Data of domain 5 (4 episodes x 800 options, Table 2).
#include <dpa/envs/treasure_game/domains.hpp>
#include <dpa/envs/treasure_game/game.hpp>
#include <dpa/options/discovery.hpp>
#include <dpa/options/explore.hpp>
#include <dpa/options/search.hpp>

#include <benchmark/benchmark.h>

namespace tg = dpa::envs::treasure_game;
namespace opt = dpa::options;
using dpa::envs::TreasureGame;

// A random walk over the available primitives (the availability test is part of every step, as in
// discovery); a reset every 200 steps keeps the walk spread over the map.
static void BM_PrimitiveStep(benchmark::State& state) {
  TreasureGame game(tg::domain(static_cast<int>(state.range(0))));
  dpa::Rng rng(1);
  game.reset(rng);
  std::int64_t n = 0;
  for (auto _ : state) {
    auto mask = game.available_mask();
    int p = 0;
    if (mask == 0 || (++n % 200) == 0) {
      game.reset(rng);
      continue;
    }
    // The k-th set bit for a random k: no branch on a distribution object.
    int k = static_cast<int>(rng() % static_cast<unsigned>(__builtin_popcount(mask)));
    for (auto m = mask; ; m &= m - 1) {
      if (k-- == 0) { p = __builtin_ctz(m); break; }
    }
    benchmark::DoNotOptimize(game.step(p, rng));
  }
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK(BM_PrimitiveStep)->Arg(3)->Arg(5);

static void BM_AvailableMask(benchmark::State& state) {
  TreasureGame game(tg::domain(5));
  dpa::Rng rng(2);
  game.reset(rng);
  for (auto _ : state) benchmark::DoNotOptimize(game.available_mask());
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK(BM_AvailableMask);

static opt::OptionSet discovered(int domain, std::uint64_t seed) {
  TreasureGame game(tg::domain(domain));
  dpa::Rng rng(seed);
  opt::OptionSet set;
  opt::discover(game, set, {.episodes = 1, .steps = 200}, rng);
  return set;
}

static void BM_CollectDomain5(benchmark::State& state) {
  TreasureGame game(tg::domain(5));
  auto options = discovered(5, 1);
  dpa::Rng rng(3);
  std::int64_t steps = 0, rows = 0;
  for (auto _ : state) {
    opt::CollectStats st;
    auto data = opt::collect(game, options, {.episodes = 4, .steps = 800}, rng, {}, &st);
    steps += st.primitive_steps;
    rows += data.transitions.size();
    benchmark::DoNotOptimize(data);
  }
  state.counters["options"] = static_cast<double>(options.size());
  state.counters["primitive_steps"] = benchmark::Counter(static_cast<double>(steps), benchmark::Counter::kAvgIterations);
  state.counters["transitions"] = benchmark::Counter(static_cast<double>(rows), benchmark::Counter::kAvgIterations);
}
BENCHMARK(BM_CollectDomain5)->Unit(benchmark::kMillisecond);

static void BM_DiscoverDomain3(benchmark::State& state) {
  TreasureGame game(tg::domain(3));
  dpa::Rng rng(4);
  for (auto _ : state) {
    opt::OptionSet set;
    opt::discover(game, set, {.episodes = 1, .steps = 200}, rng);
    benchmark::DoNotOptimize(set);
  }
}
BENCHMARK(BM_DiscoverDomain3)->Unit(benchmark::kMicrosecond);

static void BM_MinimalSolution(benchmark::State& state) {
  TreasureGame game(tg::domain(static_cast<int>(state.range(0))),
                    {.toggle_probability = 1.0, .fixed_step = 3, .start_noise = false});
  dpa::Rng rng(5);
  game.reset(rng);
  auto options = opt::all_options(game);
  for (auto _ : state) {
    auto r = opt::shortest_plan(game, options, [](const TreasureGame& g) { return g.key(); }, rng);
    benchmark::DoNotOptimize(r);
  }
}
BENCHMARK(BM_MinimalSolution)->Arg(1)->Arg(5)->Unit(benchmark::kMillisecond);

BENCHMARK_MAIN();
