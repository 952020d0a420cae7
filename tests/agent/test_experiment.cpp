#include <dpa/agent/experiment.hpp>

#include <csignal>
#include <filesystem>
#include <fstream>
#include <mutex>
#include <set>
#include <thread>

#include <catch2/catch.hpp>

// The file's own namespace: the layer's test files compile as one translation unit.
namespace test_experiment {

namespace fs = std::filesystem;
using namespace dpa::agent;

namespace {

// A fresh, empty folder under the system's temp dir, removed at the end of the test.
struct TempDir {
  fs::path path;
  explicit TempDir(const std::string& name) {
    path = fs::temp_directory_path() / fmt::format("dpa_test_experiment_{}_{}", name, ::getpid());
    fs::remove_all(path);
  }
  ~TempDir() {
    std::error_code ec;
    fs::remove_all(path, ec);
  }
};

Grid small_grid() {
  Grid g;
  g.domains = {"d1", "d2"};
  g.strategies = {"AB", "GB", "DB"};
  g.trials = 3;
  g.cycles = 4;
  g.seed = 2024;
  g.columns = {"success", "options", "plan"};
  g.settings = "test grid";
  g.build = "abc123";
  return g;
}

// A deterministic stand-in for a DPA trial: its metrics depend on the run's seed and the cycle
// only, like a seeded trial whose results do not depend on scheduling.
struct FakeTrial {
  std::atomic<int>* cycles_run = nullptr;
  int raise_sigint_at_cycle = -1;  // raise SIGINT in this cycle of trial 1 of (d1, GB)
  std::string fail_in_domain{};

  void operator()(const Run& run, CycleSink& sink) const {
    if (run.domain == fail_in_domain && run.trial == 1) throw dpa::Error("boom: the environment broke");
    for (int c = 0; c < run.cycles; ++c) {
      if (cycles_run) ++*cycles_run;
      if (c == raise_sigint_at_cycle && run.domain == "d1" && run.strategy == "GB" && run.trial == 1) std::raise(SIGINT);
      auto r = sink.record();
      r.set("success", (run.seed >> c) % 3 == 0).set("options", c + 2).set("plan", fmt::format("1:(go_left,go_up) x{}", c));
      if (!sink.report(c, r)) return;
    }
  }
};

std::string read(const fs::path& p) { return dpa::agent::detail::read_text(p); }

}  // namespace

TEST_CASE("Run seeds derive from names, not grid positions", "[experiment]") {
  const auto s = run_seed(7, "domain3", "DB", 4);
  CHECK(s == run_seed(7, "domain3", "DB", 4));
  CHECK(s != run_seed(7, "domain3", "DB", 5));
  CHECK(s != run_seed(7, "domain3", "GB", 4));
  CHECK(s != run_seed(8, "domain3", "DB", 4));
  // the same run has the same seed in a grid that has more domains
  Grid a = small_grid(), b = small_grid();
  b.domains = {"d0", "d1", "d2"};
  auto ra = runs_of(a), rb = runs_of(b);
  REQUIRE(ra.size() == 18);
  REQUIRE(rb.size() == 27);
  CHECK(ra[0].domain == "d1");
  CHECK(rb[9].domain == "d1");
  CHECK(ra[0].seed == rb[9].seed);
  std::set<std::uint64_t> distinct;
  for (const auto& r : rb) distinct.insert(r.seed);
  CHECK(distinct.size() == rb.size());
}

TEST_CASE("Shards parse, slice the grid round-robin and cover it exactly once", "[experiment]") {
  CHECK(Shard::parse("2/5").index == 2);
  CHECK(Shard::parse("2/5").count == 5);
  CHECK_THROWS_WITH(Shard::parse("0/5"), Catch::Contains("1 <= k <= n"));
  CHECK_THROWS_WITH(Shard::parse("6/5"), Catch::Contains("1 <= k <= n"));
  CHECK_THROWS_WITH(Shard::parse("2"), Catch::Contains("expected k/n"));
  CHECK_THROWS_WITH(Shard::parse("a/b"), Catch::Contains("whole numbers"));
  const Grid g = small_grid();
  std::multiset<int> seen;
  for (int k = 1; k <= 4; ++k)
    for (const auto& r : runs_of(g, {k, 4})) seen.insert(r.index);
  CHECK(seen.size() == 18);
  CHECK(std::set<int>(seen.begin(), seen.end()).size() == 18);
}

TEST_CASE("Bad grids are refused with the field named", "[experiment]") {
  Grid g = small_grid();
  g.cycles = 0;
  CHECK_THROWS_WITH(g.validate(), Catch::Contains("cycles = 0"));
  g = small_grid();
  g.domains = {"d1", "d1"};
  CHECK_THROWS_WITH(g.validate(), Catch::Contains("'d1' is listed twice"));
  g = small_grid();
  g.columns = {"cycle"};
  CHECK_THROWS_WITH(g.validate(), Catch::Contains("reserved"));
  g = small_grid();
  g.strategies = {"a,b"};
  CHECK_THROWS_WITH(g.validate(), Catch::Contains("comma"));
  g = small_grid();
  g.build = "abc\n123";
  CHECK_THROWS_WITH(g.validate(), Catch::Contains("build must be one line"));
  // the sidecar round-trips, and one without a build line (written before builds were recorded) reads
  const Grid back = parse_grid(small_grid().describe(), "grid.txt");
  CHECK(back.describe() == small_grid().describe());
  CHECK(back.build == "abc123");
  g = small_grid();
  g.build.clear();
  CHECK(g.describe().find("build:") == std::string::npos);
  CHECK(parse_grid(g.describe(), "grid.txt").build.empty());
  // a sidecar whose lines end in CR LF (edited on Windows) reads the same; a bad number is named
  std::string crlf;
  for (char c : small_grid().describe()) crlf += c == '\n' ? std::string("\r\n") : std::string(1, c);
  CHECK(parse_grid(crlf, "grid.txt").describe() == small_grid().describe());
  std::string bad_seed = small_grid().describe();
  bad_seed.replace(bad_seed.find("seed: 2024"), 10, "seed: 20x4");
  CHECK_THROWS_WITH(parse_grid(bad_seed, "grid.txt"), Catch::Contains("'seed' is not a number: '20x4'"));
}

TEST_CASE("An interrupted and resumed experiment writes the same results as one run straight through",
          "[experiment]") {
  const Grid g = small_grid();
  TempDir straight("straight"), resumed("resumed");

  auto whole = run_grid(g, FakeTrial{}, {.out = straight.path, .threads = 2});
  CHECK(whole.complete());
  CHECK_FALSE(whole.interrupted);
  CHECK(whole.rows_written == 18 * 4);
  const auto expected = read(straight.path / "results.csv");
  // header + one row per cycle, in grid order, the comma-holding plan quoted
  CHECK(std::count(expected.begin(), expected.end(), '\n') == 1 + 72);
  CHECK(expected.starts_with("domain,strategy,trial,seed,cycle,success,options,plan\nd1,AB,0,"));
  CHECK(expected.find("\"1:(go_left,go_up) x3\"") != std::string::npos);

  // The same grid on one thread gives the same bytes (no dependence on scheduling).
  {
    TempDir serial("serial");
    run_grid(g, FakeTrial{}, {.out = serial.path, .threads = 1});
    CHECK(read(serial.path / "results.csv") == expected);
  }

  // Ctrl-C during a cycle: the runner stops after the cycles in progress and keeps every row so far.
  // One thread, so that the interruption leaves runs for the second run to be interrupted in (with two,
  // the other worker could finish every other run first).
  auto first = run_grid(g, FakeTrial{.raise_sigint_at_cycle = 2}, {.out = resumed.path, .threads = 1});
  CHECK(first.interrupted);
  CHECK(first.rows_written > 0);
  CHECK(first.rows_written < 72);
  const auto partial = read(resumed.path / "results.csv");
  CHECK(partial != expected);
  CHECK(dpa::agent::detail::sigint_flag().load());  // the handler ran (and was removed again)

  // A second interruption through the stop flag, then a clean finish.
  std::atomic<bool> stop{false};
  std::atomic<int> cycles_run{0};
  auto second = run_grid(
      g, FakeTrial{&cycles_run},
      {.out = resumed.path, .threads = 1, .stop = &stop, .on_cycle = [&](const Run&, int) { if (cycles_run > 6) stop = true; }});
  CHECK(second.interrupted);
  CHECK(second.rows_resumed == first.rows_written);

  std::atomic<int> last_cycles{0};
  long long done_at_start = -1;
  auto third = run_grid(g, FakeTrial{&last_cycles},
                        {.out = resumed.path, .threads = 2, .on_start = [&](long long done, long long) { done_at_start = done; }});
  CHECK(third.complete());
  CHECK_FALSE(third.interrupted);
  CHECK(done_at_start == first.rows_written + second.rows_written);
  CHECK(third.runs_skipped > 0);
  CHECK(last_cycles.load() < 72);  // complete runs were not run again
  CHECK(read(resumed.path / "results.csv") == expected);

  // Running a complete grid again does nothing.
  std::atomic<int> none{0};
  auto again = run_grid(g, FakeTrial{&none}, {.out = resumed.path});
  CHECK(none.load() == 0);
  CHECK(again.rows_written == 0);
  CHECK(again.complete());
}

TEST_CASE("Resuming into a folder that holds another grid's results is refused", "[experiment]") {
  TempDir dir("refuse");
  run_grid(small_grid(), FakeTrial{}, {.out = dir.path, .threads = 2});
  const auto before = read(dir.path / "results.csv");
  Grid other = small_grid();
  other.trials = 5;
  CHECK_THROWS_WITH(run_grid(other, FakeTrial{}, {.out = dir.path}),
                    Catch::Contains("holds the results of another grid") && Catch::Contains("trials differ"));
  other = small_grid();
  other.settings = "dpa_steps=800";
  CHECK_THROWS_WITH(run_grid(other, FakeTrial{}, {.out = dir.path}),
                    Catch::Contains("its settings differ; settings there 'test grid', here 'dpa_steps=800'"));
  // every field that differs is named, not only the first
  other.trials = 5;
  other.build = "fedcba";
  CHECK_THROWS_WITH(run_grid(other, FakeTrial{}, {.out = dir.path}),
                    Catch::Contains("its trials, settings and build differ") &&
                        Catch::Contains("build there abc123, here fedcba"));
  // the same grid run by other code: its model may differ, so its rows must not join these
  other = small_grid();
  other.build = "0123abcd-dirty.55aa";
  CHECK_THROWS_WITH(run_grid(other, FakeTrial{}, {.out = dir.path}),
                    Catch::Contains("another build (abc123, this program is 0123abcd-dirty.55aa)"));
  CHECK(read(dir.path / "results.csv") == before);

  // results without a description are not resumed into either
  fs::remove(dir.path / "grid.txt");
  CHECK_THROWS_WITH(run_grid(small_grid(), FakeTrial{}, {.out = dir.path}), Catch::Contains("no grid.txt"));

  // a results file whose rows do not fit the grid is named with its line
  TempDir bad("bad_rows");
  fs::create_directories(bad.path);
  dpa::agent::detail::write_atomically(bad.path / "grid.txt", small_grid().describe());
  dpa::agent::detail::write_atomically(bad.path / "results.csv",
                                       "domain,strategy,trial,seed,cycle,success,options,plan\nd9,AB,0,1,0,1,2,x\n");
  CHECK_THROWS_WITH(run_grid(small_grid(), FakeTrial{}, {.out = bad.path}),
                    Catch::Contains("results.csv:2") && Catch::Contains("domain 'd9' is not in the grid"));
}

TEST_CASE("Shards merged give the whole grid's results", "[experiment]") {
  const Grid g = small_grid();
  TempDir whole("whole"), shards("shards"), merged("merged");
  run_grid(g, FakeTrial{}, {.out = whole.path, .threads = 2});
  for (int k = 1; k <= 3; ++k) {
    auto s = run_grid(g, FakeTrial{}, {.out = shards.path, .shard = {k, 3}, .threads = 1});
    CHECK(s.complete());
    CHECK(s.rows_total == 6 * 4);
    CHECK(fs::exists(shards.path / fmt::format("results-{}-of-3.csv", k)));
  }
  auto m = merge_results({shards.path}, merged.path);
  CHECK(m.rows == 72);
  CHECK(m.incomplete_runs.empty());
  CHECK(read(merged.path / "results.csv") == read(whole.path / "results.csv"));
  CHECK(read(merged.path / "grid.txt") == read(whole.path / "grid.txt"));

  // two shards only: the merge says which runs are missing
  TempDir part("part");
  auto m2 = merge_results({shards.path / "results-1-of-3.csv", shards.path / "results-3-of-3.csv"}, part.path);
  CHECK(m2.rows == 48);
  CHECK(m2.incomplete_runs.size() == 6);

  // shards of different grids do not merge
  TempDir foreign("foreign");
  Grid other = g;
  other.seed = 1;
  run_grid(other, FakeTrial{}, {.out = foreign.path, .shard = {2, 3}});
  TempDir out("merge_refused");
  CHECK_THROWS_WITH(merge_results({shards.path / "results-1-of-3.csv", foreign.path / "results-2-of-3.csv"}, out.path),
                    Catch::Contains("belongs to another grid"));
  CHECK_FALSE(fs::exists(out.path / "results.csv"));
}

TEST_CASE("Shards of another slicing are refused, not computed again beside them", "[experiment]") {
  const Grid g = small_grid();
  TempDir whole("slicing_whole"), thirds("slicing_thirds");
  run_grid(g, FakeTrial{}, {.out = whole.path, .threads = 1});
  CHECK_THROWS_WITH(run_grid(g, FakeTrial{}, {.out = whole.path, .shard = {1, 2}, .threads = 1}),
                    Catch::Contains("holds results.csv") && Catch::Contains("a run without --shard") &&
                        Catch::Contains("this is shard 1/2"));
  CHECK_FALSE(fs::exists(whole.path / "results-1-of-2.csv"));
  run_grid(g, FakeTrial{}, {.out = thirds.path, .shard = {1, 3}, .threads = 1});
  run_grid(g, FakeTrial{}, {.out = thirds.path, .shard = {2, 3}, .threads = 1});  // same n: one folder
  CHECK_THROWS_WITH(run_grid(g, FakeTrial{}, {.out = thirds.path, .shard = {2, 4}, .threads = 1}),
                    Catch::Contains("-of-3.csv, the results of shard") && Catch::Contains("this is shard 2/4"));
  CHECK_THROWS_WITH(run_grid(g, FakeTrial{}, {.out = thirds.path, .threads = 1}),
                    Catch::Contains("the results of shard") && Catch::Contains("this is a run without --shard"));
}

TEST_CASE("Merging two runs of one shard ignores their wall times, nothing else", "[experiment]") {
  Grid g = small_grid();
  g.columns = {"success", "time_total"};
  TempDir a("times_a"), b("times_b"), c("times_c"), out("times_out"), refused("times_refused");
  const auto header = std::string("domain,strategy,trial,seed,cycle,success,time_total\n");
  const auto seed = std::to_string(g.seed_of("d1", "AB", 0));
  for (const auto* dir : {&a, &b, &c}) {
    fs::create_directories(dir->path);
    dpa::agent::detail::write_atomically(dir->path / "grid.txt", g.describe());
  }
  dpa::agent::detail::write_atomically(a.path / "results.csv", header + "d1,AB,0," + seed + ",0,1,12.5\n");
  dpa::agent::detail::write_atomically(b.path / "results.csv", header + "d1,AB,0," + seed + ",0,1,13.25\n");
  dpa::agent::detail::write_atomically(c.path / "results.csv", header + "d1,AB,0," + seed + ",0,0,12.5\n");
  const auto m = merge_results({a.path, b.path}, out.path);
  CHECK(m.rows == 1);
  CHECK(read(out.path / "results.csv").find(",12.5\n") != std::string::npos);  // the first run's time
  CHECK_THROWS_WITH(merge_results({a.path, c.path}, refused.path),
                    Catch::Contains("two different rows") && Catch::Contains("column success: 1 and 0"));
  CHECK_FALSE(fs::exists(refused.path / "results.csv"));
}

TEST_CASE("A failing trial stops the grid with the run named and keeps the rows written", "[experiment]") {
  TempDir dir("failing");
  CHECK_THROWS_WITH(run_grid(small_grid(), FakeTrial{.fail_in_domain = "d2"}, {.out = dir.path, .threads = 1}),
                    Catch::Contains("run domain=d2 strategy=AB trial=1") && Catch::Contains("boom"));
  auto r = read_results(dir.path);
  CHECK(r.size() >= 3 * 3 * 4);  // all of d1 ran before (one thread, grid order)
}

TEST_CASE("Trials side by side share the cores for their OpenMP loops", "[experiment]") {
  const unsigned hw = std::max(1u, std::thread::hardware_concurrency());
  const dpa::ThreadLimit wide(static_cast<int>(2 * hw + 3));  // the caller's cap, not a trial's share
  for (int threads : {1, 2}) {
    TempDir dir(fmt::format("share{}", threads));
    std::mutex mutex;
    std::set<int> caps;
    auto trial = [&](const Run& run, CycleSink& sink) {
      {
        std::lock_guard lock(mutex);
        caps.insert(dpa::ThreadLimit::current());
      }
      FakeTrial{}(run, sink);
    };
    run_grid(small_grid(), trial, {.out = dir.path, .threads = threads});
#ifdef _OPENMP
    // One trial at a time runs on the caller's thread, under the caller's cap.
    const int expected = threads == 1 ? static_cast<int>(2 * hw + 3) : std::max(1, static_cast<int>(hw) / threads);
#else
    const int expected = 1;
#endif
    CHECK(caps == std::set<int>{expected});
  }
}

TEST_CASE("Trials that report cycles out of order or set unknown columns fail clearly", "[experiment]") {
  TempDir dir("order");
  auto skipper = [](const Run&, CycleSink& sink) {
    auto r = sink.record();
    r.set("success", 1).set("options", 1).set("plan", "");
    sink.report(1, r);
  };
  CHECK_THROWS_WITH(run_grid(small_grid(), skipper, {.out = dir.path, .threads = 1}), Catch::Contains("in order"));
  Grid g = small_grid();
  CycleRecord rec(g.columns);
  CHECK_THROWS_WITH(rec.set("nope", 1), Catch::Contains("no column 'nope'"));
  rec.set("success", 1);
  CHECK_THROWS_WITH(rec.values(), Catch::Contains("column 'options' was not set"));
}

TEST_CASE("Wilson intervals and per-cycle summaries", "[experiment]") {
  auto [lo0, hi0] = wilson_interval(0, 10);
  CHECK(lo0 == Approx(0.0).margin(1e-12));
  CHECK(hi0 == Approx(0.2775).epsilon(1e-3));
  auto [lo5, hi5] = wilson_interval(5, 10);
  CHECK(lo5 == Approx(0.2366).epsilon(1e-3));
  CHECK(hi5 == Approx(0.7634).epsilon(1e-3));
  auto [lo10, hi10] = wilson_interval(10, 10);
  CHECK(lo10 == Approx(0.7225).epsilon(1e-3));
  CHECK(hi10 == Approx(1.0));

  TempDir dir("summary");
  const Grid g = small_grid();
  run_grid(g, FakeTrial{}, {.out = dir.path, .threads = 2});
  const auto r = read_results(dir.path);
  const auto s = summarize(r, "success");
  REQUIRE(s.size() == 2);
  REQUIRE(s[0].size() == 3);
  REQUIRE(s[0][0].size() == 4);
  for (int d = 0; d < 2; ++d)
    for (int st = 0; st < 3; ++st)
      for (int c = 0; c < 4; ++c) {
        int k = 0;
        for (int t = 0; t < 3; ++t) k += (run_seed(g.seed, g.domains[d], g.strategies[st], t) >> c) % 3 == 0;
        const auto& cell = s[d][st][c];
        CHECK(cell.trials == 3);
        CHECK(cell.mean == Approx(k / 3.0));
        CHECK(cell.low <= cell.mean);
        CHECK(cell.high >= cell.mean);
      }
  CHECK_THROWS_WITH(summarize(r, "plan"), Catch::Contains("not a number"));
}

TEST_CASE("Two experiments of the same runs are compared cycle by cycle", "[experiment]") {
  TempDir dir_a("compare_a"), dir_b("compare_b"), dir_c("compare_c");
  const Grid ga = small_grid();
  run_grid(ga, FakeTrial{}, {.out = dir_a.path, .threads = 2});
  // b: other settings, and a trial that differs from FakeTrial in two places only
  Grid gb = small_grid();
  gb.settings = "another setting";
  gb.domains = {"d2", "d1"};  // paired by name, not by position
  auto changed = [](const Run& run, CycleSink& sink) {
    for (int c = 0; c < run.cycles; ++c) {
      bool success = (run.seed >> c) % 3 == 0;
      int options = c + 2;
      if (run.domain == "d1" && run.strategy == "GB" && run.trial == 1 && c == 2) success = !success;
      if (run.domain == "d2" && run.strategy == "DB" && run.trial == 0 && c == 3) options = 99;
      auto r = sink.record();
      r.set("success", success).set("options", options).set("plan", "p");
      if (!sink.report(c, r)) return;
    }
  };
  run_grid(gb, changed, {.out = dir_b.path, .threads = 2});
  const auto cells = compare_paired(read_results(dir_a.path), read_results(dir_b.path), "success", {"options"});
  REQUIRE(cells.size() == 6);
  CHECK(cells[0].domain == "d1");  // the first experiment's order
  CHECK(cells[0].strategy == "AB");
  const bool flipped_was_success = (run_seed(ga.seed, "d1", "GB", 1) >> 2) % 3 == 0;
  for (const auto& cell : cells) {
    INFO(cell.domain << " " << cell.strategy);
    CHECK(cell.runs == 3);
    CHECK(cell.cycles == 12);
    const bool flipped = cell.domain == "d1" && cell.strategy == "GB";
    CHECK(cell.gained == (flipped && !flipped_was_success ? 1 : 0));
    CHECK(cell.lost == (flipped && flipped_was_success ? 1 : 0));
    CHECK(cell.succeeded_b - cell.succeeded_a == cell.gained - cell.lost);
    if (flipped) CHECK((flipped_was_success ? cell.lost_at : cell.gained_at) == std::vector<std::pair<int, int>>{{1, 2}});
    CHECK(cell.alike == (cell.domain == "d2" && cell.strategy == "DB" ? 11 : 12));
    CHECK(cell.trials_better == (flipped && !flipped_was_success ? 1 : 0));
    CHECK(cell.trials_worse == (flipped && flipped_was_success ? 1 : 0));
    CHECK(cell.sign_test_p == Approx(1.0));  // one trial of three differs: no evidence
  }
  // the sign test: 9 of 9 differing trials one way gives 2/512; 5 against 4 is no evidence
  CHECK(sign_test(9, 0) == Approx(2.0 / 512));
  CHECK(sign_test(0, 9) == Approx(2.0 / 512));
  CHECK(sign_test(8, 2) == Approx(2.0 * (1 + 10 + 45) / 1024));
  CHECK(sign_test(5, 4) == Approx(1.0));
  CHECK(sign_test(0, 0) == Approx(1.0));

  // another experiment seed: the same names are other runs, so nothing pairs
  Grid gc = small_grid();
  gc.seed = 7;
  run_grid(gc, FakeTrial{}, {.out = dir_c.path, .threads = 2});
  CHECK_THROWS_WITH(compare_paired(read_results(dir_a.path), read_results(dir_c.path), "success"),
                    Catch::Contains("no run in common"));
  CHECK_THROWS_WITH(compare_paired(read_results(dir_a.path), read_results(dir_b.path), "success", {"nope"}),
                    Catch::Contains("column 'nope' is not in both"));
}

}  // namespace test_experiment
