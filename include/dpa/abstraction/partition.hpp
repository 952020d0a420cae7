// Partitioning: split each option's transitions into partitions that share one precondition, each
// with one or more probabilistic outcomes (mask + rows). Rows are grouped by mask, clustered on
// their masked next states, split where start sets partly overlap and merged where they overlap.
// Two Clusterer policies do the clustering: one for the effects, one for the start-set tests (the
// reference uses one DBSCAN for both; see start_set_eps in abstraction.hpp).
#pragma once

#include <algorithm>
#include <cstdint>
#include <limits>
#include <numeric>
#include <span>
#include <vector>

#include <Eigen/Core>

#include "dpa/abstraction/common.hpp"
#include "dpa/core/concepts.hpp"
#include "dpa/core/dataset.hpp"
#include "dpa/core/error.hpp"
#include "dpa/core/types.hpp"

namespace dpa::abstraction {

struct PartitionConfig {
  // Pieces with fewer rows than this (the clusterer's min_samples; DBSCAN's 5) cannot form a
  // start-state cluster of their own, so the reference's overlap test merges them with anything.
  // They are attached to the nearest partition instead, or kept alone.
  Index min_cluster_size = 5;
  // An effect-clustering noise row joins the cluster of its nearest clustered row when that row is
  // this close in the masked next-state space (DBSCAN's eps: it is then a border point in all but
  // name). Not wider (such as 2 * eps): outcomes a learned model must keep apart can lie closer than
  // that, and a rare outcome attached to a common one is lost.
  Scalar noise_attach_radius = 0.05;
  // Noise rows farther than that from every cluster: grouped among themselves (rows within
  // noise_attach_radius of each other, transitively) into clusters of their own, so a rare outcome
  // stays an outcome; false drops and counts them instead.
  bool group_far_noise = true;
  // A tiny piece joins the partition holding the nearest start state within this distance.
  Scalar tiny_attach_radius = 0.1;
  // Two row sets whose start-state bounding boxes are farther apart than this in some variable
  // cannot share a start-set cluster (for DBSCAN: whenever this >= the start-set clusterer's eps),
  // so the clusterer is not asked. Set it to infinity for a clusterer without a neighbourhood radius.
  Scalar separation = 0.07;
  // An effect cluster is cut where its rows end in states that afford different options (the data's
  // next_options) and those groups' end ranges do not meet in some changed variable: a stop on a
  // ladder and one on the floor below are then two outcomes however few pixels lie between them,
  // while one landing place whose options vary with something else (a door) stays one outcome.
  // Needs TransitionData::has_next_options(); off by default: the reference has no such rule.
  bool split_next_options = false;
};

// One outcome of a partition: rows (ascending) that all changed exactly `mask`.
struct PartitionOutcome {
  Mask mask;
  std::vector<Index> rows;
  template <typename Archive>
  void serialize(Archive& ar) {
    ar(mask, rows);
  }
};

struct Partition {
  OptionId option = 0;
  int index = 0;  // position among the option's partitions
  std::vector<PartitionOutcome> outcomes;

  template <typename Archive>
  void serialize(Archive& ar) {
    ar(option, index, outcomes);
  }

  Index size() const {
    Index n = 0;
    for (const auto& o : outcomes) n += static_cast<Index>(o.rows.size());
    return n;
  }
  // Empirical frequency of outcome j.
  double probability(std::size_t j) const {
    return static_cast<double>(outcomes.at(j).rows.size()) / static_cast<double>(size());
  }
  // Every row of the partition, ascending (the precondition positives).
  std::vector<Index> rows() const {
    std::vector<Index> all;
    for (const auto& o : outcomes) all.insert(all.end(), o.rows.begin(), o.rows.end());
    std::sort(all.begin(), all.end());
    return all;
  }
};

// What partitioning did with rows it could not use as they were; nothing is lost silently.
struct PartitionStats {
  Index empty_mask_rows = 0;     // dropped: no variable changed (nothing to cluster or model)
  Index noise_rows = 0;          // effect-clustering noise rows ...
  Index noise_attached = 0;      // ... of which joined a nearby cluster
  Index noise_grouped = 0;       // ... of which formed clusters of their own (group_far_noise)
  Index noise_dropped = 0;       // ... of which were too far from every cluster (dropped, counted)
  Index tiny_pieces = 0;         // pieces below min_cluster_size or without a start-state cluster ...
  Index tiny_attached = 0;       // ... of which joined the nearest partition
  Index effect_splits = 0;       // effect clusters cut by next options (split_next_options)

  template <typename Archive>
  void serialize(Archive& ar) {
    ar(empty_mask_rows, noise_rows, noise_attached, noise_grouped, noise_dropped, tiny_pieces, tiny_attached, effect_splits);
  }

  void add(const PartitionStats& o) {
    empty_mask_rows += o.empty_mask_rows;
    noise_rows += o.noise_rows;
    noise_attached += o.noise_attached;
    noise_grouped += o.noise_grouped;
    noise_dropped += o.noise_dropped;
    tiny_pieces += o.tiny_pieces;
    tiny_attached += o.tiny_attached;
    effect_splits += o.effect_splits;
  }
};

namespace detail {

struct Piece {
  std::vector<Index> rows;
  int mask_id = 0;
  int origin = 0;  // the effect cluster it was cut from: fragments of one cluster are one outcome
};

struct Box {
  State lo, hi;
};

inline Box bounding_box(const PointsView& states, std::span<const Index> rows) {
  Box b{State::Constant(states.rows(), std::numeric_limits<Scalar>::infinity()),
        State::Constant(states.rows(), -std::numeric_limits<Scalar>::infinity())};
  for (Index r : rows) {
    b.lo = b.lo.cwiseMin(states.col(r));
    b.hi = b.hi.cwiseMax(states.col(r));
  }
  return b;
}

inline bool separated(const Box& a, const Box& b, Scalar gap) {
  for (Index i = 0; i < a.lo.size(); ++i)
    if (a.lo(i) - b.hi(i) > gap || b.lo(i) - a.hi(i) > gap) return true;
  return false;
}

inline int cluster_count(const Labels& labels) {
  int n = 0;
  for (Index i = 0; i < labels.size(); ++i) n = std::max(n, labels(i) + 1);
  return n;
}

template <typename C>
Labels cluster_checked(const C& clusterer, const Points& X, OptionId option) {
  Labels labels = clusterer.cluster(X);
  if (labels.size() != X.cols())
    fail("partition (option {}): the clusterer returned {} labels for {} points", option, labels.size(), X.cols());
  return labels;
}

// Number of clusters (noise excluded) among the start states of the rows, via the clusterer.
template <typename C>
int start_clusters(const C& clusterer, const PointsView& states, std::span<const Index> rows, OptionId option) {
  return cluster_count(cluster_checked(clusterer, gather(states, rows), option));
}

inline std::vector<Index> rows_of(const std::vector<Index>& rows, const std::vector<char>& keep, bool value) {
  std::vector<Index> out;
  for (std::size_t i = 0; i < rows.size(); ++i)
    if ((keep[i] != 0) == value) out.push_back(rows[i]);
  return out;
}

inline bool mixed(const std::vector<char>& flags) {
  bool any = false, all = true;
  for (char f : flags) {
    any = any || f;
    all = all && f;
  }
  return any && !all;
}

// SHARED(e, c), the reference's start-set overlap test: which rows of e and of c fall into
// start-state clusters the other also has.
template <typename C>
void shared_rows(const C& clusterer, const PointsView& states, const std::vector<Index>& e, const std::vector<Index>& c,
                 OptionId option, std::vector<char>& es, std::vector<char>& cs) {
  std::vector<Index> both(e);
  both.insert(both.end(), c.begin(), c.end());
  Labels labels = cluster_checked(clusterer, gather(states, both), option);
  const int k = cluster_count(labels);
  // present[l + 1]: label l (-1 = noise) occurs in e (bit 1) / in c (bit 2)
  std::vector<unsigned char> present(static_cast<std::size_t>(k + 1), 0);
  const auto ne = static_cast<Index>(e.size());
  for (Index i = 0; i < labels.size(); ++i) present[static_cast<std::size_t>(labels(i) + 1)] |= i < ne ? 1 : 2;
  bool e_in_c = true, c_in_e = true;  // label set of e within that of c, and the converse
  for (auto p : present) {
    if ((p & 1) && !(p & 2)) e_in_c = false;
    if ((p & 2) && !(p & 1)) c_in_e = false;
  }
  const bool e_noise_shared = (present[0] & 1) && e_in_c;
  const bool c_noise_shared = (present[0] & 2) && c_in_e;
  es.assign(e.size(), 0);
  cs.assign(c.size(), 0);
  for (Index i = 0; i < labels.size(); ++i) {
    const int l = labels(i);
    const bool in_e = i < ne;
    char s = l >= 0 ? (present[static_cast<std::size_t>(l + 1)] == 3) : (in_e ? e_noise_shared : c_noise_shared);
    if (in_e)
      es[static_cast<std::size_t>(i)] = s;
    else
      cs[static_cast<std::size_t>(i - ne)] = s;
  }
}

struct UnionFind {
  std::vector<int> parent;
  explicit UnionFind(std::size_t n) : parent(n) { std::iota(parent.begin(), parent.end(), 0); }
  int find(int x) {
    while (parent[static_cast<std::size_t>(x)] != x) {
      parent[static_cast<std::size_t>(x)] = parent[static_cast<std::size_t>(parent[static_cast<std::size_t>(x)])];
      x = parent[static_cast<std::size_t>(x)];
    }
    return x;
  }
  void unite(int a, int b) {
    a = find(a);
    b = find(b);
    if (a != b) parent[static_cast<std::size_t>(std::max(a, b))] = std::min(a, b);  // root = smallest index
  }
};

// PartitionConfig::split_next_options: cuts one effect cluster (`members`: columns of X, the masked
// next states of `rows`) into groups of rows whose next states afford the same options, uniting
// groups whose end ranges meet in every variable. Pieces ascending, in order of their first member.
inline std::vector<std::vector<Index>> split_by_next_options(const TransitionData& data, const Points& X,
                                                             const std::vector<Index>& rows,
                                                             const std::vector<Index>& members) {
  std::vector<std::vector<OptionId>> sets;  // distinct option sets, in order of first appearance
  std::vector<int> set_of(members.size());
  for (std::size_t j = 0; j < members.size(); ++j) {
    const auto next = data.next_options(rows[static_cast<std::size_t>(members[j])]);
    std::vector<OptionId> key(next.begin(), next.end());
    std::sort(key.begin(), key.end());
    auto at = std::find(sets.begin(), sets.end(), key);
    set_of[j] = static_cast<int>(at - sets.begin());
    if (at == sets.end()) sets.push_back(std::move(key));
  }
  const auto k = sets.size();
  if (k <= 1) return {members};
  std::vector<State> lo(k, State::Constant(X.rows(), std::numeric_limits<Scalar>::infinity()));
  std::vector<State> hi(k, State::Constant(X.rows(), -std::numeric_limits<Scalar>::infinity()));
  for (std::size_t j = 0; j < members.size(); ++j) {
    const auto g = static_cast<std::size_t>(set_of[j]);
    lo[g] = lo[g].cwiseMin(X.col(members[j]));
    hi[g] = hi[g].cwiseMax(X.col(members[j]));
  }
  UnionFind uf(k);
  for (std::size_t a = 0; a < k; ++a)
    for (std::size_t b = a + 1; b < k; ++b)
      if (!((lo[a] - hi[b]).array() > 0).any() && !((lo[b] - hi[a]).array() > 0).any())
        uf.unite(static_cast<int>(a), static_cast<int>(b));
  std::vector<int> piece_of_root(k, -1);
  std::vector<std::vector<Index>> pieces;
  for (std::size_t j = 0; j < members.size(); ++j) {
    const auto root = static_cast<std::size_t>(uf.find(set_of[j]));
    if (piece_of_root[root] < 0) {
      piece_of_root[root] = static_cast<int>(pieces.size());
      pieces.emplace_back();
    }
    pieces[static_cast<std::size_t>(piece_of_root[root])].push_back(members[j]);
  }
  return pieces;
}

inline Scalar min_distance(const PointsView& states, std::span<const Index> a, std::span<const Index> b) {
  Scalar best = std::numeric_limits<Scalar>::infinity();
  for (Index i : a)
    for (Index j : b) best = std::min(best, (states.col(i) - states.col(j)).squaredNorm());
  return std::sqrt(best);
}

}  // namespace detail

// Partitions of one option, in canonical order (order of each partition's first piece). `effects`
// clusters the masked next states, `starts` the full start states of SHARED and OVERLAP. Throws
// dpa::Error if the option has no transitions.
template <typename E, typename S>
  requires Clusterer<E> && Clusterer<S>
std::vector<Partition> partition_option(const TransitionData& data, OptionId option, const E& effects, const S& starts_clusterer,
                                        const PartitionConfig& config = {}, PartitionStats* stats_out = nullptr) {
  using detail::Piece;
  auto option_rows = data.rows_of(option);
  if (option_rows.empty()) fail("partition_option: option {} has no transitions", option);
  if (config.min_cluster_size < 1) fail("PartitionConfig: min_cluster_size {} must be >= 1", config.min_cluster_size);
  PartitionStats stats;
  const PointsView starts = data.states();
  const PointsView ends = data.next_states();

  // Rows by mask, masks in order of first appearance among this option's rows.
  std::vector<int> mask_order;
  std::vector<std::vector<Index>> by_mask(data.distinct_masks().size());
  for (Index r : option_rows) {
    const int m = data.mask_id(r);
    if (data.distinct_masks()[static_cast<std::size_t>(m)].empty()) {
      ++stats.empty_mask_rows;
      continue;
    }
    if (by_mask[static_cast<std::size_t>(m)].empty()) mask_order.push_back(m);
    by_mask[static_cast<std::size_t>(m)].push_back(r);
  }

  std::vector<Piece> pieces;
  std::vector<detail::Box> boxes;
  int origin = 0;
  std::vector<char> es, cs;
  for (int m : mask_order) {
    const auto& rows = by_mask[static_cast<std::size_t>(m)];
    const Mask& mask = data.distinct_masks()[static_cast<std::size_t>(m)];
    const Points X = gather(ends, rows, mask);
    Labels labels = detail::cluster_checked(effects, X, option);
    const int k = detail::cluster_count(labels);
    // Noise rows: nearest clustered row in the masked next-state space, within the radius.
    for (Index i = 0; i < labels.size(); ++i) {
      if (labels(i) >= 0) continue;
      ++stats.noise_rows;
      Scalar best = std::numeric_limits<Scalar>::infinity();
      int label = -1;
      for (Index j = 0; j < labels.size(); ++j) {
        if (labels(j) < 0) continue;
        const Scalar d = (X.col(i) - X.col(j)).squaredNorm();
        if (d < best) {
          best = d;
          label = labels(j);
        }
      }
      if (label >= 0 && std::sqrt(best) <= config.noise_attach_radius) {
        labels(i) = -2 - label;  // attached; decoded below (kept apart so it does not chain)
        ++stats.noise_attached;
      }
    }
    // The rest: connected groups of their own (a rare but real outcome), or dropped.
    int groups = k;
    const Scalar r2 = config.noise_attach_radius * config.noise_attach_radius;
    for (Index i = 0; i < labels.size(); ++i) {
      if (labels(i) != -1) continue;
      if (!config.group_far_noise) {
        ++stats.noise_dropped;
        continue;
      }
      const int g = groups++;
      labels(i) = -2 - g;
      std::vector<Index> frontier{i};
      while (!frontier.empty()) {
        const Index a = frontier.back();
        frontier.pop_back();
        ++stats.noise_grouped;
        for (Index j = 0; j < labels.size(); ++j)
          if (labels(j) == -1 && (X.col(a) - X.col(j)).squaredNorm() <= r2) {
            labels(j) = -2 - g;
            frontier.push_back(j);
          }
      }
    }
    std::vector<std::vector<Index>> members(static_cast<std::size_t>(groups));  // columns of X
    for (Index i = 0; i < labels.size(); ++i) {
      int l = labels(i);
      if (l <= -2) l = -2 - l;
      if (l >= 0) members[static_cast<std::size_t>(l)].push_back(i);
    }
    std::vector<std::vector<Index>> clusters;
    for (const auto& group : members) {
      if (group.empty()) continue;
      auto cut = config.split_next_options && data.has_next_options()
                     ? detail::split_by_next_options(data, X, rows, group)
                     : std::vector<std::vector<Index>>{group};
      stats.effect_splits += static_cast<Index>(cut.size()) - 1;
      for (const auto& piece : cut) {
        clusters.emplace_back();
        for (Index i : piece) clusters.back().push_back(rows[static_cast<std::size_t>(i)]);
      }
    }

    for (auto& c_rows : clusters) {
      Piece c{std::move(c_rows), m, origin++};
      detail::Box c_box = detail::bounding_box(starts, c.rows);
      std::vector<Piece> fresh;
      const std::size_t existing = pieces.size();
      for (std::size_t i = 0; i < existing && !c.rows.empty(); ++i) {
        if (detail::separated(boxes[i], c_box, config.separation)) continue;  // shares nothing
        Piece& e = pieces[i];
        detail::shared_rows(starts_clusterer, starts, e.rows, c.rows, option, es, cs);
        if (detail::mixed(es)) {
          fresh.push_back(Piece{detail::rows_of(e.rows, es, true), e.mask_id, e.origin});
          e.rows = detail::rows_of(e.rows, es, false);
          boxes[i] = detail::bounding_box(starts, e.rows);
        }
        if (detail::mixed(cs)) {
          fresh.push_back(Piece{detail::rows_of(c.rows, cs, true), c.mask_id, c.origin});
          c.rows = detail::rows_of(c.rows, cs, false);
          c_box = detail::bounding_box(starts, c.rows);
        }
      }
      fresh.push_back(std::move(c));
      for (auto& p : fresh) {
        boxes.push_back(detail::bounding_box(starts, p.rows));
        pieces.push_back(std::move(p));
      }
    }
  }

  // Merge: union-find over every pair of pieces that can form a cluster of their own.
  const std::size_t n = pieces.size();
  std::vector<int> own(n);
  std::vector<char> tiny(n);
  for (std::size_t i = 0; i < n; ++i) {
    own[i] = static_cast<Index>(pieces[i].rows.size()) < config.min_cluster_size
                 ? 0
                 : detail::start_clusters(starts_clusterer, starts, pieces[i].rows, option);
    tiny[i] = own[i] == 0;
  }
  detail::UnionFind uf(n);
  std::vector<Index> both;
  for (std::size_t i = 0; i < n; ++i) {
    if (tiny[i]) continue;
    for (std::size_t j = i + 1; j < n; ++j) {
      if (tiny[j] || uf.find(static_cast<int>(i)) == uf.find(static_cast<int>(j))) continue;
      if (detail::separated(boxes[i], boxes[j], config.separation)) continue;  // n(A u B) = n(A) + n(B)
      both = pieces[i].rows;
      both.insert(both.end(), pieces[j].rows.begin(), pieces[j].rows.end());
      if (detail::start_clusters(starts_clusterer, starts, both, option) <= std::max(own[i], own[j]))
        uf.unite(static_cast<int>(i), static_cast<int>(j));
    }
  }
  // Tiny pieces join the group of the nearest start state of a non-tiny piece, or stay alone.
  for (std::size_t i = 0; i < n; ++i) {
    if (!tiny[i]) continue;
    ++stats.tiny_pieces;
    Scalar best = std::numeric_limits<Scalar>::infinity();
    std::size_t target = n;
    for (std::size_t j = 0; j < n; ++j) {
      if (tiny[j] || detail::separated(boxes[i], boxes[j], config.tiny_attach_radius)) continue;
      const Scalar d = detail::min_distance(starts, pieces[i].rows, pieces[j].rows);
      if (d < best) {
        best = d;
        target = j;
      }
    }
    if (target < n && best <= config.tiny_attach_radius) {
      uf.unite(static_cast<int>(i), static_cast<int>(target));
      ++stats.tiny_attached;
    }
  }

  // Groups in order of their first piece; outcomes in piece order, fragments of one effect
  // cluster reunited.
  std::vector<int> group_of_root(n, -1);
  std::vector<Partition> out;
  std::vector<std::vector<int>> origins;  // per partition: origin of each outcome
  for (std::size_t i = 0; i < n; ++i) {
    if (pieces[i].rows.empty()) continue;
    const auto root = static_cast<std::size_t>(uf.find(static_cast<int>(i)));
    if (group_of_root[root] < 0) {
      group_of_root[root] = static_cast<int>(out.size());
      out.push_back(Partition{option, static_cast<int>(out.size()), {}});
      origins.emplace_back();
    }
    const auto g = static_cast<std::size_t>(group_of_root[root]);
    auto& part = out[g];
    auto it = std::find(origins[g].begin(), origins[g].end(), pieces[i].origin);
    if (it == origins[g].end()) {
      origins[g].push_back(pieces[i].origin);
      part.outcomes.push_back(
          PartitionOutcome{data.distinct_masks()[static_cast<std::size_t>(pieces[i].mask_id)], pieces[i].rows});
    } else {
      auto& rows = part.outcomes[static_cast<std::size_t>(it - origins[g].begin())].rows;
      rows.insert(rows.end(), pieces[i].rows.begin(), pieces[i].rows.end());
    }
  }
  for (auto& p : out)
    for (auto& o : p.outcomes) std::sort(o.rows.begin(), o.rows.end());
  if (stats_out) stats_out->add(stats);
  return out;
}

// The reference's form: one clusterer for the effects and the start sets.
template <typename C>
  requires Clusterer<C>
std::vector<Partition> partition_option(const TransitionData& data, OptionId option, const C& clusterer,
                                        const PartitionConfig& config = {}, PartitionStats* stats_out = nullptr) {
  return partition_option(data, option, clusterer, clusterer, config, stats_out);
}

// Partitions of every option with transitions, options ascending, in parallel over options.
template <typename E, typename S>
  requires Clusterer<E> && Clusterer<S>
std::vector<Partition> partition_all(const TransitionData& data, const E& effects, const S& starts,
                                     const PartitionConfig& config = {}, PartitionStats* stats = nullptr,
                                     int threads = 0) {
  const auto options = data.option_ids();
  std::vector<std::vector<Partition>> per(options.size());
  std::vector<PartitionStats> per_stats(options.size());
  parallel_for(static_cast<Index>(options.size()), threads, [&](Index i) {
    const auto k = static_cast<std::size_t>(i);
    per[k] = partition_option(data, options[k], effects, starts, config, &per_stats[k]);
  });
  std::vector<Partition> out;
  for (std::size_t k = 0; k < options.size(); ++k) {
    if (stats) stats->add(per_stats[k]);
    for (auto& p : per[k]) out.push_back(std::move(p));
  }
  return out;
}

template <typename C>
  requires Clusterer<C>
std::vector<Partition> partition_all(const TransitionData& data, const C& clusterer, const PartitionConfig& config = {},
                                     PartitionStats* stats = nullptr, int threads = 0) {
  return partition_all(data, clusterer, clusterer, config, stats, threads);
}

}  // namespace dpa::abstraction
