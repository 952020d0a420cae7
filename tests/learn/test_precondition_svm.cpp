#include <dpa/learn/precondition_svm.hpp>

#include <cmath>
#include <random>
#include <tuple>
#include <vector>

#include <catch2/catch.hpp>

#ifdef _OPENMP
#include <omp.h>
#endif

#include <dpa/core/concepts.hpp>

// The file's own namespace: the layer's test files compile as one translation unit.
namespace test_precondition_svm {

namespace {
using dpa::Index;
using dpa::Labels;
using dpa::Points;
using dpa::learn::PreconditionSvm;

// A precondition that depends on variables 0 and 2 only (quantised like the game's positions), with
// 1:5 imbalance; the other variables are uniform noise.
std::pair<Points, Labels> precondition_problem(Index n, dpa::Rng& rng) {
  std::uniform_real_distribution<double> u(0, 1);
  Points X(5, n);
  Labels y(n);
  for (Index i = 0; i < n; ++i) {
    for (Index d = 0; d < 5; ++d) X(d, i) = u(rng);
    X(0, i) = std::round(X(0, i) * 10) / 10;
    X(2, i) = std::round(X(2, i) * 4) / 4;
    y(i) = X(0, i) >= 0.3 && X(0, i) <= 0.6 && X(2, i) >= 0.5;
  }
  return {X, y};
}
}  // namespace

TEST_CASE("PreconditionSvm selects the variables the precondition depends on", "[feature_selection]") {
  STATIC_REQUIRE(dpa::check_probabilistic_classifier<PreconditionSvm>());
  dpa::Rng data_rng(17);
  auto [X, y] = precondition_problem(600, data_rng);
  const double positives = y.cast<double>().mean();
  REQUIRE(positives > 0.05);
  REQUIRE(positives < 0.3);

  dpa::Rng rng(1);
  PreconditionSvm fast({.coarse_samples = 400});
  fast.fit(X, y, rng);
  CHECK(fast.features() == std::vector<int>{0, 2});
  CHECK(fast.cv_balanced_accuracy() > 0.95);
  CHECK(fast.classifier().support_vectors().rows() == 2);

  // Probabilities on fresh states: high inside the region, low outside, one per column.
  dpa::Rng test_rng(3);
  auto [T, t] = precondition_problem(400, test_rng);
  Eigen::VectorXd p = fast.probabilities(T);
  REQUIRE(p.size() == 400);
  double right = 0;
  for (Index k = 0; k < 400; ++k) {
    CHECK(p(k) >= 0);
    CHECK(p(k) <= 1);
    right += (p(k) > 0.5) == (t(k) == 1);
    if (k < 5) CHECK(fast.probability(dpa::State(T.col(k))) == Approx(p(k)).margin(1e-12));
  }
  CHECK(right / 400 > 0.95);

  // The exhaustive search (all data, the full grid, cold starts) agrees.
  dpa::Rng rng2(1);
  PreconditionSvm exhaustive({.coarse_samples = 0, .tune_samples = 0, .coarse_stride = 1, .warm_start = false});
  exhaustive.fit(X, y, rng2);
  CHECK(exhaustive.features() == fast.features());
  CHECK(std::abs(exhaustive.cv_balanced_accuracy() - fast.cv_balanced_accuracy()) <= 0.01);

  // (C, gamma) tuned on a 200-point subsample: the same variables, as good on fresh states.
  dpa::Rng rng4(1);
  PreconditionSvm subsampled({.coarse_samples = 400, .tune_samples = 200});
  subsampled.fit(X, y, rng4);
  CHECK(subsampled.features() == fast.features());
  const Eigen::VectorXd q = subsampled.probabilities(T);
  double right_sub = 0;
  for (Index k = 0; k < 400; ++k) right_sub += (q(k) > 0.5) == (t(k) == 1);
  CHECK(right_sub / 400 > 0.95);
  CHECK_THROWS_AS(PreconditionSvm({.tune_samples = -1}), dpa::Error);

  // Same seed, same model.
  dpa::Rng rng3(1);
  PreconditionSvm again({.coarse_samples = 400});
  again.fit(X, y, rng3);
  CHECK(again.c() == fast.c());
  CHECK(again.gamma() == fast.gamma());
  CHECK(again.probabilities(T) == p);
}

TEST_CASE("PreconditionSvm without selection uses every variable; bad input", "[feature_selection]") {
  dpa::Rng data_rng(2);
  auto [X, y] = precondition_problem(150, data_rng);
  dpa::Rng rng(1);
  PreconditionSvm all({.select_features = false});
  all.fit(X, y, rng);
  CHECK(all.features() == std::vector<int>{0, 1, 2, 3, 4});
  CHECK(all.cv_balanced_accuracy() > 0.5);
  CHECK_THROWS_WITH(all.probability(dpa::State::Zero(3)), Catch::Contains("dimension 3"));

  PreconditionSvm svm;
  CHECK_THROWS_WITH(svm.probabilities(X), Catch::Contains("before fit"));
  CHECK_THROWS_WITH(svm.fit(X, Labels::Zero(150), rng), Catch::Contains("single class"));
  CHECK_THROWS_WITH(svm.fit(X, Labels::Zero(10), rng), Catch::Contains("10 labels for 150 points"));
  Points nan = X;
  nan(0, 0) = std::nan("");
  CHECK_THROWS_WITH(svm.fit(nan, y, rng), Catch::Contains("NaN"));
  CHECK_THROWS_AS(PreconditionSvm({.c_grid = {}}), dpa::Error);
  CHECK_THROWS_AS(PreconditionSvm({.folds = 1}), dpa::Error);
}

TEST_CASE("PreconditionSvm gives the same model with 1 and 2 threads", "[feature_selection]") {
  dpa::Rng data_rng(23);
  auto [X, y] = precondition_problem(400, data_rng);
  dpa::Rng test_rng(4);
  auto [T, t] = precondition_problem(100, test_rng);
  auto run = [&](int threads) {
#ifdef _OPENMP
    omp_set_num_threads(threads);
#else
    (void)threads;
#endif
    dpa::Rng rng(8);
    PreconditionSvm svm({.coarse_samples = 200});
    svm.fit(X, y, rng);
    return std::make_tuple(svm.features(), svm.c(), svm.gamma(), svm.cv_balanced_accuracy(), svm.probabilities(T));
  };
  auto one = run(1), two = run(2);
#ifdef _OPENMP
  omp_set_num_threads(omp_get_num_procs());
#endif
  CHECK(std::get<0>(one) == std::get<0>(two));
  CHECK(std::get<1>(one) == std::get<1>(two));
  CHECK(std::get<2>(one) == std::get<2>(two));
  CHECK(std::get<3>(one) == std::get<3>(two));
  CHECK(std::get<4>(one) == std::get<4>(two));
}

TEST_CASE("PreconditionSvm::fit_with reuses settings on more data without searching", "[feature_selection]") {
  dpa::Rng data_rng(17);
  auto [X, y] = precondition_problem(600, data_rng);
  dpa::Rng rng(1);
  PreconditionSvm searched({.coarse_samples = 400});
  searched.fit(X, y, rng);
  const auto s = searched.settings();
  REQUIRE(s.features == std::vector<int>{0, 2});

  // 25% more data of the same problem: the settings carry over; the model is refitted on it.
  dpa::Rng more_rng(18);
  auto [X2, y2] = precondition_problem(750, more_rng);
  PreconditionSvm reused({.coarse_samples = 400});
  dpa::Rng rng2(1);
  reused.fit_with(s, X2, y2, rng2);
  CHECK(reused.features() == s.features);
  CHECK(reused.c() == s.c);
  CHECK(reused.gamma() == s.gamma);
  CHECK(std::isnan(reused.cv_balanced_accuracy()));
  CHECK(reused.fit_seconds().select == 0);
  CHECK(reused.fit_seconds().tune == 0);
  dpa::Rng test_rng(3);
  auto [T, t] = precondition_problem(400, test_rng);
  const Eigen::VectorXd p = reused.probabilities(T);
  double right = 0;
  for (Index k = 0; k < 400; ++k) right += (p(k) > 0.5) == (t(k) == 1);
  CHECK(right / 400 > 0.95);

  // Keeping the calibration too: the sigmoid is the searched fit's and no fold is drawn, so the
  // random stream is left where it was; the refitted SVM still classifies fresh states.
  const auto calibrated = searched.calibrated_settings();
  REQUIRE(std::isfinite(calibrated.platt_a));
  REQUIRE(std::isfinite(calibrated.platt_b));
  CHECK(std::isnan(s.platt_a));  // settings() alone leaves the sigmoid to be fitted
  PreconditionSvm kept({.coarse_samples = 400});
  dpa::Rng rng3(1), untouched(1);
  kept.fit_with(calibrated, X2, y2, rng3);
  CHECK(rng3() == untouched());
  CHECK(kept.calibrated_settings().platt_a == calibrated.platt_a);
  CHECK(kept.calibrated_settings().platt_b == calibrated.platt_b);
  CHECK(reused.calibrated_settings().platt_a != calibrated.platt_a);  // refitted on folds
  const Eigen::VectorXd pk = kept.probabilities(T);
  double right_kept = 0;
  for (Index k = 0; k < 400; ++k) right_kept += (pk(k) > 0.5) == (t(k) == 1);
  CHECK(right_kept / 400 > 0.95);

  // Settings that do not fit the data are refused, naming the fault.
  PreconditionSvm bad;
  auto half_sigmoid = calibrated;
  half_sigmoid.platt_b = std::numeric_limits<double>::quiet_NaN();
  CHECK_THROWS_WITH(bad.fit_with(half_sigmoid, X, y, rng), Catch::Contains("must both be finite"));
  CHECK_THROWS_WITH(bad.fit_with({{0, 7}, 1, 4}, X, y, rng), Catch::Contains("feature 7"));
  CHECK_THROWS_WITH(bad.fit_with({{2, 0}, 1, 4}, X, y, rng), Catch::Contains("ascending"));
  CHECK_THROWS_WITH(bad.fit_with({{}, 1, 4}, X, y, rng), Catch::Contains("no variable"));
  CHECK_THROWS_WITH(bad.fit_with({{0}, 0, 4}, X, y, rng), Catch::Contains("C = 0"));
  CHECK_THROWS_WITH(bad.fit_with({{0}, 1, 4}, X, Labels::Zero(600), rng), Catch::Contains("single class"));
  CHECK_THROWS_WITH(bad.settings(), Catch::Contains("before fit"));
}

// A walk east of the middle needs a used key (a bolt the key opened): variable 0 is the position,
// variables 1 and 2 the key's x and y, as the Treasure Game puts it: in place (0.07, 0.54), in the
// bag (0.93, 0.92), used (-0.07, -0.08). The key in place was seen only west of the middle, where
// nothing passes. Either key variable alone separates the bag from a used key.
std::pair<Points, Labels> key_problem(Index n, dpa::Rng& rng) {
  std::uniform_real_distribution<double> u(0, 1);
  const double key[3][2] = {{0.07, 0.54}, {0.93, 0.92}, {-0.07, -0.08}};
  Points X(3, n);
  Labels y(n);
  for (Index i = 0; i < n; ++i) {
    const bool west = i % 2 == 0;
    const int where = west ? static_cast<int>(i / 2 % 3) : 1 + static_cast<int>(i / 2 % 2);  // east: bag or used
    X(0, i) = west ? 0.45 * u(rng) : 0.55 + 0.45 * u(rng);
    X(1, i) = key[where][0];
    X(2, i) = key[where][1];
    y(i) = !west && where == 2;
  }
  return {X, y};
}

TEST_CASE("PreconditionSvm with variable groups reads whole groups: a key in place is not taken for a used one",
          "[feature_selection]") {
  STATIC_REQUIRE(dpa::ClassifierTakesVariableGroups<PreconditionSvm>);
  dpa::Rng data_rng(5);
  auto [X, y] = key_problem(600, data_rng);
  // East of the middle with the key in place: never seen; the bolt is still locked.
  dpa::State probe(3);
  probe << 0.8, 0.07, 0.54;

  dpa::Rng rng(1);
  PreconditionSvm single;
  single.fit(X, y, rng);
  REQUIRE(single.features() == std::vector<int>{0, 1});  // one key variable stands for both
  CHECK(single.probability(probe) > 0.5);  // in place and used lie 0.14 apart on it

  dpa::Rng rng2(1);
  PreconditionSvm grouped;
  grouped.set_variable_groups({{0}, {1, 2}});
  grouped.fit(X, y, rng2);
  CHECK(grouped.features() == std::vector<int>{0, 1, 2});
  CHECK(grouped.probability(probe) < 0.5);
  CHECK(grouped.cv_balanced_accuracy() > 0.95);
  // Settings reused under groups stay whole.
  PreconditionSvm reused;
  reused.set_variable_groups({{0}, {1, 2}});
  dpa::Rng rng3(1);
  reused.fit_with({{0, 1}, grouped.c(), grouped.gamma()}, X, y, rng3);
  CHECK(reused.features() == std::vector<int>{0, 1, 2});

  PreconditionSvm bad;
  CHECK_THROWS_WITH(bad.set_variable_groups({{0, 1}, {1}}), Catch::Contains("variable 1 is in two groups"));
  CHECK_THROWS_WITH(bad.set_variable_groups({{-1}}), Catch::Contains("negative"));
  bad.set_variable_groups({{1, 4}});
  CHECK_THROWS_WITH(bad.fit(X, y, rng), Catch::Contains("variable 4 of a 3-variable state"));
}

}  // namespace test_precondition_svm
