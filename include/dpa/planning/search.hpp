// The built-in planner: all-outcomes determinization of the PPDDL task, then heuristic search —
// A* with h_max for optimal plans (unit cost: shortest; -log p cost: most likely), or greedy /
// weighted A* with h_FF or h_add for fast satisficing plans — always within an expansion and time
// budget, so that an unsolvable or huge task returns "no plan" promptly instead of hanging a loop.
#pragma once

#include <bit>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <optional>
#include <queue>
#include <string>
#include <vector>

#include "dpa/core/concepts.hpp"
#include "dpa/core/error.hpp"
#include "dpa/core/random.hpp"
#include "dpa/planning/heuristic_memo.hpp"
#include "dpa/planning/heuristics.hpp"
#include "dpa/planning/task.hpp"

namespace dpa::planning {

// Where a search stops without a plan. The expansion count gives the same answer on every machine;
// the time limit does not (how far a search gets in a second depends on the machine and its load),
// so a caller that needs reproducible results makes max_expansions the limit that binds and keeps
// max_seconds as a guard against a runaway search (SearchStats::out_of_time says when it bound).
struct SearchBudget {
  std::size_t max_expansions = 1'000'000;
  double max_seconds = 10.0;
};

// What one determinized step costs: 1 (plan length), or -log p of the outcome, so that the cheapest
// plan is the one whose intended outcomes are jointly most likely.
enum class CostModel { unit, neg_log_probability };

enum class Algorithm {
  astar,   // f = g + weight * h; weight 1 with h_max is optimal
  greedy,  // f = h (ties: lower g); no reopening
};

struct SearchConfig {
  Algorithm algorithm = Algorithm::astar;
  Heuristic heuristic = Heuristic::h_max;
  CostModel cost = CostModel::unit;
  double weight = 1.0;
  // Outcomes less likely than this are left out of the determinization (0 keeps every outcome).
  double min_outcome_probability = 0.0;
};

struct SearchStats {
  std::size_t expanded = 0;
  std::size_t generated = 0;
  std::size_t evaluated = 0;
  std::size_t reopened = 0;
  double seconds = 0;
  bool budget_exhausted = false;  // stopped by the budget: the task may still be solvable
  bool out_of_time = false;       // ... by its time limit: another machine may have answered otherwise
  bool exhausted_space = false;   // every reachable state was searched: no plan exists
};

struct Plan {
  std::vector<std::size_t> actions;   // action indices into Task::actions
  std::vector<std::size_t> outcomes;  // the outcome each step is planned to have
  std::vector<std::string> names;
  std::vector<std::optional<OptionId>> options;
  double cost = 0;         // under the search's cost model
  double probability = 1;  // that every planned outcome happens (product over the steps)
  double reward = 0;       // the sum of the planned outcomes' rewards
  SearchStats stats;
  std::size_t size() const { return actions.size(); }
  bool empty() const { return actions.empty(); }
};

// The all-outcomes determinization of a task: one op per outcome of positive probability.
inline std::vector<DeterministicOp> determinize(const Task& task, CostModel cost, double min_probability = 0.0) {
  std::vector<DeterministicOp> ops;
  for (std::size_t a = 0; a < task.actions.size(); ++a) {
    const auto& act = task.actions[a];
    for (std::size_t o = 0; o < act.outcomes.size(); ++o) {
      double p = act.outcomes[o].probability;
      if (!(p > 0) || p < min_probability) continue;
      double c = cost == CostModel::unit ? 1.0 : -std::log(p);
      ops.push_back({a, o, c < 0 ? 0.0 : c, p});  // -log 1 may round to -0
    }
  }
  return ops;
}

class DeterminizedAStar {
public:
  explicit DeterminizedAStar(SearchConfig config = {}) : config_(config) {
    // h_add and h_FF with weight 1 are allowed, but only h_max and blind make A* optimal.
    if (!(config_.weight >= 1)) fail("DeterminizedAStar: weight {} must be >= 1", config_.weight);
  }

  // Optimal under the cost model: A* with h_max.
  static DeterminizedAStar optimal(CostModel cost = CostModel::unit) {
    return DeterminizedAStar({Algorithm::astar, Heuristic::h_max, cost, 1.0});
  }
  // The most likely plan: A* with h_max on -log p, so the plan whose planned outcomes are jointly
  // most probable. This is the one to execute open-loop in a learned model: unit costs let the
  // search ride a rare outcome (a partition's unlikely branch) as readily as a certain one, and such
  // plans almost never work in the world.
  static DeterminizedAStar most_likely() { return optimal(CostModel::neg_log_probability); }
  // Fast satisficing: greedy best-first with h_FF.
  static DeterminizedAStar fast(CostModel cost = CostModel::unit) {
    return DeterminizedAStar({Algorithm::greedy, Heuristic::h_ff, cost, 1.0});
  }
  // Weighted A*: within a factor `weight` of optimal when h is admissible, usually much faster.
  static DeterminizedAStar weighted(double weight, Heuristic h = Heuristic::h_add, CostModel cost = CostModel::unit) {
    return DeterminizedAStar({Algorithm::astar, h, cost, weight});
  }

  const SearchConfig& config() const { return config_; }
  // The statistics of the last solve, also when it returned no plan.
  const SearchStats& last_stats() const { return stats_; }
  // How many states' estimates it remembers for the task it searched last (heuristic_memo.hpp).
  std::size_t remembered_estimates() const { return memo_.size(); }
  // Nothing to save between cycles (checkpoints): a search depends only on its task, start and budget
  // (the remembered estimates only spare work).
  template <typename Archive>
  void serialize(Archive&) {}

  std::optional<Plan> solve(const Task& task, const SearchBudget& budget) { return solve_from(task, task.init, budget); }

  // Plans from `start` instead of the task's initial state (the replanning executor needs this).
  std::optional<Plan> solve_from(const Task& task, const StateBits& start, const SearchBudget& budget) {
    if (start.size() != task.words())
      fail("DeterminizedAStar: the start state has {} words, the task {}", start.size(), task.words());
    const auto started = std::chrono::steady_clock::now();
    stats_ = {};
    auto ops = determinize(task, config_.cost, config_.min_outcome_probability);
    RelaxedEvaluator relaxed(task, ops, config_.heuristic);
    // Estimates carry over between searches of the same task (heuristic_memo.hpp).
    memo_.use_for(task_fingerprint(task, config_salt()), task.words());
    auto h = [&](const Word* s) {
      if (const auto known = memo_.find(s)) return *known;
      const double v = relaxed(s);
      memo_.insert(s, v);
      return v;
    };
    Store store(task.words());
    auto finish = [&](std::optional<Plan> result) {
      stats_.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - started).count();
      if (result) result->stats = stats_;
      return result;
    };

    const bool greedy = config_.algorithm == Algorithm::greedy;
    auto priority = [&](double g, double hv) { return greedy ? hv : g + config_.weight * hv; };
    OpenList open;
    std::uint64_t tick = 0;  // FIFO among equal keys, for a deterministic order

    double h0 = h(start.data());
    ++stats_.evaluated;
    if (h0 == infinite_cost) {
      stats_.exhausted_space = true;
      return finish(std::nullopt);
    }
    std::uint32_t root = store.insert(start.data());
    store.nodes[root] = {0, h0, none, 0};
    open.push({priority(0, h0), h0, tick++, root, 0});

    std::vector<Word> next(task.words());
    while (!open.empty()) {
      OpenEntry top = open.top();
      open.pop();
      Node& node = store.nodes[top.node];
      if (top.g != node.g || node.closed) continue;  // superseded by a cheaper path
      const Word* s = store.state(top.node);
      if (task.is_goal(s)) return finish(extract(task, ops, store, top.node));
      if (stats_.expanded >= budget.max_expansions) {
        stats_.budget_exhausted = true;
        return finish(std::nullopt);
      }
      if ((stats_.expanded & 63U) == 0 &&
          std::chrono::duration<double>(std::chrono::steady_clock::now() - started).count() > budget.max_seconds) {
        stats_.budget_exhausted = true;
        stats_.out_of_time = true;
        return finish(std::nullopt);
      }
      store.nodes[top.node].closed = true;
      ++stats_.expanded;
      const double g = top.g;
      std::size_t tested_action = ops.empty() ? 0 : ops.front().action + 1;
      bool is_applicable = false;
      for (std::size_t i = 0; i < ops.size(); ++i) {
        const auto& op = ops[i];
        s = store.state(top.node);  // the pool may have grown
        if (op.action != tested_action) {  // ops of one action are adjacent: test it once
          tested_action = op.action;
          is_applicable = task.applicable(s, op.action);
        }
        if (!is_applicable) continue;
        task.apply(s, op.action, op.outcome, next.data());
        if (std::equal(next.begin(), next.end(), s)) continue;  // a self-loop never helps
        ++stats_.generated;
        double g2 = g + op.cost;
        auto [id, fresh] = store.find_or_insert(next.data());
        Node& child = store.nodes[id];
        if (!fresh) {
          if (greedy || g2 >= child.g - 1e-12) continue;
          if (child.h == infinite_cost) continue;
          if (child.closed) ++stats_.reopened;
          child.closed = false;
        } else {
          child.h = h(next.data());
          ++stats_.evaluated;
          if (child.h == infinite_cost) {  // relaxed dead end: record it, never open it
            child.g = g2;
            continue;
          }
        }
        child.g = g2;
        child.parent = top.node;
        child.op = static_cast<std::uint32_t>(i);
        open.push({priority(g2, child.h), child.h, tick++, id, g2});
      }
    }
    stats_.exhausted_space = true;
    return finish(std::nullopt);
  }

private:
  static constexpr std::uint32_t none = 0xffffffffU;

  struct Node {
    double g = 0;
    double h = 0;
    std::uint32_t parent = none;
    std::uint32_t op = 0;
    bool closed = false;
  };

  struct OpenEntry {
    double f, h;
    std::uint64_t tick;
    std::uint32_t node;
    double g;
    // priority_queue is a max-heap: "less" means "worse" (larger f, then larger h, then later).
    bool operator<(const OpenEntry& o) const {
      if (f != o.f) return f > o.f;
      if (h != o.h) return h > o.h;
      return tick > o.tick;
    }
  };
  using OpenList = std::priority_queue<OpenEntry>;

  // The searched states (heuristic_memo.hpp's StateIndex) and their nodes, by the same ids.
  struct Store {
    explicit Store(std::size_t words) : index(words) {}
    StateIndex index;
    std::vector<Node> nodes;

    const Word* state(std::uint32_t id) const { return index.state(id); }
    std::uint32_t insert(const Word* s) { return find_or_insert(s).first; }
    std::pair<std::uint32_t, bool> find_or_insert(const Word* s) {
      const auto found = index.find_or_insert(s);
      if (found.second) nodes.push_back(Node{infinite_cost, 0, none, 0, false});
      return found;
    }
  };

  Plan extract(const Task& task, const std::vector<DeterministicOp>& ops, const Store& store, std::uint32_t goal) const {
    Plan plan;
    std::vector<std::uint32_t> steps;
    for (std::uint32_t id = goal; store.nodes[id].parent != none; id = store.nodes[id].parent) steps.push_back(store.nodes[id].op);
    for (auto it = steps.rbegin(); it != steps.rend(); ++it) {
      const auto& op = ops[*it];
      const auto& act = task.actions[op.action];
      plan.actions.push_back(op.action);
      plan.outcomes.push_back(op.outcome);
      plan.names.push_back(act.name);
      plan.options.push_back(act.option);
      plan.cost += op.cost;
      plan.probability *= op.probability;
      plan.reward += act.outcomes[op.outcome].reward;
    }
    return plan;
  }

  std::uint64_t config_salt() const {
    std::uint64_t h = splitmix64(static_cast<std::uint64_t>(config_.heuristic) * 4 + static_cast<std::uint64_t>(config_.cost));
    return splitmix64(h ^ std::bit_cast<std::uint64_t>(config_.min_outcome_probability));
  }

  SearchConfig config_;
  SearchStats stats_;
  HeuristicMemo memo_;
};

static_assert(Planner<DeterminizedAStar, Task, SearchBudget>, "DeterminizedAStar must satisfy dpa::Planner");

}  // namespace dpa::planning
