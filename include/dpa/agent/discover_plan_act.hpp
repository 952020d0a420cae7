// The Discover-Plan-Act loop (Algorithm 1 of Sartor et al.): each cycle
// discovers options and collects data after replaying the exploration plan ω^EX, rebuilds the
// symbolic model on all data, plans ω^EX to a target from the goal selector, and scores the model by
// planning ω^g to the task goal and executing it in the environment. The only place that knows the order.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <functional>
#include <limits>
#include <map>
#include <optional>
#include <string>
#include <type_traits>
#include <utility>
#include <variant>
#include <vector>

#include <fmt/format.h>

#include "dpa/abstraction/abstraction.hpp"
#include "dpa/agent/fidelity.hpp"
#include "dpa/agent/goal_selector.hpp"
#include "dpa/agent/plan_trace.hpp"
#include "dpa/agent/state_to_symbols.hpp"
#include "dpa/core/archive.hpp"
#include "dpa/core/concepts.hpp"
#include "dpa/core/dataset.hpp"
#include "dpa/core/error.hpp"
#include "dpa/core/random.hpp"
#include "dpa/core/stopwatch.hpp"
#include "dpa/core/types.hpp"
#include "dpa/options/discovery.hpp"
#include "dpa/options/explore.hpp"
#include "dpa/options/option.hpp"
#include "dpa/planning/search.hpp"
#include "dpa/planning/simulate.hpp"
#include "dpa/planning/task.hpp"
#include "dpa/ppddl/ast.hpp"

namespace dpa::agent {

struct DiscoverPlanActConfig {
  options::DiscoveryConfig discovery{};  // d_eps = 1, d_steps = 200 selections (Table 2)
  options::CollectConfig collect{};      // dpa_eps = 4 episodes; dpa_steps per episode (per world)
  // Planner calls per cycle for ω^EX: the first target plus the published driver's 20 retries.
  int target_attempts = 21;
  // Search budgets (ω^EX and replanning; ω^g). The expansion counts are the limits that bind, so a
  // seed gives the same cycles on any machine; the times only guard against a runaway search
  // (CycleReport::searches_out_of_time counts the searches they stopped).
  planning::SearchBudget target_budget{20'000, 60.0};
  planning::SearchBudget task_budget{50'000, 120.0};
  // The score: ω^g executed open-loop `check_runs` times from a plain reset (the driver: any of 20).
  int check_runs = 20;
  // Closed-loop check: execute ω^g, and replan from the observed symbols whenever the next option
  // cannot start, the plan ran out, or the next action's precondition does not hold in the observed
  // symbols (see replan_run); 0 runs switches it off.
  int replan_runs = 20;
  int max_replans = 20;  // per run
  // The closed-loop check searches once per observed symbolic state and reuses that answer in
  // later runs of the same cycle: its 20 runs meet the same states again and again, and a search
  // that finds nothing spends its whole expansion budget, possibly hundreds of times a cycle. Nothing changes for a planner whose answer depends only on the task and the
  // start, as the built-in one's does while the expansion limit binds; switch it off for a planner
  // that draws at random.
  bool memoize_replans = true;
  StateToSymbolsConfig translation{};
  // When the model has no goal symbols although exploration reached the task goal, translate the
  // goal states themselves into symbols (as the paper describes Σ_g), trying up to this many
  // distinct goal-flagged end states in row order; the first whose translation has a task plan is
  // the goal. Each translation is narrowed with the end states that were not goals
  // (exclude_non_goals). The model's goal classifier (the reference's procedure) needs several goal
  // states: an SVM cannot be tuned and calibrated on one, so without this an agent that reached the
  // goal once has no goal to plan to. 0 = off, the reference's behaviour. The translation draws from
  // the check's stream, so the agent explores exactly as it would without it.
  int goal_translation_states = 5;
  // Narrow the model's own goal symbols as the translated ones are (exclude_non_goals), from the
  // first goal-flagged end state in which they hold. Goal completion adds a factor only when one
  // symbol holds in every goal state, and goal states can differ on a factor the goal needs (an
  // object held in either of two places): the goal then leaves that factor out, and end states that
  // are not goals satisfy it. Off by default, as in the reference.
  bool narrow_model_goal = false;
  // Experience::initial_state for the goal selector; empty = the mean recorded reset state.
  std::optional<State> selector_origin{};

  // The reference's loop: the goal only from the model's goal classifier, targets translated into
  // any symbols. (Default-constructed differs only in goal_translation_states = 5.)
  static DiscoverPlanActConfig reference() {
    DiscoverPlanActConfig c;
    c.goal_translation_states = 0;
    return c;
  }
  // The loop the programs use, with AbstractionConfig::recommended(): goal states translated when
  // the model has no goal symbols, the model's goal narrowed likewise, targets translated only into
  // symbols the model can make true, and the translation's support rule the abstraction's.
  static DiscoverPlanActConfig recommended() {
    DiscoverPlanActConfig c;
    c.goal_translation_states = 5;
    c.narrow_model_goal = true;
    c.translation.producible_only = true;
    c.translation.search.require_support = abstraction::AbstractionConfig::recommended().grounding.require_support;
    return c;
  }
};

// Everything one cycle did, for logs, the results CSV and the example's pictures.
struct CycleReport {
  int cycle = 0;
  // options and data (after this cycle)
  std::size_t options = 0, new_options = 0;
  Index transitions = 0, initiation = 0, new_transitions = 0;
  // the model
  bool model_built = false;
  std::string model_error;  // why the model could not be built (too little data in early cycles)
  std::size_t partitions = 0, symbols = 0, actions = 0, factors = 0;
  // the target and ω^EX (for the next cycle)
  int target_attempts = 0;  // goal-selector calls made
  // Why attempts gave no ω^EX: no symbols fit the target (the translation found none), no plan
  // within target_budget, or an empty plan (the target already holds at the start). A cycle whose
  // attempts all fail explores by the collection's random walk alone, as action babbling does.
  int targets_untranslated = 0, targets_unsolved = 0, targets_at_start = 0;
  // Of the unsolved: the search stopped at its budget (the target may be reachable in the model),
  // as far as the planner tells (planning::DeterminizedAStar::last_stats); the rest are unreachable.
  int targets_out_of_budget = 0;
  // Searches of this cycle (targets, task, goal states, replanning) stopped by a budget's time
  // limit rather than its expansion count: nonzero means the cycle may differ on another machine.
  int searches_out_of_time = 0;
  std::optional<State> target{};
  std::vector<int> target_symbols;
  double target_score = 0;
  std::vector<OptionId> exploration_plan;
  std::vector<std::string> exploration_plan_names;
  // the task: ω^g and its scores
  bool goal_symbols = false;
  bool goal_translated = false;  // the goal came from translating goal states, not the model's goal classifier
  std::vector<OptionId> task_plan;
  std::vector<std::string> task_plan_names;
  bool task_plan_found = false;
  double task_plan_probability = 0;  // in the model, exact: of ω^g's actions
  // Of its options, run as the check runs them (planning::option_success_probability): where an
  // outcome leaves the plan's next action inapplicable, another action of that option may carry on.
  // NaN where its distribution over states outgrew the bound.
  double task_option_probability = 0;
  int check_runs = 0, check_successes = 0;
  std::vector<PlanTrace> check_traces;  // one per open-loop check run: where ω^g parted from the model
  int replan_runs = 0, replan_successes = 0;
  double mean_replans = 0;
  // How well the previous cycle's model predicted this cycle's new data (prequential), and whether
  // the previous cycle's ω^EX, replayed at the start of collection, reached its target symbols.
  ModelFidelity fidelity;
  ExplorationReach reach;
  // |model probability of ω^g's options − fraction of the open-loop runs that reached the goal|; NaN
  // without ω^g. The options' probability, since the check runs run options, not actions.
  double calibration_error() const {
    return task_plan_found && check_runs > 0 ? std::abs(task_option_probability - success_rate())
                                             : std::numeric_limits<double>::quiet_NaN();
  }
  bool success() const { return check_successes > 0; }  // the published driver's score
  double success_rate() const { return check_runs ? double(check_successes) / check_runs : 0.0; }
  double replan_success_rate() const { return replan_runs ? double(replan_successes) / replan_runs : 0.0; }
  // The check runs that failed in the way `f` says (PlanTrace::failure).
  int check_failures(PlanFailure f) const {
    return static_cast<int>(std::count_if(check_traces.begin(), check_traces.end(),
                                          [f](const PlanTrace& t) { return t.failure() == f; }));
  }
  struct Seconds {
    double discover = 0, collect = 0, fidelity = 0, abstraction = 0, target = 0, task = 0, check = 0, total = 0;
  } seconds;
};

// "[ 1:(go_down,{}),\n  2:(go_left,go_up) ]": the paper's readable plan (Figure "plans generated").
inline std::string format_plan(const std::vector<std::string>& names) {
  if (names.empty()) return "[ ]";
  std::string out = "[ ";
  for (std::size_t k = 0; k < names.size(); ++k) {
    if (k) out += ",\n  ";
    out += fmt::format("{}:{}", k + 1, names[k]);
  }
  return out + " ]";
}

namespace detail {

// The classifier type of a builder's SymbolicModel (the default target classifier), void for any
// other builder, so that the loop's static_asserts report the fault instead of this lookup.
template <typename Model>
struct ModelClassifier {
  using type = void;
};
template <typename Classifier, typename Density>
struct ModelClassifier<abstraction::SymbolicModel<Classifier, Density>> {
  using type = Classifier;
};
template <typename Builder>
struct BuilderClassifier {
  using type = void;
};
template <typename Builder>
  requires requires { typename Builder::Model; }
struct BuilderClassifier<Builder> {
  using type = typename ModelClassifier<typename Builder::Model>::type;
};

// The target classifier's contract, unless it is void (no SymbolicModel: already reported above).
template <typename C>
constexpr bool check_target_classifier() {
  if constexpr (std::is_void_v<C>)
    return true;
  else
    return check_probabilistic_classifier<C>();
}

}  // namespace detail

// The loop over any policies (core/concepts.hpp states each contract): an Environment, a
// ModelBuilder whose Model is a SymbolicModel, a Planner of planning::Task, a GoalSelector, and the
// classifier that translates targets into symbols (by default the model's precondition classifier).
template <typename Environment, typename Abstraction, typename Planner, typename GoalSelector,
          typename TargetClassifier = typename detail::BuilderClassifier<Abstraction>::type>
class DiscoverPlanActType {
  static_assert(check_environment<Environment>());
  static_assert(check_model_builder<Abstraction>());
  static_assert(!std::is_void_v<typename detail::BuilderClassifier<Abstraction>::type>,
                "DiscoverPlanAct: the abstraction's Model must be abstraction::SymbolicModel<Classifier, Density> "
                "(the loop reads its symbols, actions and PPDDL); wrap AbstractionType to build one");
  static_assert(check_planner<Planner, planning::Task, planning::SearchBudget>());
  static_assert(check_goal_selector<GoalSelector, Experience>());
  static_assert(detail::check_target_classifier<TargetClassifier>());

public:
  using Model = typename Abstraction::Model;
  using Classifier = TargetClassifier;
  using Translator = StateToSymbolsType<Classifier>;

  DiscoverPlanActType(Environment environment, Abstraction abstraction, Planner planner, GoalSelector selector,
                      DiscoverPlanActConfig config = {}, Classifier target_classifier = Classifier{})
      : env_(std::move(environment)),
        abstraction_(std::move(abstraction)),
        planner_(std::move(planner)),
        selector_(std::move(selector)),
        config_(std::move(config)),
        translator_(config_.translation, std::move(target_classifier)),
        initiation_(env_.state_dim()),
        transitions_(env_.state_dim(), config_.collect.mask_tolerance) {
    if (config_.target_attempts < 0) fail("DiscoverPlanAct: target_attempts {} must be >= 0", config_.target_attempts);
    if (config_.goal_translation_states < 0)
      fail("DiscoverPlanAct: goal_translation_states {} must be >= 0", config_.goal_translation_states);
    if (config_.check_runs < 0 || config_.replan_runs < 0 || config_.max_replans < 0)
      fail("DiscoverPlanAct: check_runs ({}), replan_runs ({}) and max_replans ({}) must be >= 0", config_.check_runs,
           config_.replan_runs, config_.max_replans);
  }

  // One cycle of Algorithm 1. The rng is the only source of randomness: the same seed gives the
  // same cycles. Sub-steps that only measure (the check runs) draw their own stream from it once,
  // so that changing check_runs does not change what the agent explores.
  CycleReport cycle(Rng& rng) {
    Stopwatch total;
    CycleReport r;
    r.cycle = cycle_++;
    searches_out_of_time_ = 0;
    // 1. discover options after ω^EX.
    {
      Stopwatch w;
      r.new_options = static_cast<std::size_t>(options::discover(env_, options_, config_.discovery, rng, plan_));
      r.options = options_.size();
      r.seconds.discover = w.seconds();
    }
    // 2. collect data after ω^EX, appended to everything so far (episode ids never repeat).
    {
      Stopwatch w;
      if (!options_.empty()) {
        auto collect = config_.collect;
        collect.first_episode = episodes_;
        options::CollectStats stats;
        auto data = options::collect(env_, options_, collect, rng, plan_, &stats);
        episodes_ += collect.episodes;
        r.new_transitions = data.transitions.size();
        r.seconds.collect = w.seconds();
        // Before the new data joins: how well the last model predicts it. Measures only (no draws).
        Stopwatch f;
        if (model_) {
          r.fidelity = score_model(*model_, data.initiation, data.transitions, model_options_);
          r.reach = exploration_reach(*model_, stats);
        }
        r.seconds.fidelity = f.seconds();
        initiation_.append(data.initiation);
        transitions_.append(data.transitions);
      }
      r.transitions = transitions_.size();
      r.initiation = initiation_.size();
    }
    // 3. rebuild the model on all data. Too little data (the first cycles) is not an error of the
    // loop: the cycle scores 0 and the next one explores from the reset state.
    plan_.clear();
    // The last model stays alive through the build: its precondition settings may be reused
    // (PreconditionConfig::reuse_growth).
    std::optional<Model> previous = std::move(model_);
    model_.reset();
    {
      Stopwatch w;
      try {
        if (transitions_.empty()) fail("no transition data yet");
        model_.emplace(abstraction_.build(initiation_, transitions_, rng, previous ? &*previous : nullptr));
        model_->label_options(options_.names(env_));  // action names "option-3-go_left_interact-partition-0-5"
        model_options_ = static_cast<OptionId>(options_.size());
        r.model_built = true;
      } catch (const Error& e) {
        r.model_error = e.what();
      }
      previous.reset();
      r.seconds.abstraction = w.seconds();
    }
    if (model_) {
      const Model& m = *model_;
      r.partitions = m.partitions().size();
      r.symbols = m.symbol_count();
      r.actions = m.actions().size();
      r.factors = m.factors().size();
      domain_ = m.domain();
      // 4. a target and ω^EX to it.
      {
        Stopwatch w;
        plan_target(m, rng, r);
        r.seconds.target = w.seconds();
      }
      // 5. ω^g to the task goal, and the score. Both only measure, so they share one draw of the
      // loop's stream (the goal translation a stream of its own, derived from it).
      const std::uint64_t check_seed = rng();
      {
        Stopwatch w;
        Rng goal_rng(splitmix64(check_seed));
        plan_task(m, r, goal_rng);
        r.seconds.task = w.seconds();
      }
      {
        Stopwatch w;
        Rng check_rng(check_seed);
        check(m, r, check_rng);
        r.seconds.check = w.seconds();
      }
    } else {
      domain_.reset();
      target_problem_.reset();
      task_problem_.reset();
      task_plan_.clear();
      rng();  // the check stream's draw, so that later cycles do not shift with model failures
    }
    r.exploration_plan = plan_;
    r.exploration_plan_names = names_of(plan_);
    r.searches_out_of_time = searches_out_of_time_;
    r.seconds.total = total.seconds();
    return r;
  }

  // Runs `cycles` cycles, calling observer(report) after each; an observer that returns bool can
  // stop the loop early by returning false. Returns every report.
  template <typename Observer>
  std::vector<CycleReport> run(int cycles, Rng& rng, Observer&& observer) {
    if (cycles < 1) fail("DiscoverPlanAct::run: cycles = {} (need at least 1)", cycles);
    std::vector<CycleReport> out;
    for (int c = 0; c < cycles; ++c) {
      out.push_back(cycle(rng));
      if constexpr (std::is_convertible_v<std::invoke_result_t<Observer&, const CycleReport&>, bool>) {
        if (!observer(out.back())) break;
      } else {
        observer(out.back());
      }
    }
    return out;
  }
  std::vector<CycleReport> run(int cycles, Rng& rng) {
    return run(cycles, rng, [](const CycleReport&) {});
  }

  // State after the last cycle.
  const Environment& environment() const { return env_; }
  Environment& environment() { return env_; }
  const options::OptionSet& options() const { return options_; }
  const InitiationData& initiation() const { return initiation_; }
  const TransitionData& transitions() const { return transitions_; }
  const std::optional<Model>& model() const { return model_; }
  const std::optional<ppddl::Domain>& domain() const { return domain_; }
  const std::optional<ppddl::Problem>& target_problem() const { return target_problem_; }
  const std::optional<ppddl::Problem>& task_problem() const { return task_problem_; }
  const std::vector<OptionId>& exploration_plan() const { return plan_; }
  const std::vector<OptionId>& task_plan() const { return task_plan_; }
  const DiscoverPlanActConfig& config() const { return config_; }
  int cycles_done() const { return cycle_; }

  // Checkpoints (core/concepts.hpp): everything the next cycle depends on, so that a loop restored
  // into one constructed alike goes on exactly as this one would. The policies' own settings and the
  // loop's configuration are the constructor's; the last cycle's compiled task is not kept (each
  // cycle compiles its own). The caller saves its Rng beside.
  static constexpr bool checkpointable = Serializable<Environment> && Serializable<Planner> &&
                                         Serializable<GoalSelector> && ModelBuilderCheckpoints<Abstraction>;
  void save_checkpoint(ArchiveWriter& ar) const
    requires checkpointable
  {
    ar(std::string(checkpoint_tag), env_, planner_, selector_, options_, initiation_, transitions_);
    ar(model_.has_value());
    if (model_) abstraction_.save_model(*model_, ar);
    save_problem(ar, target_problem_);
    save_problem(ar, task_problem_);
    ar(task_goal_symbols_, plan_, target_symbols_, target_distance_, model_options_, task_plan_, episodes_, cycle_);
  }
  void restore_checkpoint(ArchiveReader& ar)
    requires checkpointable
  {
    std::string tag;
    ar(tag);
    if (tag != checkpoint_tag) ar.corrupt(fmt::format("not a loop checkpoint: it starts with '{}'", excerpt(tag, 40)));
    ar(env_, planner_, selector_, options_, initiation_, transitions_);
    if (initiation_.state_dim() != env_.state_dim() || transitions_.state_dim() != env_.state_dim())
      ar.corrupt(fmt::format("data of dimension {} for an environment of dimension {}", transitions_.state_dim(),
                             env_.state_dim()));
    bool has_model = false;
    ar(has_model);
    model_.reset();
    if (has_model) model_.emplace(abstraction_.restore_model(ar));
    domain_.reset();
    if (model_) domain_ = model_->domain();
    restore_problem(ar, target_problem_);
    restore_problem(ar, task_problem_);
    task_.reset();
    task_plan_bits_.reset();
    ar(task_goal_symbols_, plan_, target_symbols_, target_distance_, model_options_, task_plan_, episodes_, cycle_);
    for (OptionId o : plan_)
      if (o < 0 || static_cast<std::size_t>(o) >= options_.size()) ar.corrupt("an exploration plan of unknown options");
  }

  std::vector<std::string> names_of(const std::vector<OptionId>& plan) const {
    std::vector<std::string> out;
    for (OptionId id : plan) out.push_back(options_.at(id).name(env_));
    return out;
  }

private:
  // Every planner call goes through these two, which count the searches the time limit stopped.
  std::optional<planning::Plan> solve(const planning::Task& task, const planning::SearchBudget& budget) {
    auto plan = planner_.solve(task, budget);
    note_search();
    return plan;
  }
  std::optional<planning::Plan> solve_from(const planning::Task& task, const planning::StateBits& start,
                                           const planning::SearchBudget& budget) {
    std::optional<planning::Plan> plan;
    if constexpr (PlannerSolveFrom<Planner, planning::Task, planning::StateBits, planning::SearchBudget>) {
      plan = planner_.solve_from(task, start, budget);
    } else {
      planning::Task copy = task;
      copy.init = start;
      plan = planner_.solve(copy, budget);
    }
    note_search();
    return plan;
  }
  void note_search() {
    if constexpr (PlannerTimeStats<Planner>)
      searches_out_of_time_ += planner_.last_stats().out_of_time;
  }

  // The options of a plan, through the model (the task's actions are the domain's, in order).
  static std::vector<OptionId> options_of(const Model& m, const planning::Plan& plan) {
    std::vector<OptionId> out;
    for (std::size_t a : plan.actions) out.push_back(m.option_of(a));
    return out;
  }

  void plan_target(const Model& m, Rng& rng, CycleReport& r) {
    target_problem_.reset();
    target_symbols_.clear();
    target_distance_ = std::numeric_limits<double>::quiet_NaN();
    if (config_.target_attempts == 0) return;
    const Points visited = detail::visited_states(transitions_);
    std::vector<std::vector<int>> observed;  // the model's view of every end state (SymbolicSelector)
    if constexpr (SymbolicSelector<GoalSelector>)
      observed = abstraction::observe_states(m.vocabulary(), m.factors().size(), Points(transitions_.next_states()));
    const Experience experience{transitions_, config_.selector_origin, observed, m.start_symbols()};
    for (int attempt = 0; attempt < config_.target_attempts; ++attempt) {
      auto target = selector_.select(experience, rng);
      ++r.target_attempts;
      if (!target) return;  // action babbling, or nothing visited
      auto t = translator_.translate(*target, m, visited, rng);
      if (!t) {
        ++r.targets_untranslated;
        continue;
      }
      auto problem = m.problem(m.start_symbols(), t->symbols, "im_goal");
      const auto task = planning::compile(*domain_, problem);
      auto plan = solve(task, config_.target_budget);
      // An empty plan means the target already holds at the start: no exploration gained, try again.
      if (!plan || plan->empty()) {
        ++(plan ? r.targets_at_start : r.targets_unsolved);
        if constexpr (PlannerBudgetStats<Planner>)
          r.targets_out_of_budget += !plan && planner_.last_stats().budget_exhausted;
        continue;
      }
      plan_ = options_of(m, *plan);
      target_symbols_ = t->symbols;
      target_distance_ = (*target - detail::origin_of(experience)).norm();
      r.target = std::move(target);
      r.target_symbols = t->symbols;
      r.target_score = t->score;
      target_problem_ = std::move(problem);
      return;
    }
  }

  void plan_task(const Model& m, CycleReport& r, Rng& rng) {
    task_problem_.reset();
    task_plan_.clear();
    task_.reset();
    task_plan_bits_.reset();
    task_goal_symbols_.clear();
    std::optional<planning::Plan> plan;
    if (m.goal_symbols()) {
      r.goal_symbols = true;
      auto goal = *m.goal_symbols();
      if (config_.narrow_model_goal) goal = narrow_goal(std::move(goal), transitions_, m);
      task_problem_ = m.problem(m.start_symbols(), goal, "task_goal");
      task_goal_symbols_ = goal;
      task_ = planning::compile(*domain_, *task_problem_);
      plan = solve(*task_, config_.task_budget);
    } else {
      plan = plan_to_goal_states(m, r, rng);
    }
    if (!plan) return;
    r.task_plan_found = true;
    task_plan_ = options_of(m, *plan);
    r.task_plan = task_plan_;
    r.task_plan_names = names_of(task_plan_);
    r.task_plan_probability = planning::success_probability(*task_, *plan);
    std::vector<std::size_t> option_of(task_->action_count());
    for (std::size_t a = 0; a < option_of.size(); ++a) option_of[a] = m.option_of(a);
    // More branches than the actions' figure carries: past the bound it is not computed (NaN), and the
    // cycle's calibration with it, rather than ending the run.
    const auto by_options = planning::try_option_success_probability(*task_, *plan, option_of);
    const double* p = std::get_if<double>(&by_options);
    r.task_option_probability = p ? *p : std::numeric_limits<double>::quiet_NaN();
    task_plan_bits_ = std::move(plan);
  }

  // The goal-state translation (DiscoverPlanActConfig::goal_translation_states): sets task_problem_
  // and task_ to the first translated goal state with a plan, or to the last translation when none
  // has one (the cycle then reports goal symbols without a plan). Nullopt: no plan.
  std::optional<planning::Plan> plan_to_goal_states(const Model& m, CycleReport& r, Rng& rng) {
    if (config_.goal_translation_states <= 0) return std::nullopt;
    std::vector<Index> rows;
    for (Index i = 0; i < transitions_.size() && static_cast<int>(rows.size()) < config_.goal_translation_states; ++i) {
      if (!transitions_.goal(i)) continue;
      const bool seen = std::any_of(rows.begin(), rows.end(),
                                    [&](Index j) { return transitions_.next_state(j) == transitions_.next_state(i); });
      if (!seen) rows.push_back(i);
    }
    if (rows.empty()) return std::nullopt;  // the goal was never reached during exploration
    const Points visited = detail::visited_states(transitions_);
    const Points others = non_goal_end_states(transitions_);
    for (Index row : rows) {
      auto t = translator_.translate(transitions_.next_state(row), m, visited, rng);
      if (!t) continue;
      r.goal_symbols = true;
      r.goal_translated = true;
      const auto symbols = exclude_non_goals(t->symbols, transitions_.next_state(row), m, others);
      task_problem_ = m.problem(m.start_symbols(), symbols, "task_goal");
      task_goal_symbols_ = symbols;
      task_ = planning::compile(*domain_, *task_problem_);
      auto plan = solve(*task_, config_.task_budget);
      if (plan && !plan->empty()) return plan;
    }
    return std::nullopt;
  }

  // Where the replays of ω^EX in this cycle's collection ended, read with the model that planned it.
  ExplorationReach exploration_reach(const Model& m, const options::CollectStats& stats) const {
    ExplorationReach out;
    out.target_distance = target_distance_;
    if (target_symbols_.empty()) return out;
    for (std::size_t e = 0; e < stats.plan_ends.size(); ++e) {
      const State& end = stats.plan_ends[e];
      ++out.replays;
      out.reached += std::all_of(target_symbols_.begin(), target_symbols_.end(), [&](int id) { return m.holds(id, end); });
      out.distance_sum += (end - stats.plan_starts[e]).norm();
    }
    return out;
  }

  // Any-of-N and fraction of N open-loop runs from a plain reset, each traced; then the
  // closed-loop executor.
  void check(const Model& m, CycleReport& r, Rng& rng) {
    if (!task_plan_bits_) return;
    for (int run = 0; run < config_.check_runs; ++run) {
      env_.reset(rng);
      ++r.check_runs;
      r.check_traces.push_back(
          trace_plan(env_, options_, m, task_plan_bits_->actions, task_goal_symbols_, rng, config_.collect.max_steps));
      r.check_successes += r.check_traces.back().goal_reached;
    }
    int replans = 0;
    ReplanMemo memo;
    for (int run = 0; run < config_.replan_runs; ++run) {
      ++r.replan_runs;
      int used = 0;
      r.replan_successes += replan_run(m, rng, used, memo);
      replans += used;
    }
    if (r.replan_runs) r.mean_replans = double(replans) / r.replan_runs;
  }

  // The symbols of the current low-level state as task facts: notfailed plus, per factor, the most
  // likely symbol that holds (SymbolicModel::symbols_of).
  planning::StateBits observe(const Model& m) const {
    planning::StateBits s(task_->words(), 0);
    const int nf = task_->fact(Model::notfailed);
    if (nf >= 0) planning::Task::set(s.data(), nf, true);
    for (int id : m.symbols_of(env_.state())) {
      const int f = task_->fact(m.symbol_name(id));
      if (f >= 0) planning::Task::set(s.data(), f, true);
    }
    return s;
  }

  // Observed symbolic state -> the replanned actions from it (nullopt: no plan), within one check.
  using ReplanMemo = std::map<planning::StateBits, std::optional<std::vector<std::size_t>>>;

  // With memoize_replans each observed state is searched once per check; without, every time.
  std::optional<std::vector<std::size_t>> replan_from(const planning::StateBits& observed, ReplanMemo& memo) {
    if (config_.memoize_replans) {
      if (const auto known = memo.find(observed); known != memo.end()) return known->second;
    }
    const auto again = solve_from(*task_, observed, config_.target_budget);
    std::optional<std::vector<std::size_t>> actions;
    if (again && !again->empty()) actions = again->actions;
    if (config_.memoize_replans) memo.emplace(observed, actions);
    return actions;
  }

  // Closed-loop execution of ω^g. Before each option: replan from the observed symbols when the
  // plan has run out or its next option cannot start in the world; when the observed symbols merely
  // disagree with the next action's precondition, replan too, but keep the current plan if the
  // model offers none from there (a symbol reading of a state the model has barely seen is less
  // trustworthy than a plan that has worked so far).
  bool replan_run(const Model& m, Rng& rng, int& replans, ReplanMemo& memo) {
    env_.reset(rng);
    std::vector<std::size_t> plan = task_plan_bits_->actions;
    std::size_t k = 0;
    const std::size_t max_options = 3 * plan.size() + 20;
    auto replan = [&](const planning::StateBits& observed) -> bool {
      if (replans >= config_.max_replans) return false;
      ++replans;
      auto actions = replan_from(observed, memo);
      if (!actions) return false;
      plan = std::move(*actions);
      k = 0;
      return true;
    };
    for (std::size_t executed = 0; executed < max_options; ++executed) {
      if (env_.goal_reached()) return true;
      const auto observed = observe(m);
      const bool startable = k < plan.size() && options::can_execute(env_, options_.at(m.option_of(plan[k])));
      if (!startable) {
        if (!replan(observed)) return false;
      } else if (!task_->applicable(observed.data(), plan[k])) {
        replan(observed);  // no plan from the observed symbols: carry on with the current one
      }
      const auto& option = options_.at(m.option_of(plan[k++]));
      if (options::can_execute(env_, option)) options::run(env_, option, rng, config_.collect.max_steps, nullptr, nullptr);
    }
    return env_.goal_reached();
  }

  static constexpr const char* checkpoint_tag = "dpa::DiscoverPlanAct checkpoint 1";
  template <typename Archive>
  static void serialize_problem(Archive& ar, ppddl::Problem& p) {
    ar(p.name, p.domain, p.init);
    if constexpr (Archive::loading) p.goal.assign(ar.count(), {});
    else ar.count(p.goal.size());
    for (auto& l : p.goal) ar(l.predicate, l.positive);
  }
  static void save_problem(ArchiveWriter& ar, const std::optional<ppddl::Problem>& p) {
    ar(p.has_value());
    if (p) serialize_problem(ar, const_cast<ppddl::Problem&>(*p));
  }
  static void restore_problem(ArchiveReader& ar, std::optional<ppddl::Problem>& p) {
    bool present = false;
    ar(present);
    p.reset();
    if (present) serialize_problem(ar, p.emplace());
  }

  Environment env_;
  Abstraction abstraction_;
  Planner planner_;
  GoalSelector selector_;
  DiscoverPlanActConfig config_;
  Translator translator_;
  options::OptionSet options_;
  InitiationData initiation_;
  TransitionData transitions_;
  std::optional<Model> model_;
  std::optional<ppddl::Domain> domain_;
  std::optional<ppddl::Problem> target_problem_, task_problem_;
  std::optional<planning::Task> task_;
  std::optional<planning::Plan> task_plan_bits_;
  std::vector<int> task_goal_symbols_;  // the goal of task_problem_
  std::vector<OptionId> plan_;       // ω^EX for the next cycle
  std::vector<int> target_symbols_;  // its goal in the model that planned it
  double target_distance_ = std::numeric_limits<double>::quiet_NaN();  // its target's distance from the origin
  OptionId model_options_ = 0;       // options known when model_ was built
  std::vector<OptionId> task_plan_;  // ω^g of the last cycle
  std::int64_t episodes_ = 0;
  int cycle_ = 0;
  int searches_out_of_time_ = 0;  // in the current cycle
};

// The loop with dpa's default abstraction (SVM preconditions, KDE effects, DBSCAN) and planner; pass
// planning::DeterminizedAStar::most_likely() for the planner the programs use.
template <typename Environment, typename GoalSelector = DistanceGoalBabbling>
using DiscoverPlanAct = DiscoverPlanActType<Environment, abstraction::Abstraction, planning::DeterminizedAStar, GoalSelector>;

}  // namespace dpa::agent

namespace dpa {
using agent::DiscoverPlanAct;
using agent::DiscoverPlanActConfig;
using agent::DiscoverPlanActType;
}  // namespace dpa
