// PreconditionConfig::separate_feasibility: whether an option can start is learned from all its
// initiation rows, apart from which of its partitions follows, and a precondition is the product.
#include <dpa/abstraction/abstraction.hpp>
#include <dpa/abstraction/describe.hpp>

#include <catch2/catch.hpp>

#include "corridor.hpp"

// The file's own namespace: the layer's test files compile as one translation unit.
namespace test_feasibility {

namespace {
using dpa::Index;
using dpa::State;
using dpa::abstraction::Partition;
using dpa::abstraction::PartitionOutcome;
using dpa::abstraction::PreconditionConfig;
using Knn = dpa::test::KnnClassifier;

Partition partition_of(Index index, std::vector<Index> rows) {
  Partition p;
  p.option = 0;
  p.index = index;
  p.outcomes.push_back(PartitionOutcome{});
  p.outcomes[0].rows = std::move(rows);
  return p;
}

// One variable x. Option 0 ran three times from x = 0.1 (partition A, rows 0-2) and three times from
// x = 0.5 (partition B, rows 3-5). It could start at 0.1, 0.5 and 0.75 (never run there) and not
// at 0.9, three initiation rows each.
struct Line {
  dpa::TransitionData td{1};
  dpa::InitiationData id{1};
  std::vector<Partition> parts;
  Line() {
    td.begin_episode(0, State{{0.1}});
    for (double x : {0.1, 0.1, 0.1, 0.5, 0.5, 0.5}) td.append(0, State{{x}}, State{{x + 0.05}}, -1.0, 0, false, false);
    for (double x : {0.1, 0.5, 0.75, 0.9})
      for (int k = 0; k < 3; ++k) id.append(State{{x}}, 0, x < 0.8);
    parts = {partition_of(0, {0, 1, 2}), partition_of(1, {3, 4, 5})};
  }
};

double at(const dpa::abstraction::Precondition<Knn>& p, double x) { return p.probability(State{{x}}); }

}  // namespace

TEST_CASE("feasibility: a feasible state the option never ran from is accepted by the partition that would follow",
          "[abstraction][feasibility]") {
  const Line line;
  const Knn one{1};  // the nearest training point decides: every figure below follows from the data
  dpa::Rng rng(3);
  PreconditionConfig joint;  // the reference: infeasible rows and the sibling's starts are both negatives
  const auto a = dpa::abstraction::learn_precondition(line.td, line.id, std::span<const Partition>(line.parts), 0, one,
                                                      joint, rng);
  const auto b = dpa::abstraction::learn_precondition(line.td, line.id, std::span<const Partition>(line.parts), 1, one,
                                                      joint, rng);
  CHECK(a.negatives() == 6);  // 0.9 x 3 and B's starts
  // At 0.75 the nearest point either classifier was shown is the infeasible 0.9: both refuse.
  CHECK(at(a, 0.75) == 0.0);
  CHECK(at(b, 0.75) == 0.0);

  PreconditionConfig apart;
  apart.separate_feasibility = true;
  const auto own_a = dpa::abstraction::learn_precondition(line.td, line.id, std::span<const Partition>(line.parts), 0,
                                                          one, apart, rng);
  auto own_b = dpa::abstraction::learn_precondition(line.td, line.id, std::span<const Partition>(line.parts), 1, one,
                                                    apart, rng);
  CHECK(own_a.positives() == 3);
  CHECK(own_a.negatives() == 3);  // B's starts only: the infeasible rows are the feasibility's
  const auto f = dpa::abstraction::learn_feasibility(line.td, line.id, 0, one, apart, rng);
  CHECK(f.positives() == 9);
  CHECK(f.negatives() == 3);
  CHECK(at(f, 0.75) == 1.0);
  CHECK(at(f, 0.9) == 0.0);

  own_b.set_feasibility(std::make_shared<const dpa::abstraction::Precondition<Knn>>(f));
  CHECK(own_b.feasibility() != nullptr);
  CHECK(at(own_b, 0.75) == 1.0);  // feasible there, and B's start is the nearest start
  CHECK(at(own_b, 0.9) == 0.0);   // B's start is nearest, but the option cannot start there
  CHECK(at(own_b, 0.1) == 0.0);   // A's start
  const dpa::Points xs{{0.1, 0.5, 0.75, 0.9}};
  const Eigen::VectorXd joint_p = own_b.probabilities(xs), own_p = own_b.own_probabilities(xs);
  CHECK(joint_p(2) == 1.0);
  CHECK(own_p(3) == 1.0);  // the partition's own classifier alone would accept 0.9
  CHECK(joint_p(3) == 0.0);
}

TEST_CASE("feasibility: every partition's precondition includes its option's, and a saved model keeps it",
          "[abstraction][feasibility]") {
  dpa::TransitionData td(2);
  dpa::InitiationData id(2);
  dpa::test::Corridor::generate(td, id, 30, 20, 11);
  auto config = dpa::AbstractionConfig::recommended();
  config.precondition.separate_feasibility = true;
  const dpa::Abstraction abstraction(config);
  dpa::Rng rng(5);
  const auto m = abstraction.build(id, td, rng);
  REQUIRE(m.partitions().size() >= 2);
  // Option 0 "right" cannot start in cell 1 with the door closed: its feasibility is learned. Each
  // partition's precondition points at its option's and multiplies it.
  const auto* right = m.feasibility(0);
  REQUIRE(right != nullptr);
  CHECK(right->negatives() > 0);
  const dpa::Points probe{{0.1, 0.5, 0.5, 0.9}, {0.0, 0.0, 1.0, 1.0}};
  for (std::size_t k = 0; k < m.partitions().size(); ++k) {
    const auto& p = m.precondition(k);
    CHECK(p.feasibility() == m.feasibility(m.partitions()[k].option));
    if (!p.feasibility()) continue;
    const Eigen::VectorXd joint = p.probabilities(probe);
    const Eigen::VectorXd product = p.own_probabilities(probe).cwiseProduct(p.feasibility()->probabilities(probe));
    CHECK(joint.isApprox(product));
  }
  CHECK(right->probabilities(probe)(1) < 0.5);  // cell 1, door closed
  CHECK(right->probabilities(probe)(2) > 0.5);  // cell 1, door open

  dpa::ArchiveWriter out;
  abstraction.save_model(m, out);
  const std::string bytes = out.take();
  dpa::ArchiveReader in(bytes, "model");
  const auto restored = abstraction.restore_model(in);
  CHECK(in.done());
  REQUIRE(restored.feasibility(0) != nullptr);
  for (std::size_t k = 0; k < m.partitions().size(); ++k) {
    CHECK(restored.precondition(k).mask() == m.precondition(k).mask());
    CHECK(restored.precondition(k).probabilities(probe).isApprox(m.precondition(k).probabilities(probe)));
  }
  CHECK(restored.domain() == m.domain());
  CHECK(dpa::abstraction::describe_model(m).find("feasibility option 0 ") != std::string::npos);
}

TEST_CASE("feasibility: a rebuild on grown data keeps an option's feasibility that labels the new rows right",
          "[abstraction][feasibility][reuse]") {
  dpa::TransitionData td(2), more(2);
  dpa::InitiationData id(2), more_id(2);
  dpa::test::Corridor::generate(td, id, 30, 20, 11);
  dpa::test::Corridor::generate(more, more_id, 36, 20, 11);  // the same 30 episodes and 6 more
  auto config = dpa::AbstractionConfig::recommended();
  config.precondition.separate_feasibility = true;
  const dpa::Abstraction abstraction(config);
  dpa::Rng rng(5);
  const auto first = abstraction.build(id, td, rng);
  const auto second = abstraction.build(more_id, more, rng, &first);
  // The corridor's cells are points: the 6 new episodes revisit the states the first build saw.
  CHECK(second.report().feasibility_kept == 2);
  REQUIRE(second.feasibility(0) != nullptr);
  CHECK(second.feasibility(0)->kept());
  const dpa::Points probe{{0.1, 0.5, 0.5, 0.9}, {0.0, 0.0, 1.0, 1.0}};
  CHECK(second.feasibility(0)->probabilities(probe).isApprox(first.feasibility(0)->probabilities(probe)));
  // Without keep_agreement every build fits them again.
  auto refit = config;
  refit.precondition.keep_agreement = 0;
  const dpa::Abstraction again(refit);
  const auto third = again.build(more_id, more, rng, &first);
  CHECK(third.report().feasibility_kept == 0);
  CHECK(!third.feasibility(0)->kept());
}

}  // namespace test_feasibility
