// Model fidelity (agent/fidelity.hpp) on worlds whose answers can be computed by hand: a model
// written out for a corridor of three cells, scored on data chosen so that every figure is known,
// and the loop on the switch corridor, whose model of a deterministic world must predict it.
#include <dpa/agent/fidelity.hpp>

#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>
#include <limits>
#include <vector>

#include <dpa/abstraction/operators.hpp>
#include <dpa/agent/discover_plan_act.hpp>
#include <dpa/learn/dbscan.hpp>
#include <dpa/learn/kde.hpp>

#include "abstraction/corridor.hpp"
#include "agent/switch_corridor.hpp"

// The file's own namespace: the layer's test files compile as one translation unit.
namespace test_fidelity {

namespace {

// A symbol that holds on [lo, hi] of variable 0 (log density 0 there, -inf elsewhere).
struct IntervalSymbol {
  double lo, hi;
  int factor() const { return 0; }
  double log_density_floor() const { return 0; }
  Eigen::VectorXd log_densities(const dpa::Points& X) const {
    Eigen::VectorXd out(X.cols());
    for (dpa::Index c = 0; c < X.cols(); ++c)
      out(c) = X(0, c) >= lo && X(0, c) <= hi ? 0.0 : -std::numeric_limits<double>::infinity();
    return out;
  }
};

// An outcome that moves from cell `from` to cell `to` with probability p, and a failure outcome.
dpa::abstraction::GroundedOutcome to_cell(int from, int to, double p) {
  dpa::abstraction::GroundedOutcome o;
  o.outcome = 0;
  o.probability = p;
  o.add = {to};
  o.del = {from};
  return o;
}
dpa::abstraction::GroundedOutcome failed(double p) {
  dpa::abstraction::GroundedOutcome o;
  o.probability = p;
  return o;
}

// The corridor x in {0, 0.5, 1} with one symbol per cell (0, 1, 2) and two options: right (0) and
// left (1). The model says: right from cell 0 reaches cell 1; right from cell 1 reaches cell 2 half
// the time and fails otherwise; left from cell 2 reaches cell 1. It knows nothing of left elsewhere.
struct CorridorModel {
  std::vector<IntervalSymbol> symbols{{-0.1, 0.1}, {0.4, 0.6}, {0.9, 1.1}};
  std::vector<dpa::abstraction::GroundedAction> actions_;
  struct Vocabulary {
    std::vector<int> on_factor(int) const { return {0, 1, 2}; }
  } vocabulary_;
  std::vector<int> factors_{0};

  CorridorModel() {
    using dpa::abstraction::GroundedAction;
    const auto failure = failed(0.5);
    actions_.push_back(GroundedAction{0, 0, 0, 0, {0}, 1.0, {to_cell(0, 1, 1.0)}});
    actions_.push_back(GroundedAction{1, 0, 1, 1, {1}, 0.5, {failure, to_cell(1, 2, 0.5)}});
    actions_.push_back(GroundedAction{2, 1, 2, 0, {2}, 1.0, {to_cell(2, 1, 1.0)}});
  }
  std::size_t symbol_count() const { return symbols.size(); }
  const IntervalSymbol& symbol(int id) const { return symbols[static_cast<std::size_t>(id)]; }
  const Vocabulary& vocabulary() const { return vocabulary_; }
  const std::vector<int>& factors() const { return factors_; }
  const std::vector<dpa::abstraction::GroundedAction>& actions() const { return actions_; }
  const dpa::abstraction::GroundedAction& action(std::size_t k) const { return actions_[k]; }
  dpa::OptionId option_of(std::size_t k) const { return actions_[k].option; }
};

dpa::State at(double x) { return dpa::State{{x}}; }

}  // namespace

TEST_CASE("score_model: precondition and effect figures on a corridor computed by hand", "[fidelity]") {
  const CorridorModel model;
  // Initiation: at each cell both options' feasibility. Right can start in cells 0 and 1, left in
  // cells 1 and 2. The model predicts right in cells 0 and 1 (true positives 2 of 2, no false
  // positive in cell 2) and left in cell 2 only (1 of 2 feasible, no false positive in cell 0).
  dpa::InitiationData initiation(1);
  for (double x : {0.0, 0.5, 1.0}) {
    initiation.append(at(x), 0, x < 0.9);
    initiation.append(at(x), 1, x > 0.1);
  }
  // Transitions: right 0 -> 0.5 (predicted with 1), right 0.5 -> 1 (predicted with 0.5, tied with
  // the failure: not a top-1 hit), left 1 -> 0.5 (1), left 0.5 -> 0 (the model has no left action in
  // cell 1: not grounded), right 0 -> 1 (the model gives it 0: impossible), and an option the model
  // was built without (id 2, left out).
  dpa::TransitionData transitions(1);
  transitions.append(0, at(0.0), at(0.5), -1);
  transitions.append(0, at(0.5), at(1.0), -1);
  transitions.append(1, at(1.0), at(0.5), -1);
  transitions.append(1, at(0.5), at(0.0), -1);
  transitions.append(0, at(0.0), at(1.0), -1);
  transitions.append(2, at(0.0), at(0.5), -1);
  const auto f = dpa::agent::score_model(model, initiation, transitions, 2);
  REQUIRE(f.scored);
  CHECK(f.initiation_rows == 6);
  CHECK(f.feasible_rows == 4);
  CHECK(f.feasible_predicted == 3);
  CHECK(f.infeasible_rows == 2);
  CHECK(f.infeasible_predicted == 0);
  CHECK(f.precondition_recall() == Approx(0.75));
  CHECK(f.precondition_specificity() == Approx(1.0));
  CHECK(f.precondition_balanced_accuracy() == Approx(0.875));
  CHECK(f.transitions == 5);
  CHECK(f.transitions_grounded == 4);
  CHECK(f.grounded_fraction() == Approx(0.8));
  CHECK(f.top1_hits == 2);
  CHECK(f.impossible == 1);
  CHECK(f.effect_top1_accuracy() == Approx(0.5));
  const double expected = (std::log(1.0) + std::log(0.5) + std::log(1.0) + std::log(dpa::agent::fidelity_probability_floor)) / 4;
  CHECK(f.effect_mean_log_probability() == Approx(expected));
  // The two misses: right from cell 1, whose failure ties the observed outcome, and the impossible one.
  CHECK(f.failure_favoured == 1);
  CHECK(f.other_favoured == 0);
  CHECK_FALSE(f.causes_known);  // the corridor model has no preconditions to ask
  CHECK(std::isnan(f.refused_fraction()));
}

namespace {

// The corridor model with one partition per action and a precondition that accepts an interval of x.
struct IntervalPrecondition {
  double lo, hi;
  Eigen::VectorXd probabilities(const dpa::Points& X) const {
    Eigen::VectorXd p(X.cols());
    for (dpa::Index c = 0; c < X.cols(); ++c) p(c) = X(0, c) >= lo && X(0, c) <= hi ? 0.9 : 0.1;
    return p;
  }
};
struct CorridorWithPreconditions : CorridorModel {
  struct Part {
    dpa::OptionId option;
  };
  std::vector<Part> parts{{0}, {0}, {1}};
  std::vector<IntervalPrecondition> pre;
  explicit CorridorWithPreconditions(IntervalPrecondition left)
      : pre{{-0.1, 0.1}, {0.4, 0.6}, left} {}
  const std::vector<Part>& partitions() const { return parts; }
  const IntervalPrecondition& precondition(std::size_t p) const { return pre[p]; }
};

}  // namespace

TEST_CASE("score_model: a missed feasible row is refused by the classifiers or left ungrounded", "[fidelity]") {
  static_assert(dpa::agent::detail::ExposesPreconditions<CorridorWithPreconditions>);
  static_assert(!dpa::agent::detail::ExposesPreconditions<CorridorModel>);
  // The one missed row is left in cell 1 (feasible; the model has no left action there). Left's
  // classifier either accepts cell 1 too (the grounding is what misses it) or only cell 2 (it refuses).
  dpa::InitiationData initiation(1);
  for (double x : {0.0, 0.5, 1.0}) {
    initiation.append(at(x), 0, x < 0.9);
    initiation.append(at(x), 1, x > 0.1);
  }
  const auto wide = dpa::agent::score_model(CorridorWithPreconditions({0.4, 1.1}), initiation, dpa::TransitionData(1), 2);
  CHECK(wide.causes_known);
  CHECK(wide.feasible_rows - wide.feasible_predicted == 1);
  CHECK(wide.feasible_ungrounded == 1);
  CHECK(wide.feasible_refused == 0);
  CHECK(wide.ungrounded_fraction() == Approx(0.25));  // 1 of the 4 feasible rows
  const auto narrow = dpa::agent::score_model(CorridorWithPreconditions({0.9, 1.1}), initiation, dpa::TransitionData(1), 2);
  CHECK(narrow.feasible_ungrounded == 0);
  CHECK(narrow.feasible_refused == 1);
}

TEST_CASE("score_model: the effect figures of starts the learned data never ran the option from", "[fidelity]") {
  const CorridorModel model;
  // Learned from: right run from cell 0 only. Scored: right from cell 0 (seen; predicted with 1),
  // right from cell 1 (novel; 0.5 tied with the failure: grounded, no hit), left from cell 2 (novel:
  // the learned data never ran left; predicted with 1, a hit) and left from cell 1 (novel, not grounded).
  dpa::TransitionData learned(1);
  learned.append(0, at(0.0), at(0.5), -1);
  learned.append(0, at(0.0), at(0.5), -1);
  dpa::TransitionData transitions(1);
  transitions.append(0, at(0.0), at(0.5), -1);
  transitions.append(0, at(0.5), at(1.0), -1);
  transitions.append(1, at(1.0), at(0.5), -1);
  transitions.append(1, at(0.5), at(0.0), -1);
  const auto f = dpa::agent::score_model(model, dpa::InitiationData(1), transitions, 2, &learned);
  CHECK(f.transitions_grounded == 3);
  CHECK(f.top1_hits == 2);
  CHECK(f.novel_transitions == 3);
  CHECK(f.novel_grounded == 2);
  CHECK(f.novel_top1_hits == 1);
  CHECK(f.novel_top1_accuracy() == Approx(0.5));
  CHECK(f.novel_mean_log_probability() == Approx((std::log(0.5) + std::log(1.0)) / 2));
  CHECK(f.novel_impossible == 0);
  // Without the learned data, no transition is counted novel; a learned set of another width is an error.
  CHECK(f.novel_known);
  CHECK(f.novel_grounded_fraction() == Approx(2.0 / 3));
  const auto plain = dpa::agent::score_model(model, dpa::InitiationData(1), transitions, 2);
  CHECK(!plain.novel_known);  // a hand-made model that records no starts
  CHECK(plain.novel_transitions == 0);
  CHECK(std::isnan(plain.novel_top1_accuracy()));
  CHECK(std::isnan(plain.novel_grounded_fraction()));
  const dpa::TransitionData wide(2);
  CHECK_THROWS_AS(dpa::agent::score_model(model, dpa::InitiationData(1), transitions, 2, &wide), dpa::Error);
}

TEST_CASE("score_model: a built model knows the starts its data ran each option from", "[fidelity]") {
  dpa::TransitionData td(2);
  dpa::InitiationData id(2);
  dpa::test::Corridor::generate(td, id, 30, 20, 11);
  const dpa::Abstraction abstraction(dpa::AbstractionConfig::recommended());
  dpa::Rng rng(5);
  const auto m = abstraction.build(id, td, rng);
  // Scored: "right" from cell 0 (run there in the data) and "toggle" from cell 1 (never: it cannot
  // start there, so the data never ran it there), both as the world would end them.
  dpa::TransitionData scored(2);
  scored.append(0, dpa::State{{0.1, 0.0}}, dpa::State{{0.5, 0.0}}, -1.0);
  scored.append(1, dpa::State{{0.5, 0.0}}, dpa::State{{0.5, 1.0}}, -2.0);
  const auto recorded = dpa::agent::score_model(m, dpa::InitiationData(2), scored, 2);
  const auto given = dpa::agent::score_model(m, dpa::InitiationData(2), scored, 2, &td);
  CHECK(recorded.novel_known);
  CHECK(recorded.novel_transitions == 1);
  CHECK(given.novel_transitions == 1);
  CHECK(recorded.novel_grounded == given.novel_grounded);
  CHECK(recorded.novel_top1_hits == given.novel_top1_hits);
  auto sorted_symbols = [&](const dpa::State& x) {
    auto s = m.symbols_of(x);
    std::sort(s.begin(), s.end());
    return s;
  };
  CHECK(m.executed_from(0, sorted_symbols(dpa::State{{0.1, 0.0}})));
  CHECK(!m.executed_from(1, sorted_symbols(dpa::State{{0.5, 0.0}})));
  CHECK(!m.executed_from(7, {}));  // an option the model does not know
}

TEST_CASE("score_model: the actions of one option's partitions predict together, their masses added", "[fidelity]") {
  using dpa::abstraction::GroundedAction;
  CorridorModel model;
  // Right from cell 1 follows one partition to cell 2 (0.7 of its executions) and another back to
  // cell 0 (0.3); each action fails where the other partition's effect happens. Right from cell 0
  // has two actions that each claim certainty (classifier scores of overlapping partitions): their
  // masses sum to 2 and are scaled to 0.5 each.
  model.actions_ = {GroundedAction{0, 0, 0, 0, {0}, 1.0, {to_cell(0, 1, 1.0)}},
                    GroundedAction{1, 0, 3, 3, {0}, 1.0, {to_cell(0, 2, 1.0)}},
                    GroundedAction{2, 0, 1, 1, {1}, 0.7, {failed(0.3), to_cell(1, 2, 0.7)}},
                    GroundedAction{3, 0, 2, 2, {1}, 0.3, {failed(0.7), to_cell(1, 0, 0.3)}}};
  dpa::TransitionData transitions(1);
  transitions.append(0, at(0.5), at(1.0), -1);  // 0.7, above 0.3 and a failure of 0: a hit
  transitions.append(0, at(0.5), at(0.0), -1);  // 0.3: not the most likely
  transitions.append(0, at(0.0), at(0.5), -1);  // 0.5, tied with cell 2: not a hit
  const auto f = dpa::agent::score_model(model, dpa::InitiationData(1), transitions, 1);
  CHECK(f.transitions_grounded == 3);
  CHECK(f.top1_hits == 1);
  CHECK(f.impossible == 0);
  CHECK(f.other_favoured == 2);  // cell 2 for the second, cell 2 tied for the third
  CHECK(f.failure_favoured == 0);
  CHECK(f.effect_mean_log_probability() == Approx((std::log(0.7) + std::log(0.3) + std::log(0.5)) / 3));
}

TEST_CASE("score_model: a figure without data is NaN, not a number that looks measured", "[fidelity]") {
  const CorridorModel model;
  const auto f = dpa::agent::score_model(model, dpa::InitiationData(1), dpa::TransitionData(1), 2);
  CHECK(f.scored);
  CHECK(std::isnan(f.precondition_balanced_accuracy()));
  CHECK(std::isnan(f.effect_top1_accuracy()));
  CHECK(std::isnan(f.effect_mean_log_probability()));
  CHECK(std::isnan(dpa::agent::ExplorationReach{}.reached_fraction()));
}

TEST_CASE("score_model: states in two dimensions must agree", "[fidelity]") {
  const CorridorModel model;
  dpa::InitiationData initiation(2);
  initiation.append(dpa::State{{0.0, 0.0}}, 0, true);
  dpa::TransitionData transitions(1);
  transitions.append(0, at(0.0), at(0.5), -1);
  CHECK_THROWS_AS(dpa::agent::score_model(model, initiation, transitions, 2), dpa::Error);
}

namespace {

using KnnAbstraction = dpa::AbstractionType<dpa::test::KnnClassifier, dpa::learn::GaussianKde, dpa::learn::Dbscan>;
using Loop = dpa::agent::DiscoverPlanActType<dpa::test::SwitchCorridor, KnnAbstraction, dpa::planning::DeterminizedAStar,
                                             dpa::agent::DistanceGoalBabbling>;

}  // namespace

TEST_CASE("The loop scores each cycle's model on the next cycle's data; a deterministic world is predicted", "[fidelity]") {
  const auto c = dpa::test::small_loop_config();
  dpa::test::KnnClassifier target;
  target.k = 1;
  Loop loop(dpa::test::SwitchCorridor{}, KnnAbstraction{}, dpa::planning::DeterminizedAStar{},
            dpa::agent::DistanceGoalBabbling{}, c, target);
  dpa::Rng rng(17);
  const auto reports = loop.run(6, rng);
  CHECK_FALSE(reports.front().fidelity.scored);  // no model before the first cycle
  for (std::size_t k = 1; k < reports.size(); ++k) {
    const auto& f = reports[k].fidelity;
    INFO("cycle " << k + 1);
    REQUIRE(f.scored);
    // Every new row of the options the last model knew is scored.
    CHECK(f.initiation_rows > 0);
    CHECK(f.transitions > 0);
    CHECK(f.transitions <= static_cast<dpa::Index>(reports[k].new_transitions));
    // The loop's model can be asked why: each missed feasible row has exactly one cause, and each
    // top-1 miss one kind.
    CHECK(f.causes_known);
    CHECK(f.feasible_refused + f.feasible_ungrounded == f.feasible_rows - f.feasible_predicted);
    CHECK(f.impossible + f.failure_favoured + f.other_favoured == f.transitions_grounded - f.top1_hits);
  }
  // By the last cycle the corridor's ten states are all known and every option is deterministic.
  const auto& last = reports.back();
  CHECK(last.fidelity.precondition_balanced_accuracy() == Approx(1.0));
  CHECK(last.fidelity.grounded_fraction() == Approx(1.0));
  CHECK(last.fidelity.effect_top1_accuracy() == Approx(1.0));
  CHECK(last.fidelity.impossible == 0);
  // ω^EX of the cycle before was replayed in each collection episode and reached its target.
  REQUIRE_FALSE(reports[last.cycle - 1].exploration_plan.empty());
  CHECK(last.reach.replays == c.collect.episodes);
  CHECK(last.reach.reached == last.reach.replays);
  CHECK(last.reach.mean_distance() > 0);
  CHECK(last.reach.target_distance > 0);
  // The deterministic world is what the model says: its plan probability is the observed fraction.
  REQUIRE(last.task_plan_found);
  // Its options add no branch there either: every outcome is the planned one.
  CHECK(last.task_option_probability == Approx(last.task_plan_probability));
  CHECK(last.calibration_error() == Approx(std::abs(last.task_option_probability - last.success_rate())));
}

}  // namespace test_fidelity
