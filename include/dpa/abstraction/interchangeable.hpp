// Interchangeable symbols: two symbols of one factor whose sample ranges meet, and which neither the
// initiation data nor a precondition or the goal classifier tells apart, are one place to the model.
// They become one symbol, fitted on the data of both. A place reached two ways (a ladder from the left and from the
// right, a floor by a climb that stops a pixel early) otherwise gives two near-copies of a symbol, and
// an option's outcome is then split over them as if the world had two outcomes where it has one.
#pragma once

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <functional>
#include <map>
#include <optional>
#include <span>
#include <utility>
#include <vector>

#include <Eigen/Core>

#include "dpa/abstraction/common.hpp"
#include "dpa/abstraction/factors.hpp"
#include "dpa/abstraction/observation.hpp"
#include "dpa/abstraction/precondition.hpp"
#include "dpa/abstraction/symbols.hpp"
#include "dpa/core/concepts.hpp"
#include "dpa/core/dataset.hpp"
#include "dpa/core/error.hpp"
#include "dpa/core/types.hpp"

namespace dpa::abstraction {

// A classifier that reads symbols (a partition's precondition, the goal classifier) and the states
// it is asked about: its own positive states, whose values on a factor are replaced by a symbol's
// samples to see what it says of that symbol there.
template <typename Classifier>
struct SymbolJudge {
  const Precondition<Classifier>* classifier = nullptr;
  Points context;            // full-dimension states
  std::vector<int> factors;  // the factors its mask touches
};

namespace detail {

inline bool ranges_meet(const State& lo_a, const State& hi_a, const State& lo_b, const State& hi_b) {
  for (Index v = 0; v < lo_a.size(); ++v)
    if (lo_a(v) > hi_b(v) || lo_b(v) > hi_a(v)) return false;
  return true;
}

}  // namespace detail

// What the initiation data say of two symbols of a factor: each recorded step's state observed as
// the model's symbols (observation.hpp), and for two symbols whether some option could start in a
// different share of the steps observed in the one than of those observed in the other, with the
// other factors observed alike. A classifier smooth across a few pixels can miss what the data show
// (a ladder's last rungs against the floor beside it), and a merge would then erase it.
class FeasibilityWitness {
public:
  template <typename Density>
  FeasibilityWitness(const Vocabulary<Density>& vocabulary, std::size_t factors, const InitiationData& initiation)
      : initiation_(&initiation) {
    // The rows of one step share its state: observe each run of equal states once.
    for (Index r = 0; r < initiation.size(); ++r)
      if (first_.empty() || initiation.state(r) != initiation.state(first_.back())) first_.push_back(r);
    first_.push_back(initiation.size());
    Points distinct(initiation.state_dim(), static_cast<Index>(first_.size() - 1));
    for (std::size_t g = 0; g + 1 < first_.size(); ++g) distinct.col(static_cast<Index>(g)) = initiation.state(first_[g]);
    observed_ = observe_states(vocabulary, factors, distinct);
    with_.assign(factors, {});
    for (std::size_t g = 0; g < observed_.size(); ++g)
      for (std::size_t f = 0; f < factors; ++f)
        if (observed_[g][f] >= 0) with_[f][observed_[g][f]].push_back(g);
  }

  // Whether some option's share of feasible steps differs between the steps observed in `a` and in
  // `b` (same factor), in one situation of the other factors, by more than `tolerance` and by more
  // than twice its standard error (pooled binomial): a difference the data can tell from noise.
  bool tells_apart(int a, int b, int factor, double tolerance) const {
    const auto f = static_cast<std::size_t>(factor);
    std::map<std::vector<int>, std::map<OptionId, std::array<double, 4>>> counts;  // (feasible, steps) for a, then b
    for (int side = 0; side < 2; ++side) {
      const auto it = with_[f].find(side == 0 ? a : b);
      if (it == with_[f].end()) return false;  // never observed: nothing to tell them apart by
      for (std::size_t g : it->second) {
        std::vector<int> situation = observed_[g];
        situation[f] = -2;
        auto& per_option = counts[std::move(situation)];
        for (Index r = first_[g]; r < first_[g + 1]; ++r) {
          auto& c = per_option[initiation_->option(r)];
          c[static_cast<std::size_t>(2 * side)] += initiation_->feasible(r) ? 1 : 0;
          c[static_cast<std::size_t>(2 * side + 1)] += 1;
        }
      }
    }
    for (const auto& [situation, per_option] : counts)
      for (const auto& [option, c] : per_option) {
        if (c[1] == 0 || c[3] == 0) continue;
        const double pa = c[0] / c[1], pb = c[2] / c[3], pooled = (c[0] + c[2]) / (c[1] + c[3]);
        const double se = std::sqrt(pooled * (1 - pooled) * (1 / c[1] + 1 / c[3]));
        if (std::abs(pa - pb) > tolerance && std::abs(pa - pb) > 2 * se) return true;
      }
    return false;
  }

private:
  const InitiationData* initiation_;
  std::vector<Index> first_;                    // the first row of each distinct state, and the end
  std::vector<std::vector<int>> observed_;      // per distinct state, the symbol observed per factor
  std::vector<std::map<int, std::vector<std::size_t>>> with_;  // per factor and symbol, its distinct states
};

// Groups of interchangeable symbols, per factor: each symbol (in id order) joins the first group all
// of whose members it is interchangeable with, else starts its own. Interchangeable: the sample
// ranges meet in every variable, the data (`data`, if given) do not tell them apart, and for every
// judge touching the factor each holds in one of its states if the other does, and the mean absolute
// difference of its probabilities, over its context with the factor set to the one symbol's samples
// and to the other's (the same sample index for both), is at most `tolerance`. Groups are returned
// ascending by their first member; every symbol is in exactly one.
template <typename Density, typename Classifier>
std::vector<std::vector<int>> interchangeable_groups(const Vocabulary<Density>& vocabulary, const FactorSet& factors,
                                                     std::span<const SymbolJudge<Classifier>> judges, double tolerance,
                                                     const FeasibilityWitness* data = nullptr) {
  if (!(tolerance >= 0) || !std::isfinite(tolerance)) fail("interchangeable_groups: tolerance {} must be finite and >= 0", tolerance);
  const auto n = vocabulary.size();
  // What judge j says of symbol s (computed once, on demand).
  std::vector<std::vector<std::optional<Eigen::VectorXd>>> said(judges.size(), std::vector<std::optional<Eigen::VectorXd>>(n));
  auto verdict = [&](std::size_t j, int s) -> const Eigen::VectorXd& {
    auto& slot = said[j][static_cast<std::size_t>(s)];
    if (!slot) {
      const auto& symbol = vocabulary[static_cast<std::size_t>(s)];
      Points x = judges[j].context;
      const Points& samples = symbol.samples();
      for (Index c = 0; c < x.cols(); ++c)
        for (std::size_t v = 0; v < symbol.variables().size(); ++v)
          x(symbol.variables()[v], c) = samples(static_cast<Index>(v), c % samples.cols());
      slot = judges[j].classifier->probabilities(x);
    }
    return *slot;
  };
  // Whether symbol s holds in one of judge j's own states (GroundingConfig::require_support grounds
  // a precondition only on symbols that do, so two symbols differing in it ground differently).
  std::vector<std::vector<signed char>> supported(judges.size(), std::vector<signed char>(n, -1));
  auto supports = [&](std::size_t j, int s) {
    auto& slot = supported[j][static_cast<std::size_t>(s)];
    if (slot < 0) {
      const auto h = vocabulary[static_cast<std::size_t>(s)].holds_in(judges[j].context);
      slot = std::find(h.begin(), h.end(), char{1}) != h.end() ? 1 : 0;
    }
    return slot == 1;
  };
  auto interchangeable = [&](int a, int b) {
    const auto& sa = vocabulary[static_cast<std::size_t>(a)];
    const auto& sb = vocabulary[static_cast<std::size_t>(b)];
    if (!detail::ranges_meet(sa.lower(), sa.upper(), sb.lower(), sb.upper())) return false;
    if (data && data->tells_apart(a, b, sa.factor(), tolerance)) return false;
    for (std::size_t j = 0; j < judges.size(); ++j) {
      const auto& fs = judges[j].factors;
      if (judges[j].context.cols() == 0 || std::find(fs.begin(), fs.end(), sa.factor()) == fs.end()) continue;
      if (supports(j, a) != supports(j, b)) return false;
      if ((verdict(j, a) - verdict(j, b)).cwiseAbs().mean() > tolerance) return false;
    }
    return true;
  };
  std::vector<std::vector<int>> groups;
  for (std::size_t f = 0; f < factors.size(); ++f) {
    std::vector<std::vector<int>> here;
    for (int s : vocabulary.on_factor(static_cast<int>(f))) {
      auto joined = std::find_if(here.begin(), here.end(), [&](const std::vector<int>& g) {
        return std::all_of(g.begin(), g.end(), [&](int m) { return interchangeable(m, s); });
      });
      if (joined != here.end()) joined->push_back(s);
      else here.push_back({s});
    }
    for (auto& g : here) groups.push_back(std::move(g));
  }
  std::sort(groups.begin(), groups.end(), [](const auto& a, const auto& b) { return a.front() < b.front(); });
  return groups;
}

// The vocabulary with each group as one symbol, and the new id of every old one. A group of one keeps
// its symbol; a larger group becomes `prototype` fitted on the union of its members' data (`data_of`:
// an old symbol's rows on its factor's variables, variables x rows), a start symbol if any member was.
template <typename Density>
  requires DensityEstimator<Density>
std::pair<Vocabulary<Density>, std::vector<int>> merge_symbol_groups(const Vocabulary<Density>& vocabulary,
                                                                     const std::vector<std::vector<int>>& groups,
                                                                     const std::function<Points(int)>& data_of,
                                                                     const Density& prototype, const SymbolConfig& config,
                                                                     std::uint64_t seed) {
  std::vector<int> new_id(vocabulary.size(), -1);
  std::vector<Symbol<Density>> merged;
  std::vector<bool> start;
  for (std::size_t g = 0; g < groups.size(); ++g) {
    const auto& members = groups[g];
    if (members.empty()) fail("merge_symbol_groups: group {} is empty", g);
    bool is_start = false;
    for (int s : members) {
      if (s < 0 || static_cast<std::size_t>(s) >= vocabulary.size() || new_id[static_cast<std::size_t>(s)] >= 0)
        fail("merge_symbol_groups: symbol {} of group {} is not a symbol or is in two groups", s, g);
      new_id[static_cast<std::size_t>(s)] = static_cast<int>(g);
      is_start = is_start || vocabulary[static_cast<std::size_t>(s)].is_start();
    }
    const auto& first = vocabulary[static_cast<std::size_t>(members.front())];
    if (members.size() == 1) {
      merged.push_back(first);
    } else {
      std::vector<Points> parts;
      for (int s : members) {
        parts.push_back(data_of(s));
        if (parts.back().rows() != static_cast<Index>(first.variables().size()))
          fail("merge_symbol_groups: the data of symbol {} has {} variables, its factor {}", s, parts.back().rows(),
               first.variables().size());
      }
      const Points all = side_by_side(parts, static_cast<Index>(first.variables().size()));
      const Index cols = all.cols();
      Rng fit = task_rng(seed, Stage::symbol_merge, 2 * g), draw = task_rng(seed, Stage::symbol_merge, 2 * g + 1);
      Density d = prototype;
      d.fit(all, fit);
      merged.push_back(Symbol<Density>(first.factor(), first.variables(), std::move(d), draw, config.samples).with_support(cols));
    }
    start.push_back(is_start);
  }
  for (std::size_t s = 0; s < new_id.size(); ++s)
    if (new_id[s] < 0) fail("merge_symbol_groups: symbol {} is in no group", s);
  return {Vocabulary<Density>::from_symbols(std::move(merged), start), std::move(new_id)};
}

}  // namespace dpa::abstraction
