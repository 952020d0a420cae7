// Scoring combinations of symbol samples through a separable classifier (core/concepts.hpp,
// ClassifierSeparable) without assembling each combined point. The terms of each slot's symbols
// are computed once per sample; the combinations of one slot (the pivot) with all the others are
// then one matrix product per sample, so no kernel is evaluated per combination. The points are the
// ones grounding assembles (grounding.hpp, detail::score_assignments): point i of an assignment takes
// sample i % ns of each slot's symbol and context column i % cols elsewhere, so the probabilities
// agree with the classifier's own to rounding.
#pragma once

#include <algorithm>
#include <climits>
#include <map>
#include <optional>
#include <vector>

#include <Eigen/Core>

#include "dpa/abstraction/symbols.hpp"
#include "dpa/core/concepts.hpp"
#include "dpa/core/error.hpp"
#include "dpa/core/types.hpp"

namespace dpa::abstraction {

// Probabilities (assignments x n) of the assignments' points: assignments[a][k] is a symbol id for
// slot k, or -1 for the context's values on slot k's variables (`slot_variables[k]`, those of one
// factor). Nullopt when the product path does not apply and the caller should assemble the points:
// the classifier is not separable as fitted, a symbol's variables are not its slot's, or the
// assignments are so far from a product of one slot with the rest that the matrix products would
// waste more than they save.
template <typename Classifier, typename Density>
  requires ClassifierSeparable<Classifier>
std::optional<Eigen::MatrixXd> product_probabilities(const Classifier& classifier,
                                                     const std::vector<std::vector<int>>& assignments,
                                                     const std::vector<Mask>& slot_variables,
                                                     const Vocabulary<Density>& vocabulary, const Points& context,
                                                     Index n) {
  const Index T = classifier.term_count();
  const std::size_t F = slot_variables.size(), A = assignments.size();
  if (T <= 0 || F == 0 || A == 0 || n <= 0 || context.cols() == 0) return std::nullopt;
  // The distinct values of each slot, and the pivot: the slot with the most.
  std::vector<std::vector<int>> values(F);
  for (const auto& a : assignments) {
    if (a.size() != F) fail("product_probabilities: an assignment of {} slots for {} slots", a.size(), F);
    for (std::size_t k = 0; k < F; ++k) {
      if (a[k] < -1 || a[k] >= static_cast<int>(vocabulary.size()))
        fail("product_probabilities: symbol id {} in slot {} is not in the vocabulary of {} symbols", a[k], k,
             vocabulary.size());
      values[k].push_back(a[k]);
    }
  }
  for (const auto& vars : slot_variables)
    for (int v : vars)
      if (v < 0 || v >= static_cast<int>(context.rows()))
        fail("product_probabilities: slot variable {} is not one of the context's {} variables", v, context.rows());
  for (std::size_t k = 0; k < F; ++k) {
    std::sort(values[k].begin(), values[k].end());
    values[k].erase(std::unique(values[k].begin(), values[k].end()), values[k].end());
    for (int id : values[k])
      if (id >= 0 && vocabulary[static_cast<std::size_t>(id)].variables() != slot_variables[k]) return std::nullopt;
  }
  std::size_t pivot = 0;
  for (std::size_t k = 1; k < F; ++k)
    if (values[k].size() >= values[pivot].size()) pivot = k;
  auto position = [&](std::size_t k, int id) {
    return static_cast<std::size_t>(std::lower_bound(values[k].begin(), values[k].end(), id) - values[k].begin());
  };
  // Assignments grouped by their values on the other slots.
  std::map<std::vector<int>, std::size_t> group_of;
  std::vector<std::vector<int>> keys;
  std::vector<std::size_t> group(A), at(A);
  for (std::size_t a = 0; a < A; ++a) {
    std::vector<int> key = assignments[a];
    key[pivot] = INT_MIN;
    auto [it, fresh] = group_of.try_emplace(key, keys.size());
    if (fresh) keys.push_back(std::move(key));
    group[a] = it->second;
    at[a] = position(pivot, assignments[a][pivot]);
  }
  std::vector<std::vector<std::size_t>> members(keys.size());  // the assignments of each group
  for (std::size_t a = 0; a < A; ++a) members[group[a]].push_back(a);
  const std::size_t G = keys.size(), V = values[pivot].size();
  if (G * V > 4 * A + 64) return std::nullopt;
  // The variables no slot covers come from the context.
  Mask covered;
  for (const auto& vars : slot_variables) covered.insert(covered.end(), vars.begin(), vars.end());
  std::sort(covered.begin(), covered.end());
  Mask rest;
  for (int v = 0; v < static_cast<int>(context.rows()); ++v)
    if (!std::binary_search(covered.begin(), covered.end(), v)) rest.push_back(v);

  const Eigen::VectorXd w = classifier.term_weights();
  if (w.size() != T) fail("product_probabilities: {} term weights for {} terms", w.size(), T);
  auto check_terms = [&](const Eigen::MatrixXd& t, Index cols) {
    if (t.rows() != 0 && (t.rows() != T || t.cols() != cols))
      fail("product_probabilities: the classifier returned {} x {} terms for {} terms of {} points", t.rows(), t.cols(),
           T, cols);
  };
  Eigen::MatrixXd out(static_cast<Index>(A), n);
  constexpr Index chunk = 8;
  std::vector<std::vector<Eigen::MatrixXd>> blocks(F);
  for (Index i0 = 0; i0 < n; i0 += chunk) {
    const Index m = std::min(chunk, n - i0);
    // The terms of each slot's values on this chunk of samples (0 rows: the classifier reads none of
    // the slot's variables, every term 1).
    auto context_rows = [&](const Mask& vars) {
      Points P(static_cast<Index>(vars.size()), m);
      for (Index b = 0; b < m; ++b)
        for (std::size_t r = 0; r < vars.size(); ++r) P(static_cast<Index>(r), b) = context(vars[r], (i0 + b) % context.cols());
      return P;
    };
    for (std::size_t k = 0; k < F; ++k) {
      blocks[k].resize(values[k].size());
      for (std::size_t v = 0; v < values[k].size(); ++v) {
        const int id = values[k][v];
        Points P;
        if (id < 0) {
          P = context_rows(slot_variables[k]);
        } else {
          const auto& samples = vocabulary[static_cast<std::size_t>(id)].samples();
          P.resize(samples.rows(), m);
          for (Index b = 0; b < m; ++b) P.col(b) = samples.col((i0 + b) % samples.cols());
        }
        blocks[k][v] = classifier.group_terms(slot_variables[k], P);
        check_terms(blocks[k][v], m);
      }
    }
    Eigen::MatrixXd outside;
    if (!rest.empty()) outside = classifier.group_terms(rest, context_rows(rest)), check_terms(outside, m);
    // The groups in blocks of at most `span` columns, so that the prefix matrix stays small however
    // many groups there are (terms x span doubles).
    constexpr std::size_t span = 256;
    Eigen::MatrixXd prefix(T, static_cast<Index>(std::min(G, span))), pivots(T, static_cast<Index>(V));
    for (Index b = 0; b < m; ++b) {
      for (std::size_t v = 0; v < V; ++v) {
        const auto& t = blocks[pivot][v];
        if (t.rows() == 0) pivots.col(static_cast<Index>(v)).setOnes();
        else pivots.col(static_cast<Index>(v)) = t.col(b);
      }
      for (std::size_t g0 = 0; g0 < G; g0 += span) {
        const std::size_t g1 = std::min(G, g0 + span);
        for (std::size_t g = g0; g < g1; ++g) {
          auto col = prefix.col(static_cast<Index>(g - g0));
          col = w;
          if (outside.rows() != 0) col.array() *= outside.col(b).array();
          for (std::size_t k = 0; k < F; ++k) {
            if (k == pivot) continue;
            const auto& t = blocks[k][position(k, keys[g][k])];
            if (t.rows() != 0) col.array() *= t.col(b).array();
          }
        }
        const Eigen::MatrixXd sums = prefix.leftCols(static_cast<Index>(g1 - g0)).transpose() * pivots;  // groups x V
        for (std::size_t g = g0; g < g1; ++g)
          for (std::size_t a : members[g])
            out(static_cast<Index>(a), i0 + b) =
                classifier.probability_of_sum(sums(static_cast<Index>(g - g0), static_cast<Index>(at[a])));
      }
    }
  }
  return out;
}

}  // namespace dpa::abstraction
