// Reusing precondition settings across builds (PreconditionConfig::reuse_growth): the loop rebuilds
// its model on data that only grows, and a partition that continues one of the previous build's is
// fitted with that one's variables and (C, gamma) while its data grew by at most the bound.
#include <dpa/abstraction/abstraction.hpp>

#include <catch2/catch.hpp>

#include <dpa/ppddl/writer.hpp>

#include "corridor.hpp"

// The file's own namespace: the layer's test files compile as one translation unit.
namespace test_reuse {

namespace {
using dpa::Index;
using dpa::abstraction::Partition;
using dpa::abstraction::PartitionOutcome;

struct Data {
  dpa::TransitionData td{2};
  dpa::InitiationData id{2};
};
Data corridor(int episodes, std::uint64_t seed = 11) {
  Data d;
  dpa::test::Corridor::generate(d.td, d.id, episodes, 20, seed);
  return d;
}
dpa::Abstraction with_growth(double growth) {
  dpa::AbstractionConfig config;
  config.precondition.reuse_growth = growth;
  return dpa::Abstraction(config);
}
// The previous build's partition with the same option and index (the corridor's are stable).
std::size_t same_partition(const dpa::Abstraction::Model& m, const Partition& p) {
  for (std::size_t j = 0; j < m.partitions().size(); ++j)
    if (m.partitions()[j].option == p.option && m.partitions()[j].index == p.index) return j;
  FAIL("no partition of option " << p.option << " index " << p.index);
  return 0;
}
Partition partition_of(dpa::OptionId option, std::vector<Index> rows) {
  Partition p;
  p.option = option;
  p.outcomes.push_back(PartitionOutcome{});
  p.outcomes[0].rows = std::move(rows);
  return p;
}
}  // namespace

TEST_CASE("reuse: continued_partition matches by shared rows of the old data", "[abstraction][reuse]") {
  using dpa::abstraction::continued_partition;
  const std::vector<Partition> before{partition_of(0, {0, 1, 2, 3}), partition_of(0, {4, 5, 6, 7, 8, 9, 10, 11, 12, 13}),
                                      partition_of(1, {14, 15})};
  // All old rows of partition 1 plus new rows (>= 20): continues it.
  CHECK(continued_partition(partition_of(0, {4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 20, 21}), before, 20, 0.95) == 1u);
  // Half of partition 1: it was split, so nothing continues it.
  CHECK_FALSE(continued_partition(partition_of(0, {4, 5, 6, 7, 8, 20}), before, 20, 0.95).has_value());
  // Partitions 0 and 1 merged: neither is most of the new one's old rows.
  CHECK_FALSE(continued_partition(partition_of(0, {0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13}), before, 20, 0.95));
  // The same rows under another option, and a partition made of new rows only.
  CHECK_FALSE(continued_partition(partition_of(2, {14, 15}), before, 20, 0.95).has_value());
  CHECK_FALSE(continued_partition(partition_of(0, {20, 21, 22}), before, 20, 0.95).has_value());
  // A looser overlap accepts the split one.
  CHECK(continued_partition(partition_of(0, {4, 5, 6, 7, 8, 20}), before, 20, 0.5) == 1u);
}

TEST_CASE("reuse: a partition that grew within the bound is fitted with the previous settings", "[abstraction][reuse]") {
  const Data small = corridor(100), large = corridor(115);
  // The larger data set begins with the smaller one (one random stream across episodes).
  REQUIRE(large.td.size() > small.td.size());
  for (Index r = 0; r < small.td.size(); ++r) REQUIRE(large.td.state(r) == small.td.state(r));

  const auto abstraction = with_growth(0.25);
  dpa::Rng rng(5);
  const auto before = abstraction.build(small.id, small.td, rng);
  CHECK(before.report().preconditions_reused == 0);
  CHECK(before.transitions_seen() == small.td.size());

  dpa::Rng rng2(6);
  const auto after = abstraction.build(large.id, large.td, rng2, &before);
  int reused = 0, learned = 0;
  for (std::size_t k = 0; k < after.partitions().size(); ++k) {
    const auto& p = after.precondition(k);
    if (p.is_always()) continue;
    ++learned;
    if (!p.reused_settings()) continue;
    ++reused;
    const auto& was = before.precondition(same_partition(before, after.partitions()[k]));
    CHECK(p.mask() == was.mask());
    CHECK(p.classifier()->c() == was.classifier()->c());
    CHECK(p.classifier()->gamma() == was.classifier()->gamma());
    // The search origin is carried, so the next build measures growth from the search, not from here.
    CHECK(p.searched_positives() == was.searched_positives());
    CHECK(p.searched_negatives() == was.searched_negatives());
    CHECK(p.positives() > was.positives());  // refitted on the new data
  }
  REQUIRE(learned > 0);
  CHECK(reused == learned);  // 15% more episodes: every learned precondition is within 25%
  CHECK(after.report().preconditions_reused == reused);
  // The precondition tasks' time goes to what they did: all refits here, all searches before.
  CHECK(after.report().seconds.precondition_refit > 0);
  CHECK(after.report().seconds.precondition_kept == 0);
  CHECK(before.report().seconds.precondition_refit == 0);
  CHECK(before.report().seconds.precondition_searched > 0);

  // The same model as a search would give, where it matters: the corridor's actions.
  dpa::Rng rng3(6);
  const auto fresh = abstraction.build(large.id, large.td, rng3);
  CHECK(fresh.report().preconditions_reused == 0);
  CHECK(after.actions().size() == fresh.actions().size());

  // A bound below the growth searches again.
  dpa::Rng rng4(6);
  CHECK(with_growth(0.01).build(large.id, large.td, rng4, &before).report().preconditions_reused == 0);

  // With reuse_sigmoid a reused precondition keeps the previous calibration too; without it the
  // sigmoid is refitted on the new data's folds and differs.
  auto config = dpa::AbstractionConfig{};
  config.precondition.reuse_growth = 0.25;
  config.precondition.reuse_sigmoid = true;
  dpa::Rng rng5(6);
  const auto kept = dpa::Abstraction(config).build(large.id, large.td, rng5, &before);
  CHECK(kept.report().preconditions_reused == reused);
  int same_sigmoid = 0, refitted_same = 0;
  for (std::size_t k = 0; k < kept.partitions().size(); ++k) {
    const auto& p = kept.precondition(k);
    if (!p.reused_settings()) continue;
    const auto was = before.precondition(same_partition(before, kept.partitions()[k])).classifier()->calibrated_settings();
    const auto now = p.classifier()->calibrated_settings();
    same_sigmoid += now.platt_a == was.platt_a && now.platt_b == was.platt_b;
    const auto refit = after.precondition(k).classifier()->calibrated_settings();
    refitted_same += refit.platt_a == was.platt_a && refit.platt_b == was.platt_b;
  }
  CHECK(same_sigmoid == reused);
  CHECK(refitted_same == 0);
  CHECK(kept.actions().size() == fresh.actions().size());
}

TEST_CASE("reuse: off by default, and a previous model of other data is an error", "[abstraction][reuse]") {
  const Data small = corridor(100), large = corridor(115);
  dpa::Rng rng(5);
  const auto before = with_growth(0.25).build(small.id, small.td, rng);

  // Off: the previous model is ignored and the text is that of a build without it.
  const dpa::Abstraction off;
  dpa::Rng a(6), b(6);
  const auto with_previous = off.build(large.id, large.td, a, &before);
  const auto without = off.build(large.id, large.td, b);
  CHECK(with_previous.report().preconditions_reused == 0);
  CHECK(dpa::ppddl::to_text(with_previous.domain()) == dpa::ppddl::to_text(without.domain()));

  const Data other = corridor(115, 12);
  dpa::Rng c(6);
  CHECK_THROWS_WITH(with_growth(0.25).build(other.id, other.td, c, &before),
                    Catch::Contains("not the first rows") && Catch::Contains(std::to_string(small.td.size())));
  // Nor is the same transitions with other initiation rows.
  dpa::Rng e(6);
  CHECK_THROWS_WITH(with_growth(0.25).build(other.id, large.td, e, &before),
                    Catch::Contains("initiation rows are not the first rows"));
  // Less data than the previous model's is not a continuation either.
  const Data fewer = corridor(50);
  dpa::Rng d(6);
  CHECK_THROWS_WITH(with_growth(0.25).build(fewer.id, fewer.td, d, &before), Catch::Contains("not the first rows"));

  dpa::AbstractionConfig bad;
  bad.precondition.reuse_growth = -0.5;
  CHECK_THROWS_WITH(dpa::Abstraction(bad), Catch::Contains("reuse_growth -0.5"));
  bad.precondition.reuse_growth = 0.2;
  bad.precondition.reuse_overlap = 0;
  CHECK_THROWS_WITH(dpa::Abstraction(bad), Catch::Contains("reuse_overlap 0"));
  dpa::AbstractionConfig sigmoid_only;
  sigmoid_only.precondition.reuse_sigmoid = true;
  CHECK_THROWS_WITH(dpa::Abstraction(sigmoid_only), Catch::Contains("reuse_sigmoid needs reuse_growth"));
}

namespace {
// One option on a line: starts at x (transitions to x + 0.01) and infeasible initiation rows at x.
void add_start(dpa::TransitionData& t, double x) {
  t.append(0, dpa::State::Constant(1, x), dpa::State::Constant(1, x + 0.01), 0.0);
}
void add_infeasible(dpa::InitiationData& d, double x) { d.append(dpa::State::Constant(1, x), 0, false); }
}  // namespace

TEST_CASE("reuse: a precondition is kept only where it labels the new data right", "[abstraction][reuse]") {
  using dpa::abstraction::learn_precondition;
  using Classifier = dpa::test::KnnClassifier;
  dpa::abstraction::PreconditionConfig config;
  config.keep_agreement = 0.99;
  // The old data: ten starts in [0, 0.09], ten infeasible states in [0.8, 0.89].
  dpa::TransitionData t(1);
  dpa::InitiationData init(1);
  for (int k = 0; k < 10; ++k) add_start(t, 0.01 * k), add_infeasible(init, 0.8 + 0.01 * k);
  std::vector<Index> old_rows(10);
  for (Index k = 0; k < 10; ++k) old_rows[static_cast<std::size_t>(k)] = k;
  const std::vector<Partition> old_part{partition_of(0, old_rows)};
  dpa::Rng rng(1);
  const auto before = learn_precondition(t, init, old_part, 0, Classifier{}, config, rng);
  REQUIRE_FALSE(before.kept());
  REQUIRE(before.positives() == 10);

  SECTION("new data where the old classifier already says so: kept as it is") {
    for (int k = 0; k < 10; ++k) add_start(t, 0.1 + 0.01 * k), add_infeasible(init, 0.9 + 0.01 * k);
    std::vector<Index> rows(20);
    for (Index k = 0; k < 20; ++k) rows[static_cast<std::size_t>(k)] = k;
    const std::vector<Partition> now{partition_of(0, rows)};
    dpa::Rng r(2);
    const auto after = learn_precondition(t, init, now, 0, Classifier{}, config, r, {&before, &old_part[0], 10, 10});
    CHECK(after.kept());
    CHECK(after.positives() == 10);  // the old fit's training set, not refitted on 20
    CHECK(after.classifier()->X.cols() == before.classifier()->X.cols());
    // Off: the same data is fitted again.
    auto off = config;
    off.keep_agreement = 0;
    dpa::Rng r2(2);
    const auto refit = learn_precondition(t, init, now, 0, Classifier{}, off, r2, {&before, &old_part[0], 10, 10});
    CHECK_FALSE(refit.kept());
    CHECK(refit.positives() == 20);
  }
  SECTION("new starts beside the infeasible ones, which the old classifier rejects: fitted again") {
    for (int k = 0; k < 10; ++k) add_start(t, 0.7 + 0.005 * k);
    std::vector<Index> rows(20);
    for (Index k = 0; k < 20; ++k) rows[static_cast<std::size_t>(k)] = k;
    const std::vector<Partition> now{partition_of(0, rows)};
    dpa::Rng r(2);
    const auto after = learn_precondition(t, init, now, 0, Classifier{}, config, r, {&before, &old_part[0], 10, 10});
    CHECK_FALSE(after.kept());
    CHECK(after.positives() == 20);
    CHECK(after.probability(dpa::State::Constant(1, 0.72)) > 0.5);
    CHECK(before.probability(dpa::State::Constant(1, 0.72)) < 0.5);
  }
  SECTION("rows that moved out of the partition count as new negatives") {
    // The old partition's last five rows now belong to a sibling partition: the old classifier
    // accepts them, so it disagrees with half of the negatives it has not seen.
    const std::vector<Partition> now{partition_of(0, {0, 1, 2, 3, 4}), partition_of(0, {5, 6, 7, 8, 9})};
    dpa::Rng r(2);
    const auto after = learn_precondition(t, init, now, 0, Classifier{}, config, r, {&before, &old_part[0], 10, 10});
    CHECK_FALSE(after.kept());
  }
}

TEST_CASE("reuse: keep_agreement is checked", "[abstraction][reuse]") {
  dpa::AbstractionConfig bad;
  bad.precondition.keep_agreement = 1.5;
  CHECK_THROWS_WITH(dpa::Abstraction(bad), Catch::Contains("keep_agreement 1.5"));
  bad.precondition.keep_agreement = 0.9;
  bad.precondition.keep_check_rows = 0;
  CHECK_THROWS_WITH(dpa::Abstraction(bad), Catch::Contains("keep_check_rows 0"));
}

}  // namespace test_reuse
