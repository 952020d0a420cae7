// Checkpoints: a loop restored from one goes on exactly as the original, and the experiment runner
// resumes a stopped trial at its next cycle, also when the stop came between the checkpoint and
// the row, giving the rows of an uninterrupted run.
#include <dpa/abstraction/abstraction.hpp>
#include <dpa/agent/discover_plan_act.hpp>
#include <dpa/agent/experiment.hpp>
#include <dpa/envs/treasure_game/game.hpp>

#include <catch2/catch.hpp>

#include <atomic>
#include <filesystem>
#include <unistd.h>

#include "switch_corridor.hpp"

// The file's own namespace: the layer's test files compile as one translation unit.
namespace test_checkpoint {

namespace fs = std::filesystem;
using namespace dpa::agent;

namespace {

// The corridor with its state saved, so that the loop over it is checkpointable.
struct SavedCorridor : dpa::test::SwitchCorridor {
  template <typename Archive>
  void serialize(Archive& ar) {
    ar(x, on);
  }
};

using Loop = DiscoverPlanActType<SavedCorridor, dpa::Abstraction, dpa::planning::DeterminizedAStar, NoveltyGoalBabbling>;
using PlainLoop = DiscoverPlanActType<dpa::test::SwitchCorridor, dpa::Abstraction, dpa::planning::DeterminizedAStar,
                                      NoveltyGoalBabbling>;
static_assert(Loop::checkpointable);
static_assert(!PlainLoop::checkpointable, "an environment without serialize: no checkpoints, the loop still runs");
static_assert(DiscoverPlanAct<dpa::envs::TreasureGame, DistanceGoalBabbling>::checkpointable,
              "the built-in policies save and restore themselves");

Loop make_loop() {
  SavedCorridor env;
  env.slippery = true;  // executions draw from the stream
  auto config = dpa::test::small_loop_config();
  return Loop(env, dpa::Abstraction(dpa::abstraction::AbstractionConfig::recommended()),
              dpa::planning::DeterminizedAStar::most_likely(), NoveltyGoalBabbling{}, config);
}

// What a cycle reports, without its wall times.
std::string outcome(const CycleReport& r) {
  return fmt::format("{} {} {} {} {} {} {} | {} {} {} | {} {:.17g} {:.17g} {}/{} {}/{} | {:.17g} {:.17g} {}", r.cycle, r.options,
                     r.transitions, r.initiation, r.partitions, r.symbols, r.actions, fmt::join(r.exploration_plan, ","),
                     r.target_attempts, fmt::join(r.target_symbols, ","), fmt::join(r.task_plan, ","),
                     r.task_plan_probability, r.task_option_probability, r.check_successes, r.check_runs, r.replan_successes, r.replan_runs,
                     r.fidelity.precondition_balanced_accuracy(), r.fidelity.effect_top1_accuracy(), r.reach.replays);
}

std::string save(const Loop& loop, const dpa::Rng& rng) {
  dpa::ArchiveWriter ar;
  ar(rng);
  loop.save_checkpoint(ar);
  return ar.take();
}

struct TempDir {
  fs::path path;
  explicit TempDir(const std::string& name)
      : path(fs::temp_directory_path() / fmt::format("dpa_test_checkpoint_{}_{}", name, ::getpid())) {
    fs::remove_all(path);
  }
  ~TempDir() {
    std::error_code ec;
    fs::remove_all(path, ec);
  }
};

}  // namespace

TEST_CASE("checkpoint: a loop restored from a checkpoint goes on exactly as the original", "[checkpoint]") {
  auto original = make_loop();
  dpa::Rng rng(11);
  for (int c = 0; c < 3; ++c) original.cycle(rng);
  REQUIRE(original.model());
  const std::string bytes = save(original, rng);

  auto restored = make_loop();
  dpa::Rng rng2(999);
  dpa::ArchiveReader ar(bytes, "checkpoint");
  ar(rng2);
  restored.restore_checkpoint(ar);
  CHECK(ar.done());
  CHECK(restored.cycles_done() == 3);
  CHECK((save(restored, rng2) == bytes));  // everything saved was restored (compared, not printed: binary)
  REQUIRE(restored.domain());
  CHECK(*restored.domain() == *original.domain());

  for (int c = 3; c < 6; ++c) {
    const auto a = original.cycle(rng), b = restored.cycle(rng2);
    INFO("cycle " << c + 1);
    CHECK(outcome(b) == outcome(a));
  }
  CHECK(*restored.domain() == *original.domain());
}

TEST_CASE("checkpoint: a truncated or foreign loop checkpoint is an error, not a crash", "[checkpoint]") {
  auto loop = make_loop();
  dpa::Rng rng(5);
  for (int c = 0; c < 2; ++c) loop.cycle(rng);
  const std::string bytes = save(loop, rng);
  for (std::size_t cut : {bytes.size() / 3, bytes.size() - 3}) {
    auto other = make_loop();
    dpa::ArchiveReader ar(std::string_view(bytes).substr(0, cut), "trial.bin");
    dpa::Rng r;
    CHECK_THROWS_WITH((ar(r), other.restore_checkpoint(ar)), Catch::Contains("trial.bin"));
  }
  dpa::ArchiveWriter foreign;
  foreign(std::string("something else"));
  auto other = make_loop();
  dpa::ArchiveReader ar(foreign.bytes(), "foreign.bin");
  CHECK_THROWS_WITH(other.restore_checkpoint(ar), Catch::Contains("foreign.bin") && Catch::Contains("not a loop checkpoint"));
}

namespace {

// A checkpointable stand-in for the loop: each cycle draws from the stream and adds to a sum.
struct CountingLoop {
  static constexpr bool checkpointable = true;
  struct Report {
    int cycle;
    double sum;
  };
  std::atomic<int>* computed = nullptr;
  int cycle_ = 0;
  double sum_ = 0;
  int cycles_done() const { return cycle_; }
  Report cycle(dpa::Rng& rng) {
    ++*computed;
    sum_ += dpa::uniform01(rng);
    return {cycle_++, sum_};
  }
  void save_checkpoint(dpa::ArchiveWriter& ar) const { ar(cycle_, sum_); }
  void restore_checkpoint(dpa::ArchiveReader& ar) { ar(cycle_, sum_); }
};

Grid counting_grid() {
  Grid g;
  g.domains = {"d1"};
  g.strategies = {"DB", "NB"};
  g.trials = 2;
  g.cycles = 6;
  g.seed = 3;
  g.columns = {"sum", "time_total"};
  g.settings = "checkpoint test";
  return g;
}

struct CountingTrial {
  std::atomic<int>* computed;
  void operator()(const Run& run, CycleSink& sink) const {
    CountingLoop loop{computed};
    dpa::Rng rng(run.seed);
    run_checkpointed(loop, rng, run.cycles, sink, [&](const CountingLoop::Report& r) {
      auto rec = sink.record();
      rec.set("sum", r.sum).set("time_total", static_cast<double>(computed->load()));  // differs between sessions
      return rec;
    });
  }
};

std::string without_times(const fs::path& folder) {
  auto results = read_results(folder);
  std::string out;
  for (const auto& [key, values] : results.rows()) out += fmt::format("{} {} {} {}: {}\n", key.domain, key.strategy, key.trial, key.cycle, values[0]);
  return out;
}

}  // namespace

TEST_CASE("checkpoint: a trial stopped between its checkpoint and its row resumes at the next cycle with the "
          "rows of an uninterrupted run",
          "[checkpoint][experiment]") {
  const Grid g = counting_grid();
  TempDir straight("straight"), stopped("stopped");
  std::atomic<int> computed{0};
  run_grid(g, CountingTrial{&computed}, {.out = straight.path, .threads = 1, .handle_sigint = false});
  CHECK(computed == 24);
  CHECK_FALSE(fs::exists(straight.path / "checkpoints"));  // removed with the last trial

  // Stop DB trial 1 right after its cycle-3 checkpoint is on disk, before its row is.
  computed = 0;
  auto stop_there = [](const Run& run, int cycle) {
    if (run.strategy == "DB" && run.trial == 1 && cycle == 2) throw dpa::Error("killed");
  };
  CHECK_THROWS_WITH(run_grid(g, CountingTrial{&computed},
                             {.out = stopped.path, .threads = 1, .handle_sigint = false, .after_checkpoint = stop_there}),
                    Catch::Contains("killed"));
  CHECK(computed == 6 + 3);  // DB trial 0, then DB trial 1 up to its third cycle
  const auto checkpoint = stopped.path / "checkpoints" / "d1-DB-trial1.bin";
  REQUIRE(fs::exists(checkpoint));
  CHECK(read_results(stopped.path).cycles_present(0, 0, 1) == 2);  // the row of cycle 3 is not there

  // Resumed: DB trial 1 computes its cycles 4-6 only (cycle 3's row comes from its checkpoint). A
  // checkpoint of another run, put where NB trial 0's would be, is refused by name.
  fs::copy_file(checkpoint, stopped.path / "checkpoints" / "d1-NB-trial0.bin");
  computed = 0;
  CHECK_THROWS_WITH(run_grid(g, CountingTrial{&computed}, {.out = stopped.path, .threads = 1, .handle_sigint = false}),
                    Catch::Contains("d1-NB-trial0.bin") && Catch::Contains("another grid or run"));
  CHECK(computed == 3);
  CHECK_FALSE(fs::exists(checkpoint));  // removed when its trial completed
  fs::remove(stopped.path / "checkpoints" / "d1-NB-trial0.bin");

  computed = 0;
  const auto summary = run_grid(g, CountingTrial{&computed}, {.out = stopped.path, .threads = 2, .handle_sigint = false});
  CHECK(summary.complete());
  CHECK(computed == 12);  // the NB trials
  CHECK(without_times(stopped.path) == without_times(straight.path));
  CHECK_FALSE(fs::exists(stopped.path / "checkpoints"));
}

TEST_CASE("checkpoint: a loop that cannot save its state runs from cycle 0 on resume", "[checkpoint][experiment]") {
  struct PlainTrial {
    std::atomic<int>* computed;
    void operator()(const Run& run, CycleSink& sink) const {
      for (int c = 0; c < run.cycles; ++c) {
        ++*computed;
        auto rec = sink.record();
        rec.set("sum", static_cast<double>(run.seed % 97 + static_cast<std::uint64_t>(c))).set("time_total", 0.0);
        if (!sink.report(c, rec)) return;
      }
    }
  };
  const Grid g = counting_grid();
  TempDir dir("plain");
  std::atomic<int> computed{0};
  std::atomic<bool> stop{false};
  int rows = 0;
  run_grid(g, PlainTrial{&computed},
           {.out = dir.path, .threads = 1, .handle_sigint = false, .stop = &stop, .on_cycle = [&](const Run&, int) {
              if (++rows == 3) stop = true;
            }});
  CHECK_FALSE(fs::exists(dir.path / "checkpoints" / "d1-DB-trial0.bin"));
  computed = 0;
  stop = false;
  CHECK(run_grid(g, PlainTrial{&computed}, {.out = dir.path, .threads = 1, .handle_sigint = false}).complete());
  CHECK(computed == 24);  // trial 0 again from its first cycle, as before checkpoints
}

}  // namespace test_checkpoint
