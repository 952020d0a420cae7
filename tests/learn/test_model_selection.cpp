#include <dpa/learn/model_selection.hpp>

#include <cmath>
#include <random>
#include <set>
#include <vector>

#include <catch2/catch.hpp>

#ifdef _OPENMP
#include <omp.h>
#endif

#include <dpa/learn/kde.hpp>

// The file's own namespace: the layer's test files compile as one translation unit.
namespace test_model_selection {

namespace {
using dpa::Index;
using dpa::Labels;
}  // namespace

TEST_CASE("stratified_kfold: disjoint, covering, stratified; unshuffled as scikit-learn", "[model_selection]") {
  Labels y(20);
  y << 0, 0, 1, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 1;  // 15 zeros, 5 ones
  auto folds = dpa::learn::stratified_kfold(y, 3);
  REQUIRE(folds.size() == 3);
  // scikit-learn 1.x StratifiedKFold(3).split gives these test folds for this y.
  CHECK(folds[0].test == std::vector<Index>{0, 1, 2, 3, 4, 5, 6});
  CHECK(folds[1].test == std::vector<Index>{7, 8, 9, 10, 11, 12, 16});
  CHECK(folds[2].test == std::vector<Index>{13, 14, 15, 17, 18, 19});

  dpa::Rng rng(4);
  std::bernoulli_distribution b(0.15);
  Labels big(1000);
  for (Index i = 0; i < big.size(); ++i) big(i) = b(rng);
  const Index ones = big.sum();
  for (bool shuffled : {false, true}) {
    auto f = dpa::learn::stratified_kfold(big, 5, shuffled ? &rng : nullptr);
    std::set<Index> seen;
    for (const auto& fold : f) {
      CHECK(fold.train.size() + fold.test.size() == 1000);
      for (Index i : fold.test) CHECK(seen.insert(i).second);  // each point in one test fold only
      std::set<Index> train(fold.train.begin(), fold.train.end());
      for (Index i : fold.test) CHECK(train.count(i) == 0);
      Index fold_ones = 0;
      for (Index i : fold.test) fold_ones += big(i);
      CHECK(std::abs(double(fold_ones) - double(ones) / 5) <= 1.0);  // stratified
      CHECK(std::is_sorted(fold.test.begin(), fold.test.end()));
    }
    CHECK(seen.size() == 1000);
  }
  CHECK_THROWS_AS(dpa::learn::stratified_kfold(y, 1), dpa::Error);
  CHECK_THROWS_AS(dpa::learn::stratified_kfold(Labels::Zero(2), 3), dpa::Error);
}

TEST_CASE("scores: accuracy, balanced accuracy, log-likelihood", "[model_selection]") {
  Labels truth(10), majority = Labels::Zero(10);
  truth << 0, 0, 0, 0, 0, 0, 0, 0, 1, 1;
  CHECK(dpa::learn::accuracy(truth, majority) == Approx(0.8));
  CHECK(dpa::learn::balanced_accuracy(truth, majority) == Approx(0.5));
  Labels one_right = majority;
  one_right(9) = 1;
  CHECK(dpa::learn::balanced_accuracy(truth, one_right) == Approx(0.75));
  CHECK_THROWS_AS(dpa::learn::accuracy(truth, Labels::Zero(3)), dpa::Error);
  Eigen::VectorXd ld(3);
  ld << -1, -2, -0.5;
  CHECK(dpa::learn::log_likelihood(ld) == Approx(-3.5));
}

TEST_CASE("grid_search finds the known best point, ties to the first, same choice for 1 and 2 threads", "[model_selection]") {
  const std::vector<double> xs{0, 1, 2, 3, 4, 5}, ys{0, 2, 4, 6, 8};
  auto grid = dpa::learn::product_grid(xs, ys);
  auto quadratic = [](const std::pair<double, double>& p) {
    return -(p.first - 3) * (p.first - 3) - (p.second - 4) * (p.second - 4);
  };
  auto r = dpa::learn::grid_search(grid, quadratic);
  CHECK(r.best_param == std::pair<double, double>{3, 4});
  CHECK(r.best_score == 0);
  CHECK(r.scores.size() == grid.size());
  auto flat = dpa::learn::grid_search(grid, [](const auto&) { return 1.0; });
  CHECK(flat.best == 0);

  // A noisy score: the choice depends on the per-point generators, never on the schedule.
  auto noisy = [&](const std::pair<double, double>& p, dpa::Rng& rng) {
    std::normal_distribution<double> noise(0, 3);
    return quadratic(p) + noise(rng);
  };
  auto run = [&](int threads) {
#ifdef _OPENMP
    omp_set_num_threads(threads);
#else
    (void)threads;
#endif
    dpa::Rng rng(99);
    return dpa::learn::grid_search(grid, noisy, rng);
  };
  auto one = run(1), two = run(2);
  CHECK(one.best == two.best);
  CHECK(one.scores == two.scores);
#ifdef _OPENMP
  omp_set_num_threads(omp_get_num_procs());
#endif

  // Errors in a grid point surface as that point's exception.
  CHECK_THROWS_WITH(dpa::learn::grid_search(grid, [](const std::pair<double, double>& p) -> double {
                      if (p.first == 2) dpa::fail("bad point {}", p.second);
                      return 0;
                    }),
                    "bad point 0");
  CHECK_THROWS_AS(dpa::learn::grid_search(std::vector<int>{}, [](int) { return 0.0; }), dpa::Error);
}

TEST_CASE("grid_search over KDE bandwidths with contiguous folds reproduces GaussianKde's choice", "[model_selection]") {
  dpa::Rng rng(12);
  std::normal_distribution<double> g(0, 1);
  dpa::Points X(1, 300);
  for (Index i = 0; i < 300; ++i) X(0, i) = g(rng);
  std::vector<double> grid;
  for (int i = 1; i <= 20; ++i) grid.push_back(0.05 * i);
  auto score = [&](double h) {
    double total = 0;
    for (Index f = 0; f < 3; ++f) {
      dpa::Points train(1, 200), test(1, 100);
      Index a = 0, b = 0;
      for (Index i = 0; i < 300; ++i) (i / 100 == f ? test(0, b++) : train(0, a++)) = X(0, i);
      total += dpa::learn::log_likelihood(dpa::learn::GaussianKde::from_points(train, h).log_density(test));
    }
    return total;
  };
  auto r = dpa::learn::grid_search(grid, score);
  dpa::learn::GaussianKde kde({.grid = grid});
  kde.fit(X, rng);
  CHECK(kde.bandwidth() == r.best_param);
}

}  // namespace test_model_selection
