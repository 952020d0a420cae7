// Summaries of an experiment's results: per-cycle means over trials with Wilson intervals, and the
// paired comparison of two experiments that ran the same runs under other settings or code.
#pragma once

#include <algorithm>
#include <cmath>
#include <string>
#include <string_view>
#include <utility>
#include <tuple>
#include <utility>
#include <vector>

#include "dpa/core/error.hpp"
#include "dpa/agent/experiment/grid.hpp"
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

// Two experiments cell by cell, (domain, strategy) of the first in its order: the runs present in
// both (same domain, strategy, trial and run seed) are paired cycle by cycle, which is what an
// ablation needs (10 trials are too few to tell 60% from 70% unpaired; a paired cycle that fails in
// one and succeeds in the other is the evidence).
struct PairedCell {
  std::string domain, strategy;
  int runs = 0;            // trials with rows in both experiments
  int cycles = 0;          // (trial, cycle) rows in both
  int succeeded_a = 0, succeeded_b = 0;
  int gained = 0;          // succeeded in b, not in a
  int lost = 0;            // succeeded in a, not in b
  int alike = 0;           // rows whose `alike` columns agree (e.g. the same exploration)
  std::vector<std::pair<int, int>> gained_at, lost_at;  // (trial, cycle), 0-based as in the CSV
  // Trials with more (fewer) successful paired cycles in b, and the exact two-sided sign test of
  // those counts: trials are independent, the cycles of one trial are not, so the test is over trials.
  int trials_better = 0, trials_worse = 0;
  double sign_test_p = 1;
};

// The exact two-sided sign test: the probability, with no difference, of a split of better + worse
// trials at least as uneven as this one.
inline double sign_test(int better, int worse) {
  const int n = better + worse, k = std::min(better, worse);
  if (n == 0) return 1.0;
  double tail = 0, term = std::ldexp(1.0, -n);  // C(n, 0) / 2^n
  for (int i = 0; i <= k; ++i) {
    tail += term;
    term = term * (n - i) / (i + 1);
  }
  return std::min(1.0, 2 * tail);
}

// `metric` is read as success when above 0.5; `alike` names columns both experiments have whose
// equality means the two runs did the same in that cycle (for the Treasure Game: options,
// transitions, initiation). `pairs` (strategy of A, strategy of B) compares A's runs of one
// strategy with B's of another (B's taking A's seeds through Grid::seed_as); unlisted strategies
// pair by name. Throws when no run is common to both, or a column is missing.
inline std::vector<PairedCell> compare_paired(const Results& a, const Results& b, std::string_view metric,
                                              const std::vector<std::string>& alike = {},
                                              const std::vector<std::pair<std::string, std::string>>& pairs = {}) {
  const auto& ga = a.grid();
  const auto& gb = b.grid();
  for (const auto* g : {&ga, &gb}) {
    for (const auto& column : alike)
      if (detail::position_of(g->columns, column) < 0) fail("compare: column '{}' is not in both experiments", column);
    if (detail::position_of(g->columns, metric) < 0) fail("compare: column '{}' is not in both experiments", metric);
  }
  auto text = [](const Results& r, const Results::Key& k, const std::string& column) {
    return r.rows().at(k)[static_cast<std::size_t>(detail::position_of(r.grid().columns, column))];
  };
  std::vector<PairedCell> out;
  for (std::size_t d = 0; d < ga.domains.size(); ++d)
    for (std::size_t s = 0; s < ga.strategies.size(); ++s) {
      std::string strategy_b = ga.strategies[s];
      for (const auto& [sa, sb_name] : pairs)
        if (sa == strategy_b) {
          strategy_b = sb_name;
          break;
        }
      const int db = detail::position_of(gb.domains, ga.domains[d]);
      const int sb = detail::position_of(gb.strategies, strategy_b);
      if (db < 0 || sb < 0) continue;
      PairedCell cell;
      cell.domain = ga.domains[d];
      cell.strategy = strategy_b == ga.strategies[s] ? strategy_b : ga.strategies[s] + "/" + strategy_b;
      for (int t = 0; t < std::min(ga.trials, gb.trials); ++t) {
        if (ga.seed_of(ga.domains[d], ga.strategies[s], t) != gb.seed_of(ga.domains[d], strategy_b, t))
          continue;  // another run under the same name
        bool paired = false;
        int difference = 0;  // successful cycles in b minus in a
        for (int c = 0; c < std::min(ga.cycles, gb.cycles); ++c) {
          const Results::Key ka{int(d), int(s), t, c}, kb{db, sb, t, c};
          if (!a.contains(ka) || !b.contains(kb)) continue;
          paired = true;
          ++cell.cycles;
          const bool sa = a.number(ka, metric) > 0.5, sbb = b.number(kb, metric) > 0.5;
          cell.succeeded_a += sa;
          cell.succeeded_b += sbb;
          difference += int(sbb) - int(sa);
          if (sbb && !sa) ++cell.gained, cell.gained_at.emplace_back(t, c);
          if (sa && !sbb) ++cell.lost, cell.lost_at.emplace_back(t, c);
          cell.alike += std::all_of(alike.begin(), alike.end(),
                                    [&](const std::string& col) { return text(a, ka, col) == text(b, kb, col); });
        }
        cell.runs += paired;
        cell.trials_better += difference > 0;
        cell.trials_worse += difference < 0;
      }
      cell.sign_test_p = sign_test(cell.trials_better, cell.trials_worse);
      if (cell.cycles > 0) out.push_back(std::move(cell));
    }
  if (out.empty())
    fail("compare: the two experiments have no run in common (the same domain, strategy, trial and seed)");
  return out;
}

}  // namespace dpa::agent
