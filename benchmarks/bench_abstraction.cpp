// Benchmarks of the skills-to-symbols abstraction on the published Treasure Game data: partitioning,
// effects, preconditions and the whole build, each with 1 and 2 OpenMP threads. The build reports
// its per-stage wall times as counters (seconds).
//
// `bench_abstraction --chain DIR [--threads N] [--keep A] [--reuse G]`: the chain of one run's builds instead. DIR
// holds `treasure_game run --save-data`'s transitions.csv, initiation.csv and cycles.csv; for every
// cycle's prefix of the data it builds the model from scratch and from the previous cycle's model
// (settings reuse, and the preconditions kept where they label A of the new data right: --keep A,
// by default the programs' 0.99; --keep 0 refits every changed partition; a partition searches its
// settings again once its data grew by G since the last search, by default the programs' 0.25),
// each chain in a process of its own, and prints the two build times side by side with the peak
// memory of each process.
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <optional>
#include <sstream>
#include <string>
#include <vector>

#ifdef _OPENMP
#include <omp.h>
#endif

#include <benchmark/benchmark.h>

#include <dpa/abstraction/abstraction.hpp>
#include <dpa/core/csv.hpp>
#include <dpa/learn/precondition_svm.hpp>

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

// The programs' model rules (the recommended presets), which the loop's builds use; `keep` replaces
// the preset's keep_agreement (--keep).
dpa::Abstraction chain_abstraction(int threads, double keep, double reuse) {
  auto config = dpa::AbstractionConfig::recommended();
  config.threads = threads;
  config.precondition.keep_agreement = keep;
  config.precondition.reuse_growth = reuse;
  return dpa::Abstraction(config, dpa::learn::PreconditionSvm(dpa::learn::PreconditionSvmConfig::recommended()));
}

struct Prefix {
  dpa::Index transitions = 0, initiation = 0;
};

// The data size after each cycle, from cycles.csv's transitions and initiation columns.
std::vector<Prefix> read_cycles(const std::filesystem::path& file) {
  std::ifstream in(file);
  if (!in) throw dpa::Error("bench_abstraction --chain: cannot read " + file.string());
  std::string line;
  std::getline(in, line);
  std::vector<std::string> header;
  for (std::stringstream ss(line); std::getline(ss, line, ',');) header.push_back(line);
  const auto column = [&](const char* name) {
    for (std::size_t k = 0; k < header.size(); ++k)
      if (header[k] == name) return k;
    throw dpa::Error(fmt::format("bench_abstraction --chain: {} has no column '{}'", file.string(), name));
  };
  const std::size_t t = column("transitions"), i = column("initiation");
  std::vector<Prefix> out;
  while (std::getline(in, line)) {
    std::vector<std::string> f;
    for (std::stringstream ss(line); std::getline(ss, line, ',');) f.push_back(line);
    if (f.size() != header.size()) throw dpa::Error(fmt::format("bench_abstraction --chain: a short row in {}", file.string()));
    out.push_back({std::stoll(f[t]), std::stoll(f[i])});
  }
  return out;
}

dpa::csv::Dataset prefix_of(const dpa::csv::Dataset& d, Prefix p) {
  const auto& t = d.transitions;
  const auto& in = d.initiation;
  dpa::csv::Dataset out{dpa::TransitionData(t.state_dim(), t.mask_tolerance()), dpa::InitiationData(in.state_dim())};
  for (dpa::Index r = 0; r < p.transitions; ++r)
    out.transitions.append(t.option(r), t.state(r), t.next_state(r), t.reward(r), t.episode(r), t.done(r), t.goal(r),
                           t.next_options(r));
  for (dpa::Index r = 0; r < p.initiation; ++r) out.initiation.append(in.state(r), in.option(r), in.feasible(r));
  return out;
}

// One chain in a child process: its build seconds per cycle (and the kept and reused
// preconditions) as lines on a pipe, its peak resident memory from wait4.
struct ChainResult {
  std::vector<std::string> lines;
  long peak_kib = 0;
  bool ok = false;
};
ChainResult run_chain(const dpa::csv::Dataset& data, const std::vector<Prefix>& cycles, bool incremental, int threads,
                      double keep, double reuse) {
  int fd[2];
  if (pipe(fd) != 0) throw dpa::Error("bench_abstraction --chain: pipe failed");
  std::fflush(stdout);
  const pid_t pid = fork();
  if (pid < 0) throw dpa::Error("bench_abstraction --chain: fork failed");
  if (pid == 0) {
    close(fd[0]);
    FILE* out = fdopen(fd[1], "w");
    int code = 0;
    try {
      const auto abstraction = chain_abstraction(threads, keep, reuse);
      std::optional<dpa::Abstraction::Model> previous;
      for (std::size_t c = 0; c < cycles.size(); ++c) {
        const auto d = prefix_of(data, cycles[c]);
        dpa::Rng rng(c + 1);
        auto model = abstraction.build(d.initiation, d.transitions, rng, incremental && previous ? &*previous : nullptr);
        const auto& r = model.report();
        std::fprintf(out, "%.3f %d %d %zu %.3f %.3f %.3f %.3f\n", r.seconds.total, r.preconditions_kept,
                     r.preconditions_reused, model.actions().size(), r.seconds.precondition_refit,
                     r.seconds.precondition_searched, r.seconds.operators, r.seconds.partition);
        std::fflush(out);
        previous.reset();
        previous.emplace(std::move(model));
      }
    } catch (const std::exception& e) {
      std::fprintf(stderr, "bench_abstraction --chain: %s\n", e.what());
      code = 1;
    }
    std::fclose(out);
    _exit(code);
  }
  close(fd[1]);
  ChainResult result;
  FILE* in = fdopen(fd[0], "r");
  char buf[256];
  while (std::fgets(buf, sizeof buf, in)) result.lines.emplace_back(buf);
  std::fclose(in);
  int status = 0;
  rusage usage{};
  wait4(pid, &status, 0, &usage);
  result.peak_kib = usage.ru_maxrss;
  result.ok = WIFEXITED(status) && WEXITSTATUS(status) == 0;
  return result;
}

int chain_main(const std::filesystem::path& dir, int threads, double keep, double reuse) {
  const auto data = dpa::csv::read_dataset(dir / "transitions.csv", dir / "initiation.csv");
  const auto cycles = read_cycles(dir / "cycles.csv");
  fmt::print("chain of {} builds on {} ({} threads, keep {}, reuse {}): from scratch, then incremental\n", cycles.size(),
             dir.string(), threads, keep, reuse);
  const auto scratch = run_chain(data, cycles, false, threads, keep, reuse);
  const auto incremental = run_chain(data, cycles, true, threads, keep, reuse);
  // Per incremental build also where its time went: the refitted and the searched preconditions (their
  // tasks' seconds, summed over threads), and the operators and partitions (wall seconds).
  fmt::print("{:>5} {:>12} {:>11} | {:>9} {:>11} | {:>9} {:>6} {:>6} {:>11} | {:>7} {:>8} {:>9} {:>10}\n", "cycle",
             "transitions", "initiation", "scratch s", "actions", "incr. s", "kept", "reused", "actions", "refit s",
             "search s", "operators", "partitions");
  double sum_s = 0, sum_i = 0;
  for (std::size_t c = 0; c < cycles.size(); ++c) {
    double ts = 0, ti = 0, x = 0, refit = 0, search = 0, ops = 0, parts = 0;
    int ks = 0, rs = 0, ki = 0, ri = 0;
    std::size_t as = 0, ai = 0;
    if (c < scratch.lines.size())
      std::sscanf(scratch.lines[c].c_str(), "%lf %d %d %zu %lf %lf %lf %lf", &ts, &ks, &rs, &as, &x, &x, &x, &x);
    if (c < incremental.lines.size())
      std::sscanf(incremental.lines[c].c_str(), "%lf %d %d %zu %lf %lf %lf %lf", &ti, &ki, &ri, &ai, &refit, &search,
                  &ops, &parts);
    sum_s += ts, sum_i += ti;
    fmt::print("{:>5} {:>12} {:>11} | {:>9.2f} {:>11} | {:>9.2f} {:>6} {:>6} {:>11} | {:>7.2f} {:>8.2f} {:>9.2f} {:>10.2f}\n",
               c + 1, cycles[c].transitions, cycles[c].initiation, ts, as, ti, ki, ri, ai, refit, search, ops, parts);
  }
  fmt::print("total build seconds: from scratch {:.1f}, incremental {:.1f}\n", sum_s, sum_i);
  fmt::print("peak resident memory: from scratch {:.0f} MiB, incremental {:.0f} MiB\n", scratch.peak_kib / 1024.0,
             incremental.peak_kib / 1024.0);
  return scratch.ok && incremental.ok ? 0 : 1;
}

}  // namespace

int main(int argc, char** argv) {
  for (int k = 1; k < argc; ++k)
    if (std::strcmp(argv[k], "--chain") == 0) {
      if (k + 1 >= argc) {
        std::fprintf(stderr, "bench_abstraction: --chain needs a folder\n");
        return 2;
      }
      // The programs' defaults; each value must parse whole and lie in its range.
      const auto& recommended = dpa::AbstractionConfig::recommended().precondition;
      double threads = 2, keep = recommended.keep_agreement, reuse = recommended.reuse_growth;
      auto number = [&](int j, const char* name, double lo, double hi, double& out) {
        if (std::strcmp(argv[j], name) != 0) return true;
        char* end = nullptr;
        out = std::strtod(argv[j + 1], &end);
        if (end == argv[j + 1] || *end != '\0' || !(out >= lo && out <= hi)) {
          std::fprintf(stderr, "bench_abstraction: %s %s: expected a number in [%g, %g]\n", name, argv[j + 1], lo, hi);
          return false;
        }
        return true;
      };
      for (int j = 1; j + 1 < argc; ++j)
        if (!number(j, "--threads", 1, 256, threads) || !number(j, "--keep", 0, 1, keep) ||
            !number(j, "--reuse", 0, 1e9, reuse))
          return 2;
      if (threads != static_cast<double>(static_cast<int>(threads))) {
        std::fprintf(stderr, "bench_abstraction: --threads %g: expected a whole number\n", threads);
        return 2;
      }
      try {
        return chain_main(argv[k + 1], static_cast<int>(threads), keep, reuse);
      } catch (const std::exception& e) {
        std::fprintf(stderr, "bench_abstraction: %s\n", e.what());
        return 1;
      }
    }
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
