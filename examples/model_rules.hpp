// The abstraction's opt-in rules as command-line options, shared by treasure_game and abstract so
// that one flag sets the same configuration in both (a model rebuilt by `abstract` from a run's
// saved data is the run's model only if the two agree).
#pragma once

#include <CLI/CLI.hpp>

#include <dpa/abstraction/abstraction.hpp>
#include <dpa/learn/feature_selection.hpp>

namespace dpa_examples {

struct ModelRules {
  bool resolve_conflicts = false;  // PreconditionSvmConfig::resolve_conflicts
  bool require_support = false;    // GroundingConfig::require_support
  double symbol_coverage = 0;      // SymbolConfig::min_coverage (0 = the reference's duplicate test)
  double split_gap = 0;            // PartitionConfig::split_gap (0 = off, the reference)
  double reuse_settings = 0;       // PreconditionConfig::reuse_growth (0 = off: every build searches)
  bool reuse_sigmoid = false;      // PreconditionConfig::reuse_sigmoid

  void add_options(CLI::App& cmd) {
    cmd.add_flag("--resolve-conflicts", resolve_conflicts,
                 "add precondition variables that resolve label conflicts (off by default)");
    cmd.add_flag("--require-support", require_support,
                 "a precondition symbol must hold in one of its partition's start states (off by default)");
    cmd.add_option("--symbol-coverage", symbol_coverage,
                   "a candidate symbol joins an existing one only if that one holds in this fraction of its "
                   "samples (0 = off, the reference's test)")
        ->check(CLI::Range(0.0, 1.0));
    cmd.add_option("--split-gap", split_gap,
                   "cut an effect cluster where its start regions end more than this far apart (0 = off)")
        ->check(CLI::NonNegativeNumber);
    cmd.add_option("--reuse-settings", reuse_settings,
                   "fit a precondition with the previous build's variables and (C, gamma) while its data grew "
                   "by at most this fraction since they were searched (0 = off, search every build)")
        ->check(CLI::NonNegativeNumber);
    cmd.add_flag("--reuse-sigmoid", reuse_sigmoid,
                 "with --reuse-settings, keep the reused precondition's Platt sigmoid too (one SVM fit instead "
                 "of six)");
  }

  // The library settings; the Abstraction's constructor refuses inconsistent ones (reuse_sigmoid
  // without reuse_settings) with a message naming them.
  void apply(dpa::AbstractionConfig& config, dpa::learn::PreconditionSvmConfig& svm) const {
    config.grounding.require_support = require_support;
    config.symbols.min_coverage = symbol_coverage;
    config.partition.split_gap = split_gap;
    config.precondition.reuse_growth = reuse_settings;
    config.precondition.reuse_sigmoid = reuse_sigmoid;
    svm.resolve_conflicts = resolve_conflicts;
  }
};

}  // namespace dpa_examples
