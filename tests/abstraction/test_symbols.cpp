// Factors, symbols (de-duplication), the bounded conjunction search and the delete rule, each on
// small hand-made inputs.
#include <dpa/abstraction/factors.hpp>
#include <dpa/abstraction/goal.hpp>
#include <dpa/abstraction/grounding.hpp>
#include <dpa/abstraction/operators.hpp>
#include <dpa/abstraction/symbols.hpp>

#include <algorithm>

#include <catch2/catch.hpp>

#include <dpa/learn/kde.hpp>

// The file's own namespace: the layer's test files compile as one translation unit.
namespace test_symbols {

using dpa::Mask;
using dpa::Points;
using dpa::abstraction::FactorSet;
using dpa::abstraction::Symbol;
using dpa::abstraction::SymbolConfig;
using dpa::abstraction::Vocabulary;
using Kde = dpa::learn::GaussianKde;

namespace {

Kde kde_at(std::vector<double> centre, double h = 0.01) {
  Points X(static_cast<dpa::Index>(centre.size()), 1);
  for (std::size_t i = 0; i < centre.size(); ++i) X(static_cast<dpa::Index>(i), 0) = centre[i];
  return Kde::from_points(X, h);
}

Symbol<Kde> symbol(int factor, Mask vars, std::vector<double> centre, std::uint64_t seed, double h = 0.01) {
  dpa::Rng rng(seed);
  return Symbol<Kde>(factor, std::move(vars), kde_at(std::move(centre), h), rng, 100);
}

}  // namespace

TEST_CASE("factors: variables that always change together form one factor", "[abstraction][factors]") {
  const std::vector<Mask> masks{{0}, {0, 2, 3}, {1}, {2, 3}, {0}};
  FactorSet f(5, masks);
  REQUIRE(f.size() == 4);
  CHECK(f[0] == Mask{0});
  CHECK(f[1] == Mask{1});
  CHECK(f[2] == Mask{2, 3});
  CHECK(f[3] == Mask{4});  // never changed: the factor of unchanged variables
  CHECK(f.cover(Mask{0, 2, 3}) == std::vector<int>{0, 2});
  CHECK(f.touching(Mask{2}) == std::vector<int>{2});
  CHECK_THROWS_WITH(f.cover(Mask{2}), Catch::Contains("not a union of whole factors"));
  CHECK_THROWS_AS(FactorSet(2, std::vector<Mask>{{3}}), dpa::Error);
}

TEST_CASE("symbols: de-duplication compares mean vectors and ranges", "[abstraction][symbols]") {
  const SymbolConfig config;
  Vocabulary<Kde> v;
  const int a = v.add(symbol(0, {0, 1}, {0.1, 0.9}, 1), config);
  // Same scalar mean over all dimensions, different centres: the reference would merge these.
  const int b = v.add(symbol(0, {0, 1}, {0.9, 0.1}, 2), config);
  // The same distribution drawn with another stream: merged into a.
  const int c = v.add(symbol(0, {0, 1}, {0.1, 0.9}, 3), config, true);
  // Close means but disjoint ranges (narrow kernels 0.06 apart): kept apart by the range test.
  const int d = v.add(symbol(0, {0, 1}, {0.16, 0.9}, 4, 0.001), config);
  CHECK(a == 0);
  CHECK(b == 1);
  CHECK(c == a);
  CHECK(d == 2);
  CHECK(v[0].is_start());  // the start flag moved to the symbol the candidate matched
  CHECK(v.size() == 3);
  CHECK(v.on_factor(0) == std::vector<int>{0, 1, 2});
  // Another factor never matches.
  CHECK(v.add(symbol(1, {2}, {0.1}, 5), config) == 3);
  // Groundings: a state holds the symbol whose mass it lies in.
  CHECK(v[0].holds(dpa::State{{0.1, 0.9, 0.0}}));
  CHECK_FALSE(v[0].holds(dpa::State{{0.9, 0.1, 0.0}}));
}

TEST_CASE("symbols: under mutual coverage a narrow symbol does not swallow a wider candidate", "[abstraction][symbols]") {
  // Stops at x = 0.62 on three floors and at 0.645 on a fourth, one outcome (a fifth of its rows at
  // 0.645), after a symbol of the 0.62 stops alone: the means are 0.005 apart and the ranges meet.
  Points wide_points(1, 10);
  wide_points << 0.620, 0.620, 0.621, 0.619, 0.620, 0.621, 0.619, 0.620, 0.645, 0.646;
  auto narrow = [] { return symbol(0, {0}, {0.620}, 1, 0.002); };
  auto wide = [&] {
    dpa::Rng rng(2);
    return Symbol<Kde>(0, {0}, Kde::from_points(wide_points, 0.002), rng, 100);
  };
  const dpa::State at_gold{{0.645}};
  REQUIRE_FALSE(narrow().holds(at_gold));
  REQUIRE(wide().holds(at_gold));

  SymbolConfig reference;
  Vocabulary<Kde> merged;
  merged.add(narrow(), reference);
  CHECK(merged.add(wide(), reference) == 0);  // the reference's test: taken for the narrow one
  CHECK(merged.size() == 1);
  CHECK_FALSE(merged[0].holds(at_gold));  // and the gold's position has no symbol

  SymbolConfig mutual;
  mutual.identity = dpa::abstraction::SymbolIdentity::mutual_coverage;
  CHECK(narrow().coverage_of(wide().samples()) > 0.5);  // most wide samples lie at 0.62 ...
  CHECK(wide().coverage_of(narrow().samples()) == 1.0);
  // ... so the two are one symbol, and the wider one, fitted from more rows, stands for both.
  Vocabulary<Kde> kept;
  kept.add(narrow().with_support(1), mutual);
  CHECK(kept.add(wide().with_support(10), mutual) == 0);
  CHECK(kept.size() == 1);
  CHECK(kept[0].holds(at_gold));
  CHECK(kept[0].support() == 10);
  // In the other order the first already is the better supported one and stays.
  Vocabulary<Kde> other;
  other.add(wide().with_support(10), mutual);
  CHECK(other.add(narrow().with_support(1), mutual) == 0);
  CHECK(other[0].holds(at_gold));
  // Two places side by side (each holds on none of the other's samples) stay two symbols.
  CHECK(kept.add(symbol(0, {0}, {0.645}, 3, 0.002).with_support(5), mutual) == 1);
  CHECK(kept.size() == 2);
}

TEST_CASE("symbols: a symbol several candidates were found to be holds on the rows of all of them once refitted on their union",
          "[abstraction][symbols]") {
  // One ladder's landings (300 rows at 0.3095-0.3125) and another's (40 rows, 15 of them lower, at
  // 0.301-0.305, the rest among the first's): each fit holds on at least half of the other's
  // samples, so they are one symbol, and the better-supported fit stands for both.
  Points many(1, 300), few(1, 40), low(1, 15);
  for (dpa::Index c = 0; c < many.cols(); ++c) many(0, c) = 0.3095 + 0.003 * static_cast<double>(c) / 299.0;
  for (dpa::Index c = 0; c < low.cols(); ++c) low(0, c) = 0.301 + 0.004 * static_cast<double>(c) / 14.0;
  for (dpa::Index c = 0, l = 0, h = 0; c < few.cols(); ++c)  // in time order: three low landings in every eight
    few(0, c) = c % 8 < 3 ? low(0, l++) : 0.3095 + 0.003 * static_cast<double>(h++) / 24.0;
  const dpa::learn::GaussianKdeConfig cv{};  // cross-validated bandwidth, the library's default
  auto fitted = [&](const Points& X, std::uint64_t seed, dpa::Index support) {
    dpa::Rng rng(seed);
    Kde d(cv);
    d.fit(X, rng);
    return Symbol<Kde>(0, {0}, std::move(d), rng, 100).with_support(support);
  };
  SymbolConfig mutual;
  mutual.identity = dpa::abstraction::SymbolIdentity::mutual_coverage;
  Vocabulary<Kde> v;
  REQUIRE(v.add(fitted(many, 1, 300), mutual) == 0);
  REQUIRE(v.add(fitted(few, 2, 40), mutual) == 0);
  REQUIRE(v.size() == 1);
  auto held = [&](const Points& X) {
    const auto in = v[0].holds_in(X);
    return static_cast<dpa::Index>(std::count(in.begin(), in.end(), char{1}));
  };
  CHECK(held(low) == 0);  // the lower landings lie outside the symbol that stands for them
  CHECK(held(many) == 300);

  dpa::abstraction::refit_on_union(v, 0, {many, few}, Kde(cv), mutual, 7);
  CHECK(held(low) == 15);
  CHECK(held(many) == 300);
  CHECK(v[0].support() == 340);
  CHECK(v[0].id() == 0);
  CHECK(v.size() == 1);
  // The same seed gives the same symbol; a part over the wrong variables is an error that says so.
  Vocabulary<Kde> again;
  again.add(fitted(many, 1, 300), mutual);
  dpa::abstraction::refit_on_union(again, 0, {many, few}, Kde(cv), mutual, 7);
  CHECK(again[0].samples() == v[0].samples());
  CHECK_THROWS_WITH(dpa::abstraction::refit_on_union(v, 0, {Points(2, 3)}, Kde(cv), mutual, 7),
                    Catch::Contains("part 0 of symbol 0 has 2 variables, its factor 1"));
  CHECK_THROWS_WITH(dpa::abstraction::refit_on_union(v, 3, {many}, Kde(cv), mutual, 7), Catch::Contains("no symbol 3"));
}

TEST_CASE("grounding: pruning, full product and beam find the same accepted conjunction", "[abstraction][grounding]") {
  const SymbolConfig config;
  Vocabulary<Kde> v;
  FactorSet f(3, std::vector<Mask>{{0}, {1}, {2}});
  std::uint64_t seed = 1;
  for (int factor = 0; factor < 3; ++factor)
    for (double centre : {0.1, 0.5, 0.9}) v.add(symbol(factor, {factor}, {centre}, seed++), config);
  // The "classifier": accepts states with every variable near 0.5, and mildly likes x0 near 0.9.
  auto scorer = [](const Points& X) {
    Eigen::VectorXd p(X.cols());
    for (dpa::Index i = 0; i < X.cols(); ++i) {
      const bool mid = ((X.col(i).array() - 0.5).abs() < 0.1).all();
      p(i) = mid ? 0.97 : (std::abs(X(0, i) - 0.9) < 0.1 ? 0.06 : 0.0);
    }
    return p;
  };
  Points context(3, 4);
  context.setConstant(0.5);
  const std::vector<int> factors{0, 1, 2};
  dpa::abstraction::GroundingConfig g;
  dpa::abstraction::GroundingStats full_stats, beam_stats;
  auto full = dpa::abstraction::find_conjunctions(scorer, factors, f, v, context, g.low_threshold, g, &full_stats);
  REQUIRE(full.size() == 1);
  CHECK(full[0].symbols == std::vector<int>{1, 4, 7});
  CHECK(full[0].score == Approx(0.97));
  CHECK(full_stats.candidates == 9);
  CHECK(full_stats.pruned == 5);  // x0 at 0.9 survives pruning (0.06 >= 0.05), the rest off 0.5 do not
  CHECK_FALSE(full_stats.beam);

  g.max_combinations = 1;  // 2 x 1 x 1 remaining > 1: beam
  g.beam_width = 1;
  auto beam = dpa::abstraction::find_conjunctions(scorer, factors, f, v, context, g.low_threshold, g, &beam_stats);
  CHECK(beam_stats.beam);
  REQUIRE(beam.size() == 1);
  CHECK(beam[0].symbols == full[0].symbols);

  // Nothing acceptable: an empty result, not a crash.
  auto none = dpa::abstraction::find_conjunctions([](const Points& X) { return Eigen::VectorXd::Zero(X.cols()).eval(); },
                                                  factors, f, v, context, g.low_threshold, g);
  CHECK(none.empty());
}

TEST_CASE("grounding: a symbol that holds in no context state is not a candidate, unless none of its factor does",
          "[abstraction][grounding]") {
  const SymbolConfig config;
  Vocabulary<Kde> v;
  FactorSet f(2, std::vector<Mask>{{0}, {1}});
  std::uint64_t seed = 1;
  for (double centre : {0.1, 0.3, 0.5}) v.add(symbol(0, {0}, {centre}, seed++), config);
  // A smooth classifier that extrapolates: x0 anywhere below 0.6 looks like a start state.
  auto scorer = [](const Points& X) {
    Eigen::VectorXd p(X.cols());
    for (dpa::Index i = 0; i < X.cols(); ++i) p(i) = X(0, i) < 0.6 ? 0.99 : 0.0;
    return p;
  };
  // The option was only ever executed from x0 = 0.5 (the context: its start states).
  Points context(2, 3);
  context << 0.495, 0.5, 0.505, 0.2, 0.7, 0.4;
  const std::vector<int> factors{0};
  dpa::abstraction::GroundingConfig g;
  g.require_support = true;
  dpa::abstraction::GroundingStats stats;
  auto found = dpa::abstraction::find_conjunctions(scorer, factors, f, v, context, g.low_threshold, g, &stats);
  REQUIRE(found.size() == 1);
  CHECK(found[0].symbols == std::vector<int>{2});
  CHECK(stats.candidates == 3);
  CHECK(stats.unsupported == 2);
  CHECK(stats.pruned == 2);

  // The reference trusts the classifier everywhere: all three are preconditions.
  g.require_support = false;
  dpa::abstraction::GroundingStats ref_stats;
  auto trusted = dpa::abstraction::find_conjunctions(scorer, factors, f, v, context, g.low_threshold, g, &ref_stats);
  REQUIRE(trusted.size() == 3);
  CHECK(ref_stats.unsupported == 0);

  // No symbol holds anywhere the option ran (x0 = 0.2, between the learned stops): the classifier is
  // all there is, so every candidate stays.
  Points between(2, 2);
  between << 0.2, 0.2, 0.5, 0.6;
  g.require_support = true;
  dpa::abstraction::GroundingStats between_stats;
  CHECK(dpa::abstraction::find_conjunctions(scorer, factors, f, v, between, g.low_threshold, g, &between_stats).size() == 3);
  CHECK(between_stats.unsupported == 0);
}

TEST_CASE("grounding: with support by observation, a symbol must be the one observed in a context state",
          "[abstraction][grounding]") {
  SymbolConfig config;
  config.mean_gap = 0.001;  // two symbols 0.004 apart stay two
  Vocabulary<Kde> v;
  FactorSet f(2, std::vector<Mask>{{0}, {1}});
  v.add(symbol(0, {0}, {0.300}, 1, 0.002), config);  // 0: the floor
  v.add(symbol(0, {0}, {0.304}, 2, 0.002), config);  // 1: a few pixels off it
  REQUIRE(v.size() == 2);
  auto scorer = [](const Points& X) { return Eigen::VectorXd::Constant(X.cols(), 0.99).eval(); };
  // The option ran from x = 0.2995, 0.300 and 0.3015 (on the floor): symbol 1 holds at 0.3015, but
  // symbol 0 is more likely there, so the model observes 0 in every start.
  Points context(2, 3);
  context << 0.2995, 0.300, 0.3015, 0.5, 0.5, 0.5;
  REQUIRE(v[1].holds(context.col(2)));
  REQUIRE(v[0].log_density(context.col(2)) > v[1].log_density(context.col(2)));
  const std::vector<int> factors{0};
  dpa::abstraction::GroundingConfig g;
  g.require_support = true;
  CHECK(dpa::abstraction::find_conjunctions(scorer, factors, f, v, context, g.low_threshold, g).size() == 2);
  g.support_by_observation = true;
  dpa::abstraction::GroundingStats stats;
  const auto found = dpa::abstraction::find_conjunctions(scorer, factors, f, v, context, g.low_threshold, g, &stats);
  REQUIRE(found.size() == 1);
  CHECK(found[0].symbols == std::vector<int>{0});
  CHECK(stats.unsupported == 1);
  // Starts off the floor (x = 0.304) observe symbol 1: then it is the one supported.
  Points off(2, 1);
  off << 0.304, 0.5;
  const auto moved = dpa::abstraction::find_conjunctions(scorer, factors, f, v, off, g.low_threshold, g);
  REQUIRE(moved.size() == 1);
  CHECK(moved[0].symbols == std::vector<int>{1});
  g.require_support = false;
  CHECK_THROWS_WITH(dpa::abstraction::find_conjunctions(scorer, factors, f, v, context, g.low_threshold, g),
                    Catch::Contains("support_by_observation needs require_support"));
}

TEST_CASE("grounding: with support by observation, a start symbol keeps the density-floor test",
          "[abstraction][grounding]") {
  // The reset's noisy positions give a broad start symbol; an option that ends at the reset position
  // gives a narrow one at the same place, which is then what every state there is observed as. The
  // problem's initial state asserts the start symbol, so the actions from it must stay.
  SymbolConfig config;
  config.mean_gap = 0.0005;  // keep the two apart whatever the identity rule
  Vocabulary<Kde> v;
  FactorSet f(2, std::vector<Mask>{{0}, {1}});
  v.add(symbol(0, {0}, {0.300}, 1, 0.01), config, true);  // 0: the start symbol, broad
  v.add(symbol(0, {0}, {0.301}, 2, 0.002), config);       // 1: an option's end at the reset position
  v.add(symbol(0, {0}, {0.330}, 3, 0.002), config);       // 2: a place nearby that the option never ran from
  REQUIRE(v.size() == 3);
  REQUIRE(v[0].is_start());
  auto scorer = [](const Points& X) { return Eigen::VectorXd::Constant(X.cols(), 0.99).eval(); };
  Points context(2, 3);
  context << 0.300, 0.301, 0.302, 0.5, 0.5, 0.5;
  for (dpa::Index c = 0; c < context.cols(); ++c) {
    REQUIRE(v[0].holds(context.col(c)));
    REQUIRE(v[1].log_density(context.col(c)) > v[0].log_density(context.col(c)));
  }
  const std::vector<int> factors{0};
  dpa::abstraction::GroundingConfig g;
  g.require_support = true;
  g.support_by_observation = true;
  dpa::abstraction::GroundingStats stats;
  auto found = dpa::abstraction::find_conjunctions(scorer, factors, f, v, context, g.low_threshold, g, &stats);
  std::vector<std::vector<int>> got;
  for (const auto& c : found) got.push_back(c.symbols);
  std::sort(got.begin(), got.end());
  CHECK(got == std::vector<std::vector<int>>{{0}, {1}});
  CHECK(stats.unsupported == 1);  // symbol 2

  // The same broad symbol as an effect symbol is never observed there, so it loses its support.
  Vocabulary<Kde> plain;
  plain.add(symbol(0, {0}, {0.300}, 1, 0.01), config);
  plain.add(symbol(0, {0}, {0.301}, 2, 0.002), config);
  plain.add(symbol(0, {0}, {0.330}, 3, 0.002), config);
  dpa::abstraction::GroundingStats plain_stats;
  found = dpa::abstraction::find_conjunctions(scorer, factors, f, plain, context, g.low_threshold, g, &plain_stats);
  REQUIRE(found.size() == 1);
  CHECK(found[0].symbols == std::vector<int>{1});
  CHECK(plain_stats.unsupported == 2);
}

TEST_CASE("grounding: with joint support, a conjunction must hold as a whole in one context state",
          "[abstraction][grounding]") {
  const SymbolConfig config;
  Vocabulary<Kde> v;
  FactorSet f(2, std::vector<Mask>{{0}, {1}});
  std::uint64_t seed = 11;
  for (double centre : {0.1, 0.5}) v.add(symbol(0, {0}, {centre}, seed++), config);  // x: 0, 1
  for (double centre : {0.2, 0.8}) v.add(symbol(1, {1}, {centre}, seed++), config);  // y: 2, 3
  // A classifier that accepts everything: only the support tests choose.
  auto scorer = [](const Points& X) { return Eigen::VectorXd::Constant(X.cols(), 0.99).eval(); };
  // The option ran from (0.1, 0.2) and (0.5, 0.8): each symbol holds in some start, two of the four
  // pairs in none.
  Points context(2, 2);
  context << 0.1, 0.5, 0.2, 0.8;
  const std::vector<int> factors{0, 1};
  dpa::abstraction::GroundingConfig g;
  g.require_support = true;
  dpa::abstraction::GroundingStats per_symbol;
  CHECK(dpa::abstraction::find_conjunctions(scorer, factors, f, v, context, g.low_threshold, g, &per_symbol).size() == 4);
  CHECK(per_symbol.jointly_unsupported == 0);

  g.require_joint_support = true;
  dpa::abstraction::GroundingStats joint;
  const auto found = dpa::abstraction::find_conjunctions(scorer, factors, f, v, context, g.low_threshold, g, &joint);
  REQUIRE(found.size() == 2);
  CHECK(found[0].symbols == std::vector<int>{0, 2});
  CHECK(found[1].symbols == std::vector<int>{1, 3});
  CHECK(joint.jointly_unsupported == 2);

  // A factor no symbol describes in any start (y = 0.5, between the learned ones) is left out of the
  // joint test, as it is of the per-symbol one: x = 0.1 pairs with both y symbols.
  Points between(2, 2);
  between << 0.1, 0.1, 0.5, 0.5;
  const auto loose = dpa::abstraction::find_conjunctions(scorer, factors, f, v, between, g.low_threshold, g);
  REQUIRE(loose.size() == 2);
  CHECK(loose[0].symbols == std::vector<int>{0, 2});
  CHECK(loose[1].symbols == std::vector<int>{0, 3});

  g.require_support = false;
  CHECK_THROWS_WITH(dpa::abstraction::find_conjunctions(scorer, factors, f, v, context, g.low_threshold, g),
                    Catch::Contains("require_joint_support needs require_support"));
}

TEST_CASE("operators: an outcome leaves exactly one true symbol per changed factor", "[abstraction][operators]") {
  const SymbolConfig config;
  Vocabulary<Kde> v;
  FactorSet f(2, std::vector<Mask>{{0}, {1}});
  for (double c : {0.1, 0.5, 0.9}) v.add(symbol(0, {0}, {c}, static_cast<std::uint64_t>(c * 10)), config);  // 0, 1, 2
  for (double c : {0.2, 0.8}) v.add(symbol(1, {1}, {c}, static_cast<std::uint64_t>(c * 100)), config);     // 3, 4
  dpa::abstraction::Effect<Kde> effect{{0, 1}, kde_at({0.5, 0.8}), 1.0, -2.0, 10};
  // The precondition names x = symbol 0 only: x deletes just that one, y (not in the precondition)
  // deletes every other y symbol.
  dpa::abstraction::GroundedOutcome o;
  const std::vector<int> pre_factors{0}, pre_symbols{0}, adds{1, 4};
  dpa::abstraction::outcome_literals(f, v, effect, adds, pre_factors, pre_symbols, o);
  CHECK(o.add == std::vector<int>{1, 4});
  CHECK(o.del == std::vector<int>{0, 3});
  // An outcome that changes a factor without asserting a symbol there is a modelling error.
  dpa::abstraction::GroundedOutcome bad;
  const std::vector<int> short_adds{1};
  CHECK_THROWS_WITH(dpa::abstraction::outcome_literals(f, v, effect, short_adds, pre_factors, pre_symbols, bad),
                    Catch::Contains("each changed factor needs one"));
}

TEST_CASE("goal completion: a factor every goal state changed the same way joins the goal", "[abstraction][goal]") {
  // Three one-variable factors: position, key, treasure. The classifier's conjunction names only the
  // key; the treasure is in the bag in every goal state but not at the start; the position varies
  // (two of the four goal states are at the start position).
  const SymbolConfig config;
  FactorSet factors(3, std::vector<Mask>{{0}, {1}, {2}});
  Vocabulary<Kde> v;
  const std::vector<int> start{v.add(symbol(0, {0}, {0.2}, 1), config, true), v.add(symbol(1, {1}, {0.3}, 2), config, true),
                               v.add(symbol(2, {2}, {0.4}, 3), config, true)};
  const int far = v.add(symbol(0, {0}, {0.5}, 4), config);
  const int key_used = v.add(symbol(1, {1}, {0.9}, 5), config);
  const int treasure_away = v.add(symbol(2, {2}, {0.6}, 6), config);
  const int treasure_in_bag = v.add(symbol(2, {2}, {0.9}, 7), config);
  Points goals(3, 4);
  goals << 0.2, 0.5, 0.2, 0.5,  //
      0.9, 0.9, 0.9, 0.9,       //
      0.9, 0.9, 0.9, 0.9;
  dpa::abstraction::GoalConfig goal_config;
  dpa::abstraction::Conjunction goal{{key_used}, 0.9};
  dpa::abstraction::complete_goal(goal, goals, start, factors, v, goal_config);
  CHECK(goal.symbols == std::vector<int>{key_used, treasure_in_bag});  // not `far`: the start position is a goal position
  CHECK(goal.score == 0.9);
  (void)far;
  (void)treasure_away;

  // Below the minimum number of goal states nothing is added (every factor would look constant).
  goal_config.complete_min_positives = 5;
  dpa::abstraction::Conjunction few{{key_used}, 0.9};
  dpa::abstraction::complete_goal(few, goals, start, factors, v, goal_config);
  CHECK(few.symbols == std::vector<int>{key_used});
  CHECK_THROWS_WITH(dpa::abstraction::complete_goal(few, goals, std::vector<int>{0}, factors, v, {}),
                    Catch::Contains("1 start symbols for 3 factors"));
}

}  // namespace test_symbols
