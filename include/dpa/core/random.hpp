// Random draws written out rather than taken from <random>'s distributions: the standard leaves
// uniform_int_distribution and normal_distribution implementation-defined, and dpa promises that
// one seed gives the same model on every standard library. Every layer draws through these.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <numbers>
#include <tuple>
#include <utility>
#include <vector>

#include "dpa/core/types.hpp"

namespace dpa {

// The splitmix64 finaliser: a bijective mix, so that nearby inputs (task 3 and task 4, trial 3 and
// trial 4) give unrelated seeds and hashes.
inline std::uint64_t splitmix64(std::uint64_t x) {
  x += 0x9e3779b97f4a7c15ULL;
  x = (x ^ (x >> 30)) * 0xbf58476d1ce4e5b9ULL;
  x = (x ^ (x >> 27)) * 0x94d049bb133111ebULL;
  return x ^ (x >> 31);
}

// Two families of draws. These first ones are the learners' and the planner's simulation's, the ones
// after them the options', agent's and Treasure Game's. Both are fixed algorithms, so each gives the
// same stream everywhere; they stay apart because every recorded result depends on its layer's draws.

// A double uniform in [0, 1) from the top 53 bits of one draw.
inline double uniform01(Rng& rng) { return static_cast<double>(rng() >> 11) * 0x1.0p-53; }

// An integer uniform in [0, n), without modulo bias (rejection of the short last block).
inline std::uint64_t uniform_index(Rng& rng, std::uint64_t n) {
  if (n <= 1) return 0;
  const std::uint64_t limit = UINT64_MAX - UINT64_MAX % n;
  std::uint64_t r;
  do r = rng();
  while (r >= limit);
  return r % n;
}

// A standard normal draw (Box-Muller; one draw per call keeps the stream position easy to reason about).
inline double standard_normal(Rng& rng) {
  double u1;
  do u1 = uniform01(rng);
  while (u1 <= 0.0);
  const double u2 = uniform01(rng);
  return std::sqrt(-2.0 * std::log(u1)) * std::cos(2.0 * std::numbers::pi * u2);
}

// The draws of the options, agent and Treasure Game layers. They follow the algorithms libstdc++
// (GCC 11 and later) uses for <random>'s distributions with a 64-bit generator, so a seed gives the
// draws libstdc++ would give, on every standard library.

namespace detail {
// The 128-bit product of two 64-bit words as (high, low), without a compiler's __int128.
inline std::pair<std::uint64_t, std::uint64_t> multiply_wide(std::uint64_t a, std::uint64_t b) {
  const std::uint64_t a_lo = a & 0xffffffffULL, a_hi = a >> 32, b_lo = b & 0xffffffffULL, b_hi = b >> 32;
  const std::uint64_t lo_lo = a_lo * b_lo, hi_lo = a_hi * b_lo, lo_hi = a_lo * b_hi, hi_hi = a_hi * b_hi;
  const std::uint64_t middle = (lo_lo >> 32) + (hi_lo & 0xffffffffULL) + lo_hi;  // at most 2^64 - 1
  const std::uint64_t high = hi_hi + (hi_lo >> 32) + (middle >> 32);
  const std::uint64_t low = (middle << 32) | (lo_lo & 0xffffffffULL);
  return {high, low};
}
}  // namespace detail

// An integer uniform in [0, n), n >= 1, by Lemire's multiply-and-reject ("Fast random integer
// generation in an interval", ACM TOMACS 29(1), 2019): the high word of draw * n, drawing again
// while the low word falls in the biased sliver below (2^64 - n) mod n. At least one draw, also
// for n = 1.
inline std::uint64_t uniform_below(Rng& rng, std::uint64_t n) {
  auto [high, low] = detail::multiply_wide(rng(), n);
  if (low < n) {
    const std::uint64_t threshold = (0 - n) % n;
    while (low < threshold) std::tie(high, low) = detail::multiply_wide(rng(), n);
  }
  return high;
}

// A double uniform in [0, 1): one draw rounded to the nearest double and scaled by 2^-64. The
// rounding can reach 1; that is stepped down to the largest double below it.
inline double uniform_canonical(Rng& rng) {
  const double u = static_cast<double>(rng()) / 18446744073709551616.0;
  return u >= 1.0 ? std::nextafter(1.0, 0.0) : u;
}

// A double uniform in [a, b).
inline double uniform_between(Rng& rng, double a, double b) { return uniform_canonical(rng) * (b - a) + a; }

// Normal draws by Marsaglia's polar method: a point uniform in the unit disc gives two independent
// normals; the second is kept and returned by the next call on the same object.
class PolarNormal {
public:
  PolarNormal(double mean = 0.0, double stddev = 1.0) : mean_(mean), stddev_(stddev) {}
  double operator()(Rng& rng) {
    double z;
    if (saved_available_) {
      saved_available_ = false;
      z = saved_;
    } else {
      double x, y, r2;
      do {
        x = 2.0 * uniform_canonical(rng) - 1.0;
        y = 2.0 * uniform_canonical(rng) - 1.0;
        r2 = x * x + y * y;
      } while (r2 > 1.0 || r2 == 0.0);
      const double mult = std::sqrt(-2 * std::log(r2) / r2);
      saved_ = x * mult;
      saved_available_ = true;
      z = y * mult;
    }
    return z * stddev_ + mean_;
  }

private:
  double mean_, stddev_;
  double saved_ = 0;
  bool saved_available_ = false;
};

// Fisher-Yates shuffle with uniform_index.
template <typename T>
void shuffle(std::vector<T>& v, Rng& rng) {
  for (std::size_t i = v.size(); i > 1; --i) {
    auto j = static_cast<std::size_t>(uniform_index(rng, i));
    std::swap(v[i - 1], v[j]);
  }
}

// k distinct positions of [0, n), ascending (partial Fisher-Yates, then sorted so that the picked
// rows keep their data order).
inline std::vector<Index> sample_without_replacement(Index n, Index k, Rng& rng) {
  std::vector<Index> all(static_cast<std::size_t>(n));
  for (Index i = 0; i < n; ++i) all[static_cast<std::size_t>(i)] = i;
  k = std::min(k, n);
  for (Index i = 0; i < k; ++i) {
    auto j = i + static_cast<Index>(uniform_index(rng, static_cast<std::uint64_t>(n - i)));
    std::swap(all[static_cast<std::size_t>(i)], all[static_cast<std::size_t>(j)]);
  }
  all.resize(static_cast<std::size_t>(k));
  std::sort(all.begin(), all.end());
  return all;
}

}  // namespace dpa
