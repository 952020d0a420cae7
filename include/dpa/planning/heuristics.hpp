// Delete-relaxation heuristics over a determinized task: h_max (admissible, for optimal A*), h_add and
// h_FF (informative, for greedy and weighted search). Negative preconditions and goals are dropped in
// the relaxation, which only makes the estimates smaller, so h_max stays admissible.
#pragma once

#include <algorithm>
#include <cstdint>
#include <functional>
#include <limits>
#include <utility>
#include <vector>

#include "dpa/planning/task.hpp"

namespace dpa::planning {

enum class Heuristic { blind, h_max, h_add, h_ff };

inline const char* to_string(Heuristic h) {
  switch (h) {
    case Heuristic::blind: return "blind";
    case Heuristic::h_max: return "h_max";
    case Heuristic::h_add: return "h_add";
    case Heuristic::h_ff: return "h_FF";
  }
  return "?";
}

// One deterministic operator of the all-outcomes determinization: outcome `outcome` of `action`.
struct DeterministicOp {
  std::size_t action = 0;
  std::size_t outcome = 0;
  double cost = 1;
  double probability = 1;
};

inline constexpr double infinite_cost = std::numeric_limits<double>::infinity();

// Evaluates one heuristic on states of one task. Holds its scratch arrays, so one evaluator per
// search (not thread-safe; make one per thread).
class RelaxedEvaluator {
public:
  RelaxedEvaluator(const Task& task, const std::vector<DeterministicOp>& ops, Heuristic kind)
      : task_(task), ops_(ops), kind_(kind) {
    const std::size_t facts = task.fact_count();
    needed_by_.assign(facts, {});
    unmet_initial_.assign(ops.size(), 0);
    for (std::size_t i = 0; i < ops.size(); ++i) {
      // An op that adds nothing (the failure outcome) cannot help in the relaxation: leave it out.
      if (task.actions[ops[i].action].outcomes[ops[i].outcome].add.empty()) continue;
      const auto& pre = task.actions[ops[i].action].pre_pos;
      unmet_initial_[i] = static_cast<int>(pre.size());
      for (int f : pre) needed_by_[static_cast<std::size_t>(f)].push_back(static_cast<int>(i));
      if (pre.empty()) free_ops_.push_back(static_cast<int>(i));
    }
    fact_cost_.resize(facts);
    supporter_.resize(facts);
    op_cost_.resize(ops.size());
    unmet_.resize(ops.size());
    in_plan_.resize(ops.size());
  }

  Heuristic kind() const { return kind_; }

  // The estimate of the cost from s to the goal; infinite_cost when the goal is unreachable even
  // with deletes ignored (a dead end every heuristic here recognises).
  double operator()(const Word* s) {
    if (task_.is_goal(s)) return 0;
    if (kind_ == Heuristic::blind) return reachable(s) ? min_cost_ : infinite_cost;
    explore(s);
    double h = 0;
    for (int g : task_.goal_pos) {
      double c = fact_cost_[static_cast<std::size_t>(g)];
      if (c == infinite_cost) return infinite_cost;
      if (kind_ == Heuristic::h_max)
        h = std::max(h, c);
      else
        h += c;
    }
    if (kind_ == Heuristic::h_ff) return relaxed_plan_cost(s);
    return h;
  }

private:
  // Generalised Dijkstra (Knuth): an op fires once all its preconditions are final; its cost is the
  // combination (max or sum) of theirs. h_FF runs on the h_add costs and keeps the best supporters.
  void explore(const Word* s) {
    std::fill(fact_cost_.begin(), fact_cost_.end(), infinite_cost);
    std::fill(supporter_.begin(), supporter_.end(), -1);
    std::copy(unmet_initial_.begin(), unmet_initial_.end(), unmet_.begin());
    std::fill(op_cost_.begin(), op_cost_.end(), 0.0);
    queue_.clear();  // a binary heap kept across calls, so an evaluation allocates nothing
    auto push = [&](double c, int f) {
      queue_.emplace_back(c, f);
      std::push_heap(queue_.begin(), queue_.end(), std::greater<>{});
    };
    for (std::size_t f = 0; f < task_.fact_count(); ++f)
      if (Task::test(s, static_cast<int>(f))) {
        fact_cost_[f] = 0;
        push(0.0, static_cast<int>(f));
      }
    auto fire = [&](int i) {
      const auto& op = ops_[static_cast<std::size_t>(i)];
      double c = op_cost_[static_cast<std::size_t>(i)] + op.cost;
      for (int f : task_.actions[op.action].outcomes[op.outcome].add) {
        auto fu = static_cast<std::size_t>(f);
        if (c < fact_cost_[fu]) {
          fact_cost_[fu] = c;
          supporter_[fu] = i;
          push(c, f);
        }
      }
    };
    for (int i : free_ops_) fire(i);
    std::size_t goals_left = task_.goal_pos.size();
    // The sweep stops once every goal fact is final (1 = goal not yet final, 2 = final).
    goal_done_.assign(task_.fact_count(), 0);
    for (int g : task_.goal_pos) goal_done_[static_cast<std::size_t>(g)] = 1;
    while (!queue_.empty() && goals_left > 0) {
      std::pop_heap(queue_.begin(), queue_.end(), std::greater<>{});
      auto [c, f] = queue_.back();
      queue_.pop_back();
      auto fu = static_cast<std::size_t>(f);
      if (c > fact_cost_[fu]) continue;  // stale entry
      if (goal_done_[fu] == 1) {
        goal_done_[fu] = 2;
        --goals_left;
      }
      for (int i : needed_by_[fu]) {
        auto iu = static_cast<std::size_t>(i);
        op_cost_[iu] = kind_ == Heuristic::h_max ? std::max(op_cost_[iu], c) : op_cost_[iu] + c;
        if (--unmet_[iu] == 0) fire(i);
      }
    }
  }

  // h_FF: the cost of a relaxed plan read off the best supporters, each op counted once.
  double relaxed_plan_cost(const Word* s) {
    std::fill(in_plan_.begin(), in_plan_.end(), 0);
    std::vector<int> open(task_.goal_pos.begin(), task_.goal_pos.end());
    std::vector<char> seen(task_.fact_count(), 0);
    double total = 0;
    while (!open.empty()) {
      int f = open.back();
      open.pop_back();
      auto fu = static_cast<std::size_t>(f);
      if (seen[fu] || Task::test(s, f)) continue;
      seen[fu] = 1;
      int i = supporter_[fu];
      if (i < 0) return infinite_cost;
      auto iu = static_cast<std::size_t>(i);
      if (in_plan_[iu]) continue;
      in_plan_[iu] = 1;
      total += ops_[iu].cost;
      for (int p : task_.actions[ops_[iu].action].pre_pos) open.push_back(p);
    }
    return total;
  }

  // Blind search still prunes relaxed dead ends; its estimate is the cheapest op (0 for -log p of a
  // sure outcome), which is admissible.
  bool reachable(const Word* s) {
    Heuristic saved = kind_;
    kind_ = Heuristic::h_max;
    explore(s);
    kind_ = saved;
    for (int g : task_.goal_pos)
      if (fact_cost_[static_cast<std::size_t>(g)] == infinite_cost) return false;
    if (min_cost_ < 0) {
      min_cost_ = infinite_cost;
      for (const auto& op : ops_) min_cost_ = std::min(min_cost_, op.cost);
    }
    return true;
  }

  using Entry = std::pair<double, int>;

  const Task& task_;
  const std::vector<DeterministicOp>& ops_;
  Heuristic kind_;
  std::vector<std::vector<int>> needed_by_;
  std::vector<int> unmet_initial_, unmet_, free_ops_, supporter_;
  std::vector<double> fact_cost_, op_cost_;
  std::vector<char> in_plan_, goal_done_;
  std::vector<Entry> queue_;
  double min_cost_ = -1;
};

}  // namespace dpa::planning
