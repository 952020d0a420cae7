// The default Abstraction on the published Treasure Game run (skipped when the data is absent):
// structure against the reference's figures, text determinism over thread counts, groundings.
// One model is built (seed 0, 2 threads) and shared by every test case, to keep ASan runs short.
#include <dpa/abstraction/abstraction.hpp>
#include <dpa/agent/state_to_symbols.hpp>

#include <optional>
#include <set>

#include <catch2/catch.hpp>

#include <dpa/core/csv.hpp>
#include <dpa/ppddl/parser.hpp>
#include <dpa/ppddl/writer.hpp>

#include "support/reference_data.hpp"

// The file's own namespace: the layer's test files compile as one translation unit.
namespace test_reference {

namespace {

struct Reference {
  dpa::csv::Dataset data;
  dpa::Abstraction::Model model;
  std::string domain_text;
};

dpa::AbstractionConfig reference_config(int threads) {
  dpa::AbstractionConfig config;
  config.domain_name = "TreasureGame";
  config.option_names = {"go_left",  "go_right",  "up_ladder",  "down_ladder", "interact",
                         "down_left", "down_right", "jump_left", "jump_right"};
  config.threads = threads;
  return config;
}

const Reference* reference() {
  static const std::optional<Reference> built = []() -> std::optional<Reference> {
    auto dir = dpa::test::treasure_game_data();
    if (!dir) return std::nullopt;
    auto data = dpa::csv::read_dataset(*dir / "transitions.csv", *dir / "initiation.csv");
    dpa::Rng rng(0);
    auto model = dpa::Abstraction(reference_config(2)).build(data.initiation, data.transitions, rng);
    auto text = dpa::ppddl::to_text(model.domain());
    return Reference{std::move(data), std::move(model), std::move(text)};
  }();
  return built ? &*built : nullptr;
}

}  // namespace

// One test case with sections, so that ctest (one process per test case) builds the shared model once.
TEST_CASE("reference: the Treasure Game run", "[abstraction][reference]") {
  const auto* ref = reference();
  if (!ref) return;
  SECTION("partitions and factors have the published structure") {
    const auto& m = ref->model;
    const auto n = m.partitions().size();
    CHECK(n >= 35);
    CHECK(n <= 50);
    std::vector<int> per_option(9, 0);
    for (const auto& p : m.partitions()) ++per_option.at(static_cast<std::size_t>(p.option));
    CHECK(per_option == std::vector<int>{7, 8, 3, 3, 5, 5, 2, 2, 5});  // the reference partitioner's counts
    CHECK(m.report().partition.noise_dropped == 0);

    const auto& f = m.factors();
    CHECK(f.factor_of(4) == f.factor_of(5));  // key x, y
    CHECK(f.factor_of(7) == f.factor_of(8));  // treasure x, y
    std::set<int> distinct;
    for (int v : {0, 1, 2, 3, 4, 6, 7}) distinct.insert(f.factor_of(v));
    CHECK(distinct.size() == 7);  // x, y, each lever, key, bolt, treasure apart
    CHECK(f.factors() == std::vector<dpa::Mask>{{0}, {1}, {2}, {3}, {4, 5}, {6}, {7, 8}});
  }
  SECTION("symbol and action counts, probabilities and preconditions") {
    const auto& m = ref->model;
    CHECK(m.symbol_count() >= 20);
    CHECK(m.symbol_count() <= 45);
    CHECK(m.actions().size() >= 150);  // the reference domain has 372
    CHECK(m.actions().size() <= 700);
    const auto domain = m.domain();
    for (const auto& a : domain.actions) {
      REQUIRE(!a.precondition.empty());
      CHECK(a.precondition.front().predicate == "notfailed");
      double total = 0;
      for (const auto& o : a.outcomes) total += o.probability;
      CHECK(total == Approx(1.0).margin(1e-9));
    }
    // The printed probabilities sum to exactly 1: read the text back.
    const auto parsed = dpa::ppddl::parse_domain(ref->domain_text, "domain");
    REQUIRE(parsed.actions.size() == domain.actions.size());
    for (const auto& a : parsed.actions) {
      long units = 0;
      for (const auto& o : a.outcomes) units += std::lround(o.probability * 1000);
      CHECK(units == 1000);
    }
  }
  SECTION("with require_support, precondition symbols hold where their option was executed") {
    auto config = reference_config(2);
    config.grounding.require_support = true;
    dpa::Rng rng(0);
    const auto m = dpa::Abstraction(config).build(ref->data.initiation, ref->data.transitions, rng);
    CHECK(m.partitions().size() == ref->model.partitions().size());
    CHECK(m.actions().size() < ref->model.actions().size());  // measured: 79 against 326
    const auto& states = ref->data.transitions.states();
    int checked = 0;
    std::set<int> partitions_with_actions;
    for (const auto& a : m.actions()) {
      partitions_with_actions.insert(a.partition);
      const auto rows = m.partitions().at(static_cast<std::size_t>(a.partition)).rows();
      for (int s : a.precondition) {
        bool held = false;
        for (auto r : rows) held = held || m.holds(s, states.col(r));
        // The exception: no symbol of the factor holds in any start state, so none is preferred.
        bool factor_described = false;
        for (int other : m.vocabulary().on_factor(m.symbol(s).factor()))
          for (auto r : rows) factor_described = factor_described || m.holds(other, states.col(r));
        CHECK((held || !factor_described));
        ++checked;
      }
    }
    CHECK(checked > 0);
    CHECK(partitions_with_actions.size() == m.partitions().size());  // no partition left without one
  }
  SECTION("walking changes x, and picks up the key or the treasure, nothing else") {
    const auto& m = ref->model;
    const auto& f = m.factors();
    const int x = f.factor_of(0), key = f.factor_of(4), gold = f.factor_of(7);
    int walks = 0;
    for (const auto& a : m.actions()) {
      if (a.option != 0 && a.option != 1) continue;
      ++walks;
      for (const auto& o : a.outcomes) {
        if (o.failure()) {
          CHECK(o.add.empty());
          continue;
        }
        std::set<int> changed;
        for (int s : o.add) changed.insert(m.symbol(s).factor());
        for (int s : o.del) changed.insert(m.symbol(s).factor());
        CHECK(changed.count(x) == 1);
        for (int c : changed) CHECK((c == x || c == key || c == gold));
      }
    }
    CHECK(walks > 0);
  }
  SECTION("start and goal symbols hold in the states they came from") {
    const auto& m = ref->model;
    const auto& td = ref->data.transitions;
    REQUIRE(m.start_symbols().size() == m.factors().size());
    const auto starts = td.initial_states();
    for (dpa::Index e = 0; e < starts.cols(); ++e)
      for (int s : m.start_symbols()) CHECK(m.holds(s, starts.col(e)));
    REQUIRE(m.goal_symbols().has_value());
    const auto goal = *m.goal_symbols();
    CHECK(!goal.empty());
    dpa::Index goal_rows = 0, held = 0;
    for (dpa::Index r = 0; r < td.size(); ++r) {
      if (!td.goal(r)) continue;
      ++goal_rows;
      bool all = true;
      for (int s : goal) all = all && m.holds(s, td.next_state(r));
      held += all;
    }
    REQUIRE(goal_rows == 223);
    CHECK(held == goal_rows);
    // And a problem in the reference's shape comes out.
    const auto problem = dpa::ppddl::to_text(m.problem());
    CHECK_THAT(problem, Catch::StartsWith(" (define (problem p1)"));
  }
  // The agent layer's translation lives here to share the one expensive model build.
  SECTION("state to symbols: a reset state's init symbols and a goal state's goal symbols hold in them") {
    const auto& m = ref->model;
    const auto& td = ref->data.transitions;
    const dpa::agent::StateToSymbolsType<dpa::learn::PreconditionSvm> translate;
    const auto visited = dpa::agent::detail::visited_states(td);
    // init: every factor gets a symbol, and each holds in the reset state it came from
    const dpa::State start = td.initial_states().col(0);
    dpa::Rng rng(11);
    auto init = translate.translate(start, m, visited, rng, dpa::agent::SymbolScope::all_factors);
    REQUIRE(init);
    CHECK(init->symbols.size() == m.factors().size());
    CHECK(init->score > 0.5);
    for (int s : init->symbols) CHECK(m.holds(s, start));
    // goal: the end state of the first row that reached the task goal; its symbols hold there.
    // (Which variables they cover is the classifier's choice: on this data y, the levers and the
    // key's place already tell the goal ball from the rest, so the gold need not appear.)
    dpa::Index goal_row = -1;
    for (dpa::Index r = 0; r < td.size() && goal_row < 0; ++r)
      if (td.goal(r)) goal_row = r;
    REQUIRE(goal_row >= 0);
    const dpa::State goal = td.next_state(goal_row);
    auto g = translate.translate(goal, m, visited, rng);
    REQUIRE(g);
    std::string read;
    for (int v : g->classifier_mask) read += std::to_string(v) + " ";
    INFO("goal translation: classifier reads variables " << read << "; " << g->positives << " positives, epsilon "
                                                         << g->epsilon << ", " << g->symbols.size() << " symbols");
    CHECK(g->score >= translate.config().min_score);
    CHECK(!g->symbols.empty());
    for (int s : g->symbols) CHECK(m.holds(s, goal));
    // and the goal conjunction does not hold in the reset state (it is a real goal)
    bool all_at_start = true;
    for (int s : g->symbols) all_at_start = all_at_start && m.holds(s, start);
    CHECK_FALSE(all_at_start);
  }
  SECTION("the same seed gives byte-identical text with 1 and 2 threads") {
    dpa::Rng rng(0);
    auto one = dpa::Abstraction(reference_config(1)).build(ref->data.initiation, ref->data.transitions, rng);
    CHECK(dpa::ppddl::to_text(one.domain()) == ref->domain_text);
    CHECK(dpa::ppddl::to_text(one.problem()) == dpa::ppddl::to_text(ref->model.problem()));
  }
}

}  // namespace test_reference
