// The policy concepts: what a user type must provide to replace one of dpa's defaults.
// Each concept states its contract in one comment block (members, complexity, what may throw), and
// each has a check_<concept>() that names the missing member in a static_assert, because a failed
// requires-clause on a large template is otherwise hard to read.
#pragma once

#include <concepts>
#include <optional>
#include <span>
#include <string>
#include <vector>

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
concept Environment = EnvironmentStateDim<E> && EnvironmentPrimitives<E> && EnvironmentReset<E> &&
                      EnvironmentObserve<E> && EnvironmentStep<E>;

template <typename E>
constexpr bool check_environment() {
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
// classifiers; default learn::RbfSvm).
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
concept ProbabilisticClassifier = ClassifierFit<C> && ClassifierQuery<C>;

template <typename C>
constexpr bool check_probabilistic_classifier() {
  static_assert(ClassifierFit<C>, "ProbabilisticClassifier: missing `void fit(const Points&, const Labels&, Rng&)`");
  static_assert(ClassifierQuery<C>,
                "ProbabilisticClassifier: missing `double probability(const State&) const` or "
                "`Eigen::VectorXd probabilities(const Points&) const`");
  return true;
}

// ---------------------------------------------------------------------------------------------
// DensityEstimator: a density over a few state variables (effects and symbols; default
// learn::GaussianKde).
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
concept DensityEstimator = DensityFit<D> && DensityQuery<D>;

template <typename D>
constexpr bool check_density_estimator() {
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
concept Clusterer = requires(const C& c, const Points& X) { { c.cluster(X) } -> std::convertible_to<Labels>; };

template <typename C>
constexpr bool check_clusterer() {
  static_assert(Clusterer<C>, "Clusterer: missing `Labels cluster(const Points&) const`");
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
concept Planner = requires(P& planner, const Task& task, const Budget& budget) {
  { planner.solve(task, budget).has_value() } -> std::convertible_to<bool>;
};

// ---------------------------------------------------------------------------------------------
// GoalSelector: picks the low-level state the agent should try to reach next (intrinsic motivation;
// default agent::DistanceGoalBabbling). Stated over the agent's experience type.
//
//   std::optional<State> select(const Experience& experience, Rng& rng)
//                                         nullopt = no target this cycle (action babbling, or no
//                                         visited state yet). Deterministic for the rng state.
// ---------------------------------------------------------------------------------------------
template <typename G, typename Experience>
concept GoalSelector = requires(G& selector, const Experience& experience, Rng& rng) {
  { selector.select(experience, rng) } -> std::convertible_to<std::optional<State>>;
};

}  // namespace dpa
