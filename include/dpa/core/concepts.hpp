// The plug-in contract: every policy a user may replace, its required members and its optional
// hooks, in one place. Each concept states its contract in one comment block, and each policy has a
// check_<policy>() of static_asserts that name the missing piece; AbstractionType and
// DiscoverPlanActType call them where they are entered, because a failed requires-clause deep in a
// large template is hard to read.
//
// Rules for every policy:
//  - Policies are values. The abstraction copies its classifier and density prototypes once per
//    partition, outcome and symbol, and the loop copies its target classifier per translation, so
//    those must be copy-constructible. The environment, planner and goal selector are moved into the
//    loop and never copied.
//  - Const queries (probability, probabilities, log_density, sample, marginal, cluster, features)
//    may be called from several threads at once on one object: no unsynchronised mutable state.
//    fit() is called on distinct objects concurrently, never twice at once on one.
//  - Default construction is needed only where a default argument relies on it (`Classifier{}`);
//    otherwise pass configured instances.
//  - Randomness comes only from the Rng handed in: the same stream gives the same result.
//  - Scale: the library's distance defaults assume every state variable scaled to [0, 1], with
//    distinct situations at least a few hundredths apart (DBSCAN eps 0.05, the start-set radius,
//    symbols' mean_gap 0.1, the KDE bandwidth grid 0.001-0.099, the mask tolerance 1e-6, the
//    translation epsilon 0.05, distance babbling's sigma 0.1). Scale your states to [0, 1] or set
//    those values for your units.
#pragma once

#include <concepts>
#include <optional>
#include <span>
#include <string>
#include <utility>
#include <vector>

#include "dpa/core/archive.hpp"
#include "dpa/core/dataset.hpp"
#include "dpa/core/types.hpp"

namespace dpa {

// ---------------------------------------------------------------------------------------------
// Environment: the world the agent acts in, seen through its primitive actions.
//
//   Index state_dim() const            length of every state vector; constant.
//   int primitive_count() const        number of primitive actions, ids 0 .. count-1; constant.
//   std::string primitive_name(int i) const
//                                      a short identifier ("go_left"), used in option names.
//   State reset(Rng& rng)              starts a new episode and returns its initial state.
//   State state() const                the current state (a copy; O(state_dim)).
//   bool available(int i) const        whether primitive i can run now (its own applicability test;
//                                      option discovery watches it change). Should be O(1).
//   Scalar step(int i, Rng& rng)       executes primitive i once and returns its reward. Only called
//                                      when available(i); may be stochastic through rng only.
//   bool goal_reached() const          whether the task goal holds in the current state.
//
// Nothing here may keep hidden randomness: the same rng stream gives the same episode. Member
// functions throw dpa::Error only for misuse (an id out of range).
// ---------------------------------------------------------------------------------------------
template <typename E>
concept EnvironmentStateDim = requires(const E& env) { { env.state_dim() } -> std::convertible_to<Index>; };
template <typename E>
concept EnvironmentPrimitives = requires(const E& env, int i) {
  { env.primitive_count() } -> std::convertible_to<int>;
  { env.primitive_name(i) } -> std::convertible_to<std::string>;
};
template <typename E>
concept EnvironmentReset = requires(E& env, Rng& rng) { { env.reset(rng) } -> std::convertible_to<State>; };
template <typename E>
concept EnvironmentObserve = requires(const E& env, int i) {
  { env.state() } -> std::convertible_to<State>;
  { env.available(i) } -> std::convertible_to<bool>;
  { env.goal_reached() } -> std::convertible_to<bool>;
};
template <typename E>
concept EnvironmentStep = requires(E& env, int i, Rng& rng) { { env.step(i, rng) } -> std::convertible_to<Scalar>; };

template <typename E>
concept Environment = std::move_constructible<E> && EnvironmentStateDim<E> && EnvironmentPrimitives<E> &&
                      EnvironmentReset<E> && EnvironmentObserve<E> && EnvironmentStep<E>;

// Optional environment hooks, used when present (options/option.hpp):
//   std::uint64_t available_mask() const   bit i = available(i), every primitive in one call (at most
//                                          64 primitives). Without it, available(i) is asked per primitive.
//   bool one_shot(int i) const             primitive i's option acts exactly once (say, "interact")
//                                          instead of repeating the primitive until another becomes
//                                          available. Without it, every option repeats its primitive.
template <typename E>
concept EnvironmentAvailableMask = requires(const E& env) {
  { env.available_mask() } -> std::convertible_to<std::uint64_t>;
};
template <typename E>
concept EnvironmentOneShot = requires(const E& env, int i) { { env.one_shot(i) } -> std::convertible_to<bool>; };

template <typename E>
constexpr bool check_environment() {
  static_assert(std::move_constructible<E>, "Environment: must be move-constructible (the loop takes it by value)");
  static_assert(EnvironmentStateDim<E>, "Environment: missing `Index state_dim() const`");
  static_assert(EnvironmentPrimitives<E>,
                "Environment: missing `int primitive_count() const` or `std::string primitive_name(int) const`");
  static_assert(EnvironmentReset<E>, "Environment: missing `State reset(Rng&)`");
  static_assert(EnvironmentObserve<E>,
                "Environment: missing `State state() const`, `bool available(int) const` or `bool goal_reached() const`");
  static_assert(EnvironmentStep<E>, "Environment: missing `Scalar step(int, Rng&)`");
  return true;
}

// ---------------------------------------------------------------------------------------------
// ProbabilisticClassifier: a binary classifier with calibrated probabilities (precondition and goal
// classifiers; default learn::PreconditionSvm, an RBF SVM with variable selection; learn::RbfSvm
// without it). Copy-constructible: a configured instance is the prototype of every fit.
//
//   void fit(const Points& X, const Labels& y, Rng& rng)
//                                      X: dim x n, one sample per column; y: n labels in {0, 1}.
//                                      Throws dpa::Error on empty input, NaN, a label count that is
//                                      not n, a label outside {0,1}, or a single class.
//   double probability(const State& x) const
//                                      P(y = 1 | x), in [0, 1]. x has the fitted dimension.
//   Eigen::VectorXd probabilities(const Points& X) const
//                                      one probability per column of X (never only the first).
//
// fit may be expensive (it can run model selection); the queries are O(support size) per point and
// never retrain. Calling a query before fit throws dpa::Error.
// ---------------------------------------------------------------------------------------------
template <typename C>
concept ClassifierFit = requires(C& c, const Points& X, const Labels& y, Rng& rng) { c.fit(X, y, rng); };
template <typename C>
concept ClassifierQuery = requires(const C& c, const State& x, const Points& X) {
  { c.probability(x) } -> std::convertible_to<double>;
  { c.probabilities(X) } -> std::convertible_to<Eigen::VectorXd>;
};
template <typename C>
concept ProbabilisticClassifier = std::copy_constructible<C> && ClassifierFit<C> && ClassifierQuery<C>;

// Optional classifier hooks, used by the abstraction when present (abstraction/precondition.hpp):
//   std::vector<int> features() const      the state variables the fitted classifier reads, ascending;
//                                          they become the precondition's variables. Without it every
//                                          precondition reads (and its grounding searches) all variables.
//   S settings() const                     what a fit chose (variables, hyperparameters), and
//   void fit_with(const S&, X, y, rng)     a fit that takes them instead of searching again: with both,
//                                          PreconditionConfig::reuse_growth reuses a partition's settings
//                                          across builds. Without, every changed partition is fitted afresh.
//   S calibrated_settings() const          the same with the fitted probability calibration, so that
//                                          fit_with skips calibrating (PreconditionConfig::reuse_sigmoid).
//   void set_variable_groups(std::vector<std::vector<int>>)
//                                          variables that belong together (the build's factors): a fit
//                                          reads all of a group or none of it (PreconditionConfig::
//                                          whole_factors). Without it the classifier picks single variables.
//   Index term_count() const              separable scores (ClassifierSeparable below): with a
//   Eigen::MatrixXd group_terms(vars, V) const
//   const Eigen::VectorXd& term_weights() const
//   double probability_of_sum(double) const
//                                          nonzero term count, grounding scores the combinations of
//                                          symbol samples from per-factor terms instead of assembling
//                                          every combined point (abstraction/product_scoring.hpp).
// A classifier-specific rule (such as learn::PreconditionSvmConfig::resolve_conflicts) belongs to that
// classifier's own config; another classifier simply has no such rule.
template <typename C>
concept ClassifierFeatures = requires(const C& c) {
  { c.features() } -> std::convertible_to<std::vector<int>>;
};
template <typename C>
concept ClassifierTakesVariableGroups = requires(C& c, std::vector<std::vector<int>> groups) {
  c.set_variable_groups(std::move(groups));
};
template <typename C>
concept ClassifierReusesSettings = requires(const C& c, C& m, const Points& X, const Labels& y, Rng& rng) {
  c.settings();
  m.fit_with(c.settings(), X, y, rng);
};
template <typename C>
concept ClassifierReusesCalibration =
    ClassifierReusesSettings<C> && requires(const C& c, C& m, const Points& X, const Labels& y, Rng& rng) {
      m.fit_with(c.calibrated_settings(), X, y, rng);
    };

// ClassifierSeparable: P(y = 1 | x) = g(sum_t w_t prod_G k_t(x_G)) for any split of the variables into
// groups G, as for an RBF kernel machine (exp(-gamma |x - s|^2) is the product of its groups' factors).
//   term_count()                 the number of terms t; 0 when the fitted model is not separable (a
//                                linear kernel), and then only probabilities() is used.
//   group_terms(vars, V)         terms x points: k_t of the columns of V, whose rows are the state
//                                variables `vars`; a matrix of 0 rows when it reads none of them (all 1).
//   term_weights(), probability_of_sum(s)
//                                w_t, and g.
template <typename C>
concept ClassifierSeparable = requires(const C& c, std::span<const int> vars, const Points& V, double s) {
  { c.term_count() } -> std::convertible_to<Index>;
  { c.group_terms(vars, V) } -> std::convertible_to<Eigen::MatrixXd>;
  { c.term_weights() } -> std::convertible_to<Eigen::VectorXd>;
  { c.probability_of_sum(s) } -> std::convertible_to<double>;
};

template <typename C>
constexpr bool check_probabilistic_classifier() {
  static_assert(std::copy_constructible<C>,
                "ProbabilisticClassifier: must be copy-constructible (each fit starts from a copy of the prototype)");
  static_assert(ClassifierFit<C>, "ProbabilisticClassifier: missing `void fit(const Points&, const Labels&, Rng&)`");
  static_assert(ClassifierQuery<C>,
                "ProbabilisticClassifier: missing `double probability(const State&) const` or "
                "`Eigen::VectorXd probabilities(const Points&) const`");
  return true;
}

// ---------------------------------------------------------------------------------------------
// DensityEstimator: a density over a few state variables (effects and symbols; default
// learn::GaussianKde). Copy-constructible: a configured instance is the prototype of every fit.
//
//   void fit(const Points& X, Rng& rng)   X: dim x n. Throws dpa::Error on empty input or NaN.
//   Index dim() const                     the fitted dimension.
//   Points sample(Index n, Rng& rng) const
//                                         n samples, dim x n; deterministic for the rng state.
//   Eigen::VectorXd log_density(const Points& X) const
//                                         log p(x) per column, finite or -inf, never NaN.
//   E marginal(std::span<const int> dims) const
//                                         the density of the kept dimensions (indices into this
//                                         estimator's own dimensions, ascending), of the same type.
// ---------------------------------------------------------------------------------------------
template <typename D>
concept DensityFit = requires(D& d, const Points& X, Rng& rng) { d.fit(X, rng); };
template <typename D>
concept DensityQuery = requires(const D& d, Index n, Rng& rng, const Points& X, std::span<const int> dims) {
  { d.dim() } -> std::convertible_to<Index>;
  { d.sample(n, rng) } -> std::convertible_to<Points>;
  { d.log_density(X) } -> std::convertible_to<Eigen::VectorXd>;
  { d.marginal(dims) } -> std::convertible_to<D>;
};
template <typename D>
concept DensityEstimator = std::copy_constructible<D> && DensityFit<D> && DensityQuery<D>;

template <typename D>
constexpr bool check_density_estimator() {
  static_assert(std::copy_constructible<D>,
                "DensityEstimator: must be copy-constructible (each fit starts from a copy of the prototype)");
  static_assert(DensityFit<D>, "DensityEstimator: missing `void fit(const Points&, Rng&)`");
  static_assert(DensityQuery<D>,
                "DensityEstimator: missing `dim()`, `sample(Index, Rng&)`, `log_density(const Points&)` or "
                "`marginal(std::span<const int>)` returning the same type");
  return true;
}

// ---------------------------------------------------------------------------------------------
// Clusterer: groups points (effect clustering and start-set overlap; default learn::Dbscan).
//
//   Labels cluster(const Points& X) const
//                                         one label per column: 0, 1, ... numbered in order of the
//                                         first point of each cluster, -1 for noise. Deterministic.
//                                         Throws dpa::Error on NaN.
// ---------------------------------------------------------------------------------------------
template <typename C>
concept ClustererQuery = requires(const C& c, const Points& X) { { c.cluster(X) } -> std::convertible_to<Labels>; };
template <typename C>
concept Clusterer = std::copy_constructible<C> && ClustererQuery<C>;

template <typename C>
constexpr bool check_clusterer() {
  static_assert(std::copy_constructible<C>, "Clusterer: must be copy-constructible");
  static_assert(ClustererQuery<C>, "Clusterer: missing `Labels cluster(const Points&) const`");
  return true;
}

// ---------------------------------------------------------------------------------------------
// Planner: finds a plan for a compiled task within a budget (default planning::DeterminizedAStar).
// Stated over the task and budget types so that core names no type of a higher layer.
//
//   std::optional<Plan> solve(const Task& task, const Budget& budget)
//                                         nullopt when no plan was found within the budget (an
//                                         unsolvable task must return promptly, not hang). Throws
//                                         dpa::Error only for a malformed task.
// ---------------------------------------------------------------------------------------------
template <typename P, typename Task, typename Budget>
concept Planner = std::move_constructible<P> && requires(P& planner, const Task& task, const Budget& budget) {
  { planner.solve(task, budget).has_value() } -> std::convertible_to<bool>;
};

// Optional planner hooks, used by the loop when present (agent/discover_plan_act.hpp):
//   solve_from(const Task&, const Start&, const Budget&)
//                                         a plan from another start state, without copying the task
//                                         (the replanning check). Without it the loop copies the task
//                                         with its initial state replaced.
//   last_stats() const                    the last search's statistics: `bool out_of_time` (stopped by
//                                         the budget's clock, so the result may depend on the machine;
//                                         CycleReport::searches_out_of_time) and `bool budget_exhausted`
//                                         (stopped by the expansion budget; CycleReport::targets_out_of_budget).
template <typename P, typename Task, typename Start, typename Budget>
concept PlannerSolveFrom = requires(P& planner, const Task& task, const Start& start, const Budget& budget) {
  { planner.solve_from(task, start, budget).has_value() } -> std::convertible_to<bool>;
};
template <typename P>
concept PlannerTimeStats = requires(const P& planner) { { planner.last_stats().out_of_time } -> std::convertible_to<bool>; };
template <typename P>
concept PlannerBudgetStats = requires(const P& planner) {
  { planner.last_stats().budget_exhausted } -> std::convertible_to<bool>;
};

template <typename P, typename Task, typename Budget>
constexpr bool check_planner() {
  static_assert(std::move_constructible<P>, "Planner: must be move-constructible (the loop takes it by value)");
  static_assert(Planner<P, Task, Budget>, "Planner: missing `std::optional<Plan> solve(const Task&, const Budget&)`");
  return true;
}

// ---------------------------------------------------------------------------------------------
// GoalSelector: picks the low-level state the agent should try to reach next (intrinsic motivation;
// default agent::DistanceGoalBabbling). Stated over the agent's experience type.
//
//   std::optional<State> select(const Experience& experience, Rng& rng)
//                                         nullopt = no target this cycle (action babbling, or no
//                                         visited state yet). Deterministic for the rng state.
//
// Optional hook: `static constexpr bool wants_symbols = true` declares a selector that reads the
// model's view of the experience (Experience::end_symbols, start_symbols); the loop then observes
// every end state with the model before asking it. Without it those views are empty.
// ---------------------------------------------------------------------------------------------
template <typename G, typename Experience>
concept GoalSelector = std::move_constructible<G> && requires(G& selector, const Experience& experience, Rng& rng) {
  { selector.select(experience, rng) } -> std::convertible_to<std::optional<State>>;
};
template <typename G>
concept GoalSelectorWantsSymbols = requires { requires G::wants_symbols; };

template <typename G, typename Experience>
constexpr bool check_goal_selector() {
  static_assert(std::move_constructible<G>, "GoalSelector: must be move-constructible (the loop takes it by value)");
  static_assert(GoalSelector<G, Experience>,
                "GoalSelector: missing `std::optional<State> select(const Experience&, Rng&)`");
  return true;
}

// ---------------------------------------------------------------------------------------------
// ModelBuilder: what the loop rebuilds its model with each cycle (default
// abstraction::AbstractionType, which is one for any classifier, density and clusterer above).
//
//   using Model = ...                     the model type. The loop reads its symbols, actions,
//                                         partitions and PPDDL, so for the loop it must be
//                                         abstraction::SymbolicModel<Classifier, Density>
//                                         (DiscoverPlanActType checks it): a builder of your own
//                                         returns one, for example by wrapping AbstractionType.
//   Model build(const InitiationData&, const TransitionData&, Rng&, const Model* previous)
//                                         the model of all the data; `previous` is the model built
//                                         before on a prefix of it (or nullptr), which the builder may
//                                         reuse. Throws dpa::Error when the data cannot make a model
//                                         (the loop records the message and goes on).
// Move-constructible; build is called from one thread at a time.
// ---------------------------------------------------------------------------------------------
template <typename A>
concept ModelBuilder = std::move_constructible<A> && requires { typename A::Model; } &&
                       requires(A& a, const InitiationData& i, const TransitionData& t, Rng& rng,
                                const typename A::Model* previous) {
                         { a.build(i, t, rng, previous) } -> std::same_as<typename A::Model>;
                       };

// ---------------------------------------------------------------------------------------------
// Optional: checkpoints, so that an experiment resumes a killed trial at its last cycle
// (agent/experiment/checkpoint.hpp). The loop checkpoints (DiscoverPlanActType::checkpointable)
// when its environment, planner and goal selector are Serializable (core/archive.hpp: one member
// template serialize(Archive&) that saves and restores the state a later cycle depends on; empty for
// a stateless policy) and its builder is a ModelBuilderCheckpoints:
//
//   void save_model(const Model&, ArchiveWriter&) const
//   Model restore_model(ArchiveReader&) const
//
// AbstractionType is one when its classifier and density are Serializable (every built-in policy
// is; a fitted policy is restored into a copy of the prototype, so only what fit() learned needs
// saving). Without these hooks everything still works, and a resumed trial recomputes its cycles.
// ---------------------------------------------------------------------------------------------
template <typename A>
concept ModelBuilderCheckpoints = requires { typename A::Model; } &&
                                  requires(const A& a, const typename A::Model& m, ArchiveWriter& w, ArchiveReader& r) {
                                    a.save_model(m, w);
                                    { a.restore_model(r) } -> std::same_as<typename A::Model>;
                                  };

template <typename A>
constexpr bool check_model_builder() {
  static_assert(std::move_constructible<A>, "ModelBuilder: must be move-constructible (the loop takes it by value)");
  static_assert(requires { typename A::Model; }, "ModelBuilder: missing the member type `Model`");
  static_assert(ModelBuilder<A>,
                "ModelBuilder: missing `Model build(const InitiationData&, const TransitionData&, Rng&, const Model*)`");
  return true;
}

}  // namespace dpa
