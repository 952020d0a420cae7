#include <dpa/learn/kde.hpp>

#include <cmath>
#include <numbers>
#include <random>
#include <vector>

#include <catch2/catch.hpp>

#include <dpa/core/concepts.hpp>

// The file's own namespace: the layer's test files compile as one translation unit.
namespace test_kde {

namespace {

using dpa::Index;
using dpa::Points;
using dpa::learn::GaussianKde;
using dpa::learn::GaussianKdeConfig;
using Bandwidth = GaussianKdeConfig::Bandwidth;

// log (1/n) sum_i N(x; x_i, h^2 I) over all points, by log-sum-exp.
double brute_log_density(const Points& P, const Eigen::VectorXd& x, double h) {
  std::vector<double> e;
  for (Index i = 0; i < P.cols(); ++i) e.push_back(-(P.col(i) - x).squaredNorm() / (2 * h * h));
  double m = *std::max_element(e.begin(), e.end()), s = 0;
  for (double v : e) s += std::exp(v - m);
  return m + std::log(s) - std::log(double(P.cols())) -
         0.5 * double(P.rows()) * std::log(2 * std::numbers::pi * h * h);
}

Points normal_points(Index dim, Index n, dpa::Rng& rng, double sd = 1) {
  std::normal_distribution<double> g(0, sd);
  Points X(dim, n);
  for (Index i = 0; i < n; ++i)
    for (Index d = 0; d < dim; ++d) X(d, i) = g(rng);
  return X;
}

}  // namespace

TEST_CASE("GaussianKde of a single point is the Gaussian, without underflow far away", "[kde]") {
  STATIC_REQUIRE(dpa::check_density_estimator<GaussianKde>());
  Points one(2, 1);
  one << 0.3, 0.7;
  const double h = 0.01;
  auto kde = GaussianKde::from_points(one, h);
  Points q(2, 3);
  q << 0.3, 0.31, 10.0,  //
      0.7, 0.68, -5.0;
  Eigen::VectorXd got = kde.log_density(q);
  for (Index k = 0; k < 3; ++k) {
    double closed = -(q.col(k) - one.col(0)).squaredNorm() / (2 * h * h) - std::log(2 * std::numbers::pi * h * h);
    CHECK(got(k) == Approx(closed).epsilon(1e-12));
  }
  CHECK(std::isfinite(got(2)));  // about -1.1e6, not -inf
}

TEST_CASE("GaussianKde matches brute force on random data and integrates to one", "[kde]") {
  dpa::Rng rng(5);
  for (Index dim : {1, 2, 3}) {
    Points P = normal_points(dim, 200, rng, 0.2);
    for (double h : {0.001, 0.03, 0.5}) {
      auto kde = GaussianKde::from_points(P, h);
      Points Q = normal_points(dim, 50, rng, 0.2);
      Q.col(0) = P.col(3);  // a query on a training point
      Eigen::VectorXd got = kde.log_density(Q);
      for (Index k = 0; k < Q.cols(); ++k) CHECK(got(k) == Approx(brute_log_density(P, Q.col(k), h)).epsilon(1e-10));
    }
  }
  // 1-D: trapezoid rule over a range that holds all the mass.
  Points P = normal_points(1, 60, rng, 0.3);
  auto kde = GaussianKde::from_points(P, 0.05);
  const double lo = P.minCoeff() - 1, hi = P.maxCoeff() + 1;
  const Index m = 20001;
  Points grid(1, m);
  for (Index k = 0; k < m; ++k) grid(0, k) = lo + (hi - lo) * double(k) / double(m - 1);
  Eigen::VectorXd p = kde.log_density(grid).array().exp();
  double integral = (p.sum() - 0.5 * (p(0) + p(m - 1))) * (hi - lo) / double(m - 1);
  CHECK(integral == Approx(1.0).margin(1e-3));
}

TEST_CASE("GaussianKde marginal is the KDE of the projected points and integrates the joint", "[kde]") {
  dpa::Rng rng(9);
  Points P = normal_points(3, 80, rng, 0.2);
  auto kde = GaussianKde::from_points(P, 0.04);
  const std::vector<int> keep{0, 2};
  auto marginal = kde.marginal(keep);
  REQUIRE(marginal.dim() == 2);
  CHECK(marginal.bandwidth() == kde.bandwidth());
  Points projected(2, P.cols());
  projected.row(0) = P.row(0);
  projected.row(1) = P.row(2);
  auto direct = GaussianKde::from_points(projected, 0.04);
  Points Q = normal_points(2, 20, rng, 0.2);
  CHECK(marginal.log_density(Q).isApprox(direct.log_density(Q), 1e-12));

  // Integrating the middle dimension out numerically gives the same density.
  auto m0 = kde.marginal(std::vector<int>{0, 1}).marginal(std::vector<int>{0});  // over dimension 0 only
  auto joint = kde.marginal(std::vector<int>{0, 1});
  const Index steps = 4001;
  const double lo = P.row(1).minCoeff() - 0.5, hi = P.row(1).maxCoeff() + 0.5, dy = (hi - lo) / double(steps - 1);
  for (double x : {-0.2, 0.0, 0.15}) {
    Points line(2, steps);
    for (Index k = 0; k < steps; ++k) line.col(k) << x, lo + dy * double(k);
    Eigen::VectorXd p = joint.log_density(line).array().exp();
    double integral = (p.sum() - 0.5 * (p(0) + p(steps - 1))) * dy;
    Points at(1, 1);
    at << x;
    CHECK(integral == Approx(std::exp(m0.log_density(at)(0))).epsilon(1e-6));
  }
}

TEST_CASE("GaussianKde samples have the mean and variance of the estimate", "[kde]") {
  dpa::Rng rng(13);
  Points P = normal_points(2, 40, rng, 0.5);
  auto kde = GaussianKde::from_points(P, 0.1);
  Points S = kde.sample(40000, rng);
  REQUIRE(S.rows() == 2);
  for (Index d = 0; d < 2; ++d) {
    const double mean = P.row(d).mean();
    const double var = (P.row(d).array() - mean).square().mean() + 0.01;  // mixture variance
    const double smean = S.row(d).mean();
    const double svar = (S.row(d).array() - smean).square().mean();
    CHECK(smean == Approx(mean).margin(4 * std::sqrt(var / 40000)));
    CHECK(svar == Approx(var).epsilon(0.03));
  }
  dpa::Rng a(1), b(1);
  CHECK(kde.sample(5, a) == kde.sample(5, b));  // reproducible for the generator state
}

TEST_CASE("GaussianKde cross-validation: exact scores, the known optimum for N(0,1), grid edges", "[kde]") {
  dpa::Rng rng(21);
  Points X = normal_points(1, 900, rng);
  std::vector<double> grid;
  for (int i = 5; i <= 100; i += 5) grid.push_back(i / 100.0);
  GaussianKde kde({.grid = grid, .folds = 3});
  kde.fit(X, rng);
  // Likelihood CV on 600 training points of N(0,1): the optimum is near Silverman's 1.06 n^(-1/5) ~ 0.29.
  CHECK(kde.bandwidth() >= 0.2);
  CHECK(kde.bandwidth() <= 0.45);
  CHECK_FALSE(kde.bandwidth_at_grid_edge());

  // Each score equals the brute-force held-out log-likelihood over contiguous folds of 300.
  REQUIRE(kde.cv_scores().size() == grid.size());
  for (std::size_t g : {0u, 7u, 19u}) {
    const double h = grid[g];
    double total = 0;
    for (Index f = 0; f < 3; ++f) {
      Points train(1, 600);
      Index c = 0;
      for (Index i = 0; i < 900; ++i)
        if (i / 300 != f) train(0, c++) = X(0, i);
      for (Index i = f * 300; i < (f + 1) * 300; ++i) total += brute_log_density(train, X.col(i), h);
    }
    CHECK(kde.cv_scores()[g].second == Approx(total).epsilon(1e-10));
  }

  // Quantised positions repeat across folds, so the likelihood keeps rising as h shrinks: the lower
  // edge wins, and a floor moves it.
  Points Q(1, 300);
  for (Index i = 0; i < 300; ++i) Q(0, i) = double(i % 7) / 7;
  GaussianKde q;
  q.fit(Q, rng);
  CHECK(q.bandwidth() == 0.001);
  CHECK(q.bandwidth_at_grid_edge());
  GaussianKde floored({.floor = 0.0095});
  floored.fit(Q, rng);
  CHECK(floored.bandwidth() == 0.01);
}

TEST_CASE("GaussianKde fixed, Scott and Silverman bandwidths", "[kde]") {
  dpa::Rng rng(2);
  Points X = normal_points(2, 500, rng, 2.0);
  GaussianKde fixed({.method = Bandwidth::fixed, .bandwidth = 0.3});
  fixed.fit(X, rng);
  CHECK(fixed.bandwidth() == 0.3);
  GaussianKde scott({.method = Bandwidth::scott}), silverman({.method = Bandwidth::silverman});
  scott.fit(X, rng);
  silverman.fit(X, rng);
  const double sigma = std::sqrt(((X.colwise() - X.rowwise().mean()).squaredNorm()) / (499.0 * 2));
  CHECK(sigma == Approx(2.0).epsilon(0.1));
  CHECK(scott.bandwidth() == Approx(sigma * std::pow(500.0, -1.0 / 6)));
  CHECK(silverman.bandwidth() == Approx(sigma * std::pow(500.0, -1.0 / 6)));  // (n (d+2)/4) = n for d = 2
  GaussianKde floored({.method = Bandwidth::scott, .floor = 5});
  floored.fit(X, rng);
  CHECK(floored.bandwidth() == 5);
}

TEST_CASE("GaussianKde rejects bad input", "[kde]") {
  dpa::Rng rng(1);
  CHECK_THROWS_AS(GaussianKde({.method = Bandwidth::fixed, .bandwidth = 0}), dpa::Error);
  CHECK_THROWS_AS(GaussianKde({.grid = {}}), dpa::Error);
  CHECK_THROWS_AS(GaussianKde({.grid = {0.1, -1}}), dpa::Error);
  CHECK_THROWS_AS(GaussianKde({.folds = 1}), dpa::Error);
  GaussianKde kde;
  CHECK_THROWS_WITH(kde.log_density(Points::Zero(1, 1)), Catch::Contains("before fit"));
  CHECK_THROWS_AS(kde.fit(Points(1, 0), rng), dpa::Error);
  Points X = Points::Zero(2, 5);
  X(0, 3) = std::nan("");
  CHECK_THROWS_WITH(kde.fit(X, rng), Catch::Contains("NaN"));
  X(0, 3) = 0;
  kde.fit(X, rng);
  CHECK_THROWS_WITH(kde.log_density(Points::Zero(3, 1)), Catch::Contains("dimension 3"));
  CHECK_THROWS_AS(kde.marginal(std::vector<int>{1, 0}), dpa::Error);
  CHECK_THROWS_AS(kde.marginal(std::vector<int>{2}), dpa::Error);
  CHECK_THROWS_AS(kde.marginal(std::vector<int>{}), dpa::Error);
  CHECK_THROWS_AS(kde.sample(-1, rng), dpa::Error);
}

}  // namespace test_kde
