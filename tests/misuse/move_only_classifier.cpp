// Misuse: a classifier that can be moved but not copied. The abstraction copies its classifier
// prototype for every fit, so AbstractionType refuses it with a static_assert that says so
// ("ProbabilisticClassifier: must be copy-constructible"). Compiled with -fsyntax-only by a ctest
// (tests/CMakeLists.txt); this file must not compile.
#include <dpa/abstraction/abstraction.hpp>

struct MoveOnlyClassifier {
  MoveOnlyClassifier() = default;
  MoveOnlyClassifier(MoveOnlyClassifier&&) = default;
  MoveOnlyClassifier(const MoveOnlyClassifier&) = delete;  // the fault
  void fit(const dpa::Points&, const dpa::Labels&, dpa::Rng&) {}
  double probability(const dpa::State&) const { return 0.5; }
  Eigen::VectorXd probabilities(const dpa::Points& X) const { return Eigen::VectorXd::Constant(X.cols(), 0.5); }
};

// sizeof needs the complete class, which instantiates it and its static_asserts.
[[maybe_unused]] constexpr auto size =
    sizeof(dpa::AbstractionType<MoveOnlyClassifier, dpa::learn::GaussianKde, dpa::learn::Dbscan>);
