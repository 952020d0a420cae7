#include <dpa/core/concepts.hpp>

#include <catch2/catch.hpp>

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
