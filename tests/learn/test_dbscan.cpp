#include <dpa/learn/dbscan.hpp>

#include <cmath>
#include <numbers>
#include <random>
#include <vector>

#include <catch2/catch.hpp>

#include <dpa/core/concepts.hpp>

// The file's own namespace: the layer's test files compile as one translation unit.
namespace test_dbscan {

namespace {

using dpa::Index;
using dpa::Labels;
using dpa::Points;

// The textbook algorithm over all pairs, with the same contract: border points join the cluster whose
// first core point comes first in input order, clusters numbered by their first point.
Labels brute_force_dbscan(const Points& X, double eps, int min_samples) {
  const Index n = X.cols();
  // Summed in dimension order, as the library does, so that distances exactly at eps round alike.
  auto near = [&](Index a, Index b) {
    double d2 = 0;
    for (Index d = 0; d < X.rows(); ++d) d2 += (X(d, a) - X(d, b)) * (X(d, a) - X(d, b));
    return d2 <= eps * eps;
  };
  std::vector<char> core(static_cast<std::size_t>(n));
  for (Index i = 0; i < n; ++i) {
    int count = 0;
    for (Index j = 0; j < n; ++j) count += near(i, j);
    core[static_cast<std::size_t>(i)] = count >= min_samples;
  }
  std::vector<int> label(static_cast<std::size_t>(n), -2);
  int clusters = 0;
  for (Index i = 0; i < n; ++i) {
    if (!core[static_cast<std::size_t>(i)] || label[static_cast<std::size_t>(i)] != -2) continue;
    const int c = clusters++;
    std::vector<Index> stack{i};
    label[static_cast<std::size_t>(i)] = c;
    while (!stack.empty()) {
      Index p = stack.back();
      stack.pop_back();
      for (Index j = 0; j < n; ++j) {
        if (!near(p, j) || label[static_cast<std::size_t>(j)] != -2) continue;
        label[static_cast<std::size_t>(j)] = c;
        if (core[static_cast<std::size_t>(j)]) stack.push_back(j);
      }
    }
  }
  std::vector<int> renumber(static_cast<std::size_t>(clusters), -1);
  int next = 0;
  Labels out(n);
  for (Index i = 0; i < n; ++i) {
    int l = label[static_cast<std::size_t>(i)];
    if (l < 0) {
      out(i) = -1;
      continue;
    }
    if (renumber[static_cast<std::size_t>(l)] < 0) renumber[static_cast<std::size_t>(l)] = next++;
    out(i) = renumber[static_cast<std::size_t>(l)];
  }
  return out;
}

// Points on a coarse lattice (so that duplicates and exact-eps distances occur) plus uniform noise.
Points random_points(Index dim, Index n, dpa::Rng& rng, bool quantised) {
  std::uniform_real_distribution<double> u(0, 1);
  Points X(dim, n);
  for (Index i = 0; i < n; ++i)
    for (Index d = 0; d < dim; ++d) X(d, i) = quantised ? std::round(u(rng) * 20) / 20 : u(rng);
  return X;
}

}  // namespace

TEST_CASE("Dbscan equals brute force on random data", "[dbscan]") {
  STATIC_REQUIRE(dpa::check_clusterer<dpa::learn::Dbscan>());
  dpa::Rng rng(7);
  int checked = 0, with_clusters = 0;
  for (Index dim : {1, 2, 3, 5}) {
    for (Index n : {1, 30, 400}) {
      for (double eps : {0.0, 0.05, 0.1, 0.3}) {
        for (bool quantised : {false, true}) {
          Points X = random_points(dim, n, rng, quantised);
          for (int min_samples : {1, 3, 6}) {
            dpa::learn::Dbscan dbscan({.eps = eps, .min_samples = min_samples});
            Labels ours = dbscan.cluster(X);
            Labels reference = brute_force_dbscan(X, eps, min_samples);
            INFO("dim " << dim << " n " << n << " eps " << eps << " quantised " << quantised << " min_samples "
                        << min_samples);
            REQUIRE(ours == reference);
            ++checked;
            with_clusters += ours.maxCoeff() >= 1;
          }
        }
      }
    }
  }
  CHECK(checked == 4 * 3 * 4 * 2 * 3);
  CHECK(with_clusters > 50);  // the comparison exercised real multi-cluster cases
}

TEST_CASE("Dbscan on a subset of dimensions ignores the others", "[dbscan]") {
  dpa::Rng rng(11);
  Points X = random_points(4, 300, rng, true);
  Points Y(2, X.cols());
  Y.row(0) = X.row(3);
  Y.row(1) = X.row(1);
  dpa::learn::Dbscan on_dims({.eps = 0.1, .min_samples = 4, .dims = {3, 1}});
  CHECK(on_dims.cluster(X) == brute_force_dbscan(Y, 0.1, 4));
}

TEST_CASE("Dbscan finds two moons, rings and only noise", "[dbscan]") {
  dpa::Rng rng(3);
  std::normal_distribution<double> jitter(0, 0.02);
  std::uniform_real_distribution<double> angle(0, std::numbers::pi);
  SECTION("two moons") {
    const Index n = 600;
    Points X(2, n);
    for (Index i = 0; i < n; ++i) {
      double t = angle(rng);
      if (i % 2 == 0) X.col(i) << std::cos(t) + jitter(rng), std::sin(t) + jitter(rng);
      else X.col(i) << 1 - std::cos(t) + jitter(rng), 0.5 - std::sin(t) + jitter(rng);
    }
    Labels l = dpa::learn::Dbscan({.eps = 0.15, .min_samples = 5}).cluster(X);
    REQUIRE(l.maxCoeff() == 1);
    for (Index i = 0; i < n; ++i) CHECK(l(i) == i % 2);  // the even points form the first moon
  }
  SECTION("concentric rings") {
    const Index n = 1800;
    Points X(2, n);
    for (Index i = 0; i < n; ++i) {
      double r = (i % 3 + 1) * 1.0, t = 2 * angle(rng);
      X.col(i) << r * std::cos(t) + jitter(rng), r * std::sin(t) + jitter(rng);
    }
    Labels l = dpa::learn::Dbscan({.eps = 0.4, .min_samples = 4}).cluster(X);
    REQUIRE(l.maxCoeff() == 2);
    for (Index i = 0; i < n; ++i) CHECK(l(i) == i % 3);
  }
  SECTION("sparse noise only") {
    Points X(2, 50);
    for (Index i = 0; i < 50; ++i) X.col(i) << i, 2 * i;  // every pair farther apart than eps
    CHECK((dpa::learn::Dbscan({.eps = 0.5, .min_samples = 2}).cluster(X).array() == -1).all());
  }
}

TEST_CASE("Dbscan edge cases: one point, duplicates, eps = 0", "[dbscan]") {
  Points one(3, 1);
  one << 0.1, 0.2, 0.3;
  CHECK(dpa::learn::Dbscan({.min_samples = 1}).cluster(one)(0) == 0);
  CHECK(dpa::learn::Dbscan({.min_samples = 2}).cluster(one)(0) == -1);

  Points dup(2, 7);
  dup << 0, 0, 0, 0, 0, 5, 5,  //
      1, 1, 1, 1, 1, 5, 5;
  Labels l = dpa::learn::Dbscan({.eps = 0.0, .min_samples = 5}).cluster(dup);
  CHECK(l == (Labels(7) << 0, 0, 0, 0, 0, -1, -1).finished());
  l = dpa::learn::Dbscan({.eps = 0.0, .min_samples = 2}).cluster(dup);
  CHECK(l == (Labels(7) << 0, 0, 0, 0, 0, 1, 1).finished());

  // A border point first in input order gives its cluster the number 0.
  // Isolated points are noise; 0.0 lies within eps of the three 0.5s and joins their cluster.
  Points border(1, 6);
  border << 10.0, 0.5, 0.5, 0.5, 0.0, 10.6;
  l = dpa::learn::Dbscan({.eps = 0.5, .min_samples = 3}).cluster(border);
  CHECK(l == (Labels(6) << -1, 0, 0, 0, 0, -1).finished());
  Points X2(1, 9);
  X2 << 9.0, 1.0, 0.0, 0.0, 0.0, 10.0, 10.0, 10.0, 0.5;
  // 9.0 borders the cluster at 10 (first core point: column 5), which is the second one grown but has
  // the earliest first point, so it is cluster 0.
  l = dpa::learn::Dbscan({.eps = 1.0, .min_samples = 3}).cluster(X2);
  CHECK(l == (Labels(9) << 0, 1, 1, 1, 1, 0, 0, 0, 1).finished());
}

TEST_CASE("Dbscan rejects bad input and configuration", "[dbscan]") {
  using dpa::learn::Dbscan;
  CHECK_THROWS_AS(Dbscan({.eps = -1}), dpa::Error);
  CHECK_THROWS_AS(Dbscan({.eps = std::nan("")}), dpa::Error);
  CHECK_THROWS_AS(Dbscan({.min_samples = 0}), dpa::Error);
  CHECK_THROWS_AS(Dbscan({.dims = {0, 0}}), dpa::Error);
  CHECK_THROWS_AS(Dbscan({.dims = {-1}}), dpa::Error);
  Points X = Points::Zero(2, 4);
  CHECK_THROWS_WITH(Dbscan({.dims = {2}}).cluster(X), Catch::Contains("dimension 2"));
  CHECK_THROWS_AS(Dbscan().cluster(Points(2, 0)), dpa::Error);
  X(1, 2) = std::nan("");
  CHECK_THROWS_WITH(Dbscan().cluster(X), Catch::Contains("NaN"));
  CHECK_NOTHROW(Dbscan({.dims = {0}}).cluster(X));  // the NaN is in a dimension that is not used
}

}  // namespace test_dbscan
