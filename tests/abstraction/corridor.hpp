// Test support for the abstraction tests: a brute-force DBSCAN (the O(n^2) textbook algorithm, to
// check partitioning independently of learn::Dbscan's grid index), a k-nearest-neighbour classifier
// without features() (exercises the "every variable" precondition mask), and the corridor world.
#pragma once

#include <algorithm>
#include <cmath>
#include <vector>

#include <dpa/abstraction/common.hpp>
#include <dpa/core/dataset.hpp>
#include <dpa/core/error.hpp>
#include <dpa/core/types.hpp>

namespace dpa::test {

struct BruteDbscan {
  double eps = 0.05;
  int min_samples = 5;

  Labels cluster(const Points& X) const {
    const Index n = X.cols();
    std::vector<std::vector<Index>> nb(static_cast<std::size_t>(n));
    for (Index i = 0; i < n; ++i)
      for (Index j = 0; j < n; ++j)
        if ((X.col(i) - X.col(j)).norm() <= eps) nb[static_cast<std::size_t>(i)].push_back(j);
    Labels label = Labels::Constant(n, -2);
    int next = 0;
    for (Index i = 0; i < n; ++i) {
      if (label(i) != -2) continue;
      if (static_cast<int>(nb[static_cast<std::size_t>(i)].size()) < min_samples) {
        label(i) = -1;
        continue;
      }
      const int c = next++;
      label(i) = c;
      std::vector<Index> stack(nb[static_cast<std::size_t>(i)]);
      while (!stack.empty()) {
        Index j = stack.back();
        stack.pop_back();
        if (label(j) == -1) label(j) = c;  // border point
        if (label(j) != -2) continue;
        label(j) = c;
        if (static_cast<int>(nb[static_cast<std::size_t>(j)].size()) >= min_samples)
          stack.insert(stack.end(), nb[static_cast<std::size_t>(j)].begin(), nb[static_cast<std::size_t>(j)].end());
      }
    }
    return label;
  }
};

// P(y = 1 | x) = share of positives among the k nearest training points (ties by index).
struct KnnClassifier {
  int k = 5;
  Points X;
  Labels y;

  void fit(const Points& points, const Labels& labels, Rng&) {
    if (points.cols() == 0) fail("KnnClassifier::fit: no points");
    if (labels.size() != points.cols()) fail("KnnClassifier::fit: {} labels for {} points", labels.size(), points.cols());
    if (labels.minCoeff() == labels.maxCoeff()) fail("KnnClassifier::fit: a single class");
    X = points;
    y = labels;
  }
  double probability(const State& x) const {
    std::vector<std::pair<double, Index>> d;
    for (Index i = 0; i < X.cols(); ++i) d.emplace_back((X.col(i) - x).squaredNorm(), i);
    const auto kk = std::min<std::size_t>(static_cast<std::size_t>(k), d.size());
    std::partial_sort(d.begin(), d.begin() + static_cast<std::ptrdiff_t>(kk), d.end());
    double pos = 0;
    for (std::size_t i = 0; i < kk; ++i) pos += y(d[i].second);
    return pos / static_cast<double>(kk);
  }
  Eigen::VectorXd probabilities(const Points& P) const {
    Eigen::VectorXd out(P.cols());
    for (Index i = 0; i < P.cols(); ++i) out(i) = probability(P.col(i));
    return out;
  }
};

// A corridor of three cells (x = 0.1, 0.5, 0.9) with a lever in cell 0 that toggles a door between
// cells 1 and 2. State (x, door), door 1 = open. Option 0 "right": cell 0 -> 1 always, cell 1 -> 2
// only with the door open. Option 1 "toggle": in cell 0 only, flips the door. Episodes start in
// cell 0 with the door closed; each step runs a uniformly drawn feasible option.
struct Corridor {
  static constexpr double cells[3] = {0.1, 0.5, 0.9};
  int cell = 0;
  int door = 0;

  State state() const { return State{{cells[cell], static_cast<double>(door)}}; }
  bool feasible(int option) const { return option == 0 ? (cell == 0 || (cell == 1 && door == 1)) : cell == 0; }
  void run(int option) {
    if (option == 0)
      ++cell;
    else
      door = 1 - door;
  }

  static void generate(TransitionData& td, InitiationData& id, int episodes, int steps, std::uint64_t seed) {
    Rng rng(seed);
    td = TransitionData(2);
    id = InitiationData(2);
    for (int e = 0; e < episodes; ++e) {
      Corridor c;
      td.begin_episode(e, c.state());
      for (int t = 0; t < steps; ++t) {
        std::vector<int> ok;
        for (int o = 0; o < 2; ++o) {
          id.append(c.state(), o, c.feasible(o));
          if (c.feasible(o)) ok.push_back(o);
        }
        if (ok.empty()) break;  // at the far end: the episode is over
        const int o = ok[dpa::uniform_index(rng, ok.size())];
        const State s = c.state();
        c.run(o);
        td.append(o, s, c.state(), o == 0 ? -1.0 : -2.0, e, false, c.cell == 2);
      }
    }
  }
};

}  // namespace dpa::test
