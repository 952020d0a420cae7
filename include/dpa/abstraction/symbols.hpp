// Symbols: a symbol is a density estimator over exactly one factor with a stable integer id. The
// vocabulary holds start symbols (the reset states projected onto each factor) and effect symbols
// (each outcome's density projected onto each factor it changes), de-duplicated by comparing
// per-dimension mean vectors and sample ranges (as the reference does).
#pragma once

#include <cmath>
#include <cstdint>
#include <limits>
#include <numeric>
#include <span>
#include <vector>

#include <Eigen/Core>

#include "dpa/abstraction/common.hpp"
#include "dpa/abstraction/effect.hpp"
#include "dpa/abstraction/factors.hpp"
#include "dpa/core/archive.hpp"
#include "dpa/core/concepts.hpp"
#include "dpa/core/error.hpp"
#include "dpa/core/types.hpp"

namespace dpa::abstraction {

// How a candidate symbol is recognised as one already in the vocabulary.
enum class SymbolIdentity {
  // The reference's test with per-dimension mean vectors: means within mean_gap and sample ranges
  // meeting in every variable; the symbol added first stands for both.
  mean_and_range,
  // Each holds on at least `coverage` of the other's samples; they are one symbol, refitted on the
  // union of the rows of every candidate found to be it (Abstraction::build), so that it describes
  // every outcome it stands for, not only the best supported one's. Scale-free, and symmetric: near-copies of one place merge, two
  // places side by side do not. Under mean_and_range, with a mean gap wider than the symbols themselves, a narrow first
  // symbol swallows every later candidate whose range it meets, and no symbol then holds where the
  // candidate reached beyond it, so no action can start there.
  mutual_coverage,
};

struct SymbolConfig {
  // Samples drawn once per symbol from its own fixed-seed stream; they serve de-duplication,
  // grounding and goal search, so that no comparison or score depends on call order.
  Index samples = 100;
  SymbolIdentity identity = SymbolIdentity::mean_and_range;
  double mean_gap = 0.1;  // mean_and_range: Euclidean distance of the sample means
  bool range_test = true;  // mean_and_range: the sample ranges must meet in every variable
  double coverage = 0.5;  // mutual_coverage: the share of each other's samples each must hold on
  // Interchangeable symbols (interchangeable.hpp): two symbols of a factor whose ranges meet become
  // one when the initiation data do not tell them apart and no precondition or goal classifier
  // differs on them by more than this (mean probability, and share of feasible steps). 0 = off.
  double interchangeable_tolerance = 0;
  Index interchangeable_context = 64;  // states per classifier for that comparison
};

template <typename Density>
  requires DensityEstimator<Density>
class Symbol {
public:
  Symbol(int factor, Mask variables, Density density, Rng& rng, Index samples)
      : factor_(factor), variables_(std::move(variables)), density_(std::move(density)) {
    if (density_.dim() != static_cast<Index>(variables_.size()))
      fail("Symbol: a density of dimension {} for a factor of {} variables", density_.dim(), variables_.size());
    if (samples < 1) fail("SymbolConfig: samples {} must be >= 1", samples);
    samples_ = density_.sample(samples, rng);
    if (samples_.rows() != density_.dim() || samples_.cols() != samples)
      fail("Symbol: the density returned a {}x{} sample for {}x{}", samples_.rows(), samples_.cols(), density_.dim(), samples);
    mean_ = samples_.rowwise().mean();
    lo_ = samples_.rowwise().minCoeff();
    hi_ = samples_.rowwise().maxCoeff();
    // The lowest density among its own samples: a state at least this likely lies inside the
    // region holding (nearly) all of the symbol's mass.
    const Eigen::VectorXd ld = density_.log_density(samples_);
    floor_ = ld.minCoeff();
  }

  // An empty symbol over a copy of `prototype`, for restoring one (serialize).
  explicit Symbol(Density prototype) : factor_(-1), density_(std::move(prototype)) {}
  template <typename Archive>
  void serialize(Archive& ar) {
    ar(id_, factor_, variables_, density_, samples_, mean_, lo_, hi_, floor_, start_, support_);
  }

  int id() const { return id_; }
  int factor() const { return factor_; }
  const Mask& variables() const { return variables_; }
  const Density& density() const { return density_; }
  const Points& samples() const { return samples_; }  // variables x samples
  const State& mean() const { return mean_; }
  const State& lower() const { return lo_; }  // per-variable sample range
  const State& upper() const { return hi_; }
  bool is_start() const { return start_; }
  // How many rows of data its density was fitted from (SymbolIdentity::mutual_coverage keeps the
  // better supported of two equal symbols).
  Index support() const { return support_; }
  Symbol& with_support(Index n) {
    support_ = n;
    return *this;
  }
  double log_density_floor() const { return floor_; }

  // log p(state restricted to the factor).
  template <typename Derived>
  double log_density(const Eigen::MatrixBase<Derived>& state) const {
    return log_densities(state)(0);
  }
  // The same for each column of full low-level states, in one density call.
  template <typename Derived>
  Eigen::VectorXd log_densities(const Eigen::MatrixBase<Derived>& states) const {
    Points x(static_cast<Index>(variables_.size()), states.cols());
    for (std::size_t v = 0; v < variables_.size(); ++v) x.row(static_cast<Index>(v)) = states.row(variables_[v]);
    return density_.log_density(x);
  }
  // Whether the symbol holds in a full low-level state: the state's factor values are at least as
  // likely as the symbol's least likely own sample.
  template <typename Derived>
  bool holds(const Eigen::MatrixBase<Derived>& state) const {
    return log_density(state) >= floor_;
  }
  // holds() for each column of `states`.
  template <typename Derived>
  std::vector<char> holds_in(const Eigen::MatrixBase<Derived>& states) const {
    const Eigen::VectorXd ld = log_densities(states);
    std::vector<char> out(static_cast<std::size_t>(ld.size()));
    for (Index c = 0; c < ld.size(); ++c) out[static_cast<std::size_t>(c)] = ld(c) >= floor_;
    return out;
  }

  // Whether `other` is this symbol (same factor, then SymbolConfig::identity).
  bool same_as(const Symbol& other, const SymbolConfig& config) const {
    if (factor_ != other.factor_ || variables_ != other.variables_) return false;
    if (config.identity == SymbolIdentity::mutual_coverage)
      return coverage_of(other.samples_) >= config.coverage && other.coverage_of(samples_) >= config.coverage;
    if ((mean_ - other.mean_).norm() > config.mean_gap) return false;
    if (config.range_test)
      for (Index v = 0; v < lo_.size(); ++v)
        if (lo_(v) > other.hi_(v) || other.lo_(v) > hi_(v)) return false;
    return true;
  }
  // The fraction of `points` (factor variables x points) in which the symbol holds.
  double coverage_of(const Points& points) const {
    if (points.cols() == 0) return 1.0;
    return static_cast<double>((density_.log_density(points).array() >= floor_).count()) / static_cast<double>(points.cols());
  }

private:
  template <typename D>
    requires DensityEstimator<D>
  friend class Vocabulary;

  int id_ = -1;
  int factor_;
  Mask variables_;
  Density density_;
  Points samples_;
  State mean_, lo_, hi_;
  double floor_ = -std::numeric_limits<double>::infinity();
  bool start_ = false;
  Index support_ = 0;
};

// The symbols in id order. Adding returns the id of the first existing symbol the candidate equals
// (under mutual_coverage the candidate's density replaces that symbol's when it was fitted from more
// rows, so that later candidates are compared with the better supported one; the id stays), else
// appends it. Candidates must be added in canonical order.
template <typename Density>
  requires DensityEstimator<Density>
class Vocabulary {
public:
  int add(Symbol<Density> candidate, const SymbolConfig& config, bool start = false) {
    for (auto& s : symbols_)
      if (s.same_as(candidate, config)) {
        const int id = s.id_;
        const bool was_start = s.start_ || start;
        if (config.identity == SymbolIdentity::mutual_coverage && candidate.support_ > s.support_) s = std::move(candidate);
        s.id_ = id;
        s.start_ = was_start;
        return id;
      }
    candidate.id_ = static_cast<int>(symbols_.size());
    candidate.start_ = start;
    symbols_.push_back(std::move(candidate));
    return symbols_.back().id_;
  }

  // Symbol `id` becomes `replacement` (a density over the same factor), keeping its id and start flag.
  void replace(int id, Symbol<Density> replacement) {
    if (id < 0 || static_cast<std::size_t>(id) >= symbols_.size()) fail("Vocabulary::replace: no symbol {} (of {})", id, symbols_.size());
    auto& s = symbols_[static_cast<std::size_t>(id)];
    if (replacement.factor_ != s.factor_ || replacement.variables_ != s.variables_)
      fail("Vocabulary::replace: symbol {} is over factor {}, its replacement over factor {}", id, s.factor_, replacement.factor_);
    replacement.id_ = id;
    replacement.start_ = s.start_;
    s = std::move(replacement);
  }

  // The given symbols as a vocabulary, ids in order; start[k] marks start symbols.
  static Vocabulary from_symbols(std::vector<Symbol<Density>> symbols, const std::vector<bool>& start) {
    if (start.size() != symbols.size()) fail("Vocabulary::from_symbols: {} start flags for {} symbols", start.size(), symbols.size());
    Vocabulary v;
    for (std::size_t k = 0; k < symbols.size(); ++k) {
      symbols[k].id_ = static_cast<int>(k);
      symbols[k].start_ = start[k];
    }
    v.symbols_ = std::move(symbols);
    return v;
  }

  // Saves or restores the symbols; their densities are restored into copies of `prototype`.
  template <typename Archive>
  void serialize(Archive& ar, const Density& prototype) {
    serialize_from_prototype(ar, symbols_, Symbol<Density>(prototype));
    for (std::size_t k = 0; k < symbols_.size(); ++k)
      if (symbols_[k].id_ != static_cast<int>(k)) fail("Vocabulary: restored symbol {} has id {}", k, symbols_[k].id_);
  }

  std::size_t size() const { return symbols_.size(); }
  const Symbol<Density>& operator[](std::size_t id) const { return symbols_.at(id); }
  const std::vector<Symbol<Density>>& symbols() const { return symbols_; }
  std::vector<int> on_factor(int factor) const {
    std::vector<int> out;
    for (const auto& s : symbols_)
      if (s.factor() == factor) out.push_back(s.id());
    return out;
  }

private:
  std::vector<Symbol<Density>> symbols_;
};

// Symbol `id` refitted on the union of `parts` (its factor's variables x rows each), in an order
// shuffled with the seed so that no cross-validation fold of the density holds one part alone.
template <typename Density>
  requires DensityEstimator<Density>
void refit_on_union(Vocabulary<Density>& vocabulary, int id, const std::vector<Points>& parts, const Density& prototype,
                    const SymbolConfig& config, std::uint64_t seed) {
  if (id < 0 || static_cast<std::size_t>(id) >= vocabulary.size()) fail("refit_on_union: no symbol {} (of {})", id, vocabulary.size());
  const auto& old = vocabulary[static_cast<std::size_t>(id)];
  const auto rows = static_cast<Index>(old.variables().size());
  Index cols = 0;
  for (std::size_t p = 0; p < parts.size(); ++p) {
    if (parts[p].rows() != rows)
      fail("refit_on_union: part {} of symbol {} has {} variables, its factor {}", p, id, parts[p].rows(), rows);
    cols += parts[p].cols();
  }
  if (cols == 0) fail("refit_on_union: symbol {} was given no rows", id);
  std::vector<Index> order(static_cast<std::size_t>(cols));
  std::iota(order.begin(), order.end(), Index{0});
  const auto u = static_cast<std::uint64_t>(id);
  Rng shuffling = task_rng(seed, Stage::symbol_union, 3 * u), fit = task_rng(seed, Stage::symbol_union, 3 * u + 1),
      draw = task_rng(seed, Stage::symbol_union, 3 * u + 2);
  shuffle(order, shuffling);
  const Points joined = side_by_side(parts, rows);
  Density d = prototype;
  d.fit(gather(joined, order), fit);
  vocabulary.replace(id, Symbol<Density>(old.factor(), old.variables(), std::move(d), draw, config.samples).with_support(cols));
}

// Draws candidate k of the canonical order with its own stream, so that the samples (hence every
// comparison) depend only on the seed and the candidate's position.
class CandidateStreams {
public:
  explicit CandidateStreams(std::uint64_t seed) : seed_(seed) {}
  Rng next() { return task_rng(seed_, Stage::symbol, count_++); }

private:
  std::uint64_t seed_;
  std::uint64_t count_ = 0;
};

// Start symbols: one density over all variables of the reset states (one per column), projected
// onto each factor in factor order. Returns one symbol id per factor.
template <typename Density>
  requires DensityEstimator<Density>
std::vector<int> add_start_symbols(Vocabulary<Density>& vocabulary, const FactorSet& factors, const Points& initial_states,
                                   const Density& prototype, const SymbolConfig& config, CandidateStreams& streams,
                                   Rng& fit_rng) {
  if (initial_states.cols() == 0) fail("add_start_symbols: no initial states (reset states) were recorded");
  Density full = prototype;
  full.fit(initial_states, fit_rng);
  std::vector<int> ids;
  Mask all(static_cast<std::size_t>(initial_states.rows()));
  for (std::size_t v = 0; v < all.size(); ++v) all[v] = static_cast<int>(v);
  for (std::size_t f = 0; f < factors.size(); ++f) {
    const auto keep = positions_in(factors[f], all, "add_start_symbols");
    Rng stream = streams.next();
    ids.push_back(vocabulary.add(Symbol<Density>(static_cast<int>(f), factors[f], full.marginal(keep), stream, config.samples)
                                     .with_support(initial_states.cols()),
                                 config, true));
  }
  return ids;
}

// The symbols an outcome's effect asserts: its density projected onto each factor of its mask, in
// factor order (the density itself when the mask is one factor).
template <typename Density>
  requires DensityEstimator<Density>
std::vector<int> add_effect_symbols(Vocabulary<Density>& vocabulary, const FactorSet& factors, const Effect<Density>& effect,
                                    const SymbolConfig& config, CandidateStreams& streams) {
  std::vector<int> ids;
  const auto fs = factors.cover(effect.mask);
  for (int f : fs) {
    const Mask& vars = factors[static_cast<std::size_t>(f)];
    Rng stream = streams.next();
    if (fs.size() == 1) {
      ids.push_back(vocabulary.add(Symbol<Density>(f, vars, effect.density, stream, config.samples).with_support(effect.rows),
                                   config));
    } else {
      const auto keep = positions_in(vars, effect.mask, "add_effect_symbols");
      ids.push_back(
          vocabulary.add(Symbol<Density>(f, vars, effect.density.marginal(keep), stream, config.samples).with_support(effect.rows),
                         config));
    }
  }
  return ids;
}

}  // namespace dpa::abstraction
