// The model rules as command-line options shared by treasure_game and abstract, so that one flag sets
// the same configuration in both (a model rebuilt by `abstract` from a run's saved data is the run's
// model only if the two agree). The defaults are the library's recommended presets
// (AbstractionConfig::recommended(), PreconditionSvmConfig::recommended()) and `--reference-rules`
// gives the reference presets; the evidence for each rule is in examples/results/README.md. Each
// on/off rule has an --x / --no-x pair.
#pragma once

#include <algorithm>
#include <functional>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>
#include <fmt/format.h>

#include <dpa/abstraction/abstraction.hpp>
#include <dpa/learn/precondition_svm.hpp>

namespace dpa_examples {

// The rules' values, read from a pair of presets; default-constructed: the recommended ones.
struct ModelRules {
  bool resolve_conflicts = false;  // PreconditionSvmConfig::resolve_conflicts
  bool require_support = false;    // GroundingConfig::require_support
  bool joint_support = false;      // GroundingConfig::require_joint_support
  bool observed_support = false;   // GroundingConfig::support_by_observation
  bool mutual_symbols = false;     // SymbolConfig::identity = mutual_coverage (off: mean_and_range)
  bool observed_grounding = false; // GroundingConfig::evidence_rows = 2 (off: 0)
  bool split_next_options = false; // PartitionConfig::split_next_options
  double reuse_settings = 0;       // PreconditionConfig::reuse_growth (0 = off: every build searches)
  bool reuse_sigmoid = false;      // PreconditionConfig::reuse_sigmoid
  double keep_agreement = 0;       // PreconditionConfig::keep_agreement (0 = off: refit every build)
  bool whole_factors = false;      // PreconditionConfig::whole_factors
  bool separate_feasibility = false;  // PreconditionConfig::separate_feasibility
  double interchangeable = 0;      // SymbolConfig::interchangeable_tolerance (0 = off)

  ModelRules() : ModelRules(dpa::AbstractionConfig::recommended(), dpa::learn::PreconditionSvmConfig::recommended()) {}
  ModelRules(const dpa::AbstractionConfig& c, const dpa::learn::PreconditionSvmConfig& svm)
      : resolve_conflicts(svm.resolve_conflicts),
        require_support(c.grounding.require_support),
        joint_support(c.grounding.require_joint_support),
        observed_support(c.grounding.support_by_observation),
        mutual_symbols(c.symbols.identity == dpa::abstraction::SymbolIdentity::mutual_coverage),
        observed_grounding(c.grounding.evidence_rows > 0),
        split_next_options(c.partition.split_next_options),
        reuse_settings(c.precondition.reuse_growth),
        reuse_sigmoid(c.precondition.reuse_sigmoid),
        keep_agreement(c.precondition.keep_agreement),
        whole_factors(c.precondition.whole_factors),
        separate_feasibility(c.precondition.separate_feasibility),
        interchangeable(c.symbols.interchangeable_tolerance) {}

  static ModelRules recommended() { return {}; }
  static ModelRules reference() {
    return {dpa::AbstractionConfig::reference(), dpa::learn::PreconditionSvmConfig::reference()};
  }

  // The library settings; the Abstraction's constructor refuses inconsistent ones (reuse_sigmoid
  // without reuse_settings) with a message naming them.
  void apply(dpa::AbstractionConfig& config, dpa::learn::PreconditionSvmConfig& svm) const {
    config.grounding.require_support = require_support;
    config.grounding.require_joint_support = joint_support;
    config.grounding.support_by_observation = observed_support;
    config.symbols.identity =
        mutual_symbols ? dpa::abstraction::SymbolIdentity::mutual_coverage : dpa::abstraction::SymbolIdentity::mean_and_range;
    config.grounding.evidence_rows = observed_grounding ? dpa::AbstractionConfig::recommended().grounding.evidence_rows : 0;
    config.partition.split_next_options = split_next_options;
    config.precondition.reuse_growth = reuse_settings;
    config.precondition.reuse_sigmoid = reuse_sigmoid;
    config.precondition.keep_agreement = keep_agreement;
    config.precondition.whole_factors = whole_factors;
    config.precondition.separate_feasibility = separate_feasibility;
    config.symbols.interchangeable_tolerance = interchangeable;
    svm.resolve_conflicts = resolve_conflicts;
  }
};

// Binds ModelRules (and any further rule of a program, such as the loop's) to a command: each rule's
// option, and `--reference-rules`, which sets every rule not given explicitly to the reference's value
// whatever the order on the command line. Call resolve() after parsing. Keeps pointers into the
// command and the values, so it lives as long as both and is not copied.
class RuleOptions {
 public:
  RuleOptions(CLI::App& cmd, ModelRules& rules) : cmd_(cmd), rules_(rules) {
    cmd.add_flag("--reference-rules", reference_,
                 "the reference pipeline's rules: every rule below that is not given explicitly is turned off");
    const ModelRules ref = ModelRules::reference();
    flag("--resolve-conflicts", rules.resolve_conflicts, ref.resolve_conflicts,
         "add precondition variables that resolve label conflicts");
    flag("--require-support", rules.require_support, ref.require_support,
         "a precondition (or goal) symbol must hold in one of its partition's (goal's) own states");
    flag("--joint-support", rules.joint_support, ref.joint_support,
         "with --require-support, a precondition (or goal) must hold as a whole in one of those states");
    observed_support_ = flag("--observed-support", rules.observed_support, ref.observed_support,
         "with --require-support, a precondition (or goal) symbol must be the one observed in one of those states "
         "(the most likely that holds there), not merely hold there; a start symbol need only hold there; off "
         "with --no-require-support unless given");
    flag("--mutual-symbols", rules.mutual_symbols, ref.mutual_symbols,
         "two candidate symbols are one when each holds on half the other's samples, fitted on the rows of both "
         "(off: the reference's "
         "means within 0.1 and ranges meeting)");
    flag("--observed-grounding", rules.observed_grounding, ref.observed_grounding,
         "an action takes its probabilities and outcomes from the recorded data where they saw its precondition "
         "(off: the classifier's score and the partition-wide frequencies)");
    flag("--split-next-options", rules.split_next_options, ref.split_next_options,
         "cut an effect cluster where its rows end in states that afford different options and those ends do "
         "not meet");
    value("--reuse-settings", rules.reuse_settings, ref.reuse_settings,
          "fit a precondition with the previous build's variables and (C, gamma) while its data grew by at most "
          "this fraction since they were searched (0 = off, search every build)")
        ->check(CLI::NonNegativeNumber);
    value("--keep-preconditions", rules.keep_agreement, ref.keep_agreement,
          "keep the previous build's precondition unchanged where it labels at least this share of the new "
          "positives and of the new negatives right (0 = off, refit every build)")
        ->check(CLI::Range(0.0, 1.0));
    flag("--whole-factors", rules.whole_factors, ref.whole_factors,
         "a precondition reads every variable of each factor it selects a variable of");
    flag("--separate-feasibility", rules.separate_feasibility, ref.separate_feasibility,
         "learn whether an option can start (all its initiation rows) apart from which partition follows (its "
         "starts); a precondition is the product of the two");
    value("--interchangeable-symbols", rules.interchangeable, ref.interchangeable,
          "two symbols of a factor whose ranges meet are one when the initiation data do not tell them apart "
          "and no precondition or goal classifier differs on them by more than this mean probability (0 = off)")
        ->check(CLI::Range(0.0, 1.0));
    reuse_sigmoid_ = flag("--reuse-sigmoid", rules.reuse_sigmoid, ref.reuse_sigmoid,
                          "with --reuse-settings, keep the reused precondition's Platt sigmoid too (one SVM fit "
                          "instead of six); off when --reuse-settings is 0 unless given");
  }
  RuleOptions(const RuleOptions&) = delete;
  RuleOptions& operator=(const RuleOptions&) = delete;

  // A further on/off rule with --name and --no-name; `reference` is its value under --reference-rules.
  CLI::Option* flag(const std::string& name, bool& value, bool reference, const std::string& what) {
    // Two flags rather than CLI11's "--x,!--no-x", whose help shows a confusing "{false}"; they
    // exclude each other, so a command line cannot say both.
    const std::string negated = "--no-" + name.substr(2);
    const bool initial = value;
    auto* on = cmd_.add_flag_callback(name, [&value] { value = true; },
                                      fmt::format("{} ({} by default)", what, initial ? "on" : "off"));
    auto* off = cmd_.add_flag_callback(negated, [&value] { value = false; }, fmt::format("turn {} off", name));
    on->excludes(off);
    resets_.push_back({{on, off}, [&value, reference] { value = reference; }});
    return on;
  }

  // A further rule with a value; `reference` is its value under --reference-rules.
  template <typename T>
  CLI::Option* value(const std::string& name, T& value, T reference, const std::string& what) {
    auto* option = cmd_.add_option(name, value, what)->capture_default_str();
    resets_.push_back({{option}, [&value, reference] { value = reference; }});
    return option;
  }

  // Sets the rules the command line left alone; call after the command is parsed.
  void resolve() {
    if (reference_)
      for (const auto& r : resets_)
        if (std::none_of(r.options.begin(), r.options.end(), [](const CLI::Option* o) { return o->count() > 0; }))
          r.to_reference();
    // The sigmoid is kept only for a reused precondition: without the reuse, the default means off
    // (an explicit --reuse-sigmoid without it is refused by the library's check).
    if (!(rules_.reuse_settings > 0) && reuse_sigmoid_->count() == 0) rules_.reuse_sigmoid = false;
    // Likewise support by observation refines --require-support: without it, off unless given.
    if (!rules_.require_support && observed_support_->count() == 0) rules_.observed_support = false;
  }

 private:
  struct Reset {
    std::vector<CLI::Option*> options;  // the rule's options: given explicitly if any was
    std::function<void()> to_reference;
  };
  CLI::App& cmd_;
  ModelRules& rules_;
  bool reference_ = false;
  CLI::Option* reuse_sigmoid_ = nullptr;
  CLI::Option* observed_support_ = nullptr;
  std::vector<Reset> resets_;
};

}  // namespace dpa_examples
