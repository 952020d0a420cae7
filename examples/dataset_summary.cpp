// dataset_summary: reads a transitions and an initiation CSV and prints what is in them.
//   dataset_summary transitions.csv initiation.csv [--tolerance 1e-6]
#include <chrono>
#include <cmath>
#include <cstdio>
#include <map>
#include <set>

#include <CLI/CLI.hpp>
#include <fmt/format.h>

#include <dpa/core/csv.hpp>

#include "program_io.hpp"

namespace {

std::string mask_text(const dpa::Mask& mask) { return fmt::format("{{{}}}", fmt::join(mask, ",")); }

void print_summary(const dpa::csv::Dataset& data, double seconds, std::uintmax_t bytes) {
  const auto& t = data.transitions;
  const auto& init = data.initiation;
  fmt::print("loaded {} transitions and {} initiation rows ({:.1f} MB) in {:.3f} s ({:.0f} MB/s)\n", t.size(),
             init.size(), bytes / 1e6, seconds, bytes / 1e6 / seconds);
  fmt::print("state dimension {}; mask tolerance {:g}\n", t.state_dim(), t.mask_tolerance());

  std::set<std::int64_t> goal_episodes;
  dpa::Index goals = 0, dones = 0;
  for (dpa::Index r = 0; r < t.size(); ++r) {
    goals += t.goal(r);
    dones += t.done(r);
    if (t.goal(r)) goal_episodes.insert(t.episode(r));
  }
  fmt::print("episodes {} (initial states), done rows {}, goal rows {} in {} episodes\n\n", t.initial_states().cols(),
             dones, goals, goal_episodes.size());

  fmt::print("{:>6} {:>12} {:>12} {:>9} {:>10}  masks (count)\n", "option", "transitions", "initiation",
             "feasible", "mean r");
  auto ids = init.option_ids();
  for (auto id : t.option_ids())
    if (!std::binary_search(ids.begin(), ids.end(), id)) ids.push_back(id);
  std::sort(ids.begin(), ids.end());
  for (auto o : ids) {
    auto rows = t.rows_of(o);
    auto irows = init.rows_of(o);
    dpa::Index feasible = 0;
    for (auto r : irows) feasible += init.feasible(r);
    double reward = 0;
    std::map<int, dpa::Index> masks;
    for (auto r : rows) {
      reward += t.reward(r);
      ++masks[t.mask_id(r)];
    }
    std::vector<std::pair<dpa::Index, int>> by_count;
    for (auto [id, count] : masks) by_count.emplace_back(count, id);
    std::sort(by_count.rbegin(), by_count.rend());
    std::string mask_list;
    for (auto [count, id] : by_count) mask_list += fmt::format("{}({}) ", mask_text(t.distinct_masks()[static_cast<std::size_t>(id)]), count);
    fmt::print("{:>6} {:>12} {:>12} {:>8.1f}% {:>10.2f}  {}\n", o, rows.size(), irows.size(),
               irows.empty() ? 0.0 : 100.0 * static_cast<double>(feasible) / static_cast<double>(irows.size()),
               rows.empty() ? 0.0 : reward / static_cast<double>(rows.size()), mask_list);
  }
}

int run(int argc, char** argv) {
  CLI::App app{"Summarize a dpa dataset (transitions + initiation CSV)"};
  std::string transitions, initiation;
  double tolerance = dpa::default_mask_tolerance;
  app.add_option("transitions", transitions, "transitions CSV")->required();
  app.add_option("initiation", initiation, "initiation CSV")->required();
  app.add_option("--tolerance", tolerance, "absolute tolerance below which a variable counts as unchanged")
      ->capture_default_str();
  CLI11_PARSE(app, argc, argv);
  dpa_examples::require_input_file(transitions, "transitions");
  dpa_examples::require_input_file(initiation, "initiation");
  if (!(tolerance >= 0) || !std::isfinite(tolerance)) dpa::fail("--tolerance {}: must be finite and >= 0", tolerance);
  {
    auto start = std::chrono::steady_clock::now();
    auto data = dpa::csv::read_dataset(transitions, initiation, tolerance);
    double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    print_summary(data, seconds, std::filesystem::file_size(transitions) + std::filesystem::file_size(initiation));
  }
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  return dpa_examples::guarded_main("dataset_summary", [&] { return run(argc, argv); });
}
