// Breadth-first search over option executions: the fewest options that take an environment from its
// current state to its goal. Meant for noise-free copies of an environment (to measure a map's
// minimal solution, as Table 2 of the paper counts it) and for hand-plan checks in tests.
#pragma once

#include <cstdint>
#include <deque>
#include <optional>
#include <string>
#include <unordered_map>
#include <vector>

#include "dpa/core/concepts.hpp"
#include "dpa/options/option.hpp"

namespace dpa::options {

struct SearchLimits {
  int max_depth = 64;             // options per plan
  std::size_t max_states = 2'000'000;
  int max_steps = default_max_steps;  // per option
};

struct SearchResult {
  std::optional<std::vector<OptionId>> plan;  // nullopt: no plan within the limits
  std::size_t states = 0;                     // distinct keys reached
  bool exhausted = false;                     // the search ran out of states or depth
};

// `key(env)` names a state: equal keys must mean equivalent futures (e.g. TreasureGame::key()). The
// environment is copied for every expansion, so it should be cheap to copy. Executions that leave
// the key unchanged are not edges. With a stochastic environment the result is one sample of a
// search, not a minimum; pass a noise-free environment.
template <Environment Env, typename KeyFn>
SearchResult shortest_plan(const Env& start, const OptionSet& options, KeyFn key, Rng& rng, SearchLimits limits = {}) {
  struct Node {
    Env env;
    int parent;
    OptionId via;
    int depth;
  };
  SearchResult result;
  std::vector<Node> nodes;
  std::unordered_map<std::string, int> seen;
  nodes.push_back({start, -1, -1, 0});
  seen.emplace(key(start), 0);
  auto plan_to = [&](int n) {
    std::vector<OptionId> plan;
    for (; nodes[static_cast<std::size_t>(n)].parent >= 0; n = nodes[static_cast<std::size_t>(n)].parent)
      plan.push_back(nodes[static_cast<std::size_t>(n)].via);
    return std::vector<OptionId>(plan.rbegin(), plan.rend());
  };
  if (start.goal_reached()) {
    result.plan = std::vector<OptionId>{};
    result.states = 1;
    return result;
  }
  for (std::size_t head = 0; head < nodes.size(); ++head) {
    if (nodes[head].depth >= limits.max_depth) { result.exhausted = true; continue; }
    for (OptionId id = 0; static_cast<std::size_t>(id) < options.size(); ++id) {
      const Option& o = options[id];
      if (!can_execute(nodes[head].env, o)) continue;
      Env next = nodes[head].env;
      run(next, o, rng, limits.max_steps, nullptr, nullptr);
      auto [it, inserted] = seen.emplace(key(next), static_cast<int>(nodes.size()));
      if (!inserted) continue;
      int depth = nodes[head].depth + 1;
      bool goal = next.goal_reached();
      nodes.push_back({std::move(next), static_cast<int>(head), id, depth});
      if (goal) {
        result.plan = plan_to(static_cast<int>(nodes.size() - 1));
        result.states = seen.size();
        return result;
      }
      if (nodes.size() >= limits.max_states) {
        result.exhausted = true;
        result.states = seen.size();
        return result;
      }
    }
  }
  result.states = seen.size();
  return result;
}

}  // namespace dpa::options
