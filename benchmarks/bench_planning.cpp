// Parsing the reference PPDDL and planning in it: the in-process replacement for the reference's
// simulator + external planner round trip (target: parse + plan under 5 ms for the reference problem).
#include <benchmark/benchmark.h>

#include <cstdlib>
#include <fstream>
#include <iterator>

#include <dpa/planning/search.hpp>
#include <dpa/planning/simulate.hpp>
#include <dpa/ppddl/parser.hpp>
#include <dpa/ppddl/writer.hpp>

#include "reference_data.hpp"

namespace {

struct Reference {
  std::string domain_text, problem_text;
};

std::optional<Reference> reference(benchmark::State& state) {
  auto dir = dpa::bench::treasure_game_data(state);
  if (!dir) return std::nullopt;
  auto slurp = [](const std::filesystem::path& p) {
    std::ifstream in(p, std::ios::binary);
    return std::string(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
  };
  return Reference{slurp(*dir / "reference-domain.ppddl"), slurp(*dir / "reference-problem.ppddl")};
}

dpa::planning::Task reference_task(const Reference& r) {
  auto domain = dpa::ppddl::parse_domain(r.domain_text, "domain");
  auto problem = dpa::ppddl::parse_problem(r.problem_text, "problem", &domain);
  return dpa::planning::compile(domain, problem);
}

}  // namespace

static void BM_ParseReferenceDomain(benchmark::State& state) {
  auto r = reference(state);
  if (!r) return;
  for (auto _ : state) benchmark::DoNotOptimize(dpa::ppddl::parse_domain(r->domain_text, "domain").actions.size());
  state.SetBytesProcessed(static_cast<std::int64_t>(state.iterations() * r->domain_text.size()));
}
BENCHMARK(BM_ParseReferenceDomain)->Unit(benchmark::kMillisecond);

static void BM_WriteReferenceDomain(benchmark::State& state) {
  auto r = reference(state);
  if (!r) return;
  auto domain = dpa::ppddl::parse_domain(r->domain_text, "domain");
  for (auto _ : state) benchmark::DoNotOptimize(dpa::ppddl::to_text(domain).size());
}
BENCHMARK(BM_WriteReferenceDomain)->Unit(benchmark::kMillisecond);

static void BM_CompileReferenceTask(benchmark::State& state) {
  auto r = reference(state);
  if (!r) return;
  auto domain = dpa::ppddl::parse_domain(r->domain_text, "domain");
  auto problem = dpa::ppddl::parse_problem(r->problem_text, "problem", &domain);
  for (auto _ : state) benchmark::DoNotOptimize(dpa::planning::compile(domain, problem).action_count());
}
BENCHMARK(BM_CompileReferenceTask)->Unit(benchmark::kMicrosecond);

// Arg 0: optimal (A*, h_max, unit); 1: fast (greedy, h_FF); 2: most likely (A*, h_max, -log p).
static dpa::planning::DeterminizedAStar planner_for(std::int64_t kind) {
  using dpa::planning::DeterminizedAStar;
  if (kind == 1) return DeterminizedAStar::fast();
  if (kind == 2) return DeterminizedAStar::optimal(dpa::planning::CostModel::neg_log_probability);
  return DeterminizedAStar::optimal();
}

static void BM_PlanReference(benchmark::State& state) {
  auto r = reference(state);
  if (!r) return;
  auto task = reference_task(*r);
  auto planner = planner_for(state.range(0));
  std::size_t length = 0;
  for (auto _ : state) {
    auto plan = planner.solve(task, {});
    length = plan ? plan->size() : 0;
    benchmark::DoNotOptimize(length);
  }
  state.counters["plan_length"] = static_cast<double>(length);
  state.counters["expanded"] = static_cast<double>(planner.last_stats().expanded);
}
BENCHMARK(BM_PlanReference)->Arg(0)->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond);

// The whole query as the agent's loop makes it: text in, plan out.
static void BM_ParseCompilePlanReference(benchmark::State& state) {
  auto r = reference(state);
  if (!r) return;
  auto planner = planner_for(state.range(0));
  for (auto _ : state) {
    auto task = reference_task(*r);
    benchmark::DoNotOptimize(planner.solve(task, {}).has_value());
  }
}
BENCHMARK(BM_ParseCompilePlanReference)->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond);

static void BM_SimulateReferencePlan(benchmark::State& state) {
  auto r = reference(state);
  if (!r) return;
  auto task = reference_task(*r);
  auto plan = dpa::planning::DeterminizedAStar::optimal().solve(task, {});
  if (!plan) {
    state.SkipWithError("no plan");
    return;
  }
  dpa::Rng rng(1);
  for (auto _ : state) benchmark::DoNotOptimize(dpa::planning::simulate(task, *plan, 1000, rng).successes);
  state.SetItemsProcessed(state.iterations() * 1000);
}
BENCHMARK(BM_SimulateReferencePlan)->Unit(benchmark::kMillisecond);

// Any other model, e.g. the abstraction's own output (examples/abstract writes domain.ppddl and
// problem.ppddl): set DPA_PLAN_DOMAIN and DPA_PLAN_PROBLEM to the two files. Arg as in BM_PlanReference.
static void BM_PlanGivenModel(benchmark::State& state) {
  const char* d = std::getenv("DPA_PLAN_DOMAIN");
  const char* p = std::getenv("DPA_PLAN_PROBLEM");
  if (!d || !p) {
    state.SkipWithError("set DPA_PLAN_DOMAIN and DPA_PLAN_PROBLEM to plan in another model");
    return;
  }
  auto domain = dpa::ppddl::read_domain(d);
  auto problem = dpa::ppddl::read_problem(p, &domain);
  auto task = dpa::planning::compile(domain, problem);
  auto planner = planner_for(state.range(0));
  std::size_t length = 0;
  for (auto _ : state) {
    auto plan = planner.solve(task, {});
    length = plan ? plan->size() : 0;
    benchmark::DoNotOptimize(length);
  }
  state.counters["plan_length"] = static_cast<double>(length);
  state.counters["expanded"] = static_cast<double>(planner.last_stats().expanded);
  state.counters["actions"] = static_cast<double>(task.action_count());
}
BENCHMARK(BM_PlanGivenModel)->Arg(0)->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond);

BENCHMARK_MAIN();
