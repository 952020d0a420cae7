#include <dpa/core/random.hpp>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <numeric>
#include <utility>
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

TEST_CASE("multiply_wide gives the exact 128-bit product", "[random]") {
  using dpa::detail::multiply_wide;
  CHECK(multiply_wide(0, 12345) == std::pair<std::uint64_t, std::uint64_t>{0, 0});
  CHECK(multiply_wide(UINT64_MAX, UINT64_MAX) == std::pair<std::uint64_t, std::uint64_t>{UINT64_MAX - 1, 1});
  CHECK(multiply_wide(1ULL << 32, 1ULL << 32) == std::pair<std::uint64_t, std::uint64_t>{1, 0});
  CHECK(multiply_wide(0xffffffffULL, 0xffffffffULL) == std::pair<std::uint64_t, std::uint64_t>{0, 0xfffffffe00000001ULL});
#ifdef __SIZEOF_INT128__
  Rng rng(3);
  for (int i = 0; i < 10000; ++i) {
    const std::uint64_t a = rng(), b = rng();
    __extension__ using u128 = unsigned __int128;
    const u128 p = static_cast<u128>(a) * b;
    REQUIRE(multiply_wide(a, b) == std::pair<std::uint64_t, std::uint64_t>{static_cast<std::uint64_t>(p >> 64),
                                                                           static_cast<std::uint64_t>(p)});
  }
#endif
}

TEST_CASE("uniform_below, uniform_between and PolarNormal: in range, unbiased, and fixed by the seed", "[random]") {
  Rng rng(11);
  std::vector<int> counts(6, 0);
  for (int i = 0; i < 60000; ++i) ++counts[static_cast<std::size_t>(dpa::uniform_below(rng, 6))];
  for (int c : counts) CHECK(std::abs(c - 10000) < 400);  // about 4 standard deviations
  // n = 1 still draws once, so the stream advances as it would for any n.
  Rng one(1), plain(1);
  CHECK(dpa::uniform_below(one, 1) == 0);
  plain();
  CHECK(one() == plain());

  double lo = 1, hi = 0, sum = 0;
  for (int i = 0; i < 20000; ++i) {
    const double u = dpa::uniform_between(rng, 0.0, 0.15);
    lo = std::min(lo, u), hi = std::max(hi, u), sum += u;
  }
  CHECK(lo >= 0.0);
  CHECK(hi < 0.15);
  CHECK(sum / 20000 == Approx(0.075).margin(0.002));

  dpa::PolarNormal normal(1.0, 2.0);
  double m = 0, m2 = 0;
  const int n = 40000;
  for (int i = 0; i < n; ++i) {
    const double z = normal(rng);
    m += z, m2 += z * z;
  }
  m /= n;
  CHECK(m == Approx(1.0).margin(0.05));
  CHECK(m2 / n - m * m == Approx(4.0).margin(0.15));

  // The same values on every standard library (recorded once from this code; the normals pass
  // through std::log, which a libm may round differently in the last place).
  Rng fixed(2024);
  CHECK(dpa::uniform_below(fixed, 1000) == 612u);
  CHECK(dpa::uniform_canonical(fixed) == 0.79471606632696579);
  dpa::PolarNormal standard;
  CHECK(standard(fixed) == Approx(-0.86029753861470992).epsilon(1e-12));
  CHECK(standard(fixed) == Approx(-1.2166635819871594).epsilon(1e-12));
}

#if defined(__GLIBCXX__) && defined(__SIZEOF_INT128__)
#include <random>

// The file's own namespace: the layer's test files compile as one translation unit.
namespace test_random {
// The options, agent and Treasure Game layers drew through <random> until these replaced it; on
// libstdc++ these must give exactly what its distributions gave, so that the recorded results stand.
TEST_CASE("On libstdc++ the draws equal <random>'s distributions value for value", "[random]") {
  Rng a(99), b(99);
  const std::uint64_t ranges[] = {1, 2, 3, 5, 6, 7, 19, 1000, 48000, (std::uint64_t{1} << 63) + 3, UINT64_MAX};
  for (std::uint64_t n : ranges) {
    for (int i = 0; i < 2000; ++i) {
      std::uniform_int_distribution<std::uint64_t> d(0, n - 1);
      REQUIRE(dpa::uniform_below(a, n) == d(b));
    }
  }
  for (int i = 0; i < 20000; ++i) {
    std::uniform_real_distribution<double> band(0.0, 0.15), unit(0.0, 1.0);
    REQUIRE(dpa::uniform_between(a, 0.0, 0.15) == band(b));
    REQUIRE(dpa::uniform_between(a, 0.0, 1.0) == unit(b));
  }
  // Stateful: the second value of each pair comes from the same object's next call.
  for (const auto& [mean, sd] : {std::pair{0.0, 1.0}, std::pair{0.0, 2.0}, std::pair{0.0, 48.0 / 36.0}}) {
    dpa::PolarNormal mine(mean, sd);
    std::normal_distribution<double> theirs(mean, sd);
    for (int i = 0; i < 5001; ++i) REQUIRE(mine(a) == theirs(b));
  }
  CHECK(a() == b());
}
#endif

}  // namespace test_random
