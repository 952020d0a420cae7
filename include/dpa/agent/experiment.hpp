// The experiment grid runner: domains × strategies × trials × cycles, generic over a callable that
// runs one trial and reports each cycle. Trials run in parallel; every cycle's row lands in a CSV that
// is rewritten atomically, so an interrupted grid (Ctrl-C, a killed job) resumes where it stopped.
//
// The pieces, each usable alone:
//   experiment/grid.hpp     Grid, Run, run_seed, Shard, runs_of, grid.txt (parse_grid, read_grid)
//   experiment/results.hpp  CycleRecord, Results (CSV), read_results, merge_results
//   experiment/runner.hpp   run_grid, CycleSink, RunnerConfig, RunnerSummary
//   experiment/summary.hpp  wilson_interval, summarize
//   experiment/checkpoint.hpp  run_checkpointed: a loop's trial that resumes at its last cycle
#pragma once

#include "dpa/agent/experiment/checkpoint.hpp"
#include "dpa/agent/experiment/grid.hpp"
#include "dpa/agent/experiment/results.hpp"
#include "dpa/agent/experiment/runner.hpp"
#include "dpa/agent/experiment/summary.hpp"
