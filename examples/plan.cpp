// plan: reads a PPDDL domain and problem, plans in-process with the built-in determinized planner and
// reports the plan (one action a line with its option), its probability (of its actions, and of its
// options as the world runs them), the simulated success rate and the time each stage took.
//
//   plan domain.ppddl problem.ppddl [--optimal | --fast] [--most-likely] [--simulate N] [--replan N]
// When the exact success probability would carry more than --max-belief-states states (independent
// probabilistic effects multiply them), it is estimated by Monte Carlo instead, with a message.
#include <chrono>
#include <cmath>
#include <cstdio>
#include <iostream>
#include <map>
#include <string>
#include <variant>
#include <vector>

#include <CLI/CLI.hpp>
#include <fmt/format.h>

#include <dpa/planning/search.hpp>
#include <dpa/planning/simulate.hpp>
#include <dpa/ppddl/parser.hpp>

#include "program_io.hpp"

namespace {

double ms_since(std::chrono::steady_clock::time_point t) {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t).count();
}

// The option an action stands for: its id when known, else the option name of the reference form
// "<option>-partition-<p>-<k>".
std::string option_label(const dpa::planning::Action& a) {
  if (a.option) return fmt::format("option {}", *a.option);
  auto at = a.name.rfind("-partition-");
  return at == std::string::npos ? std::string("-") : a.name.substr(0, at);
}

// Runs when the exact probability is out of reach and --simulate gave no run count of its own.
constexpr std::size_t fallback_runs = 10'000;

int run(int argc, char** argv) {
  CLI::App app{"Plan in a PPDDL model with dpa's built-in determinized planner"};
  std::string domain_path, problem_path;
  bool optimal = false, fast = false, most_likely = false;
  std::size_t simulate = 0, replan = 0, max_expansions = 1'000'000;
  std::size_t max_belief_states = dpa::planning::default_max_belief_states;
  double max_seconds = 10;
  std::uint64_t seed = 0;
  std::vector<std::string> option_names;
  app.add_option("domain", domain_path, "the PPDDL domain file")->required();
  app.add_option("problem", problem_path, "the PPDDL problem file")->required();
  auto* optimal_flag = app.add_flag("--optimal", optimal, "A* with h_max: an optimal plan (the default)");
  app.add_flag("--fast", fast, "greedy best-first search with h_FF: a plan quickly")->excludes(optimal_flag);
  app.add_flag("--most-likely", most_likely, "cost -log p per outcome: the plan whose planned outcomes are most likely");
  app.add_option("--simulate", simulate, "Monte Carlo runs of the open-loop plan in the model");
  app.add_option("--replan", replan, "runs of the FF-Replan executor in the model");
  app.add_option("--seed", seed, "seed of the simulations");
  app.add_option("--max-expansions", max_expansions, "search budget: expansions");
  app.add_option("--max-seconds", max_seconds, "search budget: seconds");
  app.add_option("--max-belief-states", max_belief_states,
                 "the most states the exact success probability may carry; beyond, it is estimated by Monte Carlo")
      ->capture_default_str();
  app.add_option("--option-names", option_names, "option names, in id order (maps reference-style action names to ids)")
      ->delimiter(',');
  CLI11_PARSE(app, argc, argv);
  dpa_examples::require_input_file(domain_path, "domain");
  dpa_examples::require_input_file(problem_path, "problem");
  dpa_examples::require_at_least("--max-expansions", max_expansions, std::size_t{1});
  if (!(max_seconds > 0) || !std::isfinite(max_seconds)) dpa::fail("--max-seconds {}: must be finite and > 0", max_seconds);
  dpa_examples::require_at_least("--max-belief-states", max_belief_states, std::size_t{1});

  {
    namespace pl = dpa::planning;
    auto t0 = std::chrono::steady_clock::now();
    auto domain = dpa::ppddl::read_domain(domain_path);
    auto problem = dpa::ppddl::read_problem(problem_path, &domain);
    double parse_ms = ms_since(t0);

    auto t1 = std::chrono::steady_clock::now();
    pl::CompileOptions compile_options;
    compile_options.option_names = option_names;
    pl::Task task = pl::compile(domain, problem, compile_options);
    double compile_ms = ms_since(t1);

    auto cost = most_likely ? pl::CostModel::neg_log_probability : pl::CostModel::unit;
    auto planner = fast ? pl::DeterminizedAStar::fast(cost) : pl::DeterminizedAStar::optimal(cost);
    pl::SearchBudget budget{max_expansions, max_seconds};
    auto t2 = std::chrono::steady_clock::now();
    auto plan = planner.solve(task, budget);
    double plan_ms = ms_since(t2);

    fmt::print("domain {}: {} facts, {} actions; problem {}\n", domain.name, task.fact_count(), task.action_count(),
               problem.name);
    fmt::print("planner: {} with {}, {} cost\n", fast ? "greedy best-first" : "A*", pl::to_string(planner.config().heuristic),
               most_likely ? "-log p" : "unit");
    const auto& stats = planner.last_stats();
    if (!plan) {
      fmt::print("no plan: {} ({} expanded, {} generated, {:.3f} ms)\n",
                 stats.budget_exhausted ? "the budget ran out" : "the goal is unreachable", stats.expanded,
                 stats.generated, plan_ms);
      return 2;
    }
    fmt::print("plan of {} steps:\n", plan->size());
    for (std::size_t k = 0; k < plan->size(); ++k) {
      const auto& a = task.actions[plan->actions[k]];
      fmt::print("  {:3d}  {:<45}  {:<20}  p={:.3f}\n", k + 1, a.name, option_label(a),
                 a.outcomes[plan->outcomes[k]].probability);
    }
    fmt::print("cost {:.4f}, planned-trajectory probability {:.4f}, planned reward {:.2f}\n", plan->cost,
               plan->probability, plan->reward);
    auto t3 = std::chrono::steady_clock::now();
    const auto exact = pl::try_success_probability(task, *plan, max_belief_states);
    double exact_ms = ms_since(t3);
    if (const double* p = std::get_if<double>(&exact)) {
      fmt::print("open-loop success probability (exact) {:.4f}\n", *p);
    } else {
      const auto& overflow = std::get<pl::BeliefOverflow>(exact);
      if (simulate == 0) simulate = fallback_runs;
      fmt::print("open-loop success probability: not computed exactly, the distribution over states after step {} holds "
                 "more than {} states (--max-belief-states); estimated by {} Monte Carlo runs below\n",
                 overflow.step + 1, overflow.max_states, simulate);
    }
    // The plan's options as the world runs them: another action of an option may carry a branch its
    // planned action does not (pl::option_success_probability). Only where every action names its option.
    std::vector<std::size_t> option_of(task.action_count());
    std::map<std::string, std::size_t> option_ids;
    bool options_known = true;
    for (std::size_t a = 0; a < task.action_count() && options_known; ++a) {
      const std::string label = option_label(task.actions[a]);
      options_known = label != "-";
      option_of[a] = option_ids.emplace(label, option_ids.size()).first->second;
    }
    if (options_known && std::holds_alternative<double>(exact)) {
      const auto by_options = pl::try_option_success_probability(task, *plan, option_of, max_belief_states);
      if (const double* p = std::get_if<double>(&by_options))
        fmt::print("open-loop success probability of its options (exact) {:.4f}\n", *p);
      else
        fmt::print("open-loop success probability of its options: not computed, the distribution over states after step "
                   "{} holds more than {} states (--max-belief-states)\n",
                   std::get<pl::BeliefOverflow>(by_options).step + 1, max_belief_states);
    }
    fmt::print("search: {} expanded, {} generated, {} evaluated\n", stats.expanded, stats.generated, stats.evaluated);

    double simulate_ms = 0, replan_ms = 0;
    dpa::Rng rng(seed);
    if (simulate > 0) {
      auto t4 = std::chrono::steady_clock::now();
      auto mc = pl::simulate(task, *plan, simulate, rng);
      simulate_ms = ms_since(t4);
      fmt::print("simulated open-loop success {:.4f} +- {:.4f} ({} of {} runs), mean reward {:.2f}\n", mc.success_rate,
                 mc.standard_error, mc.successes, mc.trials, mc.mean_reward);
    }
    if (replan > 0) {
      auto t5 = std::chrono::steady_clock::now();
      pl::ReplanConfig config;
      config.trials = replan;
      config.budget = budget;
      auto r = pl::replan_execute(planner, task, config, rng);
      replan_ms = ms_since(t5);
      fmt::print("FF-Replan success {:.4f} ({} of {} runs), {:.1f} steps per success, {:.2f} replans per run\n",
                 r.success_rate, r.successes, r.trials, r.mean_steps, r.mean_replans);
    }
    fmt::print("time: parse {:.3f} ms, compile {:.3f} ms, plan {:.3f} ms, exact probability {:.3f} ms", parse_ms,
               compile_ms, plan_ms, exact_ms);
    if (simulate > 0) fmt::print(", simulate {:.3f} ms", simulate_ms);
    if (replan > 0) fmt::print(", replan runs {:.3f} ms", replan_ms);
    fmt::print("\n");
  }
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  return dpa_examples::guarded_main("plan", [&] { return run(argc, argv); });
}
