#include <dpa/core/concepts.hpp>

#include <catch2/catch.hpp>

// The file's own namespace: the layer's test files compile as one translation unit.
namespace test_concepts {

namespace {
struct Corridor {
  int x = 0;
  dpa::Index state_dim() const { return 1; }
  int primitive_count() const { return 2; }
  std::string primitive_name(int i) const { return i == 0 ? "left" : "right"; }
  dpa::State reset(dpa::Rng&) { x = 0; return state(); }
  dpa::State state() const { return dpa::State::Constant(1, x); }
  bool available(int i) const { return i == 0 ? x > 0 : x < 3; }
  dpa::Scalar step(int i, dpa::Rng&) { x += i == 0 ? -1 : 1; return -1; }
  bool goal_reached() const { return x == 3; }
};
struct NoStep {
  dpa::Index state_dim() const { return 1; }
  int primitive_count() const { return 0; }
  std::string primitive_name(int) const { return {}; }
  dpa::State reset(dpa::Rng&) { return {}; }
  dpa::State state() const { return {}; }
  bool available(int) const { return false; }
  bool goal_reached() const { return false; }
};
}  // namespace

TEST_CASE("The Environment concept accepts a complete type and rejects one without step", "[concepts]") {
  STATIC_REQUIRE(dpa::Environment<Corridor>);
  STATIC_REQUIRE(dpa::check_environment<Corridor>());
  STATIC_REQUIRE_FALSE(dpa::Environment<NoStep>);
  STATIC_REQUIRE_FALSE(dpa::EnvironmentStep<NoStep>);
  STATIC_REQUIRE(dpa::EnvironmentObserve<NoStep>);
}

namespace {
// A classifier with every required member, in a copyable and a move-only variant, and one with the
// optional hooks.
struct Constant {
  double p = 0.5;
  void fit(const dpa::Points&, const dpa::Labels&, dpa::Rng&) {}
  double probability(const dpa::State&) const { return p; }
  Eigen::VectorXd probabilities(const dpa::Points& X) const { return Eigen::VectorXd::Constant(X.cols(), p); }
};
struct MoveOnly : Constant {
  MoveOnly() = default;
  MoveOnly(MoveOnly&&) = default;
  MoveOnly(const MoveOnly&) = delete;
};
struct WithHooks : Constant {
  struct Settings {};
  std::vector<int> features() const { return {0}; }
  Settings settings() const { return {}; }
  Settings calibrated_settings() const { return {}; }
  void fit_with(const Settings&, const dpa::Points&, const dpa::Labels&, dpa::Rng&) {}
};
struct Builder {
  struct Model {};
  Model build(const dpa::InitiationData&, const dpa::TransitionData&, dpa::Rng&, const Model*) { return {}; }
};
struct BuilderWithoutPrevious {
  struct Model {};
  Model build(const dpa::InitiationData&, const dpa::TransitionData&, dpa::Rng&) { return {}; }
};
}  // namespace

TEST_CASE("A classifier must be copyable, and its optional hooks are recognised only when complete", "[concepts]") {
  STATIC_REQUIRE(dpa::ProbabilisticClassifier<Constant>);
  STATIC_REQUIRE(dpa::ClassifierQuery<MoveOnly>);
  STATIC_REQUIRE_FALSE(dpa::ProbabilisticClassifier<MoveOnly>);  // prototypes are copied per fit
  STATIC_REQUIRE_FALSE(dpa::ClassifierFeatures<Constant>);
  STATIC_REQUIRE(dpa::ClassifierFeatures<WithHooks>);
  STATIC_REQUIRE(dpa::ClassifierReusesSettings<WithHooks>);
  STATIC_REQUIRE(dpa::ClassifierReusesCalibration<WithHooks>);
  STATIC_REQUIRE_FALSE(dpa::ClassifierReusesSettings<Constant>);
}

TEST_CASE("ModelBuilder needs a Model type and build(initiation, transitions, rng, previous)", "[concepts]") {
  STATIC_REQUIRE(dpa::ModelBuilder<Builder>);
  STATIC_REQUIRE_FALSE(dpa::ModelBuilder<BuilderWithoutPrevious>);
  STATIC_REQUIRE_FALSE(dpa::ModelBuilder<Constant>);
  STATIC_REQUIRE(dpa::check_model_builder<Builder>());
}

TEST_CASE("The optional environment hooks are recognised by their signatures", "[concepts]") {
  struct Masked : Corridor {
    std::uint64_t available_mask() const { return 1; }
    bool one_shot(int) const { return false; }
  };
  STATIC_REQUIRE(dpa::Environment<Masked>);
  STATIC_REQUIRE(dpa::EnvironmentAvailableMask<Masked>);
  STATIC_REQUIRE(dpa::EnvironmentOneShot<Masked>);
  STATIC_REQUIRE_FALSE(dpa::EnvironmentAvailableMask<Corridor>);
  STATIC_REQUIRE_FALSE(dpa::EnvironmentOneShot<Corridor>);
}

}  // namespace test_concepts
