#include <dpa/abstraction/abstraction.hpp>
#include <dpa/abstraction/partition.hpp>
#include <dpa/learn/dbscan.hpp>

#include <catch2/catch.hpp>

#include "corridor.hpp"

// The file's own namespace: the layer's test files compile as one translation unit.
namespace test_partition {

using dpa::Index;
using dpa::State;
using dpa::abstraction::partition_option;
using dpa::abstraction::PartitionStats;

namespace {

// n transitions of `option` from `from` to `to`, with a tiny deterministic jitter on the start x so
// that the rows are not all identical.
void add_rows(dpa::TransitionData& td, dpa::OptionId option, State from, State to, int n, double reward = -1) {
  for (int i = 0; i < n; ++i) {
    State s = from;
    s(0) += 0.001 * (i % 3);
    State t = to;
    t(0) += 0.001 * (i % 3);
    td.append(option, s, t, reward);
  }
}

}  // namespace

TEST_CASE("partition: the corridor splits into one partition per start region and effect", "[abstraction][partition]") {
  dpa::TransitionData td;
  dpa::InitiationData id;
  dpa::test::Corridor::generate(td, id, 200, 20, 7);
  const dpa::test::BruteDbscan dbscan;
  PartitionStats stats;
  auto right = partition_option(td, 0, dbscan, {}, &stats);
  REQUIRE(right.size() == 2);
  for (const auto& p : right) {
    REQUIRE(p.outcomes.size() == 1);
    CHECK(p.outcomes[0].mask == dpa::Mask{0});
    CHECK(p.probability(0) == 1.0);
  }
  // The first right move leaves cell 0 (next x = 0.5); the other leaves cell 1 through the door.
  for (auto r : right[0].rows()) CHECK(td.state(r)(0) == Approx(0.1));
  for (auto r : right[1].rows()) {
    CHECK(td.state(r)(0) == Approx(0.5));
    CHECK(td.state(r)(1) == 1.0);
  }
  auto toggle = partition_option(td, 1, dbscan, {}, &stats);
  REQUIRE(toggle.size() == 2);
  for (auto r : toggle[0].rows()) CHECK(td.state(r)(1) == 0.0);  // opens the door
  for (auto r : toggle[1].rows()) CHECK(td.state(r)(1) == 1.0);  // closes it
  CHECK(right[0].size() + right[1].size() == static_cast<Index>(td.rows_of(0).size()));
  CHECK(stats.noise_rows == 0);
  CHECK(stats.empty_mask_rows == 0);
}

TEST_CASE("partition: two effects from one start region are one probabilistic partition", "[abstraction][partition]") {
  dpa::TransitionData td(2);
  // 40 rows go to x = 0.5, 10 rows (interleaved) slip to x = 0.3, all from x = 0.1.
  for (int k = 0; k < 10; ++k) {
    add_rows(td, 0, State{{0.1, 0.0}}, State{{0.5, 0.0}}, 4);
    add_rows(td, 0, State{{0.1, 0.0}}, State{{0.3, 0.0}}, 1, -3);
  }
  // A separate start region with its own effect.
  add_rows(td, 0, State{{0.8, 0.0}}, State{{0.6, 0.0}}, 20);
  const dpa::test::BruteDbscan dbscan;
  auto parts = partition_option(td, 0, dbscan);
  REQUIRE(parts.size() == 2);
  REQUIRE(parts[0].outcomes.size() == 2);
  CHECK(parts[0].probability(0) == Approx(0.8));
  CHECK(parts[0].probability(1) == Approx(0.2));
  REQUIRE(parts[1].outcomes.size() == 1);
  CHECK(parts[1].size() == 20);
}

TEST_CASE("partition: partial start overlap splits a cluster and outcomes of different masks merge", "[abstraction][partition]") {
  dpa::TransitionData td(2);
  // Effect cluster A (mask {0}) starts in regions R1 and R2; effect cluster B (mask {0,1}) starts in R2
  // only. R2 becomes one partition with outcomes A|R2 and B; R1 keeps A|R1 alone.
  add_rows(td, 0, State{{0.1, 0.0}}, State{{0.9, 0.0}}, 20);  // A from R1
  add_rows(td, 0, State{{0.5, 0.0}}, State{{0.9, 0.0}}, 20);  // A from R2
  add_rows(td, 0, State{{0.5, 0.0}}, State{{0.7, 1.0}}, 10);  // B from R2
  const dpa::test::BruteDbscan dbscan;
  auto parts = partition_option(td, 0, dbscan);
  REQUIRE(parts.size() == 2);
  // Piece order: A|R1 stays the first piece, so R1's partition comes first.
  CHECK(parts[0].size() == 20);
  REQUIRE(parts[1].outcomes.size() == 2);
  CHECK(parts[1].outcomes[0].mask == dpa::Mask{0});
  CHECK(parts[1].outcomes[1].mask == dpa::Mask{0, 1});
  CHECK(parts[1].probability(0) == Approx(20.0 / 30.0));
}

TEST_CASE("partition: noise rows near a cluster join it, far ones form outcomes of their own", "[abstraction][partition]") {
  dpa::TransitionData td(1);
  for (int i = 0; i < 20; ++i) td.append(0, State{{0.1}}, State{{0.5 + 0.001 * (i % 5)}}, -1);
  td.append(0, State{{0.1}}, State{{0.54}}, -1);  // core (the cluster is within eps)
  td.append(0, State{{0.1}}, State{{0.58}}, -1);  // border of 0.54
  td.append(0, State{{0.1}}, State{{0.62}}, -1);  // noise, 0.04 from the border row: attached
  td.append(0, State{{0.1}}, State{{0.75}}, -1);  // noise, 0.17 away, but with its neighbour ...
  td.append(0, State{{0.1}}, State{{0.76}}, -1);  // ... a rare outcome of two rows
  td.append(0, State{{0.1}}, State{{0.95}}, -1);  // noise, alone: an outcome of one row
  const dpa::test::BruteDbscan dbscan;
  PartitionStats stats;
  auto parts = partition_option(td, 0, dbscan, {}, &stats);
  REQUIRE(parts.size() == 1);  // one start region: one partition with three outcomes
  REQUIRE(parts[0].outcomes.size() == 3);
  CHECK(parts[0].outcomes[0].rows.size() == 23);
  CHECK(parts[0].outcomes[1].rows.size() == 2);
  CHECK(parts[0].outcomes[2].rows.size() == 1);
  CHECK(stats.noise_rows == 4);
  CHECK(stats.noise_attached == 1);
  CHECK(stats.noise_grouped == 3);
  CHECK(stats.noise_dropped == 0);

  // The reference's behaviour: far noise is dropped (and counted, never lost silently).
  PartitionStats dropped;
  auto strict = partition_option(td, 0, dbscan, {.group_far_noise = false}, &dropped);
  REQUIRE(strict.size() == 1);
  CHECK(strict[0].size() == 23);
  CHECK(dropped.noise_dropped == 3);
}

TEST_CASE("partition: tiny pieces attach to the nearest partition or stay alone", "[abstraction][partition]") {
  dpa::TransitionData td(2);
  add_rows(td, 0, State{{0.1, 0.0}}, State{{0.5, 0.0}}, 30);
  add_rows(td, 0, State{{0.6, 0.0}}, State{{0.3, 0.0}}, 30);
  // Three rows with their own effect (mask {1}) from x = 0.1: too few for a start cluster; they
  // attach to the partition starting at 0.1 as its second outcome.
  for (int i = 0; i < 3; ++i) td.append(0, State{{0.1, 0.0}}, State{{0.1, 0.5}}, -1);
  // Two rows from far away (x = 0.95) with the same rare effect: kept as a partition of their own.
  for (int i = 0; i < 2; ++i) td.append(0, State{{0.95, 1.0}}, State{{0.95, 0.5}}, -1);
  dpa::test::BruteDbscan dbscan;
  dbscan.min_samples = 5;
  PartitionStats stats;
  auto parts = partition_option(td, 0, dbscan, {}, &stats);
  REQUIRE(parts.size() == 3);
  REQUIRE(parts[0].outcomes.size() == 2);
  CHECK(parts[0].outcomes[1].rows.size() == 3);
  CHECK(parts[0].outcomes[1].mask == dpa::Mask{1});
  CHECK(parts[1].size() == 30);
  CHECK(parts[2].size() == 2);
  CHECK(stats.tiny_pieces >= 2);
  CHECK(stats.tiny_attached >= 1);
  // Nothing is lost.
  CHECK(parts[0].size() + parts[1].size() + parts[2].size() == td.size());
}

TEST_CASE("partition: empty masks are dropped and counted; an unknown option is an error", "[abstraction][partition]") {
  dpa::TransitionData td(1);
  for (int i = 0; i < 10; ++i) td.append(0, State{{0.1}}, State{{0.5}}, -1);
  for (int i = 0; i < 4; ++i) td.append(0, State{{0.1}}, State{{0.1}}, -1);  // nothing changed
  const dpa::test::BruteDbscan dbscan;
  PartitionStats stats;
  auto parts = partition_option(td, 0, dbscan, {}, &stats);
  REQUIRE(parts.size() == 1);
  CHECK(parts[0].size() == 10);
  CHECK(stats.empty_mask_rows == 4);
  CHECK_THROWS_WITH(partition_option(td, 3, dbscan), Catch::Contains("option 3 has no transitions"));
  dpa::abstraction::PartitionConfig bad;
  bad.min_cluster_size = 0;
  CHECK_THROWS_AS(partition_option(td, 0, dbscan, bad), dpa::Error);
}

TEST_CASE("partition: a variable the option ignores does not hide a shared start region (start-set eps)",
          "[abstraction][partition]") {
  // The shape of a domain-3 failure. An option that climbs: from the floor at y = 0.30 it either barely
  // moves (to 0.29) or climbs to 0.08; from y = 0.085 it barely moves (to 0.075). The third variable
  // (a lever angle, say) is 0.00 in the first group and 0.055 in the climbs: just beyond DBSCAN's
  // 0.05, so with the reference's one clusterer the two groups from y = 0.30 are separate start
  // clusters, the climbs are not split off the floor moves that end near them, and the model would
  // say that climbing at y = 0.085 may lead down to 0.29.
  dpa::TransitionData td(3);
  for (int k = 0; k < 4; ++k) {
    add_rows(td, 0, State{{0.38, 0.30, 0.0}}, State{{0.38, 0.29, 0.0}}, 3);    // barely moves
    add_rows(td, 0, State{{0.38, 0.30, 0.055}}, State{{0.38, 0.08, 0.055}}, 3);  // climbs
    add_rows(td, 0, State{{0.20, 0.085, 0.0}}, State{{0.20, 0.075, 0.0}}, 3);  // barely moves, upstairs
  }
  const dpa::learn::Dbscan effects;
  auto starts_at = [&](const dpa::abstraction::Partition& p, double y) {
    for (auto r : p.rows())
      if (td.state(r)(1) != Approx(y)) return false;
    return true;
  };

  const auto fixed = partition_option(td, 0, effects, dpa::abstraction::start_set_clusterer(effects));
  REQUIRE(fixed.size() == 2);
  const auto& floor = starts_at(fixed[0], 0.30) ? fixed[0] : fixed[1];
  const auto& upstairs = starts_at(fixed[0], 0.30) ? fixed[1] : fixed[0];
  CHECK(starts_at(floor, 0.30));
  CHECK(starts_at(upstairs, 0.085));
  REQUIRE(floor.outcomes.size() == 2);  // from the floor: half barely move, half climb
  CHECK(floor.probability(0) == Approx(0.5));
  CHECK(upstairs.outcomes.size() == 1);

  // The reference's single clusterer: a partition mixes both start heights.
  const auto reference = partition_option(td, 0, effects);
  bool mixed = false;
  for (const auto& p : reference) mixed = mixed || (!starts_at(p, 0.30) && !starts_at(p, 0.085));
  CHECK(mixed);
}

TEST_CASE("partition: the default effect clusterer keeps stops less than a cell apart as two outcomes",
          "[abstraction][partition]") {
  // A go_left from one place that stops at the wall (x = 0.09) or, a little further right, where the
  // key comes within reach (x = 0.13): two outcomes the plan must tell apart. They are 0.04 apart,
  // within the reference's eps 0.05 (one effect) and beyond the default 0.03.
  dpa::TransitionData td(2);
  for (int k = 0; k < 3; ++k) {
    add_rows(td, 0, State{{0.40, 0.30}}, State{{0.09, 0.30}}, 3);
    add_rows(td, 0, State{{0.40, 0.30}}, State{{0.13, 0.30}}, 3);
  }
  const auto effects = dpa::abstraction::default_effect_clusterer<dpa::learn::Dbscan>();
  CHECK(effects.config().eps == Approx(dpa::abstraction::effect_eps));
  const auto parts = partition_option(td, 0, effects, dpa::abstraction::start_set_clusterer(effects));
  REQUIRE(parts.size() == 1);  // one start region ...
  REQUIRE(parts[0].outcomes.size() == 2);  // ... with two outcomes, half each
  CHECK(parts[0].probability(0) == Approx(0.5));

  const dpa::learn::Dbscan reference;  // eps 0.05: the two stops are one effect
  const auto chained = partition_option(td, 0, reference);
  REQUIRE(chained.size() == 1);
  CHECK(chained[0].outcomes.size() == 1);
}

TEST_CASE("partition: split_next_options keeps a stop on a ladder and one on the floor below apart",
          "[abstraction][partition]") {
  // A go_down from x = 0.30 stops on a ladder (y = 0.508-0.514, 4 of 19 runs: only up and down can
  // start there) or on the floor below (y = 0.538-0.543: left, right and interact). Eps 0.03 chains
  // the two into one effect; the options their ends afford tell them apart.
  const std::vector<dpa::OptionId> ladder{0, 1}, floor{2, 3, 4};
  dpa::TransitionData td(2);
  for (int i = 0; i < 19; ++i) {
    const bool on_ladder = i % 5 == 0;
    const double y = on_ladder ? 0.508 + 0.002 * (i % 4) : 0.538 + 0.001 * (i % 6);
    td.append(0, State{{0.30 + 0.001 * (i % 3), 0.31}}, State{{0.30 + 0.001 * (i % 3), y}}, -1, i, false, false,
              on_ladder ? ladder : floor);
  }
  const auto effects = dpa::abstraction::default_effect_clusterer<dpa::learn::Dbscan>();
  const auto starts = dpa::abstraction::start_set_clusterer(effects);
  PartitionStats stats;
  const auto chained = partition_option(td, 0, effects, starts, {}, &stats);
  REQUIRE(chained.size() == 1);
  CHECK(chained[0].outcomes.size() == 1);

  dpa::abstraction::PartitionConfig config;
  config.split_next_options = true;
  PartitionStats cut_stats;
  const auto cut = partition_option(td, 0, effects, starts, config, &cut_stats);
  REQUIRE(cut.size() == 1);  // one start region ...
  REQUIRE(cut[0].outcomes.size() == 2);  // ... with two outcomes
  CHECK(cut_stats.effect_splits == 1);
  for (std::size_t j = 0; j < 2; ++j) {
    const auto& rows = cut[0].outcomes[j].rows;
    const bool ladder_stop = td.next_state(rows[0])(1) < 0.52;
    CHECK(rows.size() == (ladder_stop ? 4u : 15u));
    for (Index r : rows) CHECK((td.next_state(r)(1) < 0.52) == ladder_stop);
  }

  // One landing place whose options vary with something else (a door: right cannot start while it
  // is closed) stays one outcome: the two groups' ends meet.
  dpa::TransitionData door(2);
  const std::vector<dpa::OptionId> open{2, 3, 4}, closed{2, 4};
  for (int i = 0; i < 20; ++i)
    door.append(0, State{{0.30, 0.31}}, State{{0.30, 0.538 + 0.001 * (i % 6)}}, -1, i, false, false, i % 2 ? open : closed);
  PartitionStats door_stats;
  const auto same = partition_option(door, 0, effects, starts, config, &door_stats);
  REQUIRE(same.size() == 1);
  CHECK(same[0].outcomes.size() == 1);
  CHECK(door_stats.effect_splits == 0);

  // Data without next options: nothing to tell the stops apart by, so nothing is cut.
  dpa::TransitionData bare(2);
  for (Index r = 0; r < td.size(); ++r) bare.append(0, td.state(r), td.next_state(r), -1, r);
  CHECK(partition_option(bare, 0, effects, starts, config)[0].outcomes.size() == 1);
}

}  // namespace test_partition
