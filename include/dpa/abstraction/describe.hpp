// A plain-text description of a SymbolicModel, for reading a model that a plan fails in: factors
// with their variables, every symbol with its factor, sample mean and spread, every partition with its
// precondition mask and outcomes (probability, rows, the symbols each adds), each option's feasibility
// when it is learned apart (PreconditionConfig::separate_feasibility), every grounded action with
// its outcome probabilities, and the goal. `abstract` writes it as model.txt, and `treasure_game run`
// writes one per cycle.
#pragma once

#include <cstddef>
#include <string>

#include <fmt/format.h>

#include "dpa/abstraction/abstraction.hpp"
#include "dpa/core/types.hpp"

namespace dpa::abstraction {

// "[0,3,4]"
inline std::string mask_text(const Mask& m) { return fmt::format("[{}]", fmt::join(m, ",")); }

template <typename Classifier, typename Density>
std::string describe_model(const SymbolicModel<Classifier, Density>& m) {
  std::string out;
  out += fmt::format("factors {}\n", m.factors().size());
  for (std::size_t f = 0; f < m.factors().size(); ++f)
    out += fmt::format("  factor {} variables {} symbols {}\n", f, mask_text(m.factors()[f]),
                       m.vocabulary().on_factor(static_cast<int>(f)).size());
  out += fmt::format("symbols {}\n", m.symbol_count());
  for (std::size_t s = 0; s < m.symbol_count(); ++s) {
    const auto& y = m.symbol(static_cast<int>(s));
    const auto& X = y.samples();
    const State spread = ((X.colwise() - y.mean()).array().square().rowwise().mean()).sqrt();
    out += fmt::format("  symbol_{} factor {} variables {} mean", s, y.factor(), mask_text(y.variables()));
    for (Index v = 0; v < y.mean().size(); ++v) out += fmt::format(" {:.4f}", y.mean()(v));
    out += " sd";
    for (Index v = 0; v < spread.size(); ++v) out += fmt::format(" {:.4f}", spread(v));
    out += y.is_start() ? " start\n" : "\n";
  }
  for (std::size_t p = 0; p < m.partitions().size(); ++p) {
    const OptionId o = m.partitions()[p].option;
    const auto* f = m.feasibility(o);
    if (!f || (p > 0 && m.partitions()[p - 1].option == o)) continue;
    out += fmt::format("feasibility option {} ({}) {} (+{} / -{})\n", o,
                       m.option_label(o).empty() ? m.option_name(o) : m.option_label(o),
                       f->is_always() ? std::string("always") : mask_text(f->mask()), f->positives(), f->negatives());
  }
  out += fmt::format("partitions {}\n", m.partitions().size());
  for (std::size_t p = 0; p < m.partitions().size(); ++p) {
    const auto& part = m.partitions()[p];
    const auto& pre = m.precondition(p);
    out += fmt::format("  partition {} option {} ({}) index {} rows {} precondition {} (+{} / -{})\n", p, part.option,
                       m.option_label(part.option).empty() ? m.option_name(part.option) : m.option_label(part.option),
                       part.index, part.size(),
                       pre.is_always() ? std::string("always") : mask_text(pre.mask()), pre.positives(), pre.negatives());
    for (std::size_t j = 0; j < part.outcomes.size(); ++j) {
      const auto& e = m.effects(p)[j];
      std::string adds;
      for (int s : m.add_list(p, j)) adds += fmt::format(" symbol_{}", s);
      out += fmt::format("    outcome {} mask {} probability {:.4f} reward {:.2f} rows {} adds{}\n", j, mask_text(e.mask),
                         e.probability, e.reward, e.rows, adds);
    }
  }
  out += fmt::format("actions {}\n", m.actions().size());
  for (std::size_t k = 0; k < m.actions().size(); ++k) {
    const auto& a = m.action(k);
    out += fmt::format("  {} partition {} score {:.4f} outcomes", m.action_name(k), a.partition, a.score);
    for (const auto& o : a.outcomes)
      out += o.failure() ? fmt::format(" fail:{:.4f}", o.probability) : fmt::format(" {}:{:.4f}", o.outcome, o.probability);
    out += "\n";
  }
  if (m.goal_symbols()) {
    out += "goal";
    for (int s : m.goal()->symbols) out += fmt::format(" symbol_{}", s);
    out += fmt::format(" score {:.4f}\n", m.goal()->score);
  } else {
    out += "goal none\n";
  }
  return out;
}

}  // namespace dpa::abstraction
