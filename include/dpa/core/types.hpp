// Vocabulary types shared by every layer of dpa.
// Points are Eigen columns (one sample per column), as in mlpack and nanoflann, so that a set of
// states is one contiguous matrix and a single state is a column view of it without a copy.
#pragma once

#include <cmath>
#include <cstdint>
#include <random>
#include <vector>

#include <Eigen/Core>

namespace dpa {

using Scalar = double;
using Index = Eigen::Index;

// Every randomized step takes the caller's generator (or a seed that makes one).
using Rng = std::mt19937_64;

// One low-level state of the environment.
using State = Eigen::Matrix<Scalar, Eigen::Dynamic, 1>;

// A set of states or samples: dimension x count, one point per column.
using Points = Eigen::Matrix<Scalar, Eigen::Dynamic, Eigen::Dynamic>;

// Read-only views into stored points without a copy: a range of columns, and one column.
using PointsView = Eigen::Block<const Points, Eigen::Dynamic, Eigen::Dynamic, true>;
using StateView = Eigen::Block<const Points, Eigen::Dynamic, 1, true>;

// Binary (0/1) class labels or cluster labels (-1 = noise), one per point.
using Labels = Eigen::VectorXi;

// Options keep their id forever once discovered (the PPDDL and the plans refer to them).
using OptionId = std::int32_t;

// The state variables an option execution changed: sorted ascending, no duplicates.
using Mask = std::vector<int>;

// Absolute tolerance below which a state variable counts as unchanged. The default suits variables
// normalised to [0, 1]: far below any real movement (a Treasure Game step is 2 px / 672 px ~ 3e-3)
// and far above the rounding noise of normalising integer pixel positions (~1e-16).
inline constexpr Scalar default_mask_tolerance = 1e-6;

// The largest magnitude of a state value the readers and learners accept. Learners square
// differences of states (kernels, distances, variances), and the square of anything beyond about
// 1.3e154 overflows a double into inf and then NaN; 1e150 leaves room for sums of many such terms.
inline constexpr Scalar max_magnitude = 1e150;

// The first column of X that holds a value beyond max_magnitude (NaN and inf included), or -1.
template <typename Derived>
Index column_beyond_magnitude(const Eigen::MatrixBase<Derived>& X) {
  for (Index j = 0; j < X.cols(); ++j)
    for (Index i = 0; i < X.rows(); ++i)
      if (!(std::abs(X(i, j)) <= max_magnitude)) return j;
  return -1;
}

// The mask of a transition s -> s_next: the variables i with |s_next_i - s_i| > tolerance.
template <typename DerivedA, typename DerivedB>
Mask changed_variables(const Eigen::MatrixBase<DerivedA>& s, const Eigen::MatrixBase<DerivedB>& s_next,
                       Scalar tolerance = default_mask_tolerance) {
  Mask mask;
  for (Index i = 0; i < s.size(); ++i) {
    if (std::abs(s_next(i) - s(i)) > tolerance) mask.push_back(static_cast<int>(i));
  }
  return mask;
}

}  // namespace dpa
