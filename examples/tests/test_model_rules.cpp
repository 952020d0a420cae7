// The programs' rule options (examples/model_rules.hpp): what the defaults, --reference-rules, the
// --no-x flags and the reuse pair resolve to, parsed as a program would parse them.
#include <algorithm>
#include <initializer_list>
#include <string>
#include <vector>

#include <catch2/catch.hpp>

#include "../model_rules.hpp"

namespace {

using dpa_examples::ModelRules;
using dpa_examples::RuleOptions;

// What a command of treasure_game holds: the model rules and one loop rule of each kind.
struct Parsed {
  ModelRules rules;
  bool narrow_goal = true;
  int goal_states = 5;
};

Parsed parse(std::vector<std::string> args) {
  Parsed p;
  CLI::App app{"test"};
  RuleOptions options(app, p.rules);
  options.flag("--narrow-goal", p.narrow_goal, false, "narrow the goal");
  options.value("--goal-states", p.goal_states, 0, "goal states");
  std::reverse(args.begin(), args.end());  // CLI11 takes a vector of arguments last first
  app.parse(args);
  options.resolve();
  return p;
}

}  // namespace

TEST_CASE("model rules: the programs' defaults are the recommended rules", "[examples][rules]") {
  const auto p = parse({});
  CHECK(p.rules.resolve_conflicts);
  CHECK(p.rules.require_support);
  CHECK(p.rules.reuse_settings == 0.25);
  CHECK(p.rules.reuse_sigmoid);
  CHECK(p.rules.keep_agreement == 0.99);
  CHECK(p.rules.mutual_symbols);
  CHECK(p.rules.observed_grounding);
  CHECK(p.rules.whole_factors);
  CHECK(p.rules.split_next_options);
  CHECK(p.rules.interchangeable == 0);  // measured, not made a default (examples/results/README.md)
  CHECK(p.narrow_goal);
  CHECK(p.goal_states == 5);

  dpa::AbstractionConfig config;
  dpa::learn::PreconditionSvmConfig svm;
  p.rules.apply(config, svm);
  CHECK(svm.resolve_conflicts);
  CHECK(config.grounding.require_support);
  CHECK(config.precondition.reuse_growth == 0.25);
  CHECK(config.precondition.reuse_sigmoid);
  CHECK(config.precondition.keep_agreement == 0.99);
  CHECK(config.symbols.identity == dpa::abstraction::SymbolIdentity::mutual_coverage);
  CHECK(config.grounding.evidence_rows == 2);
  CHECK(config.partition.split_next_options);
  CHECK(config.symbols.interchangeable_tolerance == 0);
  const auto on = parse({"--interchangeable-symbols", "0.1"});
  CHECK(on.rules.interchangeable == 0.1);
  on.rules.apply(config, svm);
  CHECK(config.symbols.interchangeable_tolerance == 0.1);
}

TEST_CASE("model rules: --reference-rules turns off every rule not given, in any order", "[examples][rules]") {
  const auto ref = parse({"--reference-rules"});
  CHECK_FALSE(ref.rules.resolve_conflicts);
  CHECK_FALSE(ref.rules.require_support);
  CHECK(ref.rules.reuse_settings == 0);
  CHECK_FALSE(ref.rules.reuse_sigmoid);
  CHECK(ref.rules.keep_agreement == 0);
  CHECK_FALSE(ref.rules.mutual_symbols);
  CHECK_FALSE(ref.rules.observed_grounding);
  CHECK_FALSE(ref.rules.split_next_options);
  CHECK(ref.rules.interchangeable == 0);
  CHECK_FALSE(ref.narrow_goal);
  CHECK(ref.goal_states == 0);

  // The reference's values are the library's own defaults, so the library alone is the reference.
  dpa::AbstractionConfig library;
  dpa::learn::PreconditionSvmConfig library_svm;
  CHECK(ref.rules.resolve_conflicts == library_svm.resolve_conflicts);
  CHECK(ref.rules.require_support == library.grounding.require_support);
  CHECK(ref.rules.reuse_settings == library.precondition.reuse_growth);
  CHECK(ref.rules.reuse_sigmoid == library.precondition.reuse_sigmoid);
  CHECK(ref.rules.keep_agreement == library.precondition.keep_agreement);
  CHECK(library.symbols.identity == dpa::abstraction::SymbolIdentity::mean_and_range);
  CHECK(library.grounding.evidence_rows == 0);
  CHECK(library.symbols.interchangeable_tolerance == ref.rules.interchangeable);

  for (const auto& args : {std::vector<std::string>{"--reference-rules", "--resolve-conflicts", "--goal-states", "3"},
                           std::vector<std::string>{"--resolve-conflicts", "--goal-states", "3", "--reference-rules"}}) {
    const auto p = parse(args);
    CHECK(p.rules.resolve_conflicts);
    CHECK(p.goal_states == 3);
    CHECK_FALSE(p.rules.require_support);
    CHECK_FALSE(p.narrow_goal);
  }
}

TEST_CASE("model rules: --no-x turns one rule off, and --x with --no-x is refused", "[examples][rules]") {
  const auto p = parse({"--no-require-support", "--no-narrow-goal"});
  CHECK_FALSE(p.rules.require_support);
  CHECK_FALSE(p.narrow_goal);
  CHECK(p.rules.resolve_conflicts);
  CHECK_THROWS_AS(parse({"--require-support", "--no-require-support"}), CLI::ExcludesError);
}

TEST_CASE("model rules: the sigmoid follows the reuse unless it is given", "[examples][rules]") {
  CHECK_FALSE(parse({"--reuse-settings", "0"}).rules.reuse_sigmoid);
  CHECK(parse({"--reuse-settings", "0.5"}).rules.reuse_sigmoid);
  CHECK_FALSE(parse({"--no-reuse-sigmoid"}).rules.reuse_sigmoid);
  // Given explicitly without the reuse it stays on, so that the library's check refuses it by name
  // rather than the program silently dropping it.
  const auto explicit_sigmoid = parse({"--reuse-settings", "0", "--reuse-sigmoid"});
  CHECK(explicit_sigmoid.rules.reuse_sigmoid);
  dpa::AbstractionConfig config;
  dpa::learn::PreconditionSvmConfig svm;
  explicit_sigmoid.rules.apply(config, svm);
  CHECK_THROWS_AS(dpa::Abstraction(config, dpa::learn::PreconditionSvm(svm)), dpa::Error);
}
