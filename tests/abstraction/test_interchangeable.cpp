// Interchangeable symbols (abstraction/interchangeable.hpp): near-copies of one place that neither
// the data nor a classifier tells apart become one symbol; a precondition boundary between them, an
// option the data saw start from one and not the other, or ranges that do not meet keep them apart.
#include <dpa/abstraction/interchangeable.hpp>

#include <catch2/catch.hpp>

#include <dpa/learn/kde.hpp>

// The file's own namespace: the layer's test files compile as one translation unit.
namespace test_interchangeable {

using dpa::Index;
using dpa::Points;
using dpa::abstraction::FactorSet;
using dpa::abstraction::Precondition;
using dpa::abstraction::Symbol;
using dpa::abstraction::SymbolConfig;
using dpa::abstraction::SymbolJudge;
using dpa::abstraction::Vocabulary;
using Kde = dpa::learn::GaussianKde;

namespace {

// P(can start) = 1 where x (variable 0) lies in [lo, hi), else 0: a ladder the option needs.
struct Window {
  double lo = 0, hi = 1;
  void fit(const Points&, const dpa::Labels&, dpa::Rng&) {}
  double probability(const dpa::State& x) const { return x(0) >= lo && x(0) < hi ? 1.0 : 0.0; }
  Eigen::VectorXd probabilities(const Points& X) const {
    Eigen::VectorXd p(X.cols());
    for (Index c = 0; c < X.cols(); ++c) p(c) = probability(X.col(c));
    return p;
  }
};

Points row(std::vector<double> values) {
  Points p(1, static_cast<Index>(values.size()));
  for (std::size_t i = 0; i < values.size(); ++i) p(0, static_cast<Index>(i)) = values[i];
  return p;
}

// A symbol on factor 0 (x) from stops at the given positions, kernel width 0.001.
Symbol<Kde> stops(std::vector<double> at, std::uint64_t seed) {
  dpa::Rng rng(seed);
  return Symbol<Kde>(0, {0}, Kde::from_points(row(std::move(at)), 0.001), rng, 100).with_support(10);
}

// States (x, y) on the floor (y = 0.3) at the given x: a judge's context, the starts it was learned from.
Points floor_states(std::vector<double> xs = {0.500, 0.504}) {
  Points s(2, 8);
  for (Index c = 0; c < s.cols(); ++c) s(0, c) = xs[static_cast<std::size_t>(c) % xs.size()], s(1, c) = 0.3;
  return s;
}

// x at a ladder reached from the left (0.500) and from the right (0.504, a few pixels on), a far wall at 0.700,
// and one y symbol.
Vocabulary<Kde> ladder_vocabulary() {
  Vocabulary<Kde> v;
  SymbolConfig c;
  c.identity = dpa::abstraction::SymbolIdentity::mutual_coverage;
  CHECK(v.add(stops({0.500, 0.500, 0.500}, 1), c) == 0);
  CHECK(v.add(stops({0.504, 0.504, 0.504}, 2), c) == 1);
  CHECK(v.add(stops({0.700}, 3), c) == 2);
  dpa::Rng rng(4);
  CHECK(v.add(Symbol<Kde>(1, {1}, Kde::from_points(row({0.3}), 0.001), rng, 100), c, true) == 3);
  return v;
}

}  // namespace

TEST_CASE("interchangeable symbols: a ladder reached from either side is one place", "[abstraction][symbols]") {
  const auto v = ladder_vocabulary();
  const FactorSet factors(2, std::vector<dpa::Mask>{{0}, {1}});
  // The two ladder symbols are near-copies the vocabulary kept apart: each holds on under half the other's samples.
  REQUIRE(v[0].coverage_of(v[1].samples()) < 0.5);
  const Precondition<Window> climb(Window{0.45, 0.55}, {0, 1}, 10, 10);
  std::vector<SymbolJudge<Window>> judges{{&climb, floor_states(), {0, 1}}};
  const auto groups = dpa::abstraction::interchangeable_groups(v, factors, std::span<const SymbolJudge<Window>>(judges), 0.1);
  // The climb starts from both ladder symbols and not from the wall: {0, 1}, {2}, {3}.
  CHECK(groups == std::vector<std::vector<int>>{{0, 1}, {2}, {3}});

  // A precondition whose boundary lies between them (a step past the ladder's top) tells them apart.
  const Precondition<Window> edge(Window{0.45, 0.502}, {0}, 10, 10);
  std::vector<SymbolJudge<Window>> strict{{&climb, floor_states(), {0, 1}}, {&edge, floor_states(), {0}}};
  CHECK(dpa::abstraction::interchangeable_groups(v, factors, std::span<const SymbolJudge<Window>>(strict), 0.1) ==
        std::vector<std::vector<int>>{{0}, {1}, {2}, {3}});
  // A climb that was only ever started from the left: the symbol of the right-hand stops holds in none of
  // its starts, so a grounding that requires support treats the two differently.
  std::vector<SymbolJudge<Window>> from_left{{&climb, floor_states({0.500}), {0, 1}}};
  CHECK(dpa::abstraction::interchangeable_groups(v, factors, std::span<const SymbolJudge<Window>>(from_left), 0.1).front() ==
        std::vector<int>{0});
  // A judge that does not read the factor has no say: the ladder symbols are one again.
  std::vector<SymbolJudge<Window>> other{{&edge, floor_states(), {1}}};
  CHECK(dpa::abstraction::interchangeable_groups(v, factors, std::span<const SymbolJudge<Window>>(other), 0.1).front() ==
        std::vector<int>{0, 1});

  // Places whose ranges do not meet stay apart even when no classifier distinguishes them.
  const Precondition<Window> anywhere(Window{0.0, 1.0}, {0}, 10, 10);
  std::vector<SymbolJudge<Window>> blind{{&anywhere, floor_states(), {0}}};
  const auto apart = dpa::abstraction::interchangeable_groups(v, factors, std::span<const SymbolJudge<Window>>(blind), 0.1);
  CHECK(apart == std::vector<std::vector<int>>{{0, 1}, {2}, {3}});
  CHECK_THROWS_AS(dpa::abstraction::interchangeable_groups(v, factors, std::span<const SymbolJudge<Window>>(blind), -0.1),
                  dpa::Error);
}

TEST_CASE("interchangeable symbols: the data tell apart what a smooth classifier does not", "[abstraction][symbols]") {
  const auto v = ladder_vocabulary();
  const FactorSet factors(2, std::vector<dpa::Mask>{{0}, {1}});
  const Precondition<Window> climb(Window{0.45, 0.55}, {0, 1}, 10, 10);
  std::vector<SymbolJudge<Window>> judges{{&climb, floor_states(), {0, 1}}};
  // Steps on the floor at x = 0.500 and 0.504; option 0 (walk off) starts from the first only, option 1 from both.
  auto steps = [](bool walks_from_right) {
    dpa::InitiationData d(2);
    for (int k = 0; k < 10; ++k)
      for (double x : {0.500, 0.504}) {
        d.append(dpa::State{{x, 0.3}}, 0, x < 0.502 || walks_from_right);
        d.append(dpa::State{{x, 0.3}}, 1, true);
      }
    return d;
  };
  const auto told = steps(false), alike = steps(true);
  const dpa::abstraction::FeasibilityWitness differs(v, 2, told), agrees(v, 2, alike);
  CHECK(differs.tells_apart(0, 1, 0, 0.1));
  CHECK_FALSE(agrees.tells_apart(0, 1, 0, 0.1));
  CHECK_FALSE(differs.tells_apart(0, 2, 0, 0.1));  // the wall was never observed: no evidence either way
  const std::span<const SymbolJudge<Window>> by(judges);
  CHECK(dpa::abstraction::interchangeable_groups(v, factors, by, 0.1, &differs).front() == std::vector<int>{0});
  CHECK(dpa::abstraction::interchangeable_groups(v, factors, by, 0.1, &agrees).front() == std::vector<int>{0, 1});
  // Two steps of each are too few to tell 1 of 1 from 0 of 1 (twice the standard error exceeds it).
  dpa::InitiationData few(2);
  few.append(dpa::State{{0.500, 0.3}}, 0, true);
  few.append(dpa::State{{0.504, 0.3}}, 0, false);
  CHECK_FALSE(dpa::abstraction::FeasibilityWitness(v, 2, few).tells_apart(0, 1, 0, 0.1));
}

TEST_CASE("interchangeable symbols: a merged symbol holds wherever either did, and ids follow", "[abstraction][symbols]") {
  const auto v = ladder_vocabulary();
  const std::vector<std::vector<int>> groups{{0, 1}, {2}, {3}};
  // Symbol 0's rows stop at 0.500, symbol 1's at 0.504.
  auto data_of = [](int s) { return s == 0 ? row({0.500, 0.500, 0.500}) : row({0.504, 0.504, 0.504}); };
  auto [merged, new_id] = dpa::abstraction::merge_symbol_groups(v, groups, std::function<Points(int)>(data_of),
                                                                 Kde(dpa::learn::GaussianKdeConfig{}), SymbolConfig{}, 7);
  CHECK(new_id == std::vector<int>{0, 0, 1, 2});
  REQUIRE(merged.size() == 3);
  CHECK(merged[0].support() == 6);
  CHECK(merged[0].holds(dpa::State{{0.500, 0.3}}));
  CHECK(merged[0].holds(dpa::State{{0.504, 0.3}}));
  CHECK_FALSE(merged[0].holds(dpa::State{{0.700, 0.3}}));
  CHECK(merged[1].holds(dpa::State{{0.700, 0.3}}));  // the wall's symbol, unchanged
  CHECK(merged[2].is_start());  // the y symbol, alone in its group, is still the start symbol
  CHECK_FALSE(merged[0].is_start());
  for (std::size_t k = 0; k < merged.size(); ++k) CHECK(merged[k].id() == static_cast<int>(k));
  // The same seed gives the same merged symbol.
  auto again = dpa::abstraction::merge_symbol_groups(v, groups, std::function<Points(int)>(data_of),
                                                     Kde(dpa::learn::GaussianKdeConfig{}), SymbolConfig{}, 7);
  CHECK(again.first[0].samples() == merged[0].samples());
  // Bad groups are errors naming the symbol.
  CHECK_THROWS_WITH(dpa::abstraction::merge_symbol_groups(v, {{0, 1}, {1}, {2}, {3}}, std::function<Points(int)>(data_of),
                                                          Kde(dpa::learn::GaussianKdeConfig{}), SymbolConfig{}, 7),
                    Catch::Contains("symbol 1 of group 1"));
  CHECK_THROWS_WITH(dpa::abstraction::merge_symbol_groups(v, {{0, 1}, {2}}, std::function<Points(int)>(data_of),
                                                          Kde(dpa::learn::GaussianKdeConfig{}), SymbolConfig{}, 7),
                    Catch::Contains("symbol 3 is in no group"));
}

}  // namespace test_interchangeable
