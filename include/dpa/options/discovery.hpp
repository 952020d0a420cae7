// Option discovery (Algorithm 2 of the Discover-Plan-Act paper): random walks over primitives that
// name an option o(a_p, a_t) after the primitive a_t that became available while a_p was repeated.
// New options are appended to an OptionSet, so ids handed out earlier never change.
#pragma once

#include <bit>
#include <cstdint>
#include <optional>
#include <vector>

#include "dpa/core/concepts.hpp"
#include "dpa/core/error.hpp"
#include "dpa/core/random.hpp"
#include "dpa/core/types.hpp"
#include "dpa/options/option.hpp"

namespace dpa::options {

// What d_steps counts. Algorithm 2 increments T once per selection of a_p (each selection runs a_p
// until it stops); the paper's experiments speak of "d_steps primitive actions". Both are offered;
// selections is the default because it is what the algorithm says.
enum class DiscoveryBudget { selections, primitive_steps };

struct DiscoveryConfig {
  int episodes = 1;    // d_eps
  int steps = 200;     // d_steps, in the unit of `budget`
  DiscoveryBudget budget = DiscoveryBudget::selections;
  int max_steps = default_max_steps;  // cap of one a_p run (tau_max)
};

struct DiscoveryStats {
  int new_options = 0;
  int selections = 0;         // a_p choices
  std::int64_t primitive_steps = 0;
  int plan_executed = 0;      // options of the exploration plan that ran
  int plan_skipped = 0;       // ... that could not run when their turn came (skipped, as the paper's runner)
};

// Runs d_eps episodes: reset, execute the exploration plan open-loop (its ids index `options`), then
// the random walk of Algorithm 2. Each selection draws a_p uniformly among the available primitives
// and repeats it until a_p is no longer available or some other primitive becomes available (a
// rising edge between consecutive steps; the first such primitive in index order names a_t). If the
// state changed, o(a_p, a_t) (or o(a_p, {}) when nothing new appeared) is added to `options`. A
// one-shot primitive (env.one_shot(i), the Treasure Game's interact) runs once and is always named
// (a_p, {}), since its option ends after one step whatever a_t would be. Returns the number of new
// options. An episode ends early if no primitive is available.
template <Environment Env>
int discover(Env& env, OptionSet& options, const DiscoveryConfig& config, Rng& rng,
             const std::vector<OptionId>& exploration_plan = {}, DiscoveryStats* stats = nullptr) {
  detail::check_primitive_count(env);
  if (config.episodes < 0 || config.steps < 0 || config.max_steps < 1)
    fail("discover: episodes ({}) and steps ({}) must be >= 0 and max_steps ({}) >= 1", config.episodes, config.steps,
         config.max_steps);
  for (OptionId id : exploration_plan) options.at(id);  // an id outside the set is the caller's error
  DiscoveryStats local;
  DiscoveryStats& st = stats ? *stats : local;
  const auto before = options.size();
  const bool count_primitives = config.budget == DiscoveryBudget::primitive_steps;
  std::vector<int> available;
  for (int ep = 0; ep < config.episodes; ++ep) {
    env.reset(rng);
    for (OptionId id : exploration_plan) {
      const Option& o = options[id];
      if (!can_execute(env, o)) { ++st.plan_skipped; continue; }
      st.primitive_steps += run(env, o, rng, config.max_steps, nullptr, nullptr);
      ++st.plan_executed;
    }
    long budget_used = 0;
    while (budget_used < config.steps) {
      std::uint64_t avail = detail::available_mask(env);
      if (avail == 0) break;
      available.clear();
      for (int p = 0; p < env.primitive_count(); ++p)
        if (avail >> p & 1) available.push_back(p);
      const int a_p = available[static_cast<std::size_t>(uniform_below(rng, available.size()))];
      const State s = env.state();
      const std::uint64_t self = std::uint64_t{1} << a_p;
      const bool once = detail::one_shot(env, a_p);
      std::uint64_t prev = avail, fresh = 0;
      int steps = 0;
      while ((prev & self) && steps < config.max_steps) {
        env.step(a_p, rng);
        ++steps;
        ++st.primitive_steps;
        std::uint64_t now = detail::available_mask(env);
        fresh = now & ~prev & ~self;
        prev = now;
        if (count_primitives) ++budget_used;
        if (fresh != 0 || once || (count_primitives && budget_used >= config.steps)) break;
      }
      ++st.selections;
      if (!count_primitives) ++budget_used;
      if (env.state() != s) {
        Option o{a_p, std::nullopt};
        if (fresh != 0 && !once) o.terminator = std::countr_zero(fresh);
        options.add(o);
      }
    }
  }
  st.new_options += static_cast<int>(options.size() - before);
  return static_cast<int>(options.size() - before);
}

}  // namespace dpa::options
