#include <dpa/core/random.hpp>

#include <algorithm>
#include <numeric>
#include <set>
#include <vector>

#include <catch2/catch.hpp>

using dpa::Index;
using dpa::Rng;

TEST_CASE("uniform_index stays in range and is close to uniform", "[random]") {
  Rng rng(7);
  std::vector<int> count(10, 0);
  for (int i = 0; i < 100000; ++i) {
    const auto k = dpa::uniform_index(rng, 10);
    REQUIRE(k < 10);
    ++count[k];
  }
  // Each share within 5 standard deviations of 1/10 (sd = sqrt(n p (1 - p)) = 95).
  for (int c : count) CHECK(std::abs(c - 10000) < 475);
  CHECK(dpa::uniform_index(rng, 1) == 0);
  CHECK(dpa::uniform_index(rng, 0) == 0);
}

TEST_CASE("uniform01 lies in [0, 1) and standard_normal has mean 0 and variance 1", "[random]") {
  Rng rng(11);
  double sum = 0, sq = 0;
  const int n = 50000;
  for (int i = 0; i < n; ++i) {
    const double u = dpa::uniform01(rng);
    REQUIRE(u >= 0);
    REQUIRE(u < 1);
    const double z = dpa::standard_normal(rng);
    sum += z;
    sq += z * z;
  }
  CHECK(std::abs(sum / n) < 0.03);          // sd of the mean: 1 / sqrt(n) = 0.0045
  CHECK(std::abs(sq / n - 1) < 0.05);       // sd of the variance estimate: sqrt(2 / n) = 0.0063
}

TEST_CASE("shuffle permutes and sample_without_replacement picks distinct ascending positions", "[random]") {
  Rng rng(3);
  std::vector<int> v(50);
  std::iota(v.begin(), v.end(), 0);
  dpa::shuffle(v, rng);
  CHECK_FALSE(std::is_sorted(v.begin(), v.end()));
  std::vector<int> sorted = v;
  std::sort(sorted.begin(), sorted.end());
  for (int i = 0; i < 50; ++i) CHECK(sorted[static_cast<std::size_t>(i)] == i);

  const auto pick = dpa::sample_without_replacement(100, 30, rng);
  REQUIRE(pick.size() == 30);
  CHECK(std::is_sorted(pick.begin(), pick.end()));
  CHECK(std::set<Index>(pick.begin(), pick.end()).size() == 30);
  CHECK(pick.back() < 100);
  CHECK(dpa::sample_without_replacement(5, 9, rng).size() == 5);  // k > n: every position
}

TEST_CASE("the draws depend only on the seed, the same on every standard library", "[random]") {
  // mt19937_64's output is fixed by the standard (its 10,000th value from the default seed is
  // 9981545732273789042), and the transforms above are plain arithmetic on it.
  Rng standard;
  standard.discard(9999);
  CHECK(standard() == 9981545732273789042ULL);
  Rng a(5), b(5);
  for (int i = 0; i < 100; ++i) CHECK(dpa::uniform_index(a, 1000) == dpa::uniform_index(b, 1000));
  CHECK(dpa::splitmix64(0) == 0xe220a8397b1dcdafULL);  // the published splitmix64 first output for seed 0
  CHECK(dpa::splitmix64(1) != dpa::splitmix64(2));
}
