// Misuse: a goal selector without select(). DiscoverPlanActType refuses it with a static_assert
// that names the member ("GoalSelector: missing `std::optional<State> select(const Experience&,
// Rng&)`"). Compiled with -fsyntax-only by a ctest (tests/CMakeLists.txt); this file must not compile.
#include <dpa/agent/discover_plan_act.hpp>

struct Corridor {  // a complete Environment, so that only the selector is at fault
  int x = 0;
  dpa::Index state_dim() const { return 1; }
  int primitive_count() const { return 2; }
  std::string primitive_name(int i) const { return i == 0 ? "left" : "right"; }
  dpa::State reset(dpa::Rng&) { x = 0; return state(); }
  dpa::State state() const { return dpa::State::Constant(1, x / 3.0); }
  bool available(int i) const { return i == 0 ? x > 0 : x < 3; }
  dpa::Scalar step(int i, dpa::Rng&) { x += i == 0 ? -1 : 1; return -1; }
  bool goal_reached() const { return x == 3; }
};

struct NoSelectSelector {
  // the fault: `choose` instead of `std::optional<dpa::State> select(const Experience&, dpa::Rng&)`
  std::optional<dpa::State> choose(const dpa::agent::Experience&, dpa::Rng&) { return std::nullopt; }
};

// sizeof needs the complete class, which instantiates it and its static_asserts.
[[maybe_unused]] constexpr auto size =
    sizeof(dpa::agent::DiscoverPlanActType<Corridor, dpa::Abstraction, dpa::planning::DeterminizedAStar, NoSelectSelector>);
