// Benchmarks of the skills-to-symbols abstraction on the published Treasure Game data: partitioning,
// effects, preconditions and the whole build, each with 1 and 2 OpenMP threads. The build reports
// its per-stage wall times as counters (seconds).
//
// `bench_abstraction --chain DIR [--threads N] [--keep A] [--reuse G] [--separate-feasibility]`: the chain of one
// run's builds instead (the last flag: PreconditionConfig::separate_feasibility on). DIR
// holds `treasure_game run --save-data`'s transitions.csv, initiation.csv and cycles.csv; for every
// cycle's prefix of the data it builds the model from scratch and from the previous cycle's model
// (settings reuse, and the preconditions kept where they label A of the new data right: --keep A,
// by default the programs' 0.99; --keep 0 refits every changed partition; a partition searches its
// settings again once its data grew by G since the last search, by default the programs' 0.25), each chain
// in a process of its own, and prints the two build times side by side with the peak memory of each
// process, and each model's prequential fidelity: scored on the next cycle's new data, as the loop does.
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <string_view>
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
#include <dpa/agent/fidelity.hpp>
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

// The chain's settings: --threads, --keep and --reuse (defaults: the programs').
struct ChainSettings {
  int threads = 2;
  double keep = 0, reuse = 0;
  bool separate_feasibility = false;
};

// The programs' model rules (the recommended presets), which the loop's builds use, with the
// chain's settings in place of the preset's.
dpa::Abstraction chain_abstraction(const ChainSettings& s) {
  auto config = dpa::AbstractionConfig::recommended();
  config.threads = s.threads;
  config.precondition.keep_agreement = s.keep;
  config.precondition.reuse_growth = s.reuse;
  config.precondition.separate_feasibility = s.separate_feasibility;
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

// The rows of `d` from prefix `from` up to prefix `p` (from the start: a prefix).
dpa::csv::Dataset prefix_of(const dpa::csv::Dataset& d, Prefix p, Prefix from = {}) {
  const auto& t = d.transitions;
  const auto& in = d.initiation;
  dpa::csv::Dataset out{dpa::TransitionData(t.state_dim(), t.mask_tolerance()), dpa::InitiationData(in.state_dim())};
  for (dpa::Index r = from.transitions; r < p.transitions; ++r)
    out.transitions.append(t.option(r), t.state(r), t.next_state(r), t.reward(r), t.episode(r), t.done(r), t.goal(r),
                           t.next_options(r));
  for (dpa::Index r = from.initiation; r < p.initiation; ++r) out.initiation.append(in.state(r), in.option(r), in.feasible(r));
  return out;
}

// One chain in a child process: its build seconds per cycle (and the kept and reused
// preconditions) as lines on a pipe, its peak resident memory from wait4.
struct ChainResult {
  std::vector<std::string> lines;
  long peak_kib = 0;
  bool ok = false;
};
ChainResult run_chain(const dpa::csv::Dataset& data, const std::vector<Prefix>& cycles, bool incremental,
                      const ChainSettings& settings) {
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
      const auto abstraction = chain_abstraction(settings);
      std::optional<dpa::Abstraction::Model> previous;
      for (std::size_t c = 0; c < cycles.size(); ++c) {
        const auto d = prefix_of(data, cycles[c]);
        dpa::Rng rng(c + 1);
        auto model = abstraction.build(d.initiation, d.transitions, rng, incremental && previous ? &*previous : nullptr);
        const auto& r = model.report();
        // Prequential fidelity: the model scored on the next cycle's new rows, over the options its data ran.
        dpa::agent::ModelFidelity f;
        if (c + 1 < cycles.size()) {
          const auto next = prefix_of(data, cycles[c + 1], cycles[c]);
          dpa::OptionId known = 0;
          for (dpa::Index t = 0; t < d.transitions.size(); ++t) known = std::max(known, d.transitions.option(t) + 1);
          f = dpa::agent::score_model(model, next.initiation, next.transitions, known);
        }
        std::fprintf(out, "%.3f %d %d %zu %.3f %.3f %.3f %.3f %ld %ld %ld %ld %ld %ld %.6f\n", r.seconds.total,
                     r.preconditions_kept, r.preconditions_reused, model.actions().size(), r.seconds.precondition_refit,
                     r.seconds.precondition_searched, r.seconds.operators, r.seconds.partition,
                     static_cast<long>(f.feasible_rows), static_cast<long>(f.feasible_predicted),
                     static_cast<long>(f.infeasible_rows), static_cast<long>(f.infeasible_predicted),
                     static_cast<long>(f.transitions_grounded), static_cast<long>(f.top1_hits), f.log_probability_sum);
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

// One build of a chain as its child printed it.
struct ChainBuild {
  double seconds = 0, refit = 0, search = 0, operators = 0, partitions = 0, log_probability = 0;
  int kept = 0, reused = 0;
  long actions = 0, feasible = 0, feasible_predicted = 0, infeasible = 0, infeasible_predicted = 0, grounded = 0,
       top1 = 0;
  bool parse(const std::string& line) {
    return std::sscanf(line.c_str(), "%lf %d %d %ld %lf %lf %lf %lf %ld %ld %ld %ld %ld %ld %lf", &seconds, &kept, &reused,
                       &actions, &refit, &search, &operators, &partitions, &feasible, &feasible_predicted, &infeasible,
                       &infeasible_predicted, &grounded, &top1, &log_probability) == 15;
  }
};

// Prequential fidelity pooled over builds: precondition balanced accuracy, effect top-1, mean ln p.
struct PooledFidelity {
  long feasible = 0, feasible_predicted = 0, infeasible = 0, infeasible_predicted = 0, grounded = 0, top1 = 0;
  double log_probability = 0;
  void add(const ChainBuild& b) {
    feasible += b.feasible, feasible_predicted += b.feasible_predicted, infeasible += b.infeasible;
    infeasible_predicted += b.infeasible_predicted, grounded += b.grounded, top1 += b.top1;
    log_probability += b.log_probability;
  }
  std::string text() const {
    const auto r = [](double a, double b) { return b > 0 ? a / b : std::nan(""); };
    const double bal = (r(feasible_predicted, feasible) + r(infeasible - infeasible_predicted, infeasible)) / 2;
    return fmt::format("{:.3f} {:.3f} {:6.3f}", bal, r(top1, grounded), r(log_probability, grounded));
  }
};

int chain_main(const std::filesystem::path& dir, const ChainSettings& settings) {
  const auto data = dpa::csv::read_dataset(dir / "transitions.csv", dir / "initiation.csv");
  const auto cycles = read_cycles(dir / "cycles.csv");
  fmt::print("chain of {} builds on {} ({} threads, keep {}, reuse {}{}): from scratch, then incremental\n",
             cycles.size(), dir.string(), settings.threads, settings.keep, settings.reuse,
             settings.separate_feasibility ? ", separate feasibility" : "");
  const auto scratch = run_chain(data, cycles, false, settings);
  const auto incremental = run_chain(data, cycles, true, settings);
  // Per incremental build also where its time went: the refitted and the searched preconditions (their
  // tasks' seconds, summed over threads), and the operators and partitions (wall seconds). Fidelity:
  // precondition balanced accuracy, effect top-1 and mean ln p on the next cycle's new data.
  fmt::print("{:>5} {:>12} {:>11} | {:>9} {:>7} {:>19} | {:>9} {:>5} {:>6} {:>7} {:>19} | {:>7} {:>8} {:>9} {:>10}\n",
             "cycle", "transitions", "initiation", "scratch s", "actions", "fidelity", "incr. s", "kept", "reused",
             "actions", "fidelity", "refit s", "search s", "operators", "partitions");
  double sum_s = 0, sum_i = 0, search_i = 0;
  PooledFidelity pooled_s, pooled_i;
  bool parsed = true;
  for (std::size_t c = 0; c < cycles.size(); ++c) {
    ChainBuild s, i;
    if (c < scratch.lines.size()) parsed = s.parse(scratch.lines[c]) && parsed;
    if (c < incremental.lines.size()) parsed = i.parse(incremental.lines[c]) && parsed;
    PooledFidelity one_s, one_i;
    one_s.add(s), one_i.add(i), pooled_s.add(s), pooled_i.add(i);
    sum_s += s.seconds, sum_i += i.seconds, search_i += i.search;
    fmt::print("{:>5} {:>12} {:>11} | {:>9.2f} {:>7} {:>19} | {:>9.2f} {:>5} {:>6} {:>7} {:>19} | {:>7.2f} {:>8.2f} "
               "{:>9.2f} {:>10.2f}\n",
               c + 1, cycles[c].transitions, cycles[c].initiation, s.seconds, s.actions,
               c + 1 < cycles.size() ? one_s.text() : "", i.seconds, i.kept, i.reused, i.actions,
               c + 1 < cycles.size() ? one_i.text() : "", i.refit, i.search, i.operators, i.partitions);
  }
  fmt::print("total build seconds: from scratch {:.1f}, incremental {:.1f} (searches {:.1f} task-s)\n", sum_s, sum_i,
             search_i);
  fmt::print("fidelity pooled over the chain (balanced accuracy, top-1, ln p): from scratch {}, incremental {}\n",
             pooled_s.text(), pooled_i.text());
  fmt::print("peak resident memory: from scratch {:.0f} MiB, incremental {:.0f} MiB\n", scratch.peak_kib / 1024.0,
             incremental.peak_kib / 1024.0);
  if (!parsed) std::fprintf(stderr, "bench_abstraction --chain: a build's line did not parse\n");
  return scratch.ok && incremental.ok && parsed ? 0 : 1;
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
      bool separate = false;
      for (int j = 1; j < argc; ++j) {
        const std::string_view a = argv[j];
        if (a == "--chain" || a == "--threads" || a == "--keep" || a == "--reuse") ++j;
        else if (a == "--separate-feasibility") separate = true;
        else {
          std::fprintf(stderr, "bench_abstraction --chain: unknown argument %s\n", argv[j]);
          return 2;
        }
      }
      try {
        return chain_main(argv[k + 1], {static_cast<int>(threads), keep, reuse, separate});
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
