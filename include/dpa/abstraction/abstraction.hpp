// The skills-to-symbols pipeline: initiation and transition data -> SymbolicModel (partitions,
// preconditions, effects, factors, symbols, grounded actions, goal), which gives the PPDDL domain and
// problem and keeps every grounding so that later stages can test states and map plans to options.
#pragma once

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstdint>
#include <functional>
#include <memory>
#include <numeric>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <type_traits>
#include <utility>
#include <vector>

#include <fmt/format.h>

#include "dpa/abstraction/common.hpp"
#include "dpa/abstraction/effect.hpp"
#include "dpa/abstraction/factors.hpp"
#include "dpa/abstraction/goal.hpp"
#include "dpa/abstraction/grounding.hpp"
#include "dpa/abstraction/interchangeable.hpp"
#include "dpa/abstraction/observation.hpp"
#include "dpa/abstraction/operators.hpp"
#include "dpa/abstraction/partition.hpp"
#include "dpa/abstraction/precondition.hpp"
#include "dpa/abstraction/symbols.hpp"
#include "dpa/core/archive.hpp"
#include "dpa/core/concepts.hpp"
#include "dpa/core/dataset.hpp"
#include "dpa/core/error.hpp"
#include "dpa/core/types.hpp"
#include "dpa/learn/dbscan.hpp"
#include "dpa/learn/precondition_svm.hpp"
#include "dpa/learn/kde.hpp"
#include "dpa/ppddl/ast.hpp"

namespace dpa::abstraction {

// Every hyperparameter of the pipeline, with the reference's values (the paper's and the reference
// implementation's). The policies' own hyperparameters (DBSCAN eps and min_samples, the SVM grids, the KDE bandwidth grid)
// live in the policies' config aggregates, handed in already configured.
struct AbstractionConfig {
  PartitionConfig partition{};
  PreconditionConfig precondition{};
  SymbolConfig symbols{};
  GroundingConfig grounding{};
  GoalConfig goal{};
  std::string domain_name = "dpa";
  // Names of the options by id, made valid PPDDL names (ppddl::to_name: "(go_left,interact)" ->
  // "go_left_interact"); a missing or empty entry becomes "option-<id>". Actions are named
  // "<option name>-partition-<p>-<k>", k = the action's position in the domain.
  std::vector<std::string> option_names{};
  // OpenMP threads for the whole build, the learners' own loops included (0 = the OpenMP default):
  // with 1 nothing in the build runs in parallel, which is what trials running side by side need.
  int threads = 0;
  // Called after each stage with its name and wall seconds (progress output); may be empty.
  std::function<void(std::string_view stage, double seconds)> progress{};

  // The reference pipeline's rules: the default-constructed config. Where a default departs from
  // the reference to avoid a defect of it (the effect clusterer's eps, the start-set radius below),
  // its declaration says so; reference() keeps those fixes.
  static AbstractionConfig reference() { return {}; }
  // The rules the programs use, which predict the world better and rebuild faster (the evidence is
  // in examples/results/README.md): a precondition symbol must be the one observed in one of its
  // partition's own states (a start symbol: hold there), an action takes its outcomes from the rows
  // where its precondition was seen, symbols are one when each holds on half the other's samples
  // (fitted on the rows of all), outcomes are apart where their ends afford different options, a
  // changed partition keeps its previous precondition where that labels the new data right, or
  // reuses its settings while its data grew by at most a quarter, and a precondition reads whole
  // factors. Use it with learn::PreconditionSvmConfig::recommended().
  static AbstractionConfig recommended() {
    AbstractionConfig c;
    c.grounding.require_support = true;
    c.grounding.support_by_observation = true;
    c.grounding.evidence_rows = 2;
    c.symbols.identity = SymbolIdentity::mutual_coverage;
    c.precondition.reuse_growth = 0.25;
    c.precondition.reuse_sigmoid = true;
    c.precondition.keep_agreement = 0.99;
    c.precondition.whole_factors = true;
    c.partition.split_next_options = true;
    return c;
  }
};

// What a build did, for logs and the example's summary.
struct BuildReport {
  struct Timings {
    double partition = 0, precondition = 0, effect = 0, symbols = 0, operators = 0, goal = 0, total = 0;
    // The precondition tasks' own seconds (summed over threads) by what each did: kept the previous
    // build's, refitted with its settings, or searched (and fitted) afresh.
    double precondition_kept = 0, precondition_refit = 0, precondition_searched = 0;
  } seconds;
  PartitionStats partition;
  GroundingStats grounding;  // over all partitions
  GroundingStats goal;
  std::vector<int> partitions_without_actions;  // indices into partitions()
  std::vector<int> partitions_with_beam;        // where the product exceeded the cap
  int preconditions_reused = 0;                 // fitted with the previous build's settings
  int preconditions_kept = 0;                   // the previous build's, unchanged (keep_agreement)
  int feasibility_kept = 0;                     // option feasibilities kept likewise (separate_feasibility)
  bool goal_found = false;

  template <typename Archive>
  void serialize(Archive& ar) {
    ar(seconds.partition, seconds.precondition, seconds.effect, seconds.symbols, seconds.operators, seconds.goal,
       seconds.total, seconds.precondition_kept, seconds.precondition_refit, seconds.precondition_searched, partition, grounding, goal, partitions_without_actions, partitions_with_beam, preconditions_reused,
       preconditions_kept, feasibility_kept, goal_found);
  }
};

// A hash of transition rows [begin, end) (option, start and next state bits), continued from `h`:
// how a build recognises that the previous build's data is a prefix of its own.
inline std::uint64_t hash_transitions(const TransitionData& t, Index begin, Index end,
                                      std::uint64_t h = 0xcbf29ce484222325ULL) {
  auto mix = [&h](std::uint64_t v) { h = splitmix64(h ^ v); };
  const PointsView s = t.states(), n = t.next_states();
  for (Index r = begin; r < end; ++r) {
    mix(static_cast<std::uint64_t>(t.option(r)));
    for (Index i = 0; i < s.rows(); ++i) {
      mix(std::bit_cast<std::uint64_t>(static_cast<double>(s(i, r))));
      mix(std::bit_cast<std::uint64_t>(static_cast<double>(n(i, r))));
    }
  }
  return h;
}

// The same for initiation rows [begin, end) (option, feasibility and state bits).
inline std::uint64_t hash_initiation(const InitiationData& d, Index begin, Index end,
                                     std::uint64_t h = 0xcbf29ce484222325ULL) {
  auto mix = [&h](std::uint64_t v) { h = splitmix64(h ^ v); };
  const PointsView s = d.states();
  for (Index r = begin; r < end; ++r) {
    mix(static_cast<std::uint64_t>(d.option(r)) * 2 + (d.feasible(r) ? 1 : 0));
    for (Index i = 0; i < s.rows(); ++i) mix(std::bit_cast<std::uint64_t>(static_cast<double>(s(i, r))));
  }
  return h;
}

template <typename Classifier, typename Density, typename Clusterer>
class AbstractionType;

template <typename Classifier, typename Density>
class SymbolicModel {
public:
  static constexpr const char* notfailed = "notfailed";

  const std::vector<Partition>& partitions() const { return partitions_; }
  const Precondition<Classifier>& precondition(std::size_t partition) const { return preconditions_.at(partition); }
  // Whether the option can start, learned apart from its partitions (PreconditionConfig::
  // separate_feasibility; each of its partitions' preconditions includes it); null without.
  const Precondition<Classifier>* feasibility(OptionId option) const {
    if (option < 0 || static_cast<std::size_t>(option) >= feasibility_.size()) return nullptr;
    return feasibility_[static_cast<std::size_t>(option)].get();
  }
  const std::vector<Effect<Density>>& effects(std::size_t partition) const { return effects_.at(partition); }
  // Whether the data the model was built from ran `option` from the symbolic state `symbols` (sorted
  // symbol ids, as observed: per factor the most likely symbol that holds).
  bool executed_from(OptionId option, const std::vector<int>& symbols) const {
    if (option < 0 || static_cast<std::size_t>(option) >= executed_starts_.size()) return false;
    const auto& starts = executed_starts_[static_cast<std::size_t>(option)];
    return std::binary_search(starts.begin(), starts.end(), symbols);
  }
  // The symbols outcome j of a partition asserts (factor order).
  const std::vector<int>& add_list(std::size_t partition, std::size_t outcome) const {
    return add_lists_.at(partition).at(outcome);
  }
  const FactorSet& factors() const { return factors_; }
  const Vocabulary<Density>& vocabulary() const { return vocabulary_; }
  const Symbol<Density>& symbol(int id) const { return vocabulary_[static_cast<std::size_t>(id)]; }
  std::size_t symbol_count() const { return vocabulary_.size(); }
  // One start symbol per factor (factor order).
  const std::vector<int>& start_symbols() const { return start_symbols_; }
  // The goal conjunction (factor order), or nullopt: no goal-flagged data, or no conjunction
  // scored the configured minimum.
  std::optional<std::vector<int>> goal_symbols() const {
    if (!goal_) return std::nullopt;
    return goal_->symbols;
  }
  const std::optional<Conjunction>& goal() const { return goal_; }
  const std::vector<GroundedAction>& actions() const { return actions_; }
  const GroundedAction& action(std::size_t k) const { return actions_.at(k); }
  OptionId option_of(std::size_t action) const { return actions_.at(action).option; }
  const BuildReport& report() const { return report_; }
  // The number of transitions and initiation rows the model was built on.
  Index transitions_seen() const { return transitions_seen_; }
  Index initiation_seen() const { return initiation_seen_; }

  std::string symbol_name(int id) const {
    if (id < 0 || static_cast<std::size_t>(id) >= vocabulary_.size()) fail("SymbolicModel: no symbol {}", id);
    return fmt::format("symbol_{}", id);
  }
  // The option's PPDDL name: its configured name made a valid name ("(go_left,interact)" ->
  // "go_left_interact"); else "option-<id>", followed by its label made a name when it has one
  // ("option-3-go_left_interact", which still says the option's id to planning::option_from_name).
  std::string option_name(OptionId option) const {
    if (option >= 0 && static_cast<std::size_t>(option) < option_names_.size()) {
      auto name = ppddl::to_name(option_names_[static_cast<std::size_t>(option)]);
      if (!name.empty()) return name;
    }
    const auto label = ppddl::to_name(option_label(option));
    return label.empty() ? fmt::format("option-{}", option) : fmt::format("option-{}-{}", option, label);
  }
  // Readable names of the options by id (the loop's "(go_left,interact)"): model.txt shows them, and
  // options without a configured name carry them in their PPDDL names.
  void label_options(std::vector<std::string> labels) { option_labels_ = std::move(labels); }
  std::string option_label(OptionId option) const {
    if (option >= 0 && static_cast<std::size_t>(option) < option_labels_.size()) return option_labels_[static_cast<std::size_t>(option)];
    return {};
  }
  std::string action_name(std::size_t k) const {
    const auto& a = action(k);
    return fmt::format("{}-partition-{}-{}", option_name(a.option), a.partition_in_option, k);
  }

  // Whether symbol `id` holds in a low-level state (its grounding distribution, Symbol::holds).
  template <typename Derived>
  bool holds(int id, const Eigen::MatrixBase<Derived>& state) const {
    check_state(state.size());
    return symbol(id).holds(state);
  }
  // The symbols that describe a state: per factor, the most likely symbol among those that hold
  // (at most one per factor, factor order).
  template <typename Derived>
  std::vector<int> symbols_of(const Eigen::MatrixBase<Derived>& state) const {
    check_state(state.size());
    std::vector<int> out;
    for (std::size_t f = 0; f < factors_.size(); ++f) {
      int best = -1;
      double best_ld = 0;
      for (int id : vocabulary_.on_factor(static_cast<int>(f))) {
        const double ld = symbol(id).log_density(state);
        if (ld >= symbol(id).log_density_floor() && (best < 0 || ld > best_ld)) {
          best = id;
          best_ld = ld;
        }
      }
      if (best >= 0) out.push_back(best);
    }
    return out;
  }

  ppddl::Domain domain() const {
    ppddl::Domain d;
    d.name = domain_name_;
    d.predicates.push_back(notfailed);
    for (std::size_t s = 0; s < vocabulary_.size(); ++s) d.predicates.push_back(symbol_name(static_cast<int>(s)));
    for (std::size_t k = 0; k < actions_.size(); ++k) {
      const auto& g = actions_[k];
      ppddl::Action a;
      a.name = action_name(k);
      a.precondition.push_back({notfailed, true});
      for (int s : g.precondition) a.precondition.push_back({symbol_name(s), true});
      for (const auto& o : g.outcomes) {
        ppddl::Outcome out;
        out.probability = o.probability;
        if (o.failure()) {
          out.del.push_back(notfailed);
        } else {
          for (int s : o.add) out.add.push_back(symbol_name(s));
          for (int s : o.del) out.del.push_back(symbol_name(s));
          out.reward = o.reward;
        }
        a.outcomes.push_back(std::move(out));
      }
      d.actions.push_back(std::move(a));
    }
    return d;
  }

  // init = notfailed + init_symbols; goal = notfailed + goal_symbols.
  ppddl::Problem problem(std::span<const int> init_symbols, std::span<const int> goal_symbols,
                         std::string name = "p1") const {
    ppddl::Problem p;
    p.name = std::move(name);
    p.domain = domain_name_;
    p.init.push_back(notfailed);
    for (int s : init_symbols) p.init.push_back(symbol_name(s));
    p.goal.push_back({notfailed, true});
    for (int s : goal_symbols) p.goal.push_back({symbol_name(s), true});
    return p;
  }
  // The task problem: start symbols and the learned goal; throws when no goal was found.
  ppddl::Problem problem() const {
    if (!goal_) fail("SymbolicModel::problem: no goal symbols were found (no goal-flagged data, or none scored enough)");
    return problem(start_symbols_, goal_->symbols);
  }

  // Saves or restores the whole model (core/archive.hpp); fitted classifiers and densities are
  // restored into copies of the prototypes (the abstraction's, which carry the program's settings).
  template <typename Archive>
  void serialize(Archive& ar, const Classifier& classifier, const Density& density) {
    ar(state_dim_, transitions_seen_, initiation_seen_, transitions_hash_, initiation_hash_, domain_name_, option_names_,
       option_labels_, partitions_);
    std::size_t n = preconditions_.size();
    ar(n);
    if constexpr (Archive::loading) {
      if (n != partitions_.size()) ar.corrupt("a model with more or fewer preconditions than partitions");
      preconditions_.assign(n, Precondition<Classifier>{});
      effects_.assign(n, {});
    }
    for (auto& p : preconditions_) p.serialize(ar, classifier);
    std::size_t options = feasibility_.size();
    ar(options);
    if constexpr (Archive::loading) {
      const std::size_t ids = partitions_.empty() ? 0 : static_cast<std::size_t>(partitions_.back().option) + 1;
      if (options > ids) ar.corrupt("more option feasibilities than options");
      feasibility_.assign(options, nullptr);
    }
    for (auto& f : feasibility_) {
      bool present = f != nullptr;
      ar(present);
      if constexpr (Archive::loading) {
        if (present) {
          Precondition<Classifier> p;
          p.serialize(ar, classifier);
          f = std::make_shared<const Precondition<Classifier>>(std::move(p));
        }
      } else {
        if (present) const_cast<Precondition<Classifier>&>(*f).serialize(ar, classifier);
      }
    }
    if constexpr (Archive::loading) link_feasibility();
    const Effect<Density> effect_prototype{{}, density, 0, 0, 0};
    for (auto& e : effects_) serialize_from_prototype(ar, e, effect_prototype);
    ar(add_lists_, executed_starts_, factors_);
    vocabulary_.serialize(ar, density);
    ar(start_symbols_, goal_, actions_, report_);
    if constexpr (Archive::loading) {
      for (const auto& a : actions_)
        if (a.partition < 0 || static_cast<std::size_t>(a.partition) >= partitions_.size())
          ar.corrupt("an action of a partition the model does not have");
    }
  }

private:
  template <typename C, typename D, typename K>
  friend class AbstractionType;

  void check_state(Index size) const {
    if (size != state_dim_) fail("SymbolicModel: state has dimension {}, the model {}", size, state_dim_);
  }
  // Each partition's precondition multiplies its option's feasibility, when there is one.
  void link_feasibility() {
    for (std::size_t k = 0; k < partitions_.size(); ++k) {
      const auto o = static_cast<std::size_t>(partitions_[k].option);
      preconditions_[k].set_feasibility(o < feasibility_.size() ? feasibility_[o] : nullptr);
    }
  }

  Index state_dim_ = 0;
  Index transitions_seen_ = 0, initiation_seen_ = 0;
  std::uint64_t transitions_hash_ = 0, initiation_hash_ = 0;
  std::string domain_name_;
  std::vector<std::string> option_names_;
  std::vector<std::string> option_labels_;
  std::vector<Partition> partitions_;
  std::vector<Precondition<Classifier>> preconditions_;
  std::vector<std::shared_ptr<const Precondition<Classifier>>> feasibility_;  // by option id
  std::vector<std::vector<Effect<Density>>> effects_;
  std::vector<std::vector<std::vector<int>>> add_lists_;
  std::vector<std::vector<std::vector<int>>> executed_starts_;  // by option: sorted observed start states
  FactorSet factors_;
  Vocabulary<Density> vocabulary_;
  std::vector<int> start_symbols_;
  std::optional<Conjunction> goal_;
  std::vector<GroundedAction> actions_;
  BuildReport report_;
};

// The default effect clusterer: DBSCAN with eps 0.03 where the reference uses 0.05, which chains
// stop positions less than a grid cell apart (a wall and the spot an object comes within reach) into
// one outcome, so that plans expect the wrong one. Other policies: default-constructed.
inline constexpr double effect_eps = 0.03;
template <typename C>
  requires dpa::Clusterer<C>
C default_effect_clusterer() {
  if constexpr (std::is_same_v<C, learn::Dbscan>)
    return learn::Dbscan({.eps = effect_eps});
  else
    return C{};
}

// The clusterer of the start-set tests of partitioning that goes with an effect clusterer. The
// reference uses DBSCAN with eps 0.05 for both; on full start states that radius fragments one start
// region into several wherever a variable the option ignores scatters, and a fragment that shares no
// cluster is not split off. Eps 0.06 keeps such regions whole and stays below the distance of two
// adjacent floors of the Treasure Game (0.077). Other policies: a copy of the effect clusterer.
inline constexpr double start_set_eps = 0.06;
template <typename C>
  requires dpa::Clusterer<C>
C start_set_clusterer(const C& effects) {
  return effects;
}
inline learn::Dbscan start_set_clusterer(const learn::Dbscan& effects) {
  learn::DbscanConfig c = effects.config();
  c.eps = std::max(c.eps, start_set_eps);
  return learn::Dbscan(std::move(c));
}

// Skills to symbols over any classifier, density estimator and clusterer (core/concepts.hpp states
// each contract; the static_asserts name what a policy lacks).
template <typename Classifier, typename Density, typename Clusterer>
class AbstractionType {
  static_assert(check_probabilistic_classifier<Classifier>());
  static_assert(check_density_estimator<Density>());
  static_assert(check_clusterer<Clusterer>());

public:
  using Model = SymbolicModel<Classifier, Density>;

  // `clusterer` clusters the effects; the start-set tests use start_set_clusterer(clusterer).
  explicit AbstractionType(AbstractionConfig config = {}, Classifier classifier = Classifier{},
                           Density density = Density{},
                           Clusterer clusterer = default_effect_clusterer<Clusterer>())
      : AbstractionType(std::move(config), std::move(classifier), std::move(density), clusterer,
                        start_set_clusterer(clusterer)) {}
  // With an explicit start-set clusterer (pass the effect clusterer twice for the reference's pipeline).
  AbstractionType(AbstractionConfig config, Classifier classifier, Density density, Clusterer clusterer,
                  Clusterer start_clusterer)
      : config_(std::move(config)),
        classifier_(std::move(classifier)),
        density_(std::move(density)),
        clusterer_(std::move(clusterer)),
        start_clusterer_(std::move(start_clusterer)) {
    check_precondition_config(config_.precondition);
    const double c = config_.symbols.coverage;
    if (!(c > 0 && c <= 1)) fail("AbstractionConfig: symbols.coverage {} must be in (0, 1]", c);
    const double t = config_.symbols.interchangeable_tolerance;
    if (!(t >= 0) || !std::isfinite(t)) fail("AbstractionConfig: symbols.interchangeable_tolerance {} must be finite and >= 0", t);
    if (config_.symbols.interchangeable_context < 1)
      fail("AbstractionConfig: symbols.interchangeable_context {} must be >= 1", config_.symbols.interchangeable_context);
    if (config_.grounding.evidence_rows < 0)
      fail("AbstractionConfig: grounding.evidence_rows {} must be >= 0", config_.grounding.evidence_rows);
    if (config_.grounding.require_joint_support && !config_.grounding.require_support)
      fail("AbstractionConfig: grounding.require_joint_support needs grounding.require_support");
    if (config_.grounding.support_by_observation && !config_.grounding.require_support)
      fail("AbstractionConfig: grounding.support_by_observation needs grounding.require_support");
  }

  const AbstractionConfig& config() const { return config_; }

  // Checkpoints (core/concepts.hpp, ModelBuilderCheckpoints): a built model saved with its fitted
  // classifiers and densities, and restored into copies of this abstraction's prototypes.
  void save_model(const Model& m, ArchiveWriter& ar) const
    requires Serializable<Classifier> && Serializable<Density>
  {
    const_cast<Model&>(m).serialize(ar, classifier_, density_);  // writing reads the model only
  }
  Model restore_model(ArchiveReader& ar) const
    requires Serializable<Classifier> && Serializable<Density>
  {
    Model m;
    m.serialize(ar, classifier_, density_);
    return m;
  }

  // Runs every stage. One draw from `rng` seeds per-task streams (stage, task index), so that the
  // model, and the PPDDL text, depend on the seed only, never on the thread count.
  // `previous`: the model built before on a prefix of this data (the loop's data only grows), whose
  // preconditions may be kept or their settings reused (PreconditionConfig::keep_agreement and
  // reuse_growth); ignored when both are 0.
  Model build(const InitiationData& initiation, const TransitionData& transitions, Rng& rng,
              const Model* previous = nullptr) const {
    Stopwatch total;
    if (transitions.empty()) fail("Abstraction::build: the transition data is empty");
    if (initiation.empty()) fail("Abstraction::build: the initiation data is empty");
    if (initiation.state_dim() != transitions.state_dim())
      fail("Abstraction::build: initiation states have dimension {}, transition states {}", initiation.state_dim(),
           transitions.state_dim());
    const std::uint64_t seed = rng();
    const int threads = config_.threads;
    const ThreadLimit limit(threads);  // also caps the learners' loops (core/parallel.hpp says why)
    Model m;
    m.state_dim_ = transitions.state_dim();
    m.transitions_seen_ = transitions.size();
    m.initiation_seen_ = initiation.size();
    if ((config_.precondition.reuse_growth > 0 || config_.precondition.keep_agreement > 0) && previous) {
      const Index before = previous->transitions_seen_, init_before = previous->initiation_seen_;
      if (previous->state_dim_ != m.state_dim_ || before > transitions.size() ||
          hash_transitions(transitions, 0, before) != previous->transitions_hash_)
        fail("Abstraction::build: the previous model's {} transitions are not the first rows of these {}", before,
             transitions.size());
      if (init_before > initiation.size() || hash_initiation(initiation, 0, init_before) != previous->initiation_hash_)
        fail("Abstraction::build: the previous model's {} initiation rows are not the first rows of these {}",
             init_before, initiation.size());
      m.transitions_hash_ = hash_transitions(transitions, before, transitions.size(), previous->transitions_hash_);
      m.initiation_hash_ = hash_initiation(initiation, init_before, initiation.size(), previous->initiation_hash_);
    } else {
      previous = nullptr;
      m.transitions_hash_ = hash_transitions(transitions, 0, transitions.size());
      m.initiation_hash_ = hash_initiation(initiation, 0, initiation.size());
    }
    m.domain_name_ = config_.domain_name;
    m.option_names_ = config_.option_names;
    auto& report = m.report_;

    // 1. partitions, options ascending.
    {
      Stopwatch w;
      m.partitions_ =
          partition_all(transitions, clusterer_, start_clusterer_, config_.partition, &report.partition, threads);
      report.seconds.partition = w.seconds();
      if (config_.progress) config_.progress("partition", report.seconds.partition);
    }
    if (m.partitions_.empty())
      fail("Abstraction::build: no partition: all {} transitions changed no variable", transitions.size());
    const auto P = static_cast<Index>(m.partitions_.size());
    // The partitions of each one's option, as [first, last) positions (they are contiguous).
    std::vector<std::pair<std::size_t, std::size_t>> same_option(m.partitions_.size());
    for (std::size_t i = 0; i < m.partitions_.size(); ++i) {
      auto [first, last] = std::pair<std::size_t, std::size_t>{i, i + 1};
      while (first > 0 && m.partitions_[first - 1].option == m.partitions_[i].option) --first;
      while (last < m.partitions_.size() && m.partitions_[last].option == m.partitions_[i].option) ++last;
      same_option[i] = {first, last};
    }

    // Partitions by decreasing size, the scheduling order of the parallel stages (ties by index).
    std::vector<Index> by_size(m.partitions_.size());
    for (Index i = 0; i < P; ++i) by_size[static_cast<std::size_t>(i)] = i;
    std::stable_sort(by_size.begin(), by_size.end(), [&](Index a, Index b) {
      return m.partitions_[static_cast<std::size_t>(a)].size() > m.partitions_[static_cast<std::size_t>(b)].size();
    });

    // The factors, from the outcomes' masks in canonical order (each outcome becomes one effect).
    {
      std::vector<Mask> masks;
      for (const auto& p : m.partitions_)
        for (const auto& o : p.outcomes) masks.push_back(o.mask);
      m.factors_ = FactorSet(transitions.state_dim(), masks);
    }

    // 2. preconditions, and the goal classifier as one more task.
    std::optional<GoalClassifier<Classifier>> goal_classifier;
    {
      Stopwatch w;
      // PreconditionConfig::whole_factors: each precondition reads whole factors.
      Classifier precondition_prototype = classifier_;
      if constexpr (ClassifierTakesVariableGroups<Classifier>)
        if (config_.precondition.whole_factors) precondition_prototype.set_variable_groups(m.factors_.factors());
      m.preconditions_.resize(m.partitions_.size());
      // PreconditionConfig::separate_feasibility: one more task per option, after the goal's.
      std::vector<OptionId> options;
      if (config_.precondition.separate_feasibility)
        for (const auto& p : m.partitions_)
          if (options.empty() || options.back() != p.option) options.push_back(p.option);
      std::vector<Precondition<Classifier>> feasibility(options.size());
      const auto O = static_cast<Index>(options.size());
      // Largest training sets first; the goal classifier (capped like the largest) leads.
      std::vector<Index> order{P};
      for (Index o = 0; o < O; ++o) order.push_back(P + 1 + o);
      for (Index i : by_size) order.push_back(i);
      std::vector<double> task_seconds(m.partitions_.size(), 0.0);
      parallel_for_in_order(order, threads, [&](Index i) {
        if (i == P) {
          Rng r = task_rng(seed, Stage::goal, 0);
          goal_classifier = learn_goal_classifier(transitions, classifier_, config_.goal, r);
          return;
        }
        if (i > P) {
          const auto o = static_cast<std::size_t>(i - P - 1);
          Rng r = task_rng(seed, Stage::feasibility, static_cast<std::uint64_t>(options[o]));
          const Precondition<Classifier>* before = previous ? previous->feasibility(options[o]) : nullptr;
          try {
            feasibility[o] = learn_feasibility(transitions, initiation, options[o], precondition_prototype,
                                               config_.precondition, r, before,
                                               previous ? previous->initiation_seen_ : 0);
          } catch (const Error& e) {
            throw Error(fmt::format("Abstraction::build (feasibility, option {}): {}", options[o], e.what()));
          }
          return;
        }
        const auto k = static_cast<std::size_t>(i);
        const auto [first, last] = same_option[k];
        Rng r = task_rng(seed, Stage::precondition, static_cast<std::uint64_t>(i));
        PreviousFit<Classifier> before;
        if (previous)
          if (auto j = continued_partition(m.partitions_[k], previous->partitions_, previous->transitions_seen_,
                                           config_.precondition.reuse_overlap))
            before = {&previous->preconditions_[*j], &previous->partitions_[*j], previous->transitions_seen_,
                      previous->initiation_seen_};
        const Stopwatch task;
        with_context(m.partitions_[k], "precondition", [&] {
          m.preconditions_[k] = learn_precondition(
              transitions, initiation, std::span<const Partition>(m.partitions_).subspan(first, last - first), k - first,
              precondition_prototype, config_.precondition, r, before);
        });
        task_seconds[k] = task.seconds();
      });
      if (!options.empty()) {
        m.feasibility_.assign(static_cast<std::size_t>(options.back()) + 1, nullptr);
        for (std::size_t o = 0; o < options.size(); ++o) {
          report.feasibility_kept += feasibility[o].kept();
          m.feasibility_[static_cast<std::size_t>(options[o])] =
              std::make_shared<const Precondition<Classifier>>(std::move(feasibility[o]));
        }
        m.link_feasibility();
      }
      for (std::size_t k = 0; k < m.preconditions_.size(); ++k) {
        const auto& p = m.preconditions_[k];
        report.preconditions_reused += p.reused_settings() && !p.kept();
        report.preconditions_kept += p.kept();
        (p.kept() ? report.seconds.precondition_kept
                  : p.reused_settings() ? report.seconds.precondition_refit : report.seconds.precondition_searched) +=
            task_seconds[k];
      }
      report.seconds.precondition = w.seconds();
      if (config_.progress) config_.progress("precondition", report.seconds.precondition);
    }

    // 3. effects.
    {
      Stopwatch w;
      m.effects_.resize(m.partitions_.size());
      parallel_for_in_order(by_size, threads, [&](Index i) {
        const auto k = static_cast<std::size_t>(i);
        Rng r = task_rng(seed, Stage::effect, static_cast<std::uint64_t>(i));
        with_context(m.partitions_[k], "effect", [&] { m.effects_[k] = learn_effects(transitions, m.partitions_[k], density_, r); });
      });
      report.seconds.effect = w.seconds();
      if (config_.progress) config_.progress("effect", report.seconds.effect);
    }

    // 4. symbols (over the factors found above), in canonical order: start symbols, then (option, partition, outcome,
    // factor).
    {
      Stopwatch w;
      CandidateStreams streams(splitmix64(seed ^ 0x5359'4d42'4f4cULL));
      Rng fit = task_rng(seed, Stage::symbol, UINT64_MAX);
      m.start_symbols_ = add_start_symbols(m.vocabulary_, m.factors_, Points(transitions.initial_states()), density_,
                                           config_.symbols, streams, fit);
      m.add_lists_.resize(m.partitions_.size());
      for (std::size_t k = 0; k < m.partitions_.size(); ++k)
        for (const auto& e : m.effects_[k])
          m.add_lists_[k].push_back(add_effect_symbols(m.vocabulary_, m.factors_, e, config_.symbols, streams));
      if (config_.symbols.identity == SymbolIdentity::mutual_coverage) fit_symbols_on_union(m, transitions, seed);
      if (config_.symbols.interchangeable_tolerance > 0) merge_interchangeable(m, transitions, initiation, goal_classifier, seed);
      report.seconds.symbols = w.seconds();
      if (config_.progress) config_.progress("symbols", report.seconds.symbols);
    }

    // 5. operators.
    {
      Stopwatch w;
      std::vector<std::vector<GroundedAction>> per(m.partitions_.size());
      std::vector<GroundingStats> stats(m.partitions_.size());
      const Index context_size = std::max(config_.grounding.prune_context, config_.symbols.samples);
      std::optional<ObservedData> observed;
      if (config_.grounding.evidence_rows > 0) observed.emplace(m.vocabulary_, m.factors_.size(), transitions, initiation);
      record_executed_starts(m, transitions, observed ? &*observed : nullptr);
      parallel_for_in_order(by_size, threads, [&](Index i) {
        const auto k = static_cast<std::size_t>(i);
        Rng r = task_rng(seed, Stage::grounding, static_cast<std::uint64_t>(i));
        with_context(m.partitions_[k], "grounding", [&] {
          const auto rows = m.partitions_[k].rows();
          const auto pick = sample_without_replacement(static_cast<Index>(rows.size()), context_size, r);
          std::vector<Index> picked;
          for (Index p : pick) picked.push_back(rows[static_cast<std::size_t>(p)]);
          const Points context = gather(transitions.states(), picked);
          std::optional<PartitionEvidence> evidence;
          if (observed) evidence.emplace(observed->evidence(m.partitions_[k]));
          per[k] = ground_partition(m.partitions_[k], static_cast<int>(k), m.preconditions_[k], m.effects_[k],
                                    m.add_lists_[k], m.factors_, m.vocabulary_, context, config_.grounding, &stats[k],
                                    evidence ? &*evidence : nullptr);
        });
      });
      for (std::size_t k = 0; k < per.size(); ++k) {
        report.grounding.add(stats[k]);
        if (stats[k].beam) report.partitions_with_beam.push_back(static_cast<int>(k));
        if (per[k].empty()) report.partitions_without_actions.push_back(static_cast<int>(k));
        for (auto& a : per[k]) {
          a.id = static_cast<int>(m.actions_.size());
          m.actions_.push_back(std::move(a));
        }
      }
      report.seconds.operators = w.seconds();
      if (config_.progress) config_.progress("operators", report.seconds.operators);
    }

    // 6. goal symbols.
    {
      Stopwatch w;
      if (goal_classifier)
        m.goal_ = find_goal_symbols(*goal_classifier, m.factors_, m.vocabulary_, config_.goal, config_.grounding,
                                    &report.goal, m.start_symbols_);
      report.goal_found = m.goal_.has_value();
      report.seconds.goal = w.seconds();
      if (config_.progress) config_.progress("goal", report.seconds.goal);
    }
    report.seconds.total = total.seconds();
    return m;
  }

private:
  // Prefixes a stage's error with the option and partition it was working on.
  template <typename Body>
  static void with_context(const Partition& p, const char* stage, Body&& body) {
    try {
      body();
    } catch (const Error& e) {
      throw Error(fmt::format("Abstraction::build ({}, option {} partition {}): {}", stage, p.option, p.index, e.what()));
    }
  }

  // Per option, the symbolic states its transitions started in (SymbolicModel::executed_from), from
  // the observed data when grounding observed them, else observed here.
  static void record_executed_starts(Model& m, const TransitionData& transitions, const ObservedData* observed) {
    std::vector<std::vector<int>> own;
    if (!observed) own = observe_states(m.vocabulary_, m.factors_.size(), Points(transitions.states()));
    std::vector<std::vector<std::vector<int>>> starts;
    for (Index r = 0; r < transitions.size(); ++r) {
      const auto o = static_cast<std::size_t>(transitions.option(r));
      if (o >= starts.size()) starts.resize(o + 1);
      const auto& per_factor = observed ? observed->states()[observed->transition_state(r)] : own[static_cast<std::size_t>(r)];
      std::vector<int> symbols;
      for (int id : per_factor)
        if (id >= 0) symbols.push_back(id);
      std::sort(symbols.begin(), symbols.end());
      starts[o].push_back(std::move(symbols));
    }
    for (auto& s : starts) {
      std::sort(s.begin(), s.end());
      s.erase(std::unique(s.begin(), s.end()), s.end());
    }
    m.executed_starts_ = std::move(starts);
  }

  // A symbol's rows, one part per source: the reset states if it is a start symbol, and the end
  // states of every outcome that asserts it, on its factor's variables.
  static std::vector<Points> symbol_data(const Model& m, const TransitionData& transitions, int s) {
    const auto& vars = m.vocabulary_[static_cast<std::size_t>(s)].variables();
    std::vector<Points> parts;
    if (std::find(m.start_symbols_.begin(), m.start_symbols_.end(), s) != m.start_symbols_.end()) {
      const Points initial(transitions.initial_states());
      std::vector<Index> cols(static_cast<std::size_t>(initial.cols()));
      for (std::size_t c = 0; c < cols.size(); ++c) cols[c] = static_cast<Index>(c);
      parts.push_back(gather(initial, cols, vars));
    }
    for (std::size_t k = 0; k < m.partitions_.size(); ++k)
      for (std::size_t j = 0; j < m.add_lists_[k].size(); ++j) {
        const auto& add = m.add_lists_[k][j];
        if (std::find(add.begin(), add.end(), s) != add.end())
          parts.push_back(gather(transitions.next_states(), m.partitions_[k].outcomes[j].rows, vars));
      }
    return parts;
  }

  // SymbolIdentity::mutual_coverage: a symbol that several candidates were found to be is refitted
  // on the union of their rows (refit_on_union); ids and add lists stay.
  void fit_symbols_on_union(Model& m, const TransitionData& transitions, std::uint64_t seed) const {
    for (std::size_t s = 0; s < m.vocabulary_.size(); ++s) {
      const auto parts = symbol_data(m, transitions, static_cast<int>(s));
      if (parts.size() > 1) refit_on_union(m.vocabulary_, static_cast<int>(s), parts, density_, config_.symbols, seed);
    }
  }

  // SymbolConfig::interchangeable_tolerance (interchangeable.hpp): symbols of a factor that neither
  // the initiation data nor a precondition or the goal classifier tells apart become one, fitted on
  // the rows of both; the add lists and start symbols follow the new ids.
  void merge_interchangeable(Model& m, const TransitionData& transitions, const InitiationData& initiation,
                             const std::optional<GoalClassifier<Classifier>>& goal_classifier, std::uint64_t seed) const {
    const Index cap = config_.symbols.interchangeable_context;
    std::vector<SymbolJudge<Classifier>> judges;
    for (std::size_t k = 0; k < m.partitions_.size(); ++k) {
      const auto& pre = m.preconditions_[k];
      if (pre.is_always()) continue;
      judges.push_back({&pre, gather(transitions.states(), evenly_spaced(m.partitions_[k].rows(), cap)),
                        m.factors_.touching(pre.mask())});
    }
    if (goal_classifier) {
      std::vector<Index> all(static_cast<std::size_t>(goal_classifier->positives.cols()));
      for (std::size_t c = 0; c < all.size(); ++c) all[c] = static_cast<Index>(c);
      judges.push_back({&goal_classifier->classifier, gather(goal_classifier->positives, evenly_spaced(all, cap)),
                        m.factors_.touching(goal_classifier->classifier.mask())});
    }
    const FeasibilityWitness data(m.vocabulary_, m.factors_.size(), initiation);
    const auto groups = interchangeable_groups(m.vocabulary_, m.factors_, std::span<const SymbolJudge<Classifier>>(judges),
                                               config_.symbols.interchangeable_tolerance, &data);
    if (groups.size() == m.vocabulary_.size()) return;
    auto data_of = [&](int s) {
      return side_by_side(symbol_data(m, transitions, s), static_cast<Index>(m.vocabulary_[static_cast<std::size_t>(s)].variables().size()));
    };
    auto [vocabulary, new_id] = merge_symbol_groups(m.vocabulary_, groups, std::function<Points(int)>(data_of), density_,
                                                    config_.symbols, seed);
    m.vocabulary_ = std::move(vocabulary);
    for (auto& lists : m.add_lists_)
      for (auto& add : lists)
        for (int& s : add) s = new_id[static_cast<std::size_t>(s)];
    for (int& s : m.start_symbols_) s = new_id[static_cast<std::size_t>(s)];
  }

  AbstractionConfig config_;
  Classifier classifier_;
  Density density_;
  Clusterer clusterer_;        // effects
  Clusterer start_clusterer_;  // start-set tests
};

using Abstraction = AbstractionType<learn::PreconditionSvm, learn::GaussianKde, learn::Dbscan>;

}  // namespace dpa::abstraction

namespace dpa {
using abstraction::Abstraction;
using abstraction::AbstractionConfig;
using abstraction::AbstractionType;
using abstraction::SymbolicModel;
}  // namespace dpa
