// Misuse: a density estimator without marginal(). Start symbols are marginals of one density over
// all variables, so AbstractionType refuses it with a static_assert that names marginal
// ("DensityEstimator: missing ... `marginal(std::span<const int>)` returning the same type").
// Compiled with -fsyntax-only by a ctest (tests/CMakeLists.txt); this file must not compile.
#include <dpa/abstraction/abstraction.hpp>

struct NoMarginalDensity {
  void fit(const dpa::Points&, dpa::Rng&) {}
  dpa::Index dim() const { return 1; }
  dpa::Points sample(dpa::Index n, dpa::Rng&) const { return dpa::Points::Zero(1, n); }
  Eigen::VectorXd log_density(const dpa::Points& X) const { return Eigen::VectorXd::Zero(X.cols()); }
  // the fault: no `NoMarginalDensity marginal(std::span<const int>) const`
};

// sizeof needs the complete class, which instantiates it and its static_asserts.
[[maybe_unused]] constexpr auto size =
    sizeof(dpa::AbstractionType<dpa::learn::PreconditionSvm, NoMarginalDensity, dpa::learn::Dbscan>);
