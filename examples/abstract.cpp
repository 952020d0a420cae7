// abstract: dataset -> PPDDL. Reads a transitions and an initiation CSV, runs the skills-to-symbols
// abstraction and writes domain.ppddl, problem.ppddl and model.txt (symbols with factor, sample
// mean and spread; operators with partition and probabilities), optionally SVG pictures of symbols.
//   abstract transitions.csv initiation.csv --out DIR [--seed N] [--threads N]
//            [--option-names a,b,...] [--domain-name NAME] [--svg DIR] [--svg-vars i,j]
//            [--reference-rules] [--[no-]resolve-conflicts] [--[no-]require-support] [--joint-support] [--observed-support]
//            [--holdout-episodes N] [--[no-]split-next-options] [--[no-]mutual-symbols] [--[no-]observed-grounding] [--[no-]whole-factors]
//            [--interchangeable-symbols T]
//            [--previous T.csv I.csv [--reuse-settings G]]
// The model rules are treasure_game's (model_rules.hpp), so that a run's saved data rebuilds the
// run's model; --reference-rules gives the reference pipeline's. --previous builds first on an
// earlier, shorter recording of the same data (what the loop had a cycle before) and then reuses its
// precondition settings, to measure PreconditionConfig::reuse_growth.
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <limits>
#include <optional>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>
#include <fmt/format.h>

#include <dpa/abstraction/abstraction.hpp>
#include <dpa/abstraction/describe.hpp>
#include <dpa/agent/fidelity.hpp>
#include <dpa/core/csv.hpp>
#include <dpa/detail/atomic_file.hpp>
#include <dpa/ppddl/writer.hpp>

#include "model_rules.hpp"
#include "program_io.hpp"

namespace {

using Model = dpa::Abstraction::Model;

// One symbol's samples in the plane of state variables (a, b): a variable of the symbol's factor
// takes the samples, the other axis spreads them evenly (the symbol says nothing about it).
std::string symbol_svg_body(const Model& m, int id, int a, int b, double x0, double y0, double size,
                            const std::array<double, 4>& range) {
  const auto& y = m.symbol(id);
  const auto& vars = y.variables();
  auto at = [&](int v) { return static_cast<int>(std::find(vars.begin(), vars.end(), v) - vars.begin()); };
  const int ia = at(a), ib = at(b);
  const bool has_a = ia < static_cast<int>(vars.size()), has_b = ib < static_cast<int>(vars.size());
  std::string out = fmt::format("<rect x='{}' y='{}' width='{}' height='{}' fill='white' stroke='#888'/>\n", x0, y0, size, size);
  out += fmt::format("<text x='{}' y='{}' font-size='{}' font-family='sans-serif'>symbol_{} {}</text>\n", x0 + 4, y0 + 14,
                     size / 16, id, dpa::abstraction::mask_text(vars));
  if (!has_a && !has_b) return out;
  const auto& X = y.samples();
  for (dpa::Index i = 0; i < X.cols(); ++i) {
    const double t = (static_cast<double>(i) + 0.5) / static_cast<double>(X.cols());
    const double u = has_a ? (X(ia, i) - range[0]) / (range[1] - range[0]) : t;
    const double w = has_b ? (X(ib, i) - range[2]) / (range[3] - range[2]) : t;
    out += fmt::format("<circle cx='{:.2f}' cy='{:.2f}' r='{:.2f}' fill='#c33' fill-opacity='0.5'/>\n", x0 + u * size,
                       y0 + w * size, size / 100);
  }
  return out;
}

// Checked as soon as the data is read, long before the pictures are drawn.
void check_svg_vars(const std::vector<int>& vars, dpa::Index state_dim) {
  for (int v : vars)
    if (v < 0 || v >= state_dim)
      dpa::fail("--svg-vars {}: variable {} is outside the state dimension {} (0..{})", fmt::join(vars, ","), v, state_dim,
                state_dim - 1);
}

// The pictures of the symbols as files to write: symbol_<id>.svg each and symbols.svg with all.
std::vector<dpa::detail::OutputFile> symbol_svgs(const Model& m, const dpa::TransitionData& td,
                                                 const std::filesystem::path& dir, int a, int b) {
  std::vector<dpa::detail::OutputFile> files;
  const auto S = td.states();
  std::array<double, 4> range{S.row(a).minCoeff(), S.row(a).maxCoeff(), S.row(b).minCoeff(), S.row(b).maxCoeff()};
  for (int k : {0, 2})
    if (range[static_cast<std::size_t>(k + 1)] - range[static_cast<std::size_t>(k)] < 1e-9) range[static_cast<std::size_t>(k + 1)] += 1;
  const double size = 300;
  const int n = static_cast<int>(m.symbol_count());
  const int cols = std::max(1, static_cast<int>(std::ceil(std::sqrt(n))));
  std::string sheet = fmt::format("<svg xmlns='http://www.w3.org/2000/svg' width='{}' height='{}'>\n", cols * size,
                                  ((n + cols - 1) / cols) * size);
  for (int id = 0; id < n; ++id) {
    files.push_back({dir / fmt::format("symbol_{}.svg", id),
                     fmt::format("<svg xmlns='http://www.w3.org/2000/svg' width='{0}' height='{0}'>\n{1}</svg>\n", size,
                                 symbol_svg_body(m, id, a, b, 0, 0, size, range))});
    sheet += symbol_svg_body(m, id, a, b, (id % cols) * size, (id / cols) * size, size, range);
  }
  files.push_back({dir / "symbols.svg", sheet + "</svg>\n"});
  return files;
}

// The rows of the given episodes (transitions) and of the steps they recorded (initiation), in order.
// Initiation rows come in runs of one state per recorded step, one run per transition row (how the
// published collection and dpa's record them); any other layout cannot be split and is refused.
struct EpisodeSplit {
  dpa::csv::Dataset kept, held_out;
  std::size_t kept_episodes = 0, held_out_episodes = 0;
};

EpisodeSplit split_last_episodes(const dpa::csv::Dataset& d, int held_out) {
  const auto& t = d.transitions;
  const auto& in = d.initiation;
  std::vector<std::int64_t> order;  // episodes by first row
  for (dpa::Index r = 0; r < t.size(); ++r)
    if (order.empty() || std::find(order.begin(), order.end(), t.episode(r)) == order.end()) order.push_back(t.episode(r));
  if (held_out < 1 || static_cast<std::size_t>(held_out) >= order.size())
    throw dpa::Error(fmt::format("--holdout-episodes {} must leave at least one of the {} episodes to learn from",
                                 held_out, order.size()));
  const std::vector<std::int64_t> out(order.end() - held_out, order.end());
  std::vector<dpa::Index> run_start;  // first initiation row of each step
  for (dpa::Index r = 0; r < in.size(); ++r)
    if (run_start.empty() || in.state(r) != in.state(run_start.back())) run_start.push_back(r);
  if (static_cast<dpa::Index>(run_start.size()) != t.size())
    throw dpa::Error(fmt::format("--holdout-episodes: the initiation rows form {} runs of one state, the "
                                 "transitions {} rows; they cannot be split by episode",
                                 run_start.size(), t.size()));
  EpisodeSplit s{{dpa::TransitionData(t.state_dim(), t.mask_tolerance()), dpa::InitiationData(in.state_dim())},
                 {dpa::TransitionData(t.state_dim(), t.mask_tolerance()), dpa::InitiationData(in.state_dim())},
                 order.size() - out.size(), out.size()};
  for (dpa::Index r = 0; r < t.size(); ++r) {
    auto& part = std::find(out.begin(), out.end(), t.episode(r)) != out.end() ? s.held_out : s.kept;
    part.transitions.append(t.option(r), t.state(r), t.next_state(r), t.reward(r), t.episode(r), t.done(r), t.goal(r),
                            t.next_options(r));
    const dpa::Index end = static_cast<std::size_t>(r + 1) < run_start.size() ? run_start[static_cast<std::size_t>(r + 1)] : in.size();
    for (dpa::Index k = run_start[static_cast<std::size_t>(r)]; k < end; ++k)
      part.initiation.append(in.state(k), in.option(k), in.feasible(k));
  }
  return s;
}

int run(int argc, char** argv) {
  CLI::App app{"abstract: learn a PPDDL domain and problem from transition and initiation data"};
  std::string transitions_path, initiation_path, out_dir, svg_dir, domain_name = "TreasureGame";
  std::uint64_t seed = 0;
  int threads = 0;
  std::vector<std::string> option_names;
  std::vector<int> svg_vars{0, 1};
  std::vector<std::string> previous;
  int holdout = 0;
  dpa_examples::ModelRules rules;
  app.add_option("transitions", transitions_path, "transitions CSV")->required();
  app.add_option("initiation", initiation_path, "initiation CSV")->required();
  app.add_option("--out", out_dir, "output folder (domain.ppddl, problem.ppddl, model.txt)")->required();
  app.add_option("--seed", seed, "random seed (the same seed gives the same files)");
  app.add_option("--threads", threads, "OpenMP threads (0 = default)");
  app.add_option("--option-names", option_names, "PPDDL names of the options by id")->delimiter(',');
  app.add_option("--domain-name", domain_name, "the PPDDL domain name");
  app.add_option("--svg", svg_dir, "write a picture of each symbol's samples (and symbols.svg with all) here");
  app.add_option("--svg-vars", svg_vars, "the two state variables of the pictures")->delimiter(',')->expected(2);
  dpa_examples::RuleOptions rule_options(app, rules);
  app.add_option("--previous", previous, "transitions and initiation CSV of an earlier prefix of the same data")
      ->expected(2);
  app.add_option("--holdout-episodes", holdout,
                 "learn from all but the last N episodes and score the model on those (model fidelity on unseen data)")
      ->check(CLI::PositiveNumber);
  CLI11_PARSE(app, argc, argv);
  rule_options.resolve();
  // Everything that can be checked before the work starts, so that no file is written by a run that fails.
  if (!previous.empty() && !(rules.reuse_settings > 0))
    dpa::fail("--previous needs --reuse-settings G > 0 (the growth within which settings are reused)");
  dpa_examples::require_at_least("--threads", threads, 0, "0 = all cores");
  dpa_examples::require_input_file(transitions_path, "transitions");
  dpa_examples::require_input_file(initiation_path, "initiation");
  for (const auto& p : previous) dpa_examples::require_input_file(p, "--previous");
  dpa_examples::prepare_output_folder(out_dir, "--out");
  if (!svg_dir.empty()) dpa_examples::prepare_output_folder(svg_dir, "--svg");

  {
    dpa::abstraction::Stopwatch total;
    auto data = dpa::csv::read_dataset(transitions_path, initiation_path);
    if (!svg_dir.empty()) check_svg_vars(svg_vars, data.transitions.state_dim());
    fmt::print("read {} transitions, {} initiation rows, {} episodes in {:.2f} s\n", data.transitions.size(),
               data.initiation.size(), data.transitions.initial_states().cols(), total.seconds());
    std::optional<dpa::csv::Dataset> held_out;
    if (holdout > 0) {
      auto split = split_last_episodes(data, holdout);
      fmt::print("learning from the first {} episodes ({} transitions), holding out the last {} ({} transitions)\n",
                 split.kept_episodes, split.kept.transitions.size(), split.held_out_episodes, split.held_out.transitions.size());
      data = std::move(split.kept);
      held_out = std::move(split.held_out);
    }
    dpa::AbstractionConfig config;
    config.threads = threads;
    config.domain_name = domain_name;
    config.option_names = option_names;
    // CPU seconds next to wall seconds: on a shared machine the wall time says little about the work.
    std::clock_t cpu_mark = std::clock();
    config.progress = [&cpu_mark](std::string_view stage, double s) {
      const std::clock_t now = std::clock();
      fmt::print("  {:<13} {:7.2f} s wall {:7.2f} s cpu\n", stage, s, static_cast<double>(now - cpu_mark) / CLOCKS_PER_SEC);
      cpu_mark = now;
      std::fflush(stdout);
    };
    dpa::learn::PreconditionSvmConfig svm;
    rules.apply(config, svm);
    const dpa::Abstraction abstraction(config, dpa::learn::PreconditionSvm(svm));
    std::optional<Model> before;
    if (!previous.empty()) {
      const auto old = dpa::csv::read_dataset(previous[0], previous[1]);
      dpa::Rng old_rng(seed);
      fmt::print("previous build on {} transitions:\n", old.transitions.size());
      before.emplace(abstraction.build(old.initiation, old.transitions, old_rng));
      fmt::print("this build:\n");
    }
    dpa::Rng rng(seed);
    const auto model = abstraction.build(data.initiation, data.transitions, rng, before ? &*before : nullptr);
    before.reset();
    const auto& r = model.report();

    // All files are written together: each to a temporary first, renamed only when all are complete.
    const std::filesystem::path out(out_dir);
    std::vector<dpa::detail::OutputFile> files{{out / "domain.ppddl", dpa::ppddl::to_text(model.domain())}};
    if (model.goal_symbols())
      files.push_back({out / "problem.ppddl", dpa::ppddl::to_text(model.problem())});
    else
      fmt::print("no goal symbols found: problem.ppddl not written\n");
    files.push_back({out / "model.txt", dpa::abstraction::describe_model(model)});
    if (!svg_dir.empty())
      for (auto& f : symbol_svgs(model, data.transitions, svg_dir, svg_vars.at(0), svg_vars.at(1))) files.push_back(std::move(f));
    dpa::detail::write_files_atomically(files);

    const auto& ps = r.partition;
    if (ps.empty_mask_rows || ps.noise_rows || ps.tiny_pieces)
      fmt::print("partitioning: {} empty-mask rows dropped; {} noise rows ({} attached, {} in outcomes of their own, {} "
                 "dropped); {} tiny pieces ({} attached)\n",
                 ps.empty_mask_rows, ps.noise_rows, ps.noise_attached, ps.noise_grouped, ps.noise_dropped, ps.tiny_pieces,
                 ps.tiny_attached);
    if (ps.effect_splits) fmt::print("partitioning: {} effect clusters cut where their ends afford different options\n", ps.effect_splits);
    if (!previous.empty())
      fmt::print("preconditions: {} of {} kept from the previous build, {} fitted with its settings, {} searched "
                 "(task seconds {:.2f}, {:.2f}, {:.2f})\n",
                 r.preconditions_kept, model.partitions().size(), r.preconditions_reused,
                 model.partitions().size() - static_cast<std::size_t>(r.preconditions_kept + r.preconditions_reused),
                 r.seconds.precondition_kept, r.seconds.precondition_refit, r.seconds.precondition_searched);
    if (!previous.empty() && config.precondition.separate_feasibility)
      fmt::print("option feasibilities: {} kept from the previous build\n", r.feasibility_kept);
    fmt::print("grounding: {} candidate symbols, {} pruned, {} conjunctions scored{}{}\n", r.grounding.candidates,
               r.grounding.pruned, r.grounding.scored,
               config.grounding.require_joint_support
                   ? fmt::format(", {} dropped without joint support", r.grounding.jointly_unsupported)
                   : "",
               r.partitions_with_beam.empty() ? "" : fmt::format(", beam search in {} partitions", r.partitions_with_beam.size()));
    for (int p : r.partitions_without_actions)
      fmt::print("warning: no action for option {} partition {}\n", model.partitions()[static_cast<std::size_t>(p)].option,
                 model.partitions()[static_cast<std::size_t>(p)].index);
    if (held_out) {
      dpa::OptionId options = 0;
      for (auto o : data.initiation.option_ids()) options = std::max<dpa::OptionId>(options, o + 1);
      const auto f = dpa::agent::score_model(model, held_out->initiation, held_out->transitions, options);  // the model knows its starts
      fmt::print("held-out fidelity: preconditions balanced accuracy {:.3f} (recall {:.3f}, specificity {:.3f}) over {} "
                 "initiation rows; effects top-1 {:.3f}, mean ln p {:.3f}, {} of {} transitions grounded, {} impossible\n",
                 f.precondition_balanced_accuracy(), f.precondition_recall(), f.precondition_specificity(),
                 f.initiation_rows, f.effect_top1_accuracy(), f.effect_mean_log_probability(), f.transitions_grounded,
                 f.transitions, f.impossible);
      fmt::print("  feasible rows missed: {} refused by every precondition classifier of their option, {} accepted by "
                 "one but grounded by no action; top-1 misses: {} failure most likely, {} another outcome, {} impossible\n",
                 f.feasible_refused, f.feasible_ungrounded, f.failure_favoured, f.other_favoured, f.impossible);
      // Split by start: the learned data ran the option from the transition's symbolic state, or never.
      const dpa::Index seen_grounded = f.transitions_grounded - f.novel_grounded;
      fmt::print("  from starts the learned data ran the option from: {} transitions, {} grounded, top-1 {:.3f}, mean ln p "
                 "{:.3f}, {} impossible\n",
                 f.transitions - f.novel_transitions, seen_grounded,
                 dpa::agent::ModelFidelity::ratio(f.top1_hits - f.novel_top1_hits, seen_grounded),
                 seen_grounded > 0 ? (f.log_probability_sum - f.novel_log_probability_sum) / static_cast<double>(seen_grounded)
                                   : std::numeric_limits<double>::quiet_NaN(),
                 f.impossible - f.novel_impossible);
      fmt::print("  from starts it never ran the option from: {} transitions, {} grounded, top-1 {:.3f}, mean ln p {:.3f}, "
                 "{} impossible\n",
                 f.novel_transitions, f.novel_grounded, f.novel_top1_accuracy(), f.novel_mean_log_probability(),
                 f.novel_impossible);
    }
    fmt::print("summary: {} partitions, {} factors, {} symbols, {} actions, goal {}; build {:.2f} s, total {:.2f} s\n",
               model.partitions().size(), model.factors().size(), model.symbol_count(), model.actions().size(),
               model.goal_symbols() ? "found" : "none", r.seconds.total, total.seconds());
    fmt::print("wrote {}\n", (out / "domain.ppddl").string());
  }
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  return dpa_examples::guarded_main("abstract", [&] { return run(argc, argv); });
}
