// A trial of the loop that resumes at its last cycle: run_checkpointed restores the loop and its
// Rng from the sink's checkpoint when there is one, runs the remaining cycles, and hands the runner
// the loop's state with every row but the last. A loop whose policies cannot be saved
// (DiscoverPlanActType::checkpointable is false) runs from cycle 0, as the runner then expects.
#pragma once

#include <string>
#include <type_traits>

#include "dpa/agent/experiment/runner.hpp"
#include "dpa/core/archive.hpp"
#include "dpa/core/types.hpp"

namespace dpa::agent {

// Runs `cycles` cycles of `loop` (a DiscoverPlanActType freshly constructed with the run's
// settings) from `rng` (seeded with the run's seed); record(report) makes each cycle's row. Stops
// early when the sink says so.
template <typename Loop, typename MakeRecord>
void run_checkpointed(Loop& loop, Rng& rng, int cycles, CycleSink& sink, MakeRecord&& record) {
  constexpr bool checkpointable = std::remove_cvref_t<Loop>::checkpointable;
  if constexpr (checkpointable) {
    if (const auto& resume = sink.resume()) {
      ArchiveReader ar(resume->state, "the checkpoint of this trial");
      ar(rng);
      loop.restore_checkpoint(ar);
      if (!ar.done()) ar.corrupt("bytes after the loop's state");
      if (loop.cycles_done() != resume->cycle + 1)
        ar.corrupt(fmt::format("a loop after {} cycles in the checkpoint of cycle {}", loop.cycles_done(), resume->cycle + 1));
    }
  }
  while (loop.cycles_done() < cycles) {
    const auto report = loop.cycle(rng);
    const auto row = record(report);
    bool go_on = true;
    if constexpr (checkpointable) {
      if (sink.checkpoints() && report.cycle + 1 < cycles) {
        ArchiveWriter ar;
        ar(rng);
        loop.save_checkpoint(ar);
        go_on = sink.report(report.cycle, row, ar.bytes());
      } else {
        go_on = sink.report(report.cycle, row);
      }
    } else {
      go_on = sink.report(report.cycle, row);
    }
    if (!go_on) return;
  }
}

}  // namespace dpa::agent
