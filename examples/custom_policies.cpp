// custom_policies: your own learners inside dpa. The abstraction and the loop take any classifier,
// density estimator and clusterer that meet the contract of dpa/core/concepts.hpp; here, written
// from scratch, a k-nearest-neighbour classifier, a diagonal Gaussian and a radius single-linkage
// clusterer, plus an environment of our own (a corridor whose door needs a key). The program
//   1. collects data in the corridor and builds a symbolic model with the three policies, then
//   2. runs the Discover-Plan-Act loop with them and prints one line per cycle and the task plan.
// Exit status 0 when the last cycle has a task plan, 2 when not (try more cycles).
//   custom_policies [--cycles 8] [--seed 1]
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <numbers>
#include <span>
#include <string>
#include <utility>
#include <vector>

#include <CLI/CLI.hpp>
#include <fmt/format.h>

#include <dpa/abstraction/abstraction.hpp>
#include <dpa/abstraction/describe.hpp>
#include <dpa/agent/discover_plan_act.hpp>
#include <dpa/agent/goal_selector.hpp>
#include <dpa/core/concepts.hpp>
#include <dpa/core/error.hpp>
#include <dpa/core/random.hpp>
#include <dpa/options/discovery.hpp>
#include <dpa/options/explore.hpp>
#include <dpa/planning/search.hpp>

#include "program_io.hpp"

// ---- A classifier: P(y = 1 | x) is the smoothed share of positives among the k nearest samples.
struct KnnProbability {
  int k = 3;            // neighbours that vote (ties in distance: the earlier sample)
  double alpha = 0.05;  // pseudo-count per class; small, so a unanimous vote clears grounding's 0.95

  void fit(const dpa::Points& X, const dpa::Labels& y, dpa::Rng&) {
    if (X.cols() == 0) dpa::fail("KnnProbability::fit: no samples");
    if (y.size() != X.cols()) dpa::fail("KnnProbability::fit: {} labels for {} samples", y.size(), X.cols());
    if (!X.allFinite()) dpa::fail("KnnProbability::fit: a sample holds NaN or infinity");
    if ((y.array() != 0 && y.array() != 1).any()) dpa::fail("KnnProbability::fit: labels must be 0 or 1");
    if (y.minCoeff() == y.maxCoeff()) dpa::fail("KnnProbability::fit: all {} labels are {}", y.size(), y(0));
    if (k < 1) dpa::fail("KnnProbability: k = {} (need at least 1)", k);
    X_ = X;
    y_ = y;
  }
  double probability(const dpa::State& x) const {
    if (X_.cols() == 0) dpa::fail("KnnProbability: probability() before fit()");
    if (x.size() != X_.rows()) dpa::fail("KnnProbability: a state of dimension {}, fitted {}", x.size(), X_.rows());
    std::vector<std::pair<double, dpa::Index>> by_distance;  // (squared distance, sample)
    by_distance.reserve(static_cast<std::size_t>(X_.cols()));
    for (dpa::Index i = 0; i < X_.cols(); ++i) by_distance.emplace_back((X_.col(i) - x).squaredNorm(), i);
    const auto voters = std::min<std::size_t>(static_cast<std::size_t>(k), by_distance.size());
    std::partial_sort(by_distance.begin(), by_distance.begin() + static_cast<std::ptrdiff_t>(voters), by_distance.end());
    double positives = 0;
    for (std::size_t i = 0; i < voters; ++i) positives += y_(by_distance[i].second);
    return (positives + alpha) / (static_cast<double>(voters) + 2 * alpha);
  }
  Eigen::VectorXd probabilities(const dpa::Points& X) const {
    Eigen::VectorXd out(X.cols());
    for (dpa::Index i = 0; i < X.cols(); ++i) out(i) = probability(X.col(i));
    return out;
  }
  // Optional hook, provided: a variable constant in the training data adds the same to every
  // distance, so the vote never depends on it; preconditions then name only the variables it reads.
  std::vector<int> features() const {
    std::vector<int> out;
    for (dpa::Index v = 0; v < X_.rows(); ++v)
      if (X_.row(v).maxCoeff() > X_.row(v).minCoeff()) out.push_back(static_cast<int>(v));
    return out;
  }

private:
  dpa::Points X_;  // the training samples, one per column
  dpa::Labels y_;
};
static_assert(dpa::check_probabilistic_classifier<KnnProbability>());

// ---- A density estimator: independent normals per variable, with a floor on each variance.
struct DiagonalGaussian {
  // sd >= 0.01: a variable that never varied (a deterministic effect) still has a density, no
  // NaN, and stays narrower than the few hundredths that separate distinct situations.
  double min_variance = 1e-4;

  void fit(const dpa::Points& X, dpa::Rng&) {
    if (X.cols() == 0 || X.rows() == 0) dpa::fail("DiagonalGaussian::fit: no samples");
    if (!X.allFinite()) dpa::fail("DiagonalGaussian::fit: a sample holds NaN or infinity");
    mean_ = X.rowwise().mean();
    variance_ = (X.colwise() - mean_).array().square().rowwise().mean().max(min_variance).matrix();
  }
  dpa::Index dim() const { return mean_.size(); }
  dpa::Points sample(dpa::Index n, dpa::Rng& rng) const {
    if (dim() == 0) dpa::fail("DiagonalGaussian: sample() before fit()");
    dpa::Points out(dim(), n);
    for (dpa::Index j = 0; j < n; ++j)
      for (dpa::Index v = 0; v < dim(); ++v) out(v, j) = mean_(v) + std::sqrt(variance_(v)) * dpa::standard_normal(rng);
    return out;
  }
  Eigen::VectorXd log_density(const dpa::Points& X) const {
    if (X.rows() != dim()) dpa::fail("DiagonalGaussian: points of dimension {}, fitted {}", X.rows(), dim());
    const double norm = -0.5 * (variance_.array() * 2 * std::numbers::pi).log().sum();
    Eigen::VectorXd out(X.cols());
    for (dpa::Index j = 0; j < X.cols(); ++j) {
      const double ld = norm - 0.5 * ((X.col(j) - mean_).array().square() / variance_.array()).sum();
      out(j) = ld > -std::numeric_limits<double>::infinity() ? ld : -std::numeric_limits<double>::infinity();  // NaN -> -inf
    }
    return out;
  }
  // Independence makes a marginal exact: keep the chosen rows of mean and variance.
  DiagonalGaussian marginal(std::span<const int> dims) const {
    DiagonalGaussian out = *this;
    out.mean_.resize(static_cast<dpa::Index>(dims.size()));
    out.variance_.resize(out.mean_.size());
    for (std::size_t i = 0; i < dims.size(); ++i) {
      if (dims[i] < 0 || dims[i] >= dim() || (i > 0 && dims[i] <= dims[i - 1]))
        dpa::fail("DiagonalGaussian::marginal: dimension {} is not ascending within 0..{}", dims[i], dim() - 1);
      out.mean_(static_cast<dpa::Index>(i)) = mean_(dims[i]);
      out.variance_(static_cast<dpa::Index>(i)) = variance_(dims[i]);
    }
    return out;
  }

private:
  dpa::State mean_, variance_;
};
static_assert(dpa::check_density_estimator<DiagonalGaussian>());

// ---- A clusterer: single linkage within a radius (points are linked when at most `radius`
// apart; a cluster is a linked group). Groups smaller than min_size are noise (-1).
struct RadiusLinkage {
  double radius = 0.05;   // the library's DBSCAN eps: distinct situations lie farther apart
  dpa::Index min_size = 1;

  dpa::Labels cluster(const dpa::Points& X) const {
    if (!X.allFinite()) dpa::fail("RadiusLinkage::cluster: a point holds NaN or infinity");
    const dpa::Index n = X.cols();
    dpa::Labels label = dpa::Labels::Constant(n, -2);  // -2: not reached yet
    int next = 0;
    std::vector<dpa::Index> group;
    for (dpa::Index first = 0; first < n; ++first) {
      if (label(first) != -2) continue;
      // Flood the linked group of `first`; it is the lowest index of its group, so clusters are
      // numbered in order of their first point.
      group.assign(1, first);
      label(first) = -3;  // -3: in the group being built
      for (std::size_t g = 0; g < group.size(); ++g)
        for (dpa::Index j = first + 1; j < n; ++j)
          if (label(j) == -2 && (X.col(j) - X.col(group[g])).squaredNorm() <= radius * radius) {
            label(j) = -3;
            group.push_back(j);
          }
      const int id = static_cast<dpa::Index>(group.size()) >= min_size ? next++ : -1;
      for (dpa::Index j : group) label(j) = id;
    }
    return label;
  }
};
static_assert(dpa::check_clusterer<RadiusLinkage>());

// ---- An environment: cells 0..5, the agent starts in cell 2, a key lies in cell 0 and a locked
// door separates cells 2 and 3; the task is to reach cell 5. State (cell / 5, has key), in [0, 1].
struct KeyCorridor {
  enum { left, right, take };
  int x = 2;
  bool key = false;

  dpa::Index state_dim() const { return 2; }
  int primitive_count() const { return 3; }
  std::string primitive_name(int i) const { return i == left ? "left" : i == right ? "right" : "take"; }
  dpa::State reset(dpa::Rng&) {
    x = 2;
    key = false;
    return state();
  }
  dpa::State state() const { return dpa::State{{x / 5.0, key ? 1.0 : 0.0}}; }
  bool available(int i) const {
    if (i == left) return x > 0;
    if (i == right) return x < 5 && (x != 2 || key);
    return x == 0 && !key;  // no one_shot() hook needed: taking makes `take` unavailable, which ends it
  }
  dpa::Scalar step(int i, dpa::Rng&) {
    if (i == left) --x;
    else if (i == right) ++x;
    else key = true;
    return -1;
  }
  bool goal_reached() const { return x == 5; }
};
static_assert(dpa::check_environment<KeyCorridor>());

using MyAbstraction = dpa::AbstractionType<KnnProbability, DiagonalGaussian, RadiusLinkage>;
using MyLoop = dpa::agent::DiscoverPlanActType<KeyCorridor, MyAbstraction, dpa::planning::DeterminizedAStar,
                                               dpa::agent::DistanceGoalBabbling>;

// The programs' model rules (AbstractionConfig::recommended): among them, a precondition symbol must
// hold in one of its partition's own start states, so k-NN guesses about unseen combinations of
// symbols do not become actions.
dpa::AbstractionConfig model_rules() { return dpa::AbstractionConfig::recommended(); }

// Part 1: discover options by a random walk, collect data with them, build a model with our policies.
void build_directly(std::uint64_t seed) {
  KeyCorridor env;
  dpa::Rng rng(seed);
  dpa::options::OptionSet options;
  dpa::options::DiscoveryConfig discovery;
  discovery.steps = 60;
  dpa::options::discover(env, options, discovery, rng);
  dpa::options::CollectConfig collect;
  collect.episodes = 8;
  collect.steps = 30;
  const auto data = dpa::options::collect(env, options, collect, rng);
  auto rules = model_rules();
  rules.option_names = options.names(env);  // the options' names instead of "option-<id>" in the model
  const MyAbstraction abstraction(rules, KnnProbability{}, DiagonalGaussian{}, RadiusLinkage{});
  const auto model = abstraction.build(data.initiation, data.transitions, rng);
  fmt::print("-- the abstraction on {} transitions of {} options --\n{}\n", data.transitions.size(), options.size(),
             dpa::abstraction::describe_model(model));
}

int run(int argc, char** argv) {
  CLI::App app{"The abstraction and the Discover-Plan-Act loop with user-written policies"};
  int cycles = 8;
  std::uint64_t seed = 1;
  app.add_option("--cycles", cycles, "cycles");
  app.add_option("--seed", seed, "seed");
  CLI11_PARSE(app, argc, argv);
  dpa_examples::require_at_least("--cycles", cycles, 1);
  build_directly(seed);

  // Part 2: the loop with the same policies and rules, configured for a small world.
  auto config = dpa::agent::DiscoverPlanActConfig::recommended();
  config.discovery.steps = 40;
  config.collect.episodes = 4;
  config.collect.steps = 30;
  // Targets are translated with a classifier fitted on distinct visited states, each seen once:
  // there the nearest one alone decides (a vote of 3 would reach into the neighbouring cells).
  KnnProbability target_classifier;
  target_classifier.k = 1;
  MyLoop loop(KeyCorridor{}, MyAbstraction(model_rules()), dpa::planning::DeterminizedAStar{}, dpa::agent::DistanceGoalBabbling{},
              config, target_classifier);
  fmt::print("-- the loop --\n");
  dpa::Rng rng(seed);
  loop.run(cycles, rng, [](const dpa::agent::CycleReport& r) {
    fmt::print("cycle {}: {} options, {} transitions, {} partitions, {} symbols, {} actions, exploration plan {}, "
               "task plan {}, success {}/{}{}\n",
               r.cycle + 1, r.options, r.transitions, r.partitions, r.symbols, r.actions, r.exploration_plan.size(),
               r.task_plan_found ? std::to_string(r.task_plan.size()) : "none", r.check_successes, r.check_runs,
               r.model_built ? "" : " (no model: " + r.model_error + ")");
  });
  if (loop.task_plan().empty()) {
    fmt::print("no task plan yet: try more cycles\n");
    return 2;
  }
  fmt::print("\ntask plan:\n{}\n", dpa::agent::format_plan(loop.names_of(loop.task_plan())));
  return 0;
}

int main(int argc, char** argv) {
  return dpa_examples::guarded_main("custom_policies", [&] { return run(argc, argv); });
}
