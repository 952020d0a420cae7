// Shared by the planning tests: small hand-written domains, the reference model, and an independent
// reading of PPDDL semantics on the AST (sets of fact names), so that the tests check the compiled
// task and the search against something that does not share their code.
#pragma once

#include <dpa/ppddl/parser.hpp>
#include <dpa/planning/task.hpp>

#include <deque>
#include <filesystem>
#include <map>
#include <optional>
#include <set>
#include <string>
#include <vector>

#include <catch2/catch.hpp>

#include "support/reference_data.hpp"

namespace dpa::test {

struct Model {
  ppddl::Domain domain;
  ppddl::Problem problem;
};

inline Model model_from_text(const std::string& domain, const std::string& problem) {
  Model m;
  m.domain = ppddl::parse_domain(domain, "test-domain");
  m.problem = ppddl::parse_problem(problem, "test-problem", &m.domain);
  return m;
}

inline const std::vector<std::string>& treasure_option_names() {
  static const std::vector<std::string> names = {"go_left_option",  "go_right_option",  "up_ladder_option",
                                                 "down_ladder_option", "interact_option", "down_left_option",
                                                 "down_right_option", "jump_left_option", "jump_right_option"};
  return names;
}

inline std::optional<Model> reference_model() {
  auto dir = reference_data_root() / "s2s-treasure-game";
  if (!std::filesystem::exists(dir / "reference-domain.ppddl") || !std::filesystem::exists(dir / "reference-problem.ppddl")) {
    WARN("SKIPPED: the reference PPDDL files are absent at " << dir.string());
    return std::nullopt;
  }
  Model m;
  m.domain = ppddl::read_domain(dir / "reference-domain.ppddl");
  m.problem = ppddl::read_problem(dir / "reference-problem.ppddl", &m.domain);
  return m;
}

// --- PPDDL semantics on the AST, written independently of planning/ -------------------------------

using Facts = std::set<std::string>;

inline bool holds(const Facts& s, const std::vector<ppddl::Literal>& conjunction) {
  for (const auto& l : conjunction)
    if ((s.count(l.predicate) > 0) != l.positive) return false;
  return true;
}

inline Facts after(Facts s, const ppddl::Outcome& o) {
  for (const auto& p : o.del) s.erase(p);
  for (const auto& p : o.add) s.insert(p);
  return s;
}

inline Facts initial_facts(const Model& m) { return Facts(m.problem.init.begin(), m.problem.init.end()); }

// Breadth-first search over the all-outcomes determinization: the length of the shortest plan, or
// nullopt when the goal is unreachable.
inline std::optional<std::size_t> shortest_plan_length(const Model& m) {
  Facts start = initial_facts(m);
  std::map<Facts, std::size_t> depth{{start, 0}};
  std::deque<Facts> queue{start};
  while (!queue.empty()) {
    Facts s = queue.front();
    queue.pop_front();
    std::size_t d = depth[s];
    if (holds(s, m.problem.goal)) return d;
    for (const auto& a : m.domain.actions) {
      if (!holds(s, a.precondition)) continue;
      for (const auto& o : a.outcomes) {
        if (!(o.probability > 0)) continue;
        Facts next = after(s, o);
        if (depth.emplace(next, d + 1).second) queue.push_back(std::move(next));
      }
    }
  }
  return std::nullopt;
}

// Whether the steps, each with its planned outcome, lead from the initial state to the goal.
inline bool valid_in_determinization(const Model& m, const std::vector<std::size_t>& actions,
                                     const std::vector<std::size_t>& outcomes) {
  Facts s = initial_facts(m);
  for (std::size_t k = 0; k < actions.size(); ++k) {
    const auto& a = m.domain.actions.at(actions[k]);
    if (!holds(s, a.precondition)) return false;
    s = after(s, a.outcomes.at(outcomes[k]));
  }
  return holds(s, m.problem.goal);
}

// The exact open-loop success probability, by propagating the distribution over states: stop when the
// goal holds, fail when the next action is inapplicable, "nothing happens" with the remaining mass.
inline double exact_success(const Model& m, const std::vector<std::size_t>& actions) {
  std::map<Facts, double> belief{{initial_facts(m), 1.0}};
  double success = 0;
  for (std::size_t k = 0; k <= actions.size(); ++k) {
    std::map<Facts, double> next;
    for (const auto& [s, p] : belief) {
      if (holds(s, m.problem.goal)) {
        success += p;
        continue;
      }
      if (k == actions.size()) continue;
      const auto& a = m.domain.actions.at(actions[k]);
      if (!holds(s, a.precondition)) continue;
      double rest = 1;
      for (const auto& o : a.outcomes) {
        next[after(s, o)] += p * o.probability;
        rest -= o.probability;
      }
      if (rest > 1e-12) next[s] += p * rest;
    }
    belief = std::move(next);
  }
  return success;
}

}  // namespace dpa::test
