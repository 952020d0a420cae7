// A uniform-grid radius index over a few dimensions of a point set, with exact duplicates merged into
// weighted sites. DBSCAN asks it "which sites lie within eps of this site"; on the quantised Treasure
// Game states most points repeat, so merging them is what makes the queries cheap.
#pragma once

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <numeric>
#include <vector>

#include "dpa/core/types.hpp"

namespace dpa::learn::detail {

class GridIndex {
public:
  // `dims`: the coordinates that count (indices into the rows of X). Cells have side >= radius, so all
  // neighbours of a site are in the 3^g cells around its own (g <= 3 grid dimensions, the ones of
  // largest spread; the other coordinates are only checked exactly).
  GridIndex(const Points& X, const std::vector<int>& dims, double radius) : k_(static_cast<Index>(dims.size())) {
    const Index n = X.cols();
    // Per selected dimension: range, to pick the grid dimensions and their cell sizes.
    std::vector<double> lo(dims.size()), hi(dims.size());
    for (std::size_t j = 0; j < dims.size(); ++j) {
      lo[j] = X.row(dims[j]).minCoeff();
      hi[j] = X.row(dims[j]).maxCoeff();
    }
    std::vector<int> order(dims.size());
    std::iota(order.begin(), order.end(), 0);
    std::stable_sort(order.begin(), order.end(), [&](int a, int b) { return hi[a] - lo[a] > hi[b] - lo[b]; });
    const std::size_t g = std::min<std::size_t>(3, dims.size());
    grid_.assign(order.begin(), order.begin() + static_cast<std::ptrdiff_t>(g));
    cell_.resize(g);
    origin_.resize(g);
    for (std::size_t a = 0; a < g; ++a) {
      const double range = hi[grid_[a]] - lo[grid_[a]];
      // A cell may be wider than the radius (never narrower): caps the coordinate at 2^20 cells.
      double c = std::max(radius, range * 0x1.0p-20);
      if (!(c > 0)) c = 1;
      cell_[a] = c;
      origin_[a] = lo[grid_[a]];
    }

    // Coordinates of the selected dimensions, contiguous per point.
    Points Y(k_, n);
    for (Index j = 0; j < k_; ++j) Y.row(j) = X.row(dims[static_cast<std::size_t>(j)]);

    std::vector<std::uint64_t> key(static_cast<std::size_t>(n));
    for (Index i = 0; i < n; ++i) key[static_cast<std::size_t>(i)] = key_of(Y.col(i));
    std::vector<Index> idx(static_cast<std::size_t>(n));
    std::iota(idx.begin(), idx.end(), Index{0});
    std::sort(idx.begin(), idx.end(), [&](Index a, Index b) {
      const auto ka = key[static_cast<std::size_t>(a)], kb = key[static_cast<std::size_t>(b)];
      if (ka != kb) return ka < kb;
      for (Index j = 0; j < k_; ++j)
        if (Y(j, a) != Y(j, b)) return Y(j, a) < Y(j, b);
      return a < b;
    });

    site_of_.assign(static_cast<std::size_t>(n), 0);
    std::vector<Index> first;
    for (std::size_t r = 0; r < idx.size(); ++r) {
      const Index i = idx[r];
      const bool same = r > 0 && (Y.col(i).array() == Y.col(idx[r - 1]).array()).all();
      if (!same) {
        first.push_back(i);
        keys_.push_back(key[static_cast<std::size_t>(i)]);
        weight_.push_back(0);
      }
      site_of_[static_cast<std::size_t>(i)] = static_cast<Index>(first.size() - 1);
      ++weight_.back();
    }
    sites_.resize(k_, static_cast<Index>(first.size()));
    for (std::size_t s = 0; s < first.size(); ++s) sites_.col(static_cast<Index>(s)) = Y.col(first[s]);
  }

  Index site_count() const { return sites_.cols(); }
  Index site_of(Index point) const { return site_of_[static_cast<std::size_t>(point)]; }
  Index weight(Index site) const { return weight_[static_cast<std::size_t>(site)]; }

  // Calls f(t) for every site t with squared distance <= radius2 to site s (s itself included).
  template <typename F>
  void for_each_neighbour(Index s, double radius2, F&& f) const {
    const auto q = coords(sites_.col(s));
    const std::size_t g = grid_.size();
    // The last grid coordinate is the least significant part of the key, so the three cells along it
    // are one contiguous key range: 3^(g-1) binary searches per query.
    const int outer = g <= 1 ? 1 : (g == 2 ? 3 : 9);
    for (int o = 0; o < outer; ++o) {
      std::uint64_t base = 0;
      int rest = o;
      for (std::size_t a = 0; a + 1 < g; ++a) {
        const int off = rest % 3 - 1;
        rest /= 3;
        base = (base | static_cast<std::uint64_t>(static_cast<std::int64_t>(q[a]) + off)) << kBits;
      }
      const std::uint64_t last = q[g - 1];
      const std::uint64_t lo_key = base | (last - 1), hi_key = base | (last + 1);
      auto it = std::lower_bound(keys_.begin(), keys_.end(), lo_key);
      for (; it != keys_.end() && *it <= hi_key; ++it) {
        const Index t = static_cast<Index>(it - keys_.begin());
        double d2 = 0;
        for (Index j = 0; j < k_ && d2 <= radius2; ++j) {
          const double diff = sites_(j, s) - sites_(j, t);
          d2 += diff * diff;
        }
        if (d2 <= radius2) f(t);
      }
    }
  }

private:
  static constexpr int kBits = 21;

  template <typename Col>
  std::array<std::uint32_t, 3> coords(const Col& y) const {
    std::array<std::uint32_t, 3> q{};
    for (std::size_t a = 0; a < grid_.size(); ++a) {
      // +1 keeps q-1 >= 0; the cell size caps q at 2^20 + 1, so q+1 fits the 21 bits.
      const double c = std::floor((y(grid_[a]) - origin_[a]) / cell_[a]);
      q[a] = static_cast<std::uint32_t>(std::clamp(c, 0.0, double(1 << 20))) + 1;
    }
    return q;
  }

  template <typename Col>
  std::uint64_t key_of(const Col& y) const {
    const auto q = coords(y);
    std::uint64_t key = 0;
    for (std::size_t a = 0; a < grid_.size(); ++a) key = (key << kBits) | q[a];
    return key;
  }

  Index k_;
  std::vector<int> grid_;  // positions within the selected dims
  std::vector<double> cell_, origin_;
  Points sites_;  // k x sites, sorted by key
  std::vector<std::uint64_t> keys_;
  std::vector<Index> weight_;
  std::vector<Index> site_of_;
};

}  // namespace dpa::learn::detail
