// Misuse: a model builder whose Model is not abstraction::SymbolicModel. It is a ModelBuilder (it
// has Model and build()), but the loop reads the model's symbols, actions and PPDDL, so
// DiscoverPlanActType refuses it with a static_assert that says which type the Model must be
// ("DiscoverPlanAct: the abstraction's Model must be abstraction::SymbolicModel<Classifier,
// Density>"). Compiled with -fsyntax-only by a ctest (tests/CMakeLists.txt); this file must not compile.
#include <dpa/agent/discover_plan_act.hpp>

struct Corridor {  // a complete Environment, so that only the builder is at fault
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

struct CountingBuilder {
  struct Model {  // the fault: a model of its own, not a SymbolicModel
    dpa::Index transitions = 0;
  };
  Model build(const dpa::InitiationData&, const dpa::TransitionData& t, dpa::Rng&, const Model*) {
    return Model{t.size()};
  }
};
static_assert(dpa::ModelBuilder<CountingBuilder>);  // the builder itself meets its contract

// sizeof needs the complete class, which instantiates it and its static_asserts.
[[maybe_unused]] constexpr auto size = sizeof(
    dpa::agent::DiscoverPlanActType<Corridor, CountingBuilder, dpa::planning::DeterminizedAStar, dpa::agent::DistanceGoalBabbling>);
