#include <dpa/learn/conflict_features.hpp>
#include <dpa/learn/precondition_svm.hpp>

#include <algorithm>
#include <cmath>
#include <vector>

#include <catch2/catch.hpp>

#include <dpa/core/error.hpp>
#include <dpa/core/random.hpp>

// The file's own namespace: the layer's test files compile as one translation unit.
namespace test_conflict_features {

namespace {
using dpa::Index;
using dpa::Labels;
using dpa::Points;
using dpa::learn::ConflictConfig;
using dpa::learn::ConflictReport;
using dpa::learn::resolve_label_conflicts;

// Variable 0 a position on a grid of ten (like the game's x), variable 1 a lever (0.05 or 0.95),
// variable 2 uniform noise. Positives: the left half, and position 0.75 when `lever_decides` and the
// lever is up (else position 0.75 is a coin flip: a stochastic cell no variable explains).
std::pair<Points, Labels> lever_problem(Index n, bool lever_decides, dpa::Rng& rng) {
  Points X(3, n);
  Labels y(n);
  for (Index i = 0; i < n; ++i) {
    X(0, i) = (std::floor(dpa::uniform01(rng) * 10) + 0.5) / 10;
    X(1, i) = dpa::uniform01(rng) < 0.5 ? 0.05 : 0.95;
    X(2, i) = dpa::uniform01(rng);
    const bool left = X(0, i) < 0.5;
    const bool at_door = std::abs(X(0, i) - 0.75) < 1e-9;
    const bool open = lever_decides ? X(1, i) > 0.5 : dpa::uniform01(rng) < 0.5;
    y(i) = left || (at_door && open);
  }
  return {X, y};
}
}  // namespace

TEST_CASE("resolve_label_conflicts adds the variable that decides a small region, not noise", "[conflicts]") {
  dpa::Rng data_rng(5), rng(9);
  const auto [X, y] = lever_problem(2000, true, data_rng);
  ConflictReport report;
  const auto features = resolve_label_conflicts(X, y, {0}, ConflictConfig{}, rng, &report);
  CHECK(features == std::vector<int>{0, 1});
  CHECK(report.added == std::vector<int>{1});
  // The one conflicting cell is position 0.75 (about a tenth of the points).
  CHECK(report.conflict_cells == 1);
  CHECK(report.conflict_points > 100);
  CHECK(report.conflict_points < 300);
  // Already resolved: nothing to add, no conflict left.
  ConflictReport again;
  CHECK(resolve_label_conflicts(X, y, {0, 1}, ConflictConfig{}, rng, &again) == std::vector<int>{0, 1});
  CHECK(again.conflict_cells == 0);
  CHECK(again.added.empty());
}

// The same door, but every lever's angle spreads within its state (down in [0, 0.15], up in
// [0.85, 1], as the game draws it), and two levers that do not matter are among the selected
// variables: variable 1 decides the door, variables 2 and 3 are selected and irrelevant.
std::pair<Points, Labels> spread_lever_problem(Index n, dpa::Rng& rng) {
  Points X(4, n);
  Labels y(n);
  auto angle = [&](bool up) { return (up ? 0.85 : 0.0) + 0.15 * dpa::uniform01(rng); };
  for (Index i = 0; i < n; ++i) {
    X(0, i) = (std::floor(dpa::uniform01(rng) * 10) + 0.5) / 10;
    for (Index v = 1; v < 4; ++v) X(v, i) = angle(dpa::uniform01(rng) < 0.5);
    const bool left = X(0, i) < 0.5, at_door = std::abs(X(0, i) - 0.75) < 1e-9;
    y(i) = left || (at_door && X(1, i) > 0.5);
  }
  return {X, y};
}

TEST_CASE("resolve_label_conflicts finds the door where the selected levers' angles spread", "[conflicts]") {
  // A grid of 0.02 cuts each selected lever into about eight cells per state, so the door's ~200
  // points fall into cells of about one point and none holds both labels twice; the runs of
  // values keep each lever state one cell.
  dpa::Rng data_rng(11), rng(9);
  const auto [X, y] = spread_lever_problem(2000, data_rng);
  ConflictReport report;
  const auto features = resolve_label_conflicts(X, y, {0, 2, 3}, ConflictConfig{}, rng, &report);
  CHECK(features == std::vector<int>{0, 1, 2, 3});
  CHECK(report.added == std::vector<int>{1});
  // The door's position under the four states of the two selected levers.
  CHECK(report.conflict_cells == 4);
  CHECK(report.conflict_points > 100);
  CHECK(report.conflict_points < 300);
}

TEST_CASE("resolve_label_conflicts adds nothing where the labels are a coin flip", "[conflicts]") {
  dpa::Rng data_rng(5), rng(9);
  const auto [X, y] = lever_problem(2000, false, data_rng);
  ConflictReport report;
  CHECK(resolve_label_conflicts(X, y, {0}, ConflictConfig{}, rng, &report) == std::vector<int>{0});
  CHECK(report.conflict_cells == 1);
  CHECK(report.added.empty());
}

TEST_CASE("resolve_label_conflicts rejects bad settings and mismatched labels", "[conflicts]") {
  dpa::Rng data_rng(5), rng(9);
  const auto [X, y] = lever_problem(100, true, data_rng);
  ConflictConfig bad;
  bad.gap = 0;
  CHECK_THROWS_WITH(resolve_label_conflicts(X, y, {0}, bad, rng), Catch::Contains("gap = 0"));
  bad = {};
  bad.purity = 0.4;
  CHECK_THROWS_AS(resolve_label_conflicts(X, y, {0}, bad, rng), dpa::Error);
  bad = {};
  bad.permutations = 0;
  CHECK_THROWS_AS(resolve_label_conflicts(X, y, {0}, bad, rng), dpa::Error);
  CHECK_THROWS_WITH(resolve_label_conflicts(X, Labels(y.head(50)), {0}, ConflictConfig{}, rng),
                    Catch::Contains("50 labels for 100 points"));
  CHECK_THROWS_WITH(resolve_label_conflicts(X, y, {3}, ConflictConfig{}, rng), Catch::Contains("feature 3 of a 3-variable"));
  Points with_nan = X;
  with_nan(2, 7) = std::nan("");
  CHECK_THROWS_WITH(resolve_label_conflicts(with_nan, y, {0}, ConflictConfig{}, rng), Catch::Contains("NaN"));
  // PreconditionSvm refuses the bad setting when it is made, not at its first fit; unused, it is ignored.
  dpa::learn::PreconditionSvmConfig svm;
  svm.conflicts.purity = 0.4;
  CHECK_NOTHROW(dpa::learn::PreconditionSvm(svm));
  svm.resolve_conflicts = true;
  CHECK_THROWS_WITH(dpa::learn::PreconditionSvm(svm), Catch::Contains("purity = 0.4"));
}

TEST_CASE("PreconditionSvm with resolve_conflicts learns the lever's region", "[conflicts][feature_selection]") {
  dpa::Rng data_rng(5);
  const auto [X, y] = lever_problem(2000, true, data_rng);
  dpa::learn::PreconditionSvm svm({.resolve_conflicts = true});
  dpa::Rng rng(3);
  svm.fit(X, y, rng);
  const auto& f = svm.features();
  REQUIRE(std::find(f.begin(), f.end(), 0) != f.end());
  REQUIRE(std::find(f.begin(), f.end(), 1) != f.end());
  dpa::State door_closed(3), door_open(3), left(3);
  door_closed << 0.75, 0.05, 0.5;
  door_open << 0.75, 0.95, 0.5;
  left << 0.25, 0.05, 0.5;
  CHECK(svm.probability(door_closed) < 0.5);
  CHECK(svm.probability(door_open) > 0.5);
  CHECK(svm.probability(left) > 0.5);
}

}  // namespace test_conflict_features
