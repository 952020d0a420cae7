// Effect learning: per partition outcome, a density estimator over the outcome's mask variables of
// the next states (every other variable is unchanged: frame axiom), its empirical probability, and
// its reward as the empirical mean over its rows.
#pragma once

#include <numeric>
#include <span>
#include <vector>

#include "dpa/abstraction/common.hpp"
#include "dpa/abstraction/partition.hpp"
#include "dpa/core/concepts.hpp"
#include "dpa/core/dataset.hpp"
#include "dpa/core/error.hpp"
#include "dpa/core/types.hpp"

namespace dpa::abstraction {

template <typename Density>
  requires DensityEstimator<Density>
struct Effect {
  Mask mask;           // the variables this outcome changes (sorted); the density's dimensions
  Density density;     // over next_state[mask]
  double probability;  // empirical frequency within its partition
  double reward;       // mean of the reward column over the outcome's rows
  Index rows;          // how many transitions support it

  template <typename Archive>
  void serialize(Archive& ar) {
    ar(mask, density, probability, reward, rows);
  }
};

template <typename Density>
  requires DensityEstimator<Density>
Effect<Density> learn_effect(const TransitionData& transitions, const Partition& partition, std::size_t outcome,
                             const Density& prototype, Rng& rng) {
  if (outcome >= partition.outcomes.size())
    fail("learn_effect: option {} partition {} has no outcome {}", partition.option, partition.index, outcome);
  const auto& o = partition.outcomes[outcome];
  if (o.mask.empty())
    fail("learn_effect: option {} partition {} outcome {} has an empty mask (nothing changed)", partition.option,
         partition.index, outcome);
  if (o.rows.empty()) fail("learn_effect: option {} partition {} outcome {} has no rows", partition.option, partition.index, outcome);
  for (Index r : o.rows)
    if (transitions.mask(r) != o.mask)
      fail("learn_effect: option {} partition {} outcome {}: row {} changed other variables than the outcome's mask",
           partition.option, partition.index, outcome, r);
  Density d = prototype;
  d.fit(gather(transitions.next_states(), o.rows, o.mask), rng);
  if (d.dim() != static_cast<Index>(o.mask.size()))
    fail("learn_effect: the density estimator has dimension {} after fitting {} variables", d.dim(), o.mask.size());
  double reward = 0;
  for (Index r : o.rows) reward += transitions.reward(r);
  reward /= static_cast<double>(o.rows.size());
  return Effect<Density>{o.mask, std::move(d), partition.probability(outcome), reward, static_cast<Index>(o.rows.size())};
}

// All outcomes of a partition, in outcome order, from one stream.
template <typename Density>
  requires DensityEstimator<Density>
std::vector<Effect<Density>> learn_effects(const TransitionData& transitions, const Partition& partition,
                                           const Density& prototype, Rng& rng) {
  std::vector<Effect<Density>> out;
  out.reserve(partition.outcomes.size());
  for (std::size_t j = 0; j < partition.outcomes.size(); ++j)
    out.push_back(learn_effect(transitions, partition, j, prototype, rng));
  return out;
}

}  // namespace dpa::abstraction
