// Factors: groups of state variables that every operator outcome changes together or not at all.
// Symbols live on exactly one factor, and every outcome mask is a union of whole factors by
// construction (checked).
#pragma once

#include <algorithm>
#include <span>
#include <vector>

#include "dpa/core/error.hpp"
#include "dpa/core/types.hpp"

namespace dpa::abstraction {

class FactorSet {
public:
  FactorSet() = default;

  // `masks`: every outcome mask in canonical order (operator, then outcome). Variables with the
  // same list of (outcome) occurrences form one factor; the variables no outcome changes share one
  // factor too (as in the reference). Factors are ordered by their first variable.
  FactorSet(Index state_dim, std::span<const Mask> masks) : of_variable_(static_cast<std::size_t>(state_dim), -1) {
    std::vector<std::vector<int>> modifies(static_cast<std::size_t>(state_dim));
    for (std::size_t k = 0; k < masks.size(); ++k)
      for (int v : masks[k]) {
        if (v < 0 || v >= state_dim) fail("FactorSet: mask {} names variable {} of {}", k, v, state_dim);
        modifies[static_cast<std::size_t>(v)].push_back(static_cast<int>(k));
      }
    for (Index v = 0; v < state_dim; ++v) {
      if (of_variable_[static_cast<std::size_t>(v)] >= 0) continue;
      Mask factor;
      for (Index w = v; w < state_dim; ++w)
        if (modifies[static_cast<std::size_t>(w)] == modifies[static_cast<std::size_t>(v)]) {
          factor.push_back(static_cast<int>(w));
          of_variable_[static_cast<std::size_t>(w)] = static_cast<int>(factors_.size());
        }
      factors_.push_back(std::move(factor));
    }
    for (std::size_t k = 0; k < masks.size(); ++k) (void)cover(masks[k]);
  }

  std::size_t size() const { return factors_.size(); }
  const Mask& operator[](std::size_t f) const { return factors_.at(f); }
  const std::vector<Mask>& factors() const { return factors_; }
  int factor_of(int variable) const { return of_variable_.at(static_cast<std::size_t>(variable)); }

  // The factors a mask is made of (ascending); throws if the mask splits a factor.
  std::vector<int> cover(std::span<const int> mask) const {
    std::vector<int> out = touching(mask);
    std::size_t n = 0;
    for (int f : out) n += factors_[static_cast<std::size_t>(f)].size();
    if (n != mask.size()) fail("FactorSet: mask of {} variables is not a union of whole factors", mask.size());
    return out;
  }

  // The factors that share a variable with the mask (ascending): a precondition's factors.
  std::vector<int> touching(std::span<const int> mask) const {
    std::vector<int> out;
    for (int v : mask) {
      if (v < 0 || static_cast<std::size_t>(v) >= of_variable_.size()) fail("FactorSet: variable {} out of range", v);
      out.push_back(of_variable_[static_cast<std::size_t>(v)]);
    }
    std::sort(out.begin(), out.end());
    out.erase(std::unique(out.begin(), out.end()), out.end());
    return out;
  }

  // The variables of the given factors, sorted.
  Mask variables(std::span<const int> factor_ids) const {
    Mask out;
    for (int f : factor_ids) {
      const auto& vs = factors_.at(static_cast<std::size_t>(f));
      out.insert(out.end(), vs.begin(), vs.end());
    }
    std::sort(out.begin(), out.end());
    return out;
  }

  template <typename Archive>
  void serialize(Archive& ar) {
    ar(factors_, of_variable_);
  }

private:
  std::vector<Mask> factors_;
  std::vector<int> of_variable_;
};

}  // namespace dpa::abstraction
