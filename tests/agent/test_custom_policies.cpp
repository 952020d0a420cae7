// Policies a user writes (a k-NN classifier, a diagonal Gaussian, a radius single-linkage
// clusterer; examples/custom_policies.cpp has the commented versions) plugged into the abstraction
// and the loop, on the switch corridor of switch_corridor.hpp: the model they build is the one the
// deterministic world implies, the loop with them reaches the goal, and a seed fixes every report.
#include <dpa/agent/discover_plan_act.hpp>

#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <set>
#include <span>
#include <tuple>
#include <utility>
#include <vector>

#include <dpa/abstraction/describe.hpp>
#include <dpa/core/concepts.hpp>
#include <dpa/core/error.hpp>
#include <dpa/options/discovery.hpp>
#include <dpa/options/explore.hpp>
#include <dpa/ppddl/writer.hpp>

#include "agent/switch_corridor.hpp"

// The file's own namespace: the layer's test files compile as one translation unit.
namespace test_custom_policies {

namespace {

using dpa::Index;
using dpa::test::SwitchCorridor;

// P(y = 1 | x): the share of positives among the k nearest samples, plus a small pseudo-count.
struct Knn {
  int k = 3;
  double alpha = 0.05;
  dpa::Points X;
  dpa::Labels y;

  void fit(const dpa::Points& points, const dpa::Labels& labels, dpa::Rng&) {
    if (points.cols() == 0) dpa::fail("Knn::fit: no samples");
    if (labels.size() != points.cols()) dpa::fail("Knn::fit: {} labels for {} samples", labels.size(), points.cols());
    if (labels.minCoeff() == labels.maxCoeff()) dpa::fail("Knn::fit: a single class");
    X = points;
    y = labels;
  }
  double probability(const dpa::State& x) const {
    if (X.cols() == 0) dpa::fail("Knn: not fitted");
    std::vector<std::pair<double, Index>> d;
    for (Index i = 0; i < X.cols(); ++i) d.emplace_back((X.col(i) - x).squaredNorm(), i);
    const auto n = std::min<std::size_t>(static_cast<std::size_t>(k), d.size());
    std::partial_sort(d.begin(), d.begin() + static_cast<std::ptrdiff_t>(n), d.end());
    double pos = 0;
    for (std::size_t i = 0; i < n; ++i) pos += y(d[i].second);
    return (pos + alpha) / (static_cast<double>(n) + 2 * alpha);
  }
  Eigen::VectorXd probabilities(const dpa::Points& P) const {
    Eigen::VectorXd out(P.cols());
    for (Index i = 0; i < P.cols(); ++i) out(i) = probability(P.col(i));
    return out;
  }
  std::vector<int> features() const {  // the variables that vary in the training data
    std::vector<int> out;
    for (Index v = 0; v < X.rows(); ++v)
      if (X.row(v).maxCoeff() > X.row(v).minCoeff()) out.push_back(static_cast<int>(v));
    return out;
  }
};

// Independent normals per variable, variance floored at 1e-4.
struct DiagGaussian {
  dpa::State mean, var;

  void fit(const dpa::Points& X, dpa::Rng&) {
    if (X.cols() == 0 || !X.allFinite()) dpa::fail("DiagGaussian::fit: no samples, or NaN");
    mean = X.rowwise().mean();
    var = (X.colwise() - mean).array().square().rowwise().mean().max(1e-4).matrix();
  }
  Index dim() const { return mean.size(); }
  dpa::Points sample(Index n, dpa::Rng& rng) const {
    dpa::Points out(dim(), n);
    for (Index j = 0; j < n; ++j)
      for (Index v = 0; v < dim(); ++v) out(v, j) = mean(v) + std::sqrt(var(v)) * dpa::standard_normal(rng);
    return out;
  }
  Eigen::VectorXd log_density(const dpa::Points& X) const {
    const double norm = -0.5 * (var.array() * 2 * std::numbers::pi).log().sum();
    Eigen::VectorXd out(X.cols());
    for (Index j = 0; j < X.cols(); ++j) {
      const double ld = norm - 0.5 * ((X.col(j) - mean).array().square() / var.array()).sum();
      out(j) = ld > -std::numeric_limits<double>::infinity() ? ld : -std::numeric_limits<double>::infinity();
    }
    return out;
  }
  DiagGaussian marginal(std::span<const int> dims) const {
    DiagGaussian out;
    out.mean.resize(static_cast<Index>(dims.size()));
    out.var.resize(out.mean.size());
    for (std::size_t i = 0; i < dims.size(); ++i) {
      out.mean(static_cast<Index>(i)) = mean(dims[i]);
      out.var(static_cast<Index>(i)) = var(dims[i]);
    }
    return out;
  }
};

// Connected components of "at most `radius` apart"; components below min_size are noise.
struct RadiusLinkage {
  double radius = 0.05;
  Index min_size = 1;

  dpa::Labels cluster(const dpa::Points& X) const {
    if (!X.allFinite()) dpa::fail("RadiusLinkage: NaN");
    dpa::Labels label = dpa::Labels::Constant(X.cols(), -2);
    int next = 0;
    for (Index first = 0; first < X.cols(); ++first) {
      if (label(first) != -2) continue;
      std::vector<Index> group{first};
      label(first) = -3;
      for (std::size_t g = 0; g < group.size(); ++g)
        for (Index j = first + 1; j < X.cols(); ++j)
          if (label(j) == -2 && (X.col(j) - X.col(group[g])).norm() <= radius) label(j) = -3, group.push_back(j);
      const int id = static_cast<Index>(group.size()) >= min_size ? next++ : -1;
      for (Index j : group) label(j) = id;
    }
    return label;
  }
};

static_assert(dpa::check_probabilistic_classifier<Knn>());
static_assert(dpa::check_density_estimator<DiagGaussian>());
static_assert(dpa::check_clusterer<RadiusLinkage>());
static_assert(dpa::check_environment<SwitchCorridor>());

using UserAbstraction = dpa::AbstractionType<Knn, DiagGaussian, RadiusLinkage>;
using UserLoop = dpa::agent::DiscoverPlanActType<SwitchCorridor, UserAbstraction, dpa::planning::DeterminizedAStar,
                                                 dpa::agent::DistanceGoalBabbling>;

struct Collected {
  dpa::options::OptionSet options;
  dpa::options::CollectedData data;
};

// Options from a random walk, then random episodes with them.
Collected collect(SwitchCorridor env, std::uint64_t seed) {
  Collected c;
  dpa::Rng rng(seed);
  dpa::options::DiscoveryConfig discovery;
  discovery.steps = 80;
  dpa::options::discover(env, c.options, discovery, rng);
  dpa::options::CollectConfig config;
  config.episodes = 10;
  config.steps = 30;
  c.data = dpa::options::collect(env, c.options, config, rng);
  return c;
}

// A value of the corridor (multiples of 1/4) as an integer, for exact comparisons.
long quarter(double v) { return std::lround(v * 4); }

dpa::agent::DiscoverPlanActConfig small_config() { return dpa::test::small_loop_config(); }

Knn nearest_one() {  // the target classifier: distinct visited states, the nearest decides
  Knn k;
  k.k = 1;
  return k;
}

}  // namespace

TEST_CASE("User-written policies keep their contracts: errors, no NaN, ordered cluster labels", "[agent][policies]") {
  dpa::Rng rng(1);
  Knn knn;
  knn.k = 2;
  const dpa::Points X{{0.0, 0.1, 0.9, 1.0}};
  CHECK_THROWS_AS(knn.fit(dpa::Points(1, 0), dpa::Labels(0), rng), dpa::Error);
  CHECK_THROWS_AS(knn.fit(X, dpa::Labels::Zero(4), rng), dpa::Error);
  CHECK_THROWS_AS(knn.fit(X, dpa::Labels::Zero(3), rng), dpa::Error);
  knn.fit(X, (dpa::Labels(4) << 0, 0, 1, 1).finished(), rng);
  const Eigen::VectorXd p = knn.probabilities(dpa::Points{{0.05, 0.95, 0.5}});
  REQUIRE(p.size() == 3);  // one per column
  CHECK(p(0) < 0.05);  // both neighbours negative
  CHECK(p(1) > 0.95);  // both positive: above grounding's high threshold despite the pseudo-count
  CHECK(p(2) == Approx(0.5));  // one of each

  DiagGaussian g;
  g.fit(dpa::Points{{0.5, 0.5, 0.5}, {0.0, 0.2, 0.4}}, rng);  // variable 0 never varies
  const Eigen::VectorXd ld = g.log_density(dpa::Points{{0.5, 0.5, 1e200, std::nan("")}, {0.2, 5.0, 0.2, 0.2}});
  CHECK(std::isfinite(ld(0)));
  CHECK(ld(1) < ld(0));
  CHECK(ld(2) == -std::numeric_limits<double>::infinity());  // overflow, not NaN
  CHECK(ld(3) == -std::numeric_limits<double>::infinity());
  const std::vector<int> keep{1};
  const DiagGaussian m = g.marginal(keep);
  CHECK(m.dim() == 1);
  CHECK(m.sample(7, rng).cols() == 7);

  RadiusLinkage linkage;
  linkage.min_size = 2;
  const dpa::Labels labels = linkage.cluster(dpa::Points{{0.9, 0.0, 0.93, 0.5, 0.03, 0.96}});
  CHECK(labels == (dpa::Labels(6) << 0, 1, 0, -1, 1, 0).finished());  // chained 0.9-0.93-0.96; 0.5 alone
}

TEST_CASE("The abstraction with user-written policies builds the model the switch corridor implies: one partition "
          "per option outcome, one symbol per value, every transition predicted", "[agent][policies]") {
  const Collected c = collect(SwitchCorridor{}, 3);
  const auto& td = c.data.transitions;
  REQUIRE(td.size() > 50);
  auto rules = dpa::AbstractionConfig::recommended();
  rules.option_names = c.options.names(SwitchCorridor{});
  dpa::Rng rng(5);
  const auto m = UserAbstraction(rules).build(c.data.initiation, td, rng);
  INFO(dpa::abstraction::describe_model(m));

  // The world is deterministic and its cells are 0.25 apart: each distinct (option, changed
  // variables, new values) is one partition with a single certain outcome.
  std::set<std::tuple<dpa::OptionId, dpa::Mask, std::vector<long>>> outcomes;
  std::set<long> values[2];  // per variable: the reset value and every value a transition set it to
  for (Index v = 0; v < 2; ++v) values[v].insert(quarter(td.initial_states()(v, 0)));
  for (Index r = 0; r < td.size(); ++r) {
    std::vector<long> changed;
    for (int v : td.mask(r)) {
      changed.push_back(quarter(td.next_state(r)(v)));
      values[v].insert(changed.back());
    }
    outcomes.emplace(td.option(r), td.mask(r), changed);
  }
  CHECK(m.partitions().size() == outcomes.size());
  for (const auto& p : m.partitions()) {
    REQUIRE(p.outcomes.size() == 1);
    CHECK(p.probability(0) == 1.0);
  }
  // The position and the switch change apart: two factors, and one symbol per value each took.
  REQUIRE(m.factors().size() == 2);
  CHECK(m.symbol_count() == values[0].size() + values[1].size());
  CHECK(m.report().partitions_without_actions.empty());

  // Every recorded transition is an action of its option that starts in the symbols of its start
  // state and surely ends in the symbols of its end state.
  for (Index r = 0; r < td.size(); ++r) {
    INFO("row " << r << ": option " << td.option(r) << " from " << td.state(r).transpose() << " to "
                << td.next_state(r).transpose());
    const auto start = m.symbols_of(td.state(r)), end = m.symbols_of(td.next_state(r));
    REQUIRE(start.size() == 2);  // one symbol per factor describes each visited state
    REQUIRE(end.size() == 2);
    bool predicted = false;
    for (const auto& a : m.actions()) {
      if (a.option != td.option(r)) continue;
      const bool applicable = std::all_of(a.precondition.begin(), a.precondition.end(),
                                          [&](int s) { return std::find(start.begin(), start.end(), s) != start.end(); });
      for (const auto& o : a.outcomes)
        if (applicable && !o.failure() && o.probability == 1.0)
          predicted = predicted || std::all_of(o.add.begin(), o.add.end(), [&](int s) {
                        return std::find(end.begin(), end.end(), s) != end.end();
                      });
    }
    CHECK(predicted);
  }

  // The goal: cell 4 (x = 1), whatever the switch; it holds in goal states only.
  REQUIRE(m.goal_symbols());
  const std::vector<int> goal = *m.goal_symbols();
  for (Index r = 0; r < td.size(); ++r) {
    const bool holds = std::all_of(goal.begin(), goal.end(), [&](int s) { return m.holds(s, td.next_state(r)); });
    CHECK(holds == td.goal(r));
  }
}

TEST_CASE("The abstraction with user-written policies keeps a slip of the corridor as one partition with two "
          "outcomes", "[agent][policies]") {
  SwitchCorridor slippery;
  slippery.slippery = true;  // a step right goes two cells half the time
  const Collected c = collect(slippery, 3);
  dpa::Rng rng(5);
  const auto m = UserAbstraction(dpa::AbstractionConfig::recommended()).build(c.data.initiation, c.data.transitions, rng);
  INFO(dpa::abstraction::describe_model(m));
  int split = 0;
  for (const auto& p : m.partitions()) {
    if (p.outcomes.size() < 2) continue;
    ++split;
    CHECK(p.outcomes.size() == 2);  // one cell or two
    for (std::size_t j = 0; j < p.outcomes.size(); ++j) {
      CHECK(p.probability(j) > 0.2);
      CHECK(p.probability(j) < 0.8);
    }
  }
  CHECK(split > 0);
}

TEST_CASE("The loop with user-written policies finds a task plan through the switch whose check runs all reach the "
          "goal", "[agent][policies]") {
  UserLoop loop(SwitchCorridor{}, UserAbstraction(dpa::AbstractionConfig::recommended()), dpa::planning::DeterminizedAStar{},
                dpa::agent::DistanceGoalBabbling{}, small_config(), nearest_one());
  dpa::Rng rng(17);
  const auto reports = loop.run(6, rng);
  REQUIRE(reports.size() == 6);
  int first_success = -1;
  for (const auto& r : reports) {
    INFO("cycle " << r.cycle + 1 << ": " << r.model_error);
    if (r.cycle > 0) CHECK(r.model_built);
    if (first_success < 0 && r.task_plan_found && r.check_successes == r.check_runs) first_success = r.cycle;
  }
  REQUIRE(first_success >= 0);
  const auto& last = reports.back();
  REQUIRE(last.task_plan_found);
  CHECK(last.success_rate() == 1.0);  // the world is deterministic
  CHECK(last.replan_success_rate() == 1.0);
  for (const auto& t : last.check_traces) CHECK(t.failure() == dpa::agent::PlanFailure::none);
  const auto plan = dpa::agent::format_plan(last.task_plan_names);
  CHECK_THAT(plan, Catch::Contains("(press,{})"));  // the door opens only with the switch
}

TEST_CASE("The loop with user-written policies gives the same reports for the same seed", "[agent][policies]") {
  auto run = [] {
    UserLoop loop(SwitchCorridor{}, UserAbstraction(dpa::AbstractionConfig::recommended()),
                  dpa::planning::DeterminizedAStar{}, dpa::agent::DistanceGoalBabbling{}, small_config(), nearest_one());
    dpa::Rng rng(23);
    auto reports = loop.run(4, rng);
    REQUIRE(loop.domain());
    return std::make_pair(std::move(reports), dpa::ppddl::to_text(*loop.domain()));
  };
  const auto [a, domain_a] = run();
  const auto [b, domain_b] = run();
  REQUIRE(a.size() == b.size());
  for (std::size_t c = 0; c < a.size(); ++c) {
    INFO("cycle " << c + 1);
    CHECK(a[c].options == b[c].options);
    CHECK(a[c].transitions == b[c].transitions);
    CHECK(a[c].partitions == b[c].partitions);
    CHECK(a[c].symbols == b[c].symbols);
    CHECK(a[c].actions == b[c].actions);
    CHECK(a[c].target == b[c].target);
    CHECK(a[c].exploration_plan == b[c].exploration_plan);
    CHECK(a[c].task_plan == b[c].task_plan);
    CHECK(a[c].task_plan_probability == b[c].task_plan_probability);
    CHECK(a[c].check_successes == b[c].check_successes);
  }
  CHECK(domain_a == domain_b);
}

}  // namespace test_custom_policies
