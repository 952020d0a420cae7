// The product path of grounding (product_scoring.hpp): combinations of symbol samples scored from
// per-factor kernel terms give the probabilities of the assembled points, and the conjunction
// search finds the same conjunctions with it as without.
#include <dpa/abstraction/grounding.hpp>
#include <dpa/abstraction/product_scoring.hpp>
#include <dpa/abstraction/symbols.hpp>

#include <catch2/catch.hpp>

#include <dpa/learn/kde.hpp>
#include <dpa/learn/precondition_svm.hpp>
#include <dpa/learn/svm.hpp>

// The file's own namespace: the layer's test files compile as one translation unit.
namespace test_product_scoring {

using dpa::Index;
using dpa::Mask;
using dpa::Points;
using dpa::abstraction::FactorSet;
using dpa::abstraction::Symbol;
using dpa::abstraction::Vocabulary;
using dpa::learn::RbfSvm;
using Kde = dpa::learn::GaussianKde;

namespace {

// Five variables: factors {0}, {1, 2}, {3}, {4}; the label depends on variables 0, 1 and 3.
struct World {
  FactorSet factors{5, std::vector<Mask>{{0}, {1, 2}, {3}, {4}}};
  Vocabulary<Kde> vocabulary;
  Points context;
  RbfSvm svm;
};

World make_world(std::uint64_t seed) {
  World w;
  dpa::Rng rng(seed);
  std::uniform_real_distribution<double> u(0, 1);
  Points X(5, 300);
  dpa::Labels y(300);
  for (Index i = 0; i < X.cols(); ++i) {
    for (Index v = 0; v < 5; ++v) X(v, i) = u(rng);
    y(i) = (X(0, i) < 0.5 && X(1, i) > 0.3) || X(3, i) > 0.8 ? 1 : 0;
  }
  w.svm = RbfSvm({.c = 4, .gamma = 6});
  w.svm.fit(X, y, rng);
  // Symbols on factors 0 to 2, three or four each, around points of both classes.
  const dpa::abstraction::SymbolConfig config;
  const std::vector<std::pair<int, std::vector<double>>> centres{
      {0, {0.2}}, {0, {0.7}}, {0, {0.45}}, {1, {0.6, 0.5}}, {1, {0.1, 0.2}}, {1, {0.9, 0.9}}, {1, {0.35, 0.4}},
      {2, {0.9}}, {2, {0.3}}, {2, {0.75}}};
  for (const auto& [f, c] : centres) {
    Points at(static_cast<Index>(c.size()), 1);
    for (std::size_t k = 0; k < c.size(); ++k) at(static_cast<Index>(k), 0) = c[k];
    w.vocabulary.add(Symbol<Kde>(f, w.factors[static_cast<std::size_t>(f)], Kde::from_points(at, 0.05), rng, 100),
                     config);
  }
  w.context.resize(5, 40);
  for (Index i = 0; i < w.context.cols(); ++i)
    for (Index v = 0; v < 5; ++v) w.context(v, i) = u(rng);
  return w;
}

// The points grounding assembles for an assignment: context column i % cols, then each slot's symbol
// sample i % ns on its variables.
Points assemble(const World& w, const std::vector<int>& assignment, Index n) {
  Points X(5, n);
  for (Index i = 0; i < n; ++i) {
    X.col(i) = w.context.col(i % w.context.cols());
    for (int id : assignment) {
      if (id < 0) continue;
      const auto& s = w.vocabulary[static_cast<std::size_t>(id)];
      for (std::size_t r = 0; r < s.variables().size(); ++r)
        X(s.variables()[r], i) = s.samples()(static_cast<Index>(r), i % s.samples().cols());
    }
  }
  return X;
}

std::vector<Mask> slots(const World& w, std::vector<int> factor_ids) {
  std::vector<Mask> out;
  for (int f : factor_ids) out.push_back(w.factors[static_cast<std::size_t>(f)]);
  return out;
}

}  // namespace

TEST_CASE("product scoring: combinations score as their assembled points", "[abstraction][grounding]") {
  const World w = make_world(7);
  REQUIRE(w.svm.term_count() > 0);
  std::vector<std::vector<int>> assignments;
  const auto on = [&](int f) { return w.vocabulary.on_factor(f); };
  for (int a : on(0))
    for (int b : on(1))
      for (int c : on(2)) assignments.push_back({a, b, c});
  // Partial assignments (a beam round): the context on the open slots.
  for (int a : on(0))
    for (int b : on(1)) assignments.push_back({a, b, -1});
  const Index n = 100;
  const auto p = dpa::abstraction::product_probabilities(w.svm, assignments, slots(w, {0, 1, 2}), w.vocabulary, w.context, n);
  REQUIRE(p.has_value());
  REQUIRE(p->rows() == static_cast<Index>(assignments.size()));
  REQUIRE(p->cols() == n);
  double worst = 0, spread = 0;
  for (std::size_t a = 0; a < assignments.size(); ++a) {
    const Eigen::VectorXd direct = w.svm.probabilities(assemble(w, assignments[a], n));
    worst = std::max(worst, (p->row(static_cast<Index>(a)).transpose() - direct).cwiseAbs().maxCoeff());
    spread = std::max(spread, direct.maxCoeff() - direct.minCoeff());
  }
  CHECK(worst < 1e-9);
  CHECK(spread > 0.3);  // the points do differ, so agreement is not a constant's

  // A single slot with every other variable from the context (the pruning pass).
  std::vector<std::vector<int>> alone;
  for (int b : on(1)) alone.push_back({-1, b});
  const auto q = dpa::abstraction::product_probabilities(w.svm, alone, slots(w, {2, 1}), w.vocabulary, w.context, 40);
  REQUIRE(q.has_value());
  for (std::size_t a = 0; a < alone.size(); ++a)
    CHECK((q->row(static_cast<Index>(a)).transpose() - w.svm.probabilities(assemble(w, alone[a], 40))).cwiseAbs().maxCoeff() <
          1e-9);
}

TEST_CASE("product scoring: more groups than one matrix product takes", "[abstraction][grounding]") {
  // 17 symbols on each of three factors: 289 groups of the other two slots per pivot value.
  World w = make_world(13);
  w.vocabulary = Vocabulary<Kde>();
  dpa::Rng rng(17);
  std::uniform_real_distribution<double> u(0, 1);
  const dpa::abstraction::SymbolConfig config;
  for (int f = 0; f < 3; ++f)
    for (int k = 0; k < 17; ++k) {
      const auto& vars = w.factors[static_cast<std::size_t>(f)];
      Points at(static_cast<Index>(vars.size()), 1);
      for (Index r = 0; r < at.rows(); ++r) at(r, 0) = (k + u(rng)) / 17.0;
      w.vocabulary.add(Symbol<Kde>(f, vars, Kde::from_points(at, 0.002), rng, 20), config);
    }
  std::vector<std::vector<int>> assignments;
  for (int a : w.vocabulary.on_factor(0))
    for (int b : w.vocabulary.on_factor(1))
      for (int c : w.vocabulary.on_factor(2)) assignments.push_back({a, b, c});
  REQUIRE(assignments.size() == 17u * 17u * 17u);
  const Index n = 20;
  const auto p = dpa::abstraction::product_probabilities(w.svm, assignments, slots(w, {0, 1, 2}), w.vocabulary, w.context, n);
  REQUIRE(p.has_value());
  double worst = 0;
  for (std::size_t a = 0; a < assignments.size(); a += 7)
    worst = std::max(worst, (p->row(static_cast<Index>(a)).transpose() - w.svm.probabilities(assemble(w, assignments[a], n)))
                                .cwiseAbs()
                                .maxCoeff());
  CHECK(worst < 1e-9);
}

TEST_CASE("product scoring: the built-in classifiers are separable", "[abstraction][grounding]") {
  STATIC_REQUIRE(dpa::ClassifierSeparable<RbfSvm>);
  STATIC_REQUIRE(dpa::ClassifierSeparable<dpa::learn::PreconditionSvm>);
  // A classifier with only the required queries is scored on assembled points.
  struct Plain {
    void fit(const Points&, const dpa::Labels&, dpa::Rng&) {}
    double probability(const dpa::State&) const { return 0.5; }
    Eigen::VectorXd probabilities(const Points& X) const { return Eigen::VectorXd::Constant(X.cols(), 0.5); }
  };
  STATIC_REQUIRE_FALSE(dpa::ClassifierSeparable<Plain>);
  const World w = make_world(3);
  const Plain plain;
  const dpa::abstraction::ClassifierScorer<Plain> scorer{plain};
  const std::vector<std::vector<int>> one{{w.vocabulary.on_factor(0)[0]}};
  CHECK_FALSE(scorer.combinations(one, slots(w, {0}), w.vocabulary, w.context, 10));
}

TEST_CASE("product scoring: declines where it does not apply", "[abstraction][grounding]") {
  const World w = make_world(11);
  const auto on = [&](int f) { return w.vocabulary.on_factor(f); };
  // A linear kernel does not factor into a product.
  RbfSvm linear({.c = 1, .kernel = dpa::learn::RbfSvmConfig::Kernel::linear});
  dpa::Rng rng(3);
  linear.fit(w.context, (w.context.row(0).array() > 0.5).cast<int>().transpose(), rng);
  CHECK(linear.term_count() == 0);
  const std::vector<std::vector<int>> one{{on(0)[0]}};
  CHECK_FALSE(dpa::abstraction::product_probabilities(linear, one, slots(w, {0}), w.vocabulary, w.context, 10));
  // A symbol that is not on its slot's factor.
  CHECK_FALSE(dpa::abstraction::product_probabilities(w.svm, one, slots(w, {1}), w.vocabulary, w.context, 10));
  // Bad input is refused with the input named.
  CHECK_THROWS_WITH(dpa::abstraction::product_probabilities(w.svm, std::vector<std::vector<int>>{{99}}, slots(w, {0}),
                                                            w.vocabulary, w.context, 10),
                    Catch::Contains("symbol id 99"));
  CHECK_THROWS_WITH(dpa::abstraction::product_probabilities(w.svm, one, std::vector<Mask>{{9}}, w.vocabulary, w.context, 10),
                    Catch::Contains("slot variable 9"));
  // Variables the model does not have give no terms (every factor 1).
  const std::vector<int> outside{7};
  CHECK(w.svm.group_terms(outside, Points::Zero(1, 3)).rows() == 0);
  CHECK_THROWS_WITH(w.svm.group_terms(std::vector<int>{0}, Points::Constant(1, 2, std::nan(""))),
                    Catch::Contains("NaN"));
}

TEST_CASE("product scoring: the conjunction search finds the same conjunctions", "[abstraction][grounding]") {
  const World w = make_world(5);
  const std::vector<int> factor_ids{0, 1, 2};
  auto plain = [&](const Points& X) { return w.svm.probabilities(X); };
  const dpa::abstraction::ClassifierScorer<RbfSvm> product{w.svm};
  for (const Index cap : {Index{4096}, Index{6}}) {  // the full product, then a beam over factors
    dpa::abstraction::GroundingConfig config;
    config.max_combinations = cap;
    config.beam_width = 4;
    dpa::abstraction::GroundingStats s1, s2;
    const auto a = dpa::abstraction::find_conjunctions(plain, factor_ids, w.factors, w.vocabulary, w.context, 0.1, config, &s1);
    const auto b = dpa::abstraction::find_conjunctions(product, factor_ids, w.factors, w.vocabulary, w.context, 0.1, config, &s2);
    CHECK(s1.beam == (cap == 6));
    CHECK(s2.beam == s1.beam);
    CHECK(s1.pruned == s2.pruned);
    CHECK(s1.scored == s2.scored);
    REQUIRE(a.size() == b.size());
    CHECK_FALSE(a.empty());
    for (std::size_t k = 0; k < a.size(); ++k) {
      CHECK(a[k].symbols == b[k].symbols);
      CHECK(a[k].score == Approx(b[k].score).margin(1e-9));
    }
  }
}

}  // namespace test_product_scoring
