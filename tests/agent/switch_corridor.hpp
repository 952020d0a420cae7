// Test support for the agent tests: a corridor of five cells with a switch in cell 0 that opens a
// door between cells 2 and 3; the task is to reach cell 4. Primitives left, right and press (one
// shot). With `slippery`, a step right goes two cells half the time (a bit of the Rng decides), so
// that executions draw random numbers; otherwise the world is deterministic and draws none.
#pragma once

#include <algorithm>
#include <string>

#include <dpa/agent/discover_plan_act.hpp>
#include <dpa/core/types.hpp>

namespace dpa::test {

struct SwitchCorridor {
  int x = 0;
  bool on = false;
  bool slippery = false;
  dpa::Index state_dim() const { return 2; }
  int primitive_count() const { return 3; }
  std::string primitive_name(int i) const { return i == 0 ? "left" : i == 1 ? "right" : "press"; }
  bool one_shot(int i) const { return i == 2; }
  dpa::State reset(dpa::Rng&) {
    x = 0;
    on = false;
    return state();
  }
  dpa::State state() const { return dpa::State{{x / 4.0, on ? 1.0 : 0.0}}; }
  bool available(int i) const {
    if (i == 0) return x > 0;
    if (i == 1) return x < 4 && (x != 2 || on);
    return x == 0;
  }
  dpa::Scalar step(int i, dpa::Rng& rng) {
    if (i == 0) {
      --x;
    } else if (i == 1) {
      const bool slip = slippery && (rng() & 1U);
      x = std::min(4, x + (slip ? 2 : 1));
    } else {
      on = !on;
    }
    return -1;
  }
  bool goal_reached() const { return x == 4; }
};

// A loop configuration small enough for the corridor: short discovery and collection, few check runs.
inline dpa::agent::DiscoverPlanActConfig small_loop_config() {
  dpa::agent::DiscoverPlanActConfig c;
  c.discovery.steps = 30;
  c.collect.episodes = 4;
  c.collect.steps = 20;
  c.target_attempts = 5;
  c.check_runs = 5;
  c.replan_runs = 5;
  return c;
}

}  // namespace dpa::test
