// Summaries of an experiment's results: per-cycle means over trials with Wilson intervals.
#pragma once

#include <algorithm>
#include <cmath>
#include <string_view>
#include <tuple>
#include <utility>
#include <vector>

#include "dpa/agent/experiment/results.hpp"

namespace dpa::agent {

// ---------------------------------------------------------------------------------------------
// Summaries
// ---------------------------------------------------------------------------------------------

// The Wilson score interval for a binomial proportion (k successes in n): unlike mean ± z·se it
// stays inside [0, 1] and does not collapse to zero width at 0/10 or 10/10.
inline std::pair<double, double> wilson_interval(double successes, double n, double z = 1.959963984540054) {
  if (n <= 0) return {0.0, 1.0};
  const double p = successes / n, z2 = z * z;
  const double centre = (p + z2 / (2 * n)) / (1 + z2 / n);
  const double half = z * std::sqrt(p * (1 - p) / n + z2 / (4 * n * n)) / (1 + z2 / n);
  // The exact ends at 0/n and n/n (the formula gives them up to rounding).
  return {successes <= 0 ? 0.0 : std::max(0.0, centre - half), successes >= n ? 1.0 : std::min(1.0, centre + half)};
}

struct CellSummary {
  int trials = 0;        // rows found for this (domain, strategy, cycle)
  double mean = 0;       // mean of the metric over trials
  double low = 0, high = 1;  // 95% Wilson interval of the mean read as a proportion
};

// Per domain, strategy and cycle: the mean over trials of a metric in [0, 1] (e.g. success) with
// its Wilson interval. Indexed [domain][strategy][cycle] in grid order.
inline std::vector<std::vector<std::vector<CellSummary>>> summarize(const Results& results, std::string_view metric) {
  const auto& g = results.grid();
  std::vector<std::vector<std::vector<CellSummary>>> out(
      g.domains.size(), std::vector<std::vector<CellSummary>>(g.strategies.size(), std::vector<CellSummary>(
                                                                                        static_cast<std::size_t>(g.cycles))));
  std::vector<std::vector<std::vector<double>>> sums(
      g.domains.size(), std::vector<std::vector<double>>(g.strategies.size(), std::vector<double>(static_cast<std::size_t>(g.cycles))));
  for (const auto& [k, values] : results.rows()) {
    const double v = results.number(k, metric);
    auto& cell = out[static_cast<std::size_t>(k.domain)][static_cast<std::size_t>(k.strategy)][static_cast<std::size_t>(k.cycle)];
    cell.trials += 1;
    sums[static_cast<std::size_t>(k.domain)][static_cast<std::size_t>(k.strategy)][static_cast<std::size_t>(k.cycle)] += v;
  }
  for (std::size_t d = 0; d < out.size(); ++d)
    for (std::size_t s = 0; s < out[d].size(); ++s)
      for (std::size_t c = 0; c < out[d][s].size(); ++c) {
        auto& cell = out[d][s][c];
        if (cell.trials == 0) continue;
        cell.mean = sums[d][s][c] / cell.trials;
        std::tie(cell.low, cell.high) = wilson_interval(sums[d][s][c], cell.trials);
      }
  return out;
}

}  // namespace dpa::agent
