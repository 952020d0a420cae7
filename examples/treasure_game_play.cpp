// The Treasure Game from the command line: draw a domain, run an option plan and see where it ends
// (optionally as an SVG animation), find a domain's minimal solution, or discover options and
// collect the datasets of one DPA cycle as CSV.
//
//   treasure_game_play render --domain 3 --svg d3.svg
//   treasure_game_play run --domain 1 --hand-plan --animate d1.svg
//   treasure_game_play run --map my.map --plan "(go_down,{}) (go_left,interact) (interact,{})"
//   treasure_game_play solve --domain 5
//   treasure_game_play collect --domain 3 --out data/d3
//   treasure_game_play write-maps --out examples/maps
#include <dpa/core/csv.hpp>
#include <dpa/envs/treasure_game/domains.hpp>
#include <dpa/envs/treasure_game/game.hpp>
#include <dpa/envs/treasure_game/map.hpp>
#include <dpa/envs/treasure_game/render.hpp>
#include <dpa/options/discovery.hpp>
#include <dpa/options/explore.hpp>
#include <dpa/options/option.hpp>
#include <dpa/options/search.hpp>

#include <dpa/detail/atomic_file.hpp>

#include <CLI/CLI.hpp>
#include <fmt/core.h>

#include "program_io.hpp"

#include <chrono>
#include <filesystem>
#include <fstream>
#include <optional>
#include <string>

namespace tg = dpa::envs::treasure_game;
namespace opt = dpa::options;
using dpa::envs::TreasureGame;

namespace {

struct Source {
  int domain = 0;
  std::string map_file;
  std::optional<double> toggle;

  tg::Map load() const {
    if (!map_file.empty()) return tg::load_map(map_file);
    return tg::domain(domain == 0 ? 1 : domain);
  }
  // Before any work: a map file must be a regular file (a FIFO would block the read).
  void check() const {
    if (!map_file.empty()) dpa_examples::require_input_file(map_file, "--map");
  }
  void add_to(CLI::App* app) {
    app->add_option("--domain,-d", domain, "built-in domain 1..5 (default 1)")->check(CLI::Range(1, 5));
    app->add_option("--map,-m", map_file, "a map file instead of a built-in domain");
    app->add_option("--toggle", toggle, "lever toggle probability (default: the map's, 0.8)")->check(CLI::Range(0.0, 1.0));
  }
};

int run_program(int argc, char** argv) {
  CLI::App app{"The Treasure Game of the Discover-Plan-Act paper"};
  app.require_subcommand(1);

  Source render_src;
  std::string render_svg;
  auto* render = app.add_subcommand("render", "print a map as ASCII and optionally write it as SVG");
  render_src.add_to(render);
  render->add_option("--svg", render_svg, "write the map's picture here");

  Source run_src;
  std::string plan_text, animate_svg;
  bool hand_plan = false;
  std::uint64_t run_seed = 1;
  int runs = 1;
  auto* run = app.add_subcommand("run", "run an option plan open-loop and report where it ends");
  run_src.add_to(run);
  run->add_option("--plan,-p", plan_text, "options separated by spaces, e.g. \"(go_down,{}) (interact,{})\"");
  run->add_flag("--hand-plan", hand_plan, "the built-in shortest plan of the domain");
  run->add_option("--seed", run_seed, "random seed");
  run->add_option("--runs", runs, "run the plan this many times and report the success rate")->check(CLI::PositiveNumber);
  run->add_option("--animate", animate_svg, "write an SVG animation of the (first) run");

  Source solve_src;
  int solve_step = 3;
  auto* solve = app.add_subcommand("solve", "minimal number of options to the goal (noise-free game, levers certain)");
  solve_src.add_to(solve);
  solve->add_option("--step", solve_step, "the fixed move length in px (2..4)")->check(CLI::Range(2, 4));

  Source collect_src;
  int d_eps = 1, d_steps = 200, dpa_eps = 4, dpa_steps = 0;
  std::uint64_t collect_seed = 1;
  std::string out_dir = ".";
  auto* collect = app.add_subcommand("collect", "discover options, then Collect_Data; write the CSV datasets");
  collect_src.add_to(collect);
  collect->add_option("--d-eps", d_eps, "discovery episodes");
  collect->add_option("--d-steps", d_steps, "discovery selections per episode");
  collect->add_option("--eps", dpa_eps, "collection episodes (dpa_eps)");
  collect->add_option("--steps", dpa_steps, "options per collection episode (dpa_steps; default: Table 2's)");
  collect->add_option("--seed", collect_seed, "random seed");
  collect->add_option("--out,-o", out_dir, "folder for transitions.csv, initiation.csv and options.txt");

  std::string maps_dir = "examples/maps";
  auto* write_maps = app.add_subcommand("write-maps", "write the five domains as map files and SVG pictures");
  write_maps->add_option("--out,-o", maps_dir, "target folder");

  CLI11_PARSE(app, argc, argv);

  {
    if (*render) {
      render_src.check();
      if (!render_svg.empty()) dpa_examples::prepare_output_file(render_svg, "--svg");
      auto map = render_src.load();
      fmt::print("{}", tg::ascii(map));
      if (!render_svg.empty()) {
        tg::render(map).save(render_svg);
        fmt::print("wrote {}\n", render_svg);
      }
    } else if (*run) {
      run_src.check();
      if (!animate_svg.empty()) dpa_examples::prepare_output_file(animate_svg, "--animate");
      TreasureGame game(run_src.load(), {.toggle_probability = run_src.toggle});
      opt::OptionSet options;
      if (hand_plan) {
        if (!run_src.map_file.empty()) throw dpa::Error("--hand-plan needs a built-in --domain");
        plan_text = std::string(tg::domain_plans[(run_src.domain == 0 ? 1 : run_src.domain) - 1]);
      }
      if (plan_text.empty()) throw dpa::Error("give --plan or --hand-plan");
      auto plan = opt::parse_plan(game, options, plan_text);
      dpa::Rng rng(run_seed);
      int wins = 0;
      for (int r = 0; r < runs; ++r) {
        tg::RecordingGame rec(game);
        rec.reset(rng);
        rec.clear();
        for (std::size_t k = 0; k < plan.size(); ++k) {
          const auto& o = options[plan[k]];
          rec.label(fmt::format("{}: {}", k + 1, o.name(rec)));
          auto res = opt::execute(rec, o, rng);
          if (r == 0)
            fmt::print("{:2} {:20} {:>8} {:3} steps -> x={} y={} cell=({}, {})\n", k + 1, o.name(rec),
                       res.executed ? "" : "SKIPPED", res.steps, rec.x(), rec.y(), rec.cell_x(), rec.cell_y());
          if (rec.goal_reached()) break;
        }
        wins += rec.goal_reached();
        if (r == 0) {
          fmt::print("{}", tg::ascii(rec));
          if (!animate_svg.empty()) {
            tg::render_animation(rec.map(), rec.frames(), rec.labels(), {.stride = 2}).save(animate_svg);
            fmt::print("wrote {} ({} frames)\n", animate_svg, rec.frames().size());
          }
        }
      }
      if (runs > 1) fmt::print("goal reached in {} of {} runs\n", wins, runs);
    } else if (*solve) {
      solve_src.check();
      TreasureGame game(solve_src.load(), {.toggle_probability = 1.0, .fixed_step = solve_step, .start_noise = false});
      dpa::Rng rng(1);
      game.reset(rng);
      auto options = opt::all_options(game);
      auto t0 = std::chrono::steady_clock::now();
      auto r = opt::shortest_plan(game, options, [](const TreasureGame& g) { return g.key(); }, rng);
      double ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
      if (!r.plan) {
        fmt::print("no plan ({} states searched)\n", r.states);
        return 1;
      }
      fmt::print("minimal solution: {} options ({} states, {:.1f} ms)\n", r.plan->size(), r.states, ms);
      for (auto id : *r.plan) fmt::print("{} ", options[id].name(game));
      fmt::print("\n");
    } else if (*collect) {
      collect_src.check();
      dpa_examples::require_at_least("--d-eps", d_eps, 0);
      dpa_examples::require_at_least("--d-steps", d_steps, 0);
      dpa_examples::require_at_least("--eps", dpa_eps, 0);
      dpa_examples::require_at_least("--steps", dpa_steps, 0, "0 = Table 2's");
      dpa_examples::prepare_output_folder(out_dir, "--out");
      TreasureGame game(collect_src.load(), {.toggle_probability = collect_src.toggle});
      int d = collect_src.domain == 0 ? 1 : collect_src.domain;
      if (dpa_steps == 0) dpa_steps = collect_src.map_file.empty() ? tg::paper_dpa_steps[d - 1] : 150;
      dpa::Rng rng(collect_seed);
      opt::OptionSet options;
      opt::DiscoveryStats ds;
      opt::discover(game, options, {.episodes = d_eps, .steps = d_steps}, rng, {}, &ds);
      opt::CollectStats cs;
      auto data = opt::collect(game, options, {.episodes = dpa_eps, .steps = dpa_steps}, rng, {}, &cs);
      auto dir = std::filesystem::path(out_dir);
      std::string names;
      for (dpa::OptionId id = 0; id < static_cast<dpa::OptionId>(options.size()); ++id)
        names += fmt::format("{} {}\n", id, options[id].name(game));
      // The three files of one dataset are renamed into place together, once all are written.
      dpa::detail::write_files_atomically({{dir / "transitions.csv", dpa::csv::format_transitions(data.transitions)},
                                           {dir / "initiation.csv", dpa::csv::format_initiation(data.initiation)},
                                           {dir / "options.txt", names}});
      fmt::print("{} options discovered ({} primitive steps); {} transitions, {} initiation rows, {} goals; wrote {}\n",
                 options.size(), ds.primitive_steps, data.transitions.size(), data.initiation.size(), cs.goals,
                 dir.string());
    } else if (*write_maps) {
      dpa_examples::prepare_output_folder(maps_dir, "--out");
      std::vector<dpa::detail::OutputFile> files;
      for (int n = 1; n <= 5; ++n) {
        auto base = std::filesystem::path(maps_dir) / fmt::format("domain{}", n);
        files.push_back({base.string() + ".map", std::string(tg::domain_text(n))});
        files.push_back({base.string() + ".svg", tg::render(tg::domain(n)).str()});
      }
      dpa::detail::write_files_atomically(files);
      for (int n = 1; n <= 5; ++n) {
        auto base = std::filesystem::path(maps_dir) / fmt::format("domain{}", n);
        fmt::print("wrote {}.map and {}.svg\n", base.string(), base.string());
      }
    }
  }
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  return dpa_examples::guarded_main("treasure_game_play", [&] { return run_program(argc, argv); });
}
