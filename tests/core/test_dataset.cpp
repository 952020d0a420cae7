#include <dpa/core/dataset.hpp>

#include <catch2/catch.hpp>

// The file's own namespace: the layer's test files compile as one translation unit.
namespace test_dataset {

using dpa::Index;
using dpa::State;

namespace {
State vec(std::initializer_list<double> v) {
  State s(static_cast<Index>(v.size()));
  Index i = 0;
  for (double x : v) s(i++) = x;
  return s;
}
}  // namespace

TEST_CASE("changed_variables uses an absolute tolerance", "[dataset]") {
  auto s = vec({0.5, 0.5, 0.5});
  CHECK(dpa::changed_variables(s, vec({0.5 + 1e-9, 0.6, 0.5})) == dpa::Mask{1});
  CHECK(dpa::changed_variables(s, vec({0.5 + 1e-9, 0.6, 0.5}), 0.0) == dpa::Mask{0, 1});
  CHECK(dpa::changed_variables(s, vec({0.4, 0.5, 0.7})) == dpa::Mask{0, 2});
  CHECK(dpa::changed_variables(s, s).empty());
}

TEST_CASE("TransitionData appends rows, masks, rows per option and episodes", "[dataset]") {
  dpa::TransitionData data(2);
  data.append(0, vec({0, 0}), vec({1, 0}), -1.0, 7);
  data.append(1, vec({1, 0}), vec({1, 1}), -2.0, 7, true, false, std::vector<dpa::OptionId>{0, 1});
  data.append(0, vec({5, 5}), vec({6, 5}), -3.0, 8, false, true);
  REQUIRE(data.size() == 3);
  CHECK(data.state_dim() == 2);
  CHECK(data.mask(0) == dpa::Mask{0});
  CHECK(data.mask(1) == dpa::Mask{1});
  CHECK(data.mask_id(2) == data.mask_id(0));
  CHECK(data.distinct_masks().size() == 2);
  auto rows0 = data.rows_of(0);
  CHECK(std::vector<Index>(rows0.begin(), rows0.end()) == std::vector<Index>{0, 2});
  CHECK(data.rows_of(5).empty());
  CHECK(data.option_ids() == std::vector<dpa::OptionId>{0, 1});
  CHECK(data.next_options(1).size() == 2);
  CHECK(data.next_options(0).empty());
  CHECK(data.goal(2));
  CHECK(data.done(1));
  REQUIRE(data.initial_states().cols() == 2);  // episodes 7 and 8 start at their first pre-state
  CHECK(data.initial_states().col(1) == vec({5, 5}));
  CHECK(data.states().cols() == 3);
  CHECK(dpa::gather_columns(data.next_states(), data.rows_of(0)).col(1) == vec({6, 5}));
}

TEST_CASE("TransitionData keeps an explicit reset state and merges datasets", "[dataset]") {
  dpa::TransitionData a(1), b(1);
  a.begin_episode(0, vec({0.25}));
  a.append(0, vec({0.5}), vec({0.75}), -1, 0);  // recorded after a plan: the reset state is not this row's
  b.append(1, vec({0.1}), vec({0.2}), -1, 3);
  b.begin_episode(4, vec({0.9}));
  b.append(1, vec({0.8}), vec({0.7}), -1, 4);
  CHECK(a.initial_states().col(0) == vec({0.25}));
  a.append(b);
  REQUIRE(a.size() == 3);
  REQUIRE(a.initial_states().cols() == 3);
  CHECK(a.initial_states()(0, 1) == 0.1);
  CHECK(a.initial_states()(0, 2) == 0.9);
  CHECK(a.initial_state_episodes()[2] == 4);
  CHECK(a.rows_of(1).size() == 2);
}

TEST_CASE("Datasets reject bad rows with messages that name the fault", "[dataset]") {
  dpa::TransitionData data(2);
  CHECK_THROWS_WITH(data.append(0, vec({0}), vec({1, 0}), 0.0), Catch::Contains("dimension 1"));
  CHECK_THROWS_WITH(data.append(0, vec({NAN, 0}), vec({1, 0}), 0.0), Catch::Contains("NaN"));
  CHECK_THROWS_WITH(data.append(-1, vec({0, 0}), vec({1, 0}), 0.0), Catch::Contains("negative"));
  CHECK_THROWS_WITH(data.append(0, vec({0, 0}), vec({1, 0}), INFINITY), Catch::Contains("reward"));
  CHECK_THROWS_AS(dpa::TransitionData(2, -1.0), dpa::Error);
  CHECK(data.empty());

  dpa::InitiationData init(3);
  CHECK_THROWS_WITH(init.append(vec({0, 0}), 0, true), Catch::Contains("dimension 2"));
  std::vector<dpa::OptionId> options{0, 1};
  std::vector<std::uint8_t> flags{1};
  CHECK_THROWS_WITH(init.append(dpa::Points::Zero(3, 2), options, flags), Catch::Contains("feasibility"));
}

TEST_CASE("InitiationData appends rows and blocks", "[dataset]") {
  dpa::InitiationData init(2);
  init.append(vec({0, 1}), 3, true);
  std::vector<dpa::OptionId> options{3, 4};
  std::vector<std::uint8_t> flags{0, 1};
  init.append(dpa::Points::Ones(2, 2), options, flags);
  REQUIRE(init.size() == 3);
  CHECK(init.rows_of(3).size() == 2);
  CHECK(init.rows_of(4)[0] == 2);
  CHECK(!init.feasible(1));
  CHECK(init.feasible(2));
  CHECK(init.state(0) == vec({0, 1}));
  dpa::InitiationData more(2);
  more.append(init);
  more.append(init);
  CHECK(more.size() == 6);
  CHECK(more.rows_of(4).size() == 2);
}

}  // namespace test_dataset
