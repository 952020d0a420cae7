// treasure_game: the Discover-Plan-Act agent on the Treasure Game, the program a user runs first.
//   treasure_game run --domain 1 --strategy DB --cycles 8 --seed 1 --out runs/d1
//   treasure_game experiment [--domains 1,2,3,4,5] [--strategies AB,GB,DB] [--trials 10] [--cycles 15]
//                            [--shard k/n] --out results/
//   treasure_game merge --out results/ shard-dir-or-csv...      treasure_game plot results/
//   treasure_game compare results-a/ results-b/   (an ablation: the same runs under other settings)
// Every file is written atomically; a bad input ends with a message naming it and exit status 1.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <list>
#include <numeric>
#include <optional>
#include <string>
#include <unistd.h>
#include <vector>

#include <CLI/CLI.hpp>
#include <fmt/format.h>
#include <fmt/ranges.h>

#include <dpa/abstraction/abstraction.hpp>
#include <dpa/agent/discover_plan_act.hpp>
#include <dpa/agent/experiment.hpp>
#include <dpa/agent/goal_selector.hpp>
#include <dpa/core/csv.hpp>
#include <dpa/core/parallel.hpp>
#include <dpa/envs/treasure_game/domains.hpp>
#include <dpa/abstraction/describe.hpp>
#include <dpa/envs/treasure_game/game.hpp>
#include <dpa/envs/treasure_game/render.hpp>
#include <dpa/io/chart.hpp>
#include <dpa/io/progress.hpp>
#include <dpa/learn/dbscan.hpp>
#include <dpa/learn/kde.hpp>
#include <dpa/planning/search.hpp>
#include <dpa/ppddl/writer.hpp>

#include "dpa_build_revision.hpp"  // DPA_BUILD_REVISION, generated at build time
#include "model_rules.hpp"
#include "program_io.hpp"

namespace fs = std::filesystem;
namespace tg = dpa::envs::treasure_game;
using dpa::agent::CycleReport;
using dpa::agent::PlanFailure;
using Game = dpa::envs::TreasureGame;
using Planner = dpa::planning::DeterminizedAStar;
using TgAbstraction = dpa::Abstraction;

namespace {

// The build as recorded in grid.txt and printed by `run`: the revision, marked "+native" for a
// -march=native build (DPA_NATIVE_ARCH), whose results may differ from a portable build's in the
// last digits, so that an experiment is never resumed by the other kind.
#ifdef DPA_NATIVE_ARCH_BUILD
constexpr const char* build_id = DPA_BUILD_REVISION "+native";
#else
constexpr const char* build_id = DPA_BUILD_REVISION;
#endif

// ---------------------------------------------------------------------------------------------
// The protocol: the paper's Table 2, with the knobs a user may want to change.
// ---------------------------------------------------------------------------------------------

const dpa::agent::DiscoverPlanActConfig& recommended_loop() {
  static const auto c = dpa::agent::DiscoverPlanActConfig::recommended();
  return c;
}
const dpa::agent::DiscoverPlanActConfig& reference_loop() {
  static const auto c = dpa::agent::DiscoverPlanActConfig::reference();
  return c;
}

struct Protocol {
  int dpa_eps = 4;
  int dpa_steps = 0;  // 0 = the paper's value for the domain (50, 50, 150, 200, 800)
  int d_eps = 1;
  int d_steps = 200;
  int check_runs = 20;
  int replan_runs = 20;
  int target_attempts = 21;
  double sigma = 0.1;
  int novelty_width = dpa::agent::NoveltyGoalBabblingConfig{}.width;
  // The rules in which the program departs from the reference (model_rules.hpp: on by default,
  // --reference-rules turns them off); require_support also applies to the goal translation.
  dpa_examples::ModelRules model;
  // The loop's rules, from DiscoverPlanActConfig::recommended() (--reference-rules: reference()).
  int goal_states = recommended_loop().goal_translation_states;
  bool narrow_goal = recommended_loop().narrow_model_goal;
  bool producible_targets = recommended_loop().translation.producible_only;
  int abstraction_threads = 0;  // 0 = OpenMP's default

  // --dpa-steps, else the paper's for a built-in domain (1..5), else 150 (domain 3's) for a map (0).
  int steps_for(int domain) const {
    return dpa_steps > 0 ? dpa_steps : domain > 0 ? tg::paper_dpa_steps[domain - 1] : 150;
  }
  // What changes results; stored in the experiment's grid.txt so that resuming checks it. The
  // novelty width is named in grids with novelty babbling (`novelty`), the only strategy it changes.
  std::string describe(bool novelty) const {
    // The opt-in rules are named only when on. Grids measured before the goal-state translation
    // existed have no goal_states entry, so they are not resumed with it (their cycles had none).
    return fmt::format("dpa_eps={} dpa_steps={} d_eps={} d_steps={} check_runs={} replan_runs={} target_attempts={} "
                       "sigma={}{} planner=astar-hmax-most-likely{}{}{}{}{}{}{}{}{}{}{}{}{}{}{}{}",
                       dpa_eps, dpa_steps > 0 ? std::to_string(dpa_steps) : "paper", d_eps, d_steps, check_runs,
                       replan_runs, target_attempts, sigma,
                       novelty ? fmt::format(" novelty_width={}", novelty_width) : "",
                       model.resolve_conflicts ? " resolve_conflicts" : "",
                       model.require_support ? " require_support" : "",
                       model.joint_support ? " joint_support" : "",
                       model.observed_support ? " observed_support" : "",
                       goal_states > 0 ? fmt::format(" goal_states={}", goal_states) : "",
                       narrow_goal ? " narrow_goal" : "", producible_targets ? " producible_targets" : "",
                       model.mutual_symbols ? " mutual_symbols" : "", model.observed_grounding ? " observed_grounding" : "",
                       model.split_next_options ? " split_next_options" : "",
                       model.reuse_settings > 0 ? fmt::format(" reuse_settings={}", model.reuse_settings) : "",
                       model.reuse_sigmoid ? " reuse_sigmoid" : "",
                       model.keep_agreement > 0 ? fmt::format(" keep_preconditions={}", model.keep_agreement) : "",
                       model.whole_factors ? " whole_factors" : "",
                       model.separate_feasibility ? " separate_feasibility" : "",
                       model.interchangeable > 0 ? fmt::format(" interchangeable={}", model.interchangeable) : "");
  }
};

dpa::agent::DiscoverPlanActConfig loop_config(const Protocol& p, int domain_steps) {
  auto c = dpa::agent::DiscoverPlanActConfig::recommended();
  c.discovery.episodes = p.d_eps;
  c.discovery.steps = p.d_steps;
  c.collect.episodes = p.dpa_eps;
  c.collect.steps = domain_steps;
  c.check_runs = p.check_runs;
  c.replan_runs = p.replan_runs;
  c.target_attempts = p.target_attempts;
  c.translation.search.require_support = p.model.require_support;
  c.goal_translation_states = p.goal_states;
  c.narrow_model_goal = p.narrow_goal;
  c.translation.producible_only = p.producible_targets;
  return c;
}

TgAbstraction make_abstraction(const Protocol& p) {
  dpa::AbstractionConfig config;
  config.threads = p.abstraction_threads;
  dpa::learn::PreconditionSvmConfig svm;
  p.model.apply(config, svm);
  return TgAbstraction(config, dpa::learn::PreconditionSvm(svm));
}

// Canonical strategy names; the long forms are accepted too.
std::string strategy_name(std::string s) {
  std::transform(s.begin(), s.end(), s.begin(), [](unsigned char c) { return static_cast<char>(std::toupper(c)); });
  if (s == "AB" || s == "ACTION_BABBLING") return "AB";
  if (s == "GB" || s == "GOAL_BABBLING") return "GB";
  if (s == "DB" || s == "DISTANCE_BABBLING" || s == "DISTANCE_GOAL_BABBLING") return "DB";
  if (s == "NB" || s == "NOVELTY_BABBLING") return "NB";
  dpa::fail("unknown strategy '{}': expected AB (action babbling), GB (goal babbling), DB (distance babbling) or NB "
            "(novelty babbling)",
            s);
}

int domain_number(const std::string& text) {
  std::string digits = text.starts_with("domain") ? text.substr(6) : text;
  if (digits.size() == 1 && digits[0] >= '1' && digits[0] <= '5') return digits[0] - '0';
  dpa::fail("unknown domain '{}': the built-in domains are 1, 2, 3, 4 and 5", text);
}

// The loop of one selector: the only place a loop is set up.
template <typename Selector, typename Body>
void with_selector_loop(Selector selector, Game game, const Protocol& p, int steps, Body&& body) {
  dpa::agent::DiscoverPlanActType<Game, TgAbstraction, Planner, Selector> loop(
      std::move(game), make_abstraction(p), Planner::most_likely(), std::move(selector), loop_config(p, steps));
  body(loop);
}

// Calls body(loop) with the loop of the named strategy (the selector is a template parameter).
template <typename Body>
void with_loop(const std::string& strategy, Game game, const Protocol& p, int steps, Body&& body) {
  if (strategy == "AB") with_selector_loop(dpa::agent::ActionBabbling{}, std::move(game), p, steps, body);
  else if (strategy == "GB") with_selector_loop(dpa::agent::GoalBabbling{}, std::move(game), p, steps, body);
  else if (strategy == "DB") with_selector_loop(dpa::agent::DistanceGoalBabbling({.sigma = p.sigma}), std::move(game), p, steps, body);
  else with_selector_loop(dpa::agent::NoveltyGoalBabbling({.width = p.novelty_width}), std::move(game), p, steps, body);
}

void check_protocol(const Protocol& p, int cycles) {
  if (cycles < 1) dpa::fail("--cycles {}: need at least 1 cycle", cycles);
  if (p.dpa_eps < 1 || p.dpa_steps < 0 || p.d_eps < 0 || p.d_steps < 0)
    dpa::fail("--dpa-eps ({}) must be >= 1, --dpa-steps ({}), --d-eps ({}) and --d-steps ({}) >= 0", p.dpa_eps,
              p.dpa_steps, p.d_eps, p.d_steps);
  if (!(p.sigma >= 0)) dpa::fail("--sigma {}: must be >= 0", p.sigma);
  if (p.novelty_width != 1 && p.novelty_width != 2)
    dpa::fail("--novelty-width {}: must be 1 (single symbols) or 2 (pairs of symbols)", p.novelty_width);
  if (p.goal_states < 0) dpa::fail("--goal-states {}: must be >= 0", p.goal_states);
  if (p.model.reuse_sigmoid && !(p.model.reuse_settings > 0))
    dpa::fail("--reuse-sigmoid needs --reuse-settings G > 0 (it keeps the sigmoid of a reused precondition)");
  (void)make_abstraction(p);  // the library's own checks of the settings, before any file is written
}

// Creates the folder and proves it is writable before any work starts (a failure after an hour of
// cycles would waste the hour).
void prepare_output(const fs::path& out) {
  if (out.empty()) dpa::fail("--out: no output folder given");
  std::error_code ec;
  fs::create_directories(out, ec);
  if (ec || !fs::is_directory(out)) dpa::fail("--out {}: cannot create the folder ({})", out.string(), ec ? ec.message() : "not a folder");
  const auto probe = out / fmt::format(".write-test-{}", ::getpid());
  {
    std::ofstream f(probe);
    if (!f || !(f << "ok") || !f.flush()) {
      fs::remove(probe, ec);
      dpa::fail("--out {}: the folder is not writable", out.string());
    }
  }
  fs::remove(probe, ec);
}

void write_text(const fs::path& path, const std::string& text) { dpa::csv::detail::write_file_atomically(path, text); }

// The metrics of one cycle, in the results CSV's column order.
const std::vector<std::string>& metric_columns() {
  static const std::vector<std::string> columns{
      "success", "success_rate", "replan_success_rate",                                   // the score
      "options", "transitions", "initiation", "symbols", "actions",                      // what was learnt
      "goal_symbols", "task_plan_length", "task_plan_probability", "task_option_probability",  // the task
      "target_plan_length", "target_attempts", "targets_untranslated", "targets_unsolved",  // exploration
      "targets_out_of_budget", "targets_at_start", "searches_out_of_time",
      "check_not_initiable", "check_goal_symbols_unmet", "check_goal_not_implied",        // why check runs failed
      "pre_balanced_accuracy", "pre_recall", "pre_specificity",                         // fidelity: the last model
      "pre_refused", "pre_ungrounded",                                                  //   on this cycle's data
      "effect_grounded", "effect_log_probability", "effect_top1", "effect_impossible",
      "effect_failure_favoured", "effect_other_favoured", "effect_novel", "effect_novel_top1",
      "calibration_error", "reach_fraction", "reach_distance", "target_distance",        // ω^g and ω^EX in the world
      "time_discover", "time_collect", "time_fidelity", "time_abstraction", "time_plan", "time_check", "time_total"};
  return columns;
}

void fill(dpa::agent::CycleRecord& rec, const CycleReport& r) {
  rec.set("success", r.success())
      .set("success_rate", r.success_rate())
      .set("replan_success_rate", r.replan_success_rate())
      .set("options", r.options)
      .set("transitions", static_cast<long long>(r.transitions))
      .set("initiation", static_cast<long long>(r.initiation))
      .set("symbols", r.symbols)
      .set("actions", r.actions)
      .set("goal_symbols", r.goal_symbols)
      .set("task_plan_length", r.task_plan_found ? static_cast<long long>(r.task_plan.size()) : -1LL)
      .set("task_plan_probability", r.task_plan_probability)
      .set("task_option_probability", r.task_option_probability)
      .set("target_plan_length", r.exploration_plan.size())
      .set("target_attempts", r.target_attempts)
      .set("targets_untranslated", r.targets_untranslated)
      .set("targets_unsolved", r.targets_unsolved)
      .set("targets_out_of_budget", r.targets_out_of_budget)
      .set("targets_at_start", r.targets_at_start)
      .set("searches_out_of_time", r.searches_out_of_time)
      .set("check_not_initiable", r.check_failures(PlanFailure::not_initiable))
      .set("check_goal_symbols_unmet", r.check_failures(PlanFailure::goal_symbols_unmet))
      .set("check_goal_not_implied", r.check_failures(PlanFailure::goal_not_implied))
      .set("pre_balanced_accuracy", r.fidelity.precondition_balanced_accuracy())
      .set("pre_recall", r.fidelity.precondition_recall())
      .set("pre_specificity", r.fidelity.precondition_specificity())
      .set("pre_refused", r.fidelity.refused_fraction())
      .set("pre_ungrounded", r.fidelity.ungrounded_fraction())
      .set("effect_grounded", r.fidelity.grounded_fraction())
      .set("effect_log_probability", r.fidelity.effect_mean_log_probability())
      .set("effect_top1", r.fidelity.effect_top1_accuracy())
      .set("effect_impossible", dpa::agent::ModelFidelity::ratio(r.fidelity.impossible, r.fidelity.transitions_grounded))
      .set("effect_failure_favoured", dpa::agent::ModelFidelity::ratio(r.fidelity.failure_favoured, r.fidelity.transitions_grounded))
      .set("effect_other_favoured", dpa::agent::ModelFidelity::ratio(r.fidelity.other_favoured, r.fidelity.transitions_grounded))
      .set("effect_novel", r.fidelity.novel_grounded_fraction())
      .set("effect_novel_top1", r.fidelity.novel_top1_accuracy())
      .set("calibration_error", r.calibration_error())
      .set("reach_fraction", r.reach.reached_fraction())
      .set("reach_distance", r.reach.mean_distance())
      .set("target_distance", r.reach.target_distance)
      .set("time_discover", r.seconds.discover)
      .set("time_collect", r.seconds.collect)
      .set("time_fidelity", r.seconds.fidelity)
      .set("time_abstraction", r.seconds.abstraction)
      .set("time_plan", r.seconds.target + r.seconds.task)
      .set("time_check", r.seconds.check)
      .set("time_total", r.seconds.total);
}

std::string one_line(const CycleReport& r) {
  // A cycle whose targets all failed says why: it explores by random walk alone.
  const std::string no_exploration =
      r.exploration_plan.empty() && r.targets_untranslated + r.targets_unsolved + r.targets_at_start > 0
          ? fmt::format(" ({} targets: {} without symbols, {} without a plan ({} at the search budget), {} at the start)",
                        r.target_attempts, r.targets_untranslated, r.targets_unsolved, r.targets_out_of_budget,
                        r.targets_at_start)
          : std::string();
  // A search stopped by its clock makes the cycle depend on the machine: say so.
  const std::string out_of_time =
      r.searches_out_of_time > 0 ? fmt::format(" | {} searches stopped by the time limit", r.searches_out_of_time) : "";
  // Failed open-loop runs by how they parted from the model (PlanTrace::failure), the kinds that occurred.
  std::vector<std::string> kinds;
  for (auto f : {PlanFailure::not_initiable, PlanFailure::goal_symbols_unmet, PlanFailure::goal_not_implied})
    if (const int n = r.check_failures(f)) kinds.push_back(fmt::format("{} {}", n, dpa::agent::failure_name(f)));
  const std::string failures = kinds.empty() ? "" : fmt::format(" | failed: {}", fmt::join(kinds, ", "));
  // How the previous model did on this cycle's data, and where the previous ω^EX ended.
  const auto& f = r.fidelity;
  std::string fidelity =
      f.scored ? fmt::format(" | model: pre {:.3f} eff {:.3f}", f.precondition_balanced_accuracy(), f.effect_top1_accuracy())
               : "";
  if (r.reach.replays > 0)
    fidelity += fmt::format(" reach {}/{} {:.2f}", r.reach.reached, r.reach.replays, r.reach.mean_distance());
  // The probability of ω^g's options, where other actions of its options carry branches its actions do not.
  const std::string options_p = std::abs(r.task_option_probability - r.task_plan_probability) >= 0.005
                                    ? fmt::format(" (options {:.2f})", r.task_option_probability)
                                    : "";
  return fmt::format("cycle {:>2}: options {:>2} transitions {:>6} symbols {:>3} actions {:>4} | ω^EX {:>2}{} | ω^g {} | "
                     "success {} ({}/{} runs, replanning {}/{}){}{} | {:.1f}s{}",
                     r.cycle + 1, r.options, r.transitions, r.symbols, r.actions, r.exploration_plan.size(), no_exploration,
                     r.task_plan_found ? fmt::format("{:>2} options{} p {:.2f}{}", r.task_plan.size(), r.goal_translated ? "*" : " ",
                                                     r.task_plan_probability, options_p)
                                       : (r.goal_symbols ? "no plan           " : "no goal           "),
                     r.success() ? "yes" : "no ", r.check_successes, r.check_runs, r.replan_successes, r.replan_runs,
                     failures, fidelity, r.seconds.total, out_of_time);
}

// ---------------------------------------------------------------------------------------------
// run
// ---------------------------------------------------------------------------------------------

struct RunArgs {
  std::string domain = "1";
  std::string map_file;
  std::string strategy = "DB";
  int cycles = 8;
  std::uint64_t seed = 1;
  fs::path out;
  bool save_data = false;  // the loop's transitions and initiation data after the last cycle
  Protocol protocol;
};

// The symbols of the final model drawn on the map: each symbol's samples, with the variables
// outside its factor taken from the mean reset state.
template <typename Model>
void draw_symbols(const Model& m, const tg::Map& map, const dpa::TransitionData& td, const fs::path& dir) {
  fs::create_directories(dir);
  const dpa::State base = td.initial_states().rowwise().mean();
  for (std::size_t id = 0; id < m.symbol_count(); ++id) {
    const auto& s = m.symbol(static_cast<int>(id));
    dpa::Points states(base.size(), s.samples().cols());
    states.colwise() = base;
    for (std::size_t v = 0; v < s.variables().size(); ++v)
      states.row(s.variables()[v]) = s.samples().row(static_cast<dpa::Index>(v));
    auto doc = tg::render_samples(map, states);
    doc.add(dpa::io::svg::Element("title")).text(fmt::format("symbol_{} (variables {})", id, fmt::join(s.variables(), ",")));
    doc.save(dir / fmt::format("symbol_{}.svg", id));
  }
}

// Each open-loop check run of ω^g in one line, then each failed run and the first successful one
// option by option.
template <typename Model, typename Loop>
std::string trace_text(const CycleReport& r, const Model& m, const Loop& loop) {
  std::vector<dpa::OptionId> all(loop.options().size());
  std::iota(all.begin(), all.end(), dpa::OptionId{0});
  const auto option_names = loop.names_of(all);
  std::string out = fmt::format("The task plan (ω^g, {} options) run open-loop {} times from a reset.\n\n",
                                r.task_plan.size(), r.check_traces.size());
  for (std::size_t k = 0; k < r.check_traces.size(); ++k) {
    const auto& t = r.check_traces[k];
    const int at = t.first_divergence(), skipped = t.first_skipped();
    out += fmt::format("run {:>2}: {}{}{}\n", k + 1, dpa::agent::failure_name(t.failure()),
                       at < 0 ? std::string() : fmt::format("; first parted from the model at option {}", at + 1),
                       skipped < 0 ? std::string() : fmt::format(", option {} could not start", skipped + 1));
  }
  // Every failed run option by option, and the first that reached the goal to compare them with.
  bool reached_shown = false;
  for (std::size_t k = 0; k < r.check_traces.size(); ++k) {
    const auto& t = r.check_traces[k];
    if (t.goal_reached && reached_shown) continue;
    reached_shown = reached_shown || t.goal_reached;
    out += fmt::format("\nRun {}:\n{}", k + 1, dpa::agent::format_trace(t, m, option_names));
  }
  return out;
}

int run_command(const RunArgs& args) {
  const std::string strategy = strategy_name(args.strategy);
  check_protocol(args.protocol, args.cycles);
  int domain = 0;
  tg::Map map = args.map_file.empty() ? tg::domain(domain = domain_number(args.domain)) : tg::load_map(args.map_file);
  const int steps = args.protocol.steps_for(domain);
  prepare_output(args.out);
  tg::render(map).save(args.out / "map.svg");

  dpa::Rng rng(args.seed);
  const dpa::ThreadLimit limit(args.protocol.abstraction_threads);  // the goal translation's learners too
  std::string cycles_csv = "cycle,options,transitions,initiation,symbols,actions,success,success_rate,replan_success_rate,"
                           "task_plan_length,seconds\n";
  int result = 0;
  with_loop(strategy, Game(map), args.protocol, steps, [&](auto& loop) {
    fmt::print("Discover-Plan-Act on {} with {} ({} cycles, dpa_eps {}, dpa_steps {}, seed {}; build {})\n",
               domain ? fmt::format("domain {}", domain) : args.map_file, strategy, args.cycles, args.protocol.dpa_eps,
               steps, args.seed, build_id);
    loop.run(args.cycles, rng, [&](const CycleReport& r) {
      const fs::path dir = args.out / fmt::format("cycle-{:02}", r.cycle + 1);
      fs::create_directories(dir);
      if (loop.domain()) dpa::ppddl::write_domain(*loop.domain(), dir / "domain.ppddl");
      if (loop.task_problem()) dpa::ppddl::write_problem(*loop.task_problem(), dir / "problem.ppddl");
      if (loop.target_problem()) dpa::ppddl::write_problem(*loop.target_problem(), dir / "im_goal.ppddl");
      if (loop.model()) write_text(dir / "model.txt", dpa::abstraction::describe_model(*loop.model()));
      std::string plans = "PLAN TASK GOAL:\n\n";
      plans += r.task_plan_found ? dpa::agent::format_plan(r.task_plan_names) : (r.goal_symbols ? "no plan" : "no goal symbols yet");
      plans += "\n\nPLAN IM GOAL:\n\n";
      plans += r.exploration_plan.empty() ? "none" : dpa::agent::format_plan(r.exploration_plan_names);
      if (!r.model_error.empty()) plans += "\n\nno model: " + r.model_error;
      write_text(dir / "plans.txt", plans + "\n");
      if (!r.check_traces.empty() && loop.model()) write_text(dir / "task_plan_trace.txt", trace_text(r, *loop.model(), loop));
      cycles_csv += fmt::format("{},{},{},{},{},{},{},{},{},{},{:.3f}\n", r.cycle + 1, r.options, r.transitions,
                                r.initiation, r.symbols, r.actions, r.success() ? 1 : 0, r.success_rate(),
                                r.replan_success_rate(), r.task_plan_found ? static_cast<long long>(r.task_plan.size()) : -1LL,
                                r.seconds.total);
      write_text(args.out / "cycles.csv", cycles_csv);
      fmt::print("{}\n", one_line(r));
      std::fflush(stdout);
    });

    if (loop.model()) draw_symbols(*loop.model(), map, loop.transitions(), args.out / "symbols");
    if (args.save_data) {
      dpa::csv::write_transitions(loop.transitions(), args.out / "transitions.csv");
      dpa::csv::write_initiation(loop.initiation(), args.out / "initiation.csv");
    }
    if (!loop.task_plan().empty()) {
      // Replays the final task plan from a reset, recording every primitive step, up to 20 times:
      // the first replay that reaches the goal is task_plan.svg (the first replay when none does),
      // the first that fails is task_plan_failed.svg, to show where the world parts from the model.
      dpa::Rng replay(args.seed ^ 0x9e3779b97f4a7c15ULL);
      auto replay_once = [&](tg::RecordingGame& recorder) {
        recorder.reset(replay);
        recorder.clear();
        for (auto id : loop.task_plan()) {
          const auto& o = loop.options().at(id);
          recorder.label(o.name(recorder));
          if (dpa::options::can_execute(recorder, o))
            dpa::options::run(recorder, o, replay, dpa::options::default_max_steps, nullptr, nullptr);
          if (recorder.goal_reached()) return true;
        }
        return false;
      };
      auto draw = [&](const tg::RecordingGame& recorder, const fs::path& file) {
        tg::render_animation(map, recorder.frames(), recorder.labels(), {.stride = 2}).save(file);
      };
      constexpr int replays = 20;
      int first_reached = 0, first_failed = 0;
      for (int k = 1; k <= replays && !(first_reached && first_failed); ++k) {
        tg::RecordingGame recorder{Game(map)};
        const bool reached = replay_once(recorder);
        if (reached && !first_reached) {
          first_reached = k;
          draw(recorder, args.out / "task_plan.svg");
        } else if (!reached && !first_failed) {
          first_failed = k;
          draw(recorder, args.out / "task_plan_failed.svg");
          if (!first_reached) draw(recorder, args.out / "task_plan.svg");  // until a replay reaches the goal
        }
      }
      fmt::print("\nTask plan (ω^g) of the last cycle{}:\n{}\n",
                 first_reached ? fmt::format(", which reached the goal in replay {}", first_reached)
                               : fmt::format(" (none of {} replays reached the goal)", replays),
                 dpa::agent::format_plan(loop.names_of(loop.task_plan())));
      if (first_failed)
        fmt::print("Replay {} did not reach the goal: {}/task_plan_failed.svg shows where it stopped.\n", first_failed,
                   args.out.string());
    } else {
      fmt::print("\nNo task plan in the last cycle (the goal was {}).\n",
                 loop.model() && loop.model()->goal_symbols() ? "not reachable in the model" : "never reached during exploration");
      result = 0;
    }
    fmt::print("\nPictures: {0}/map.svg, {0}/symbols/, {0}/task_plan.svg; PPDDL, plans and model.txt per cycle in {0}/cycle-NN/\n",
               args.out.string());
  });
  return result;
}

// ---------------------------------------------------------------------------------------------
// experiment, merge, plot
// ---------------------------------------------------------------------------------------------

struct ExperimentArgs {
  std::vector<std::string> domains{"1", "2", "3", "4", "5"};
  std::vector<std::string> strategies{"AB", "GB", "DB"};
  int trials = 10;
  int cycles = 15;
  std::uint64_t seed = 2024;
  std::string shard = "1/1";
  int threads = 2;
  fs::path out;
  bool print_settings = false;
  std::vector<fs::path> maps;  // map files run beside (or, without --domains, instead of) the domains
  bool domains_given = false;
  Protocol protocol;
};

// The worlds of a grid by the grid's domain name: "domain1".."domain5", and "map-<name>" for a map file.
struct GridWorlds {
  std::vector<std::pair<std::string, tg::Map>> worlds;
  std::string settings;  // " maps=<name>:<hash of the map text>,..." so a changed map is never resumed
  const tg::Map& operator[](const std::string& name) const {
    for (const auto& [n, m] : worlds)
      if (n == name) return m;
    dpa::fail("experiment: no world named '{}'", name);
  }
};

GridWorlds grid_worlds(const ExperimentArgs& a) {
  GridWorlds w;
  if (a.domains_given || a.maps.empty())
    for (const auto& d : a.domains) {
      const int n = domain_number(d);
      w.worlds.emplace_back(fmt::format("domain{}", n), tg::domain(n));
    }
  std::vector<std::string> hashes;
  for (const auto& file : a.maps) {
    dpa_examples::require_input_file(file, "--maps");
    tg::Map map = tg::load_map(file);
    const std::string name = dpa::ppddl::to_name("map-" + (map.name.empty() ? file.stem().string() : map.name));
    const std::string text = map.to_text();
    std::uint64_t h = 0xcbf29ce484222325ULL;
    for (unsigned char c : text) h = (h ^ c) * 0x100000001b3ULL;  // FNV-1a of the map as parsed
    hashes.push_back(fmt::format("{}:{:016x}", name, h));
    w.worlds.emplace_back(name, std::move(map));
  }
  if (!hashes.empty()) w.settings = fmt::format(" maps={}", fmt::join(hashes, ","));
  return w;
}

dpa::agent::Grid make_grid(const ExperimentArgs& a, const GridWorlds& worlds) {
  dpa::agent::Grid g;
  for (const auto& [name, map] : worlds.worlds) g.domains.push_back(name);
  for (const auto& s : a.strategies) g.strategies.push_back(strategy_name(s));
  g.trials = a.trials;
  g.cycles = a.cycles;
  g.seed = a.seed;
  g.columns = metric_columns();
  const bool novelty = std::find(g.strategies.begin(), g.strategies.end(), "NB") != g.strategies.end();
  g.settings = a.protocol.describe(novelty) + worlds.settings;
  g.build = build_id;
  // Novelty babbling takes distance babbling's seeds, so that each of its trials pairs with the DB
  // trial that starts alike (treasure_game compare --pair DB=NB).
  if (novelty) g.seed_as.emplace_back("NB", "DB");
  g.validate();
  return g;
}

// Where each complete trial stands at its last cycle, the first step in finding out why a figure
// falls short: its task plan succeeded; a plan was found and never reached the goal; goal symbols
// but no plan; goal symbols learned in some cycle and lost again; never any goal symbols (the goal
// was not in the data, or no conjunction scored).
std::string outcome_table(const dpa::agent::Results& results) {
  const auto& g = results.grid();
  std::string table =
      "| domain | strategy | complete trials | succeeded | plan fails | no plan | goal symbols lost | never goal symbols |\n"
      "|---|---|---|---|---|---|---|---|\n";
  for (std::size_t d = 0; d < g.domains.size(); ++d)
    for (std::size_t s = 0; s < g.strategies.size(); ++s) {
      int complete = 0, succeeded = 0, fails = 0, no_plan = 0, lost = 0, never = 0;
      for (int t = 0; t < g.trials; ++t) {
        bool all = true, ever_goal = false;
        for (int c = 0; c < g.cycles && all; ++c) {
          const dpa::agent::Results::Key k{int(d), int(s), t, c};
          all = results.rows().count(k) > 0;
          if (all) ever_goal = ever_goal || results.number(k, "goal_symbols") > 0;
        }
        if (!all) continue;
        ++complete;
        const dpa::agent::Results::Key last{int(d), int(s), t, g.cycles - 1};
        if (results.number(last, "success") > 0) ++succeeded;
        else if (!ever_goal) ++never;
        else if (results.number(last, "goal_symbols") == 0) ++lost;
        else if (results.number(last, "task_plan_length") < 0) ++no_plan;
        else ++fails;
      }
      table += fmt::format("| {} | {} | {} | {} | {} | {} | {} | {} |\n", g.domains[d], g.strategies[s], complete,
                           succeeded, fails, no_plan, lost, never);
    }
  return table;
}

// The mean of a column over a cell's trials at one cycle, skipping NaN (a figure the cycle could not
// have: no previous model, no task plan); NaN when no trial has it.
double mean_over_trials(const dpa::agent::Results& results, int d, int s, int cycle, std::string_view column) {
  double sum = 0;
  int n = 0;
  for (int t = 0; t < results.grid().trials; ++t) {
    const dpa::agent::Results::Key k{d, s, t, cycle};
    if (!results.contains(k)) continue;
    const double v = results.number(k, column);
    if (std::isfinite(v)) sum += v, ++n;
  }
  return n ? sum / n : std::nan("");
}

// Model fidelity (agent/fidelity.hpp) per domain and strategy: the previous model on each cycle's
// new data at the last cycle, the calibration of ω^g (|model probability - open-loop fraction| at the
// last cycle, and the Brier score of the model's probability against every check run of every
// cycle with a plan), and how often ω^EX reached its target; plus one chart per domain. Empty for
// a grid recorded without the fidelity columns.
std::string fidelity_summary(const dpa::agent::Results& results, const fs::path& folder) {
  const auto& g = results.grid();
  for (const char* c : {"pre_balanced_accuracy", "effect_top1", "calibration_error", "reach_fraction"})
    if (dpa::agent::detail::position_of(g.columns, c) < 0) return {};
  // The model's probability of ω^g's options where the grid recorded it, else of its actions (older grids).
  const bool option_level = dpa::agent::detail::position_of(g.columns, "task_option_probability") >= 0;
  std::string table =
      "| domain | strategy | preconditions: balanced accuracy | effects: top-1 | effects: mean ln p | effects: grounded | "
      "ω^g: abs(p − f) | ω^g: Brier | ω^EX reached its target |\n|---|---|---|---|---|---|---|---|---|\n";
  auto cell = [](double v, const char* format) { return std::isfinite(v) ? fmt::format(fmt::runtime(format), v) : std::string("–"); };
  double brier_all = 0;
  long long runs_all = 0;
  const int last = g.cycles - 1;
  for (std::size_t d = 0; d < g.domains.size(); ++d) {
    std::vector<dpa::io::chart::Series> series;
    for (std::size_t s = 0; s < g.strategies.size(); ++s) {
      const int di = static_cast<int>(d), si = static_cast<int>(s);
      // Brier over every check run of every cycle with ω^g: f (1 - p)^2 + (1 - f) p^2 per cycle.
      double brier = 0, reached = 0, replays = 0;
      long long runs = 0;
      for (const auto& [k, values] : results.rows()) {
        if (k.domain != di || k.strategy != si) continue;
        const double err = results.number(k, "calibration_error");
        if (std::isfinite(err)) {
          const double p = results.number(k, option_level ? "task_option_probability" : "task_plan_probability"),
                       f = results.number(k, "success_rate");
          brier += f * (1 - p) * (1 - p) + (1 - f) * p * p;
          ++runs;
        }
        const double r = results.number(k, "reach_fraction");
        if (std::isfinite(r)) reached += r, ++replays;
      }
      brier_all += brier, runs_all += runs;
      table += fmt::format("| {} | {} | {} | {} | {} | {} | {} | {} | {} |\n", g.domains[d], g.strategies[s],
                           cell(mean_over_trials(results, di, si, last, "pre_balanced_accuracy"), "{:.3f}"),
                           cell(mean_over_trials(results, di, si, last, "effect_top1"), "{:.3f}"),
                           cell(mean_over_trials(results, di, si, last, "effect_log_probability"), "{:.2f}"),
                           cell(mean_over_trials(results, di, si, last, "effect_grounded"), "{:.3f}"),
                           cell(mean_over_trials(results, di, si, last, "calibration_error"), "{:.2f}"),
                           cell(runs ? brier / static_cast<double>(runs) : std::nan(""), "{:.3f}"),
                           cell(replays ? reached / replays : std::nan(""), "{:.2f}"));
      dpa::io::chart::Series pre{g.strategies[s] + " preconditions", {}, {}, {}, {}}, eff{g.strategies[s] + " effects", {}, {}, {}, {}};
      pre.color = eff.color = dpa::io::chart::palette()[s % dpa::io::chart::palette().size()];
      eff.dashed = true;
      for (int c = 0; c < g.cycles; ++c) {
        const double a = mean_over_trials(results, di, si, c, "pre_balanced_accuracy");
        const double b = mean_over_trials(results, di, si, c, "effect_top1");
        if (std::isfinite(a)) pre.x.push_back(c + 1), pre.y.push_back(a);
        if (std::isfinite(b)) eff.x.push_back(c + 1), eff.y.push_back(b);
      }
      for (auto* line : {&pre, &eff})
        if (!line->x.empty()) series.push_back(std::move(*line));
    }
    if (series.empty()) continue;
    dpa::io::chart::line_chart(series, {.title = fmt::format("{}: the last model on each cycle's new data", g.domains[d]),
                                        .y_label = "balanced accuracy (solid), top-1 (dashed)",
                                        .width = 720})
        .save(folder / fmt::format("chart-fidelity-{}.svg", g.domains[d]));
  }
  return table + fmt::format("\nBrier score of ω^g's model probability over all {} cycles with a plan: {}\n", runs_all,
                             cell(runs_all ? brier_all / static_cast<double>(runs_all) : std::nan(""), "{:.3f}"));
}

// One SVG chart per domain (Figure 6: success ratio per cycle per strategy, 95% Wilson band) and a
// summary table (markdown) of the success ratio at cycles 5, 10 and the last, with time per domain.
std::string plot(const fs::path& folder) {
  const auto results = dpa::agent::read_results(folder);
  const auto& g = results.grid();
  const auto summary = dpa::agent::summarize(results, "success");
  const auto strict = dpa::agent::summarize(results, "success_rate");
  const auto replan = dpa::agent::summarize(results, "replan_success_rate");
  std::vector<int> marks;
  for (int c : {5, 10, g.cycles})
    if (c <= g.cycles && std::find(marks.begin(), marks.end(), c) == marks.end()) marks.push_back(c);
  std::string table = "| domain | strategy | trials |";
  for (int c : marks) table += fmt::format(" cycle {} |", c);
  table += " strict (last) | replanning (last) | minutes |\n|---|---|---|";
  for (std::size_t i = 0; i < marks.size() + 3; ++i) table += "---|";
  table += "\n";
  for (std::size_t d = 0; d < g.domains.size(); ++d) {
    std::vector<dpa::io::chart::Series> series;
    for (std::size_t s = 0; s < g.strategies.size(); ++s) {
      dpa::io::chart::Series line{g.strategies[s], {}, {}, {}, {}};
      for (int c = 0; c < g.cycles; ++c) {
        const auto& cell = summary[d][s][static_cast<std::size_t>(c)];
        if (cell.trials == 0) continue;
        line.x.push_back(c + 1);
        line.y.push_back(cell.mean);
        line.low.push_back(cell.low);
        line.high.push_back(cell.high);
      }
      double seconds = 0;
      for (const auto& [k, values] : results.rows())
        if (k.domain == int(d) && k.strategy == int(s)) seconds += results.number(k, "time_total");
      const auto& last = summary[d][s][static_cast<std::size_t>(g.cycles - 1)];
      table += fmt::format("| {} | {} | {} |", g.domains[d], g.strategies[s], last.trials);
      for (int c : marks) {
        const auto& cell = summary[d][s][static_cast<std::size_t>(c - 1)];
        table += cell.trials ? fmt::format(" {:.0f}% [{:.0f}, {:.0f}] |", 100 * cell.mean, 100 * cell.low, 100 * cell.high)
                             : std::string(" – |");
      }
      const auto& sl = strict[d][s][static_cast<std::size_t>(g.cycles - 1)];
      const auto& rl = replan[d][s][static_cast<std::size_t>(g.cycles - 1)];
      table += fmt::format(" {} | {} | {:.1f} |\n", sl.trials ? fmt::format("{:.0f}%", 100 * sl.mean) : "–",
                           rl.trials ? fmt::format("{:.0f}%", 100 * rl.mean) : "–", seconds / 60);
      if (!line.x.empty()) series.push_back(std::move(line));
    }
    if (series.empty()) continue;
    dpa::io::chart::line_chart(series, {.title = fmt::format("{}: success ratio of ω^g over {} trials (95% Wilson band)",
                                                             g.domains[d], g.trials)})
        .save(folder / fmt::format("chart-{}.svg", g.domains[d]));
  }
  table += "\n" + outcome_table(results);
  if (const auto fidelity = fidelity_summary(results, folder); !fidelity.empty())
    table += "\nModel fidelity at the last cycle (the previous model on the cycle's new data; charts "
             "chart-fidelity-<domain>.svg):\n\n" + fidelity;
  write_text(folder / "summary.md", table);
  return table;
}

// Two experiments of the same runs (an ablation: other settings or another build), cycle by cycle:
// the paired cycles, how many succeed in each, which fail in one and succeed in the other, and
// how many explored alike (the same options, transitions and initiation rows), as a markdown table.
std::string compare(const fs::path& a_folder, const fs::path& b_folder, const std::vector<std::string>& pair_args) {
  const auto a = dpa::agent::read_results(a_folder);
  const auto b = dpa::agent::read_results(b_folder);
  std::vector<std::pair<std::string, std::string>> pairs;
  for (const auto& p : pair_args) {
    const auto eq = p.find('=');
    if (eq == std::string::npos || eq == 0 || eq + 1 == p.size())
      dpa::fail("--pair '{}': expected A=B, a strategy of the first experiment and one of the second", p);
    pairs.emplace_back(strategy_name(p.substr(0, eq)), strategy_name(p.substr(eq + 1)));
  }
  const auto cells = dpa::agent::compare_paired(a, b, "success", {"options", "transitions", "initiation"}, pairs);
  std::string out = fmt::format("A: {} ({})\nB: {} ({})\n\n", a_folder.string(), a.grid().settings, b_folder.string(),
                                b.grid().settings);
  out +=
      "| domain | strategy | paired trials | paired cycles | A succeeds | B succeeds | gained by B | lost by B | "
      "explored alike | trials better / worse in B | sign test p |\n|---|---|---|---|---|---|---|---|---|---|---|\n";
  std::string detail;
  for (const auto& c : cells) {
    out += fmt::format("| {} | {} | {} | {} | {} | {} | {} | {} | {} | {} / {} | {:.3g} |\n", c.domain, c.strategy, c.runs,
                       c.cycles, c.succeeded_a, c.succeeded_b, c.gained, c.lost, c.alike, c.trials_better, c.trials_worse,
                       c.sign_test_p);
    // cycles are 1-based here, as `run` and the charts count them
    auto cycles_text = [](const std::vector<std::pair<int, int>>& at) {
      std::string text;
      for (const auto& [trial, cycle] : at) text += fmt::format("{}trial {} cycle {}", text.empty() ? "" : ", ", trial, cycle + 1);
      return text;
    };
    if (c.gained) detail += fmt::format("{} {} gained: {}\n", c.domain, c.strategy, cycles_text(c.gained_at));
    if (c.lost) detail += fmt::format("{} {} lost: {}\n", c.domain, c.strategy, cycles_text(c.lost_at));
  }
  return out + (detail.empty() ? std::string() : "\n" + detail);
}

int experiment_command(const ExperimentArgs& args) {
  check_protocol(args.protocol, args.cycles);
  const auto worlds = grid_worlds(args);
  const auto grid = make_grid(args, worlds);
  if (args.print_settings) {  // the grid's identity as grid.txt records it, without running
    fmt::print("settings: {}\n", grid.settings);
    return 0;
  }
  const auto shard = dpa::agent::Shard::parse(args.shard);
  if (args.threads < 1) dpa::fail("--threads {}: need at least 1", args.threads);
  prepare_output(args.out);
  auto protocol = args.protocol;
  // Trials run in parallel; each abstraction then uses one thread, so the cores are not oversubscribed.
  if (protocol.abstraction_threads == 0 && args.threads > 1) protocol.abstraction_threads = 1;

  std::optional<dpa::io::Progress> progress;
  auto trial = [&](const dpa::agent::Run& run, dpa::agent::CycleSink& sink) {
    const int domain = run.domain.starts_with("domain") ? domain_number(run.domain) : 0;
    dpa::Rng rng(run.seed);
    with_loop(run.strategy, Game(worlds[run.domain]), protocol, protocol.steps_for(domain), [&](auto& loop) {
      // A killed trial resumes at its next cycle from the checkpoint the runner keeps.
      dpa::agent::run_checkpointed(loop, rng, run.cycles, sink, [&](const CycleReport& r) {
        auto rec = sink.record();
        fill(rec, r);
        return rec;
      });
    });
  };
  const auto summary = dpa::agent::run_grid(
      grid, trial,
      {.out = args.out,
       .shard = shard,
       .threads = args.threads,
       .on_cycle =
           [&](const dpa::agent::Run& run, int cycle) {
             if (progress) progress->advance(1, fmt::format("{} {} trial {} cycle {}", run.domain, run.strategy, run.trial, cycle + 1));
           },
       .on_start =
           [&](long long done, long long total) {
             progress.emplace(total, "cycles");
             progress->skip(done);
           }});
  if (progress) progress->finish();
  fmt::print("{}: {} rows ({} new, {} resumed) of {}\n", summary.results.string(), summary.rows_resumed + summary.rows_written,
             summary.rows_written, summary.rows_resumed, summary.rows_total);
  if (summary.interrupted) {
    fmt::print("interrupted: run the same command again to resume\n");
    return 130;
  }
  if (shard.whole()) fmt::print("\n{}\ncharts: {}/chart-<domain>.svg\n", plot(args.out), args.out.string());
  else fmt::print("shard {} done; join the shards with: treasure_game merge --out DIR <shard folders>\n", args.shard);
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"Discover-Plan-Act on the Treasure Game"};
  app.require_subcommand(1);

  std::list<dpa_examples::RuleOptions> rule_options;  // one per command, resolved after parsing
  auto add_protocol = [&rule_options](CLI::App* cmd, Protocol& p) {
    cmd->add_option("--dpa-eps", p.dpa_eps, "collection episodes per cycle");
    cmd->add_option("--dpa-steps", p.dpa_steps, "option executions per collection episode (0 = the paper's per domain)");
    cmd->add_option("--d-eps", p.d_eps, "discovery episodes per cycle");
    cmd->add_option("--d-steps", p.d_steps, "primitive selections per discovery episode");
    cmd->add_option("--check-runs", p.check_runs, "open-loop executions of the task plan per cycle");
    cmd->add_option("--replan-runs", p.replan_runs, "closed-loop (replanning) executions per cycle");
    cmd->add_option("--sigma", p.sigma, "distance babbling noise per dimension");
    cmd->add_option("--novelty-width", p.novelty_width, "novelty babbling counts single symbols (1) or pairs (2)");
    auto& rules = rule_options.emplace_back(*cmd, p.model);
    rules.flag("--narrow-goal", p.narrow_goal, reference_loop().narrow_model_goal,
               "narrow the model's goal symbols with the end states that were not goals");
    rules.flag("--producible-targets", p.producible_targets, reference_loop().translation.producible_only,
               "translate targets and goal states only into symbols the model can make true");
    rules.value("--goal-states", p.goal_states, reference_loop().goal_translation_states,
                "without goal symbols from the model, translate up to this many goal states (0 = off)");
  };

  RunArgs run;
  auto* run_cmd = app.add_subcommand("run", "one run: PPDDL, plans and pictures per cycle");
  run_cmd->add_option("--domain", run.domain, "built-in domain 1..5");
  run_cmd->add_option("--map", run.map_file, "a map file instead of a built-in domain");
  run_cmd->add_option("--strategy", run.strategy, "AB, GB, DB or NB (novelty babbling)");
  run_cmd->add_option("--cycles", run.cycles, "cycles");
  run_cmd->add_option("--seed", run.seed, "seed (an experiment's results.csv lists each run's)");
  run_cmd->add_option("--out", run.out, "output folder")->required();
  run_cmd->add_option("--threads", run.protocol.abstraction_threads, "threads for the abstraction and the learners (0 = all)");
  run_cmd->add_flag("--save-data", run.save_data,
                    "write the data of the last cycle as transitions.csv and initiation.csv (for abstract)");
  add_protocol(run_cmd, run.protocol);

  ExperimentArgs exp;
  auto* exp_cmd = app.add_subcommand("experiment", "the grid domains x strategies x trials x cycles");
  auto* domains_opt = exp_cmd->add_option("--domains", exp.domains, "built-in domains")->delimiter(',');
  exp_cmd->add_option("--maps", exp.maps,
                      "map files, run as worlds named map-<name> (without --domains: instead of the built-in ones; "
                      "--dpa-steps, else 150)")
      ->delimiter(',');
  exp_cmd->add_option("--strategies", exp.strategies, "strategies: AB, GB, DB (the paper's) and NB (novelty babbling)")
      ->delimiter(',');
  exp_cmd->add_option("--trials", exp.trials, "trials per domain and strategy");
  exp_cmd->add_option("--cycles", exp.cycles, "cycles per trial");
  exp_cmd->add_option("--seed", exp.seed, "experiment seed (run seeds derive from it)");
  exp_cmd->add_option("--shard", exp.shard, "run slice k of n (k/n)");
  exp_cmd->add_option("--threads", exp.threads, "trials at once");
  exp_cmd->add_option("--out", exp.out, "experiment folder (resumed if it holds this grid)")->required();
  exp_cmd->add_flag("--print-settings", exp.print_settings,
                    "print the settings line of the grid's identity (grid.txt) and exit without running");
  add_protocol(exp_cmd, exp.protocol);

  fs::path merge_out;
  std::vector<fs::path> merge_inputs;
  auto* merge_cmd = app.add_subcommand("merge", "join shard results into one results.csv, then plot");
  merge_cmd->add_option("--out", merge_out, "folder for the merged results")->required();
  merge_cmd->add_option("inputs", merge_inputs, "shard folders or results CSV files")->required();

  fs::path compare_a, compare_b;
  std::vector<std::string> compare_pairs;
  auto* compare_cmd = app.add_subcommand("compare", "two experiments of the same runs, cycle by cycle (an ablation)");
  compare_cmd->add_option("a", compare_a, "experiment folder A")->required();
  compare_cmd->add_option("b", compare_b, "experiment folder B (the same domains, strategies, trials and seed)")->required();
  compare_cmd->add_option("--pair", compare_pairs,
                          "S=T: pair A's strategy S with B's strategy T (e.g. DB=NB: novelty babbling takes distance "
                          "babbling's seeds)");

  fs::path plot_dir;
  auto* plot_cmd = app.add_subcommand("plot", "charts and summary table of an experiment folder");
  plot_cmd->add_option("folder", plot_dir, "experiment folder")->required();

  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e);
  }
  return dpa_examples::guarded_main("treasure_game", [&] {
    for (auto& rules : rule_options) rules.resolve();
    if (*run_cmd) {
      dpa_examples::require_at_least("--threads", run.protocol.abstraction_threads, 0, "0 = all cores");
      if (!run.map_file.empty()) dpa_examples::require_input_file(run.map_file, "--map");
      return run_command(run);
    }
    if (*exp_cmd) {
      exp.domains_given = domains_opt->count() > 0;
      return experiment_command(exp);
    }
    if (*merge_cmd) {
      for (const auto& input : merge_inputs)
        if (!fs::is_directory(input)) dpa_examples::require_input_file(input, "merge input");
      auto m = dpa::agent::merge_results(merge_inputs, merge_out);
      fmt::print("{}/results.csv: {} of {} rows\n", merge_out.string(), m.rows, m.rows_expected);
      for (const auto& r : m.incomplete_runs) fmt::print("  incomplete: {}\n", r);
      fmt::print("\n{}", plot(merge_out));
      return m.incomplete_runs.empty() ? 0 : 2;
    }
    if (*compare_cmd) {
      fmt::print("{}", compare(compare_a, compare_b, compare_pairs));
      return 0;
    }
    if (*plot_cmd) {
      fmt::print("{}", plot(plot_dir));
      return 0;
    }
    return 0;
  });
}
