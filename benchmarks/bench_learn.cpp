// Benchmarks of the learn/ layer on the published Treasure Game data, side by side with libsvm where
// it is linked: SVM fits (2,000 and 10,000 points, 9-D), the precondition model selection of the
// largest go_left partition, KDE bandwidth cross-validation (1-D) and DBSCAN on 40,000 2-D points.
//
// The precondition data is rebuilt here as the reference builds it (spec sections 3 and 4.1-4.2):
// positives = start states of the largest go_left effect cluster (DBSCAN 0.05/5 on the changed
// variables of each mask group; the merge step of partitioning is skipped, which does not change the
// largest cluster), negatives = go_left's infeasible initiation states plus the start states of its
// other clusters, resampled to 10,000 keeping the class ratio.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <cstdio>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <benchmark/benchmark.h>

#include <dpa/core/csv.hpp>
#include <dpa/learn/dbscan.hpp>
#include <dpa/core/random.hpp>
#include <dpa/learn/kde.hpp>
#include <dpa/learn/svm.hpp>

#if __has_include(<dpa/learn/precondition_svm.hpp>)
#include <dpa/learn/precondition_svm.hpp>
#define DPA_BENCH_PRECONDITION 1
#endif

#if DPA_HAVE_LIBSVM
#include <libsvm/svm.h>
#endif

#include "reference_data.hpp"

namespace {

using dpa::Index;
using dpa::Labels;
using dpa::Points;

struct ReferenceSets {
  Points precondition_X;  // 9 x 10,000: positives first
  Labels precondition_y;
  Points effect_1d;       // the largest go_left cluster's changed variable, 1 x n
  Points next_xy;         // all 40,000 next states' player (x, y)
};

const ReferenceSets* reference_sets(benchmark::State& state) {
  static std::unique_ptr<ReferenceSets> sets;
  static bool tried = false;
  if (tried) {
    if (!sets) state.SkipWithError("reference dataset unavailable");
    return sets.get();
  }
  tried = true;
  auto dir = dpa::bench::treasure_game_data(state);
  if (!dir) return nullptr;
  auto transitions = dpa::csv::read_transitions(*dir / "transitions.csv");
  auto initiation = dpa::csv::read_initiation(*dir / "initiation.csv");
  sets = std::make_unique<ReferenceSets>();

  const dpa::OptionId go_left = 0;
  auto rows = transitions.rows_of(go_left);
  // Effect clusters per mask group, in order of first appearance of the mask.
  std::map<int, std::vector<Index>> by_mask;
  std::vector<int> mask_order;
  for (Index r : rows) {
    int m = transitions.mask_id(r);
    if (!by_mask.count(m)) mask_order.push_back(m);
    by_mask[m].push_back(r);
  }
  std::vector<std::vector<Index>> clusters;
  std::vector<std::vector<int>> cluster_mask;
  for (int m : mask_order) {
    const auto& mask = transitions.distinct_masks()[static_cast<std::size_t>(m)];
    if (mask.empty()) continue;
    const auto& group = by_mask[m];
    Points next(static_cast<Index>(mask.size()), static_cast<Index>(group.size()));
    for (std::size_t k = 0; k < group.size(); ++k)
      for (std::size_t a = 0; a < mask.size(); ++a) next(static_cast<Index>(a), static_cast<Index>(k)) = transitions.next_state(group[k])(mask[a]);
    Labels l = dpa::learn::Dbscan({.eps = 0.05, .min_samples = 5}).cluster(next);
    const int base = static_cast<int>(clusters.size());
    clusters.resize(clusters.size() + static_cast<std::size_t>(l.maxCoeff() + 1));
    cluster_mask.resize(clusters.size(), mask);
    for (std::size_t k = 0; k < group.size(); ++k)
      if (l(static_cast<Index>(k)) >= 0) clusters[static_cast<std::size_t>(base + l(static_cast<Index>(k)))].push_back(group[k]);
  }
  std::size_t largest = 0;
  for (std::size_t c = 1; c < clusters.size(); ++c)
    if (clusters[c].size() > clusters[largest].size()) largest = c;

  std::vector<dpa::State> pos, neg;
  for (Index r : clusters[largest]) pos.emplace_back(transitions.state(r));
  for (std::size_t c = 0; c < clusters.size(); ++c)
    if (c != largest)
      for (Index r : clusters[c]) neg.emplace_back(transitions.state(r));
  for (Index r : initiation.rows_of(go_left))
    if (!initiation.feasible(r)) neg.emplace_back(initiation.state(r));

  const auto& mask = cluster_mask[largest];
  sets->effect_1d.resize(1, static_cast<Index>(clusters[largest].size()));
  for (std::size_t k = 0; k < clusters[largest].size(); ++k)
    sets->effect_1d(0, static_cast<Index>(k)) = transitions.next_state(clusters[largest][k])(mask[0]);

  // Resampling cap of section 4.2 (10,000, keeping the ratio), with a fixed seed.
  const double max_samples = 10000, np = double(pos.size()), nn = double(neg.size());
  std::size_t keep_neg = neg.size(), keep_pos = pos.size();
  if (np + nn > max_samples) {
    keep_neg = pos.size() < 100 ? std::size_t(max_samples - np) : std::size_t(std::llround(max_samples * nn / (np + nn)));
    keep_pos = std::size_t(max_samples) - keep_neg;
  }
  dpa::Rng rng(0);
  dpa::shuffle(pos, rng);
  dpa::shuffle(neg, rng);
  const Index n = static_cast<Index>(keep_pos + keep_neg);
  sets->precondition_X.resize(9, n);
  sets->precondition_y.resize(n);
  for (std::size_t k = 0; k < keep_pos; ++k) sets->precondition_X.col(Index(k)) = pos[k], sets->precondition_y(Index(k)) = 1;
  for (std::size_t k = 0; k < keep_neg; ++k)
    sets->precondition_X.col(Index(keep_pos + k)) = neg[k], sets->precondition_y(Index(keep_pos + k)) = 0;

  sets->next_xy = transitions.next_states().topRows(2);
  std::fprintf(stderr, "go_left: %zu effect clusters, the largest has %zu rows (mask size %zu); precondition set %zu+%zu of %zu+%zu\n",
               clusters.size(), clusters[largest].size(), mask.size(), keep_pos, keep_neg, pos.size(), neg.size());
  return sets.get();
}

// The first n points of the precondition set with both classes in proportion (every k-th column).
std::pair<Points, Labels> precondition_subset(const ReferenceSets& sets, Index n) {
  const Index total = sets.precondition_X.cols();
  if (n >= total) return {sets.precondition_X, sets.precondition_y};
  Points X(9, n);
  Labels y(n);
  for (Index k = 0; k < n; ++k) {
    const Index c = k * total / n;
    X.col(k) = sets.precondition_X.col(c), y(k) = sets.precondition_y(c);
  }
  return {X, y};
}

void BM_SvmFit_dpa(benchmark::State& state) {
  const auto* sets = reference_sets(state);
  if (!sets) return;
  auto [X, y] = precondition_subset(*sets, state.range(0));
  const double c = state.range(1) == 0 ? 1 : 15, gamma = state.range(1) == 0 ? 4 : 20;
  Index sv = 0;
  double iters = 0;
  for (auto _ : state) {
    dpa::Rng rng(1);
    dpa::learn::RbfSvm svm({.c = c, .gamma = gamma, .probability = false});
    svm.fit(X, y, rng);
    sv = svm.support_vectors().cols();
    iters = double(svm.iterations());
    benchmark::DoNotOptimize(svm.rho());
  }
  state.counters["SV"] = double(sv);
  state.counters["iter"] = double(iters);
  state.SetLabel(state.range(1) == 0 ? "C=1 gamma=4" : "C=15 gamma=20");
}
BENCHMARK(BM_SvmFit_dpa)->ArgsProduct({{2000, 10000}, {0, 1}})->Unit(benchmark::kMillisecond);

#if DPA_HAVE_LIBSVM
void BM_SvmFit_libsvm(benchmark::State& state) {
  const auto* sets = reference_sets(state);
  if (!sets) return;
  auto [X, y] = precondition_subset(*sets, state.range(0));
  const double c = state.range(1) == 0 ? 1 : 15, gamma = state.range(1) == 0 ? 4 : 20;
  if (!std::getenv("DPA_LIBSVM_VERBOSE")) svm_set_print_string_function([](const char*) {});
  const Index n = X.cols(), d = X.rows();
  std::vector<svm_node> nodes(static_cast<std::size_t>(n * (d + 1)));
  std::vector<svm_node*> rows(static_cast<std::size_t>(n));
  std::vector<double> labels(static_cast<std::size_t>(n));
  Index n_pos = 0;
  for (Index i = 0; i < n; ++i) {
    svm_node* row = &nodes[static_cast<std::size_t>(i * (d + 1))];
    Index k = 0;
    for (Index j = 0; j < d; ++j)
      if (X(j, i) != 0) row[k++] = {static_cast<int>(j + 1), X(j, i)};  // libsvm's sparse rows
    row[k] = {-1, 0};
    rows[static_cast<std::size_t>(i)] = row;
    labels[static_cast<std::size_t>(i)] = y(i) == 1 ? 1 : -1;
    n_pos += y(i) == 1;
  }
  svm_problem problem{static_cast<int>(n), labels.data(), rows.data()};
  svm_parameter param{};
  param.svm_type = C_SVC;
  param.kernel_type = RBF;
  param.gamma = gamma;
  param.cache_size = 100;
  param.eps = 1e-3;
  param.C = c;
  param.shrinking = 1;
  int weight_label[2] = {1, -1};
  double weight[2] = {double(n) / (2.0 * double(n_pos)), double(n) / (2.0 * double(n - n_pos))};
  param.nr_weight = 2;
  param.weight_label = weight_label;
  param.weight = weight;
  int sv = 0;
  for (auto _ : state) {
    svm_model* model = svm_train(&problem, &param);
    sv = model->l;
    benchmark::DoNotOptimize(model->rho[0]);
    svm_free_and_destroy_model(&model);
  }
  state.counters["SV"] = sv;
  // Agreement with ours on the same problem (outside the timing): the largest decision-value gap and
  // the number of points whose predicted label differs, over the training points.
  svm_model* model = svm_train(&problem, &param);
  dpa::Rng rng(1);
  dpa::learn::RbfSvm ours({.c = c, .gamma = gamma, .probability = false});
  ours.fit(X, y, rng);
  Eigen::VectorXd f = ours.decision_values(X);
  double max_gap = 0;
  int disagree = 0;
  for (Index i = 0; i < n; ++i) {
    double g = 0;
    svm_predict_values(model, rows[static_cast<std::size_t>(i)], &g);
    max_gap = std::max(max_gap, std::abs(g - f(i)));
    disagree += (g > 0) != (f(i) > 0);
  }
  svm_free_and_destroy_model(&model);
  state.counters["max_dec_gap"] = max_gap;
  state.counters["label_diff"] = disagree;
  state.SetLabel(state.range(1) == 0 ? "C=1 gamma=4" : "C=15 gamma=20");
}
BENCHMARK(BM_SvmFit_libsvm)->ArgsProduct({{2000, 10000}, {0, 1}})->Unit(benchmark::kMillisecond);
#endif

#ifdef DPA_BENCH_PRECONDITION
// The whole precondition model selection of the largest go_left partition: variable selection, the
// (C, gamma) grid with 3 folds, then the Platt-calibrated fit. Arg 0: dpa's default (fast) search;
// arg 1: the exhaustive search (all data, full grid, cold starts) that the fast one is held against.
void BM_PreconditionModelSelection(benchmark::State& state) {
  const auto* sets = reference_sets(state);
  if (!sets) return;
  const bool exhaustive = state.range(0) == 1;
  dpa::learn::PreconditionSvmConfig config;
  if (exhaustive) config.coarse_samples = 0, config.tune_samples = 0, config.coarse_stride = 1, config.warm_start = false;
  std::string features;
  double accuracy = 0, c = 0, gamma = 0;
  for (auto _ : state) {
    dpa::Rng rng(0);
    dpa::learn::PreconditionSvm svm(config);
    svm.fit(sets->precondition_X, sets->precondition_y, rng);
    accuracy = svm.cv_balanced_accuracy(), c = svm.c(), gamma = svm.gamma();
    features.clear();
    for (int f : svm.features()) features += (features.empty() ? "" : ",") + std::to_string(f);
  }
  state.counters["cv_bal_acc"] = accuracy;
  state.counters["C"] = c;
  state.counters["gamma"] = gamma;
  state.SetLabel((exhaustive ? "exhaustive, features {" : "fast, features {") + features + "}");
}
// CPU time here is the whole process's (both OpenMP threads); wall time is "Time".
BENCHMARK(BM_PreconditionModelSelection)->Arg(0)->MeasureProcessCPUTime()->UseRealTime()->Unit(benchmark::kMillisecond);
BENCHMARK(BM_PreconditionModelSelection)->Arg(1)->Iterations(1)->MeasureProcessCPUTime()->UseRealTime()->Unit(benchmark::kMillisecond);
#endif

void BM_KdeBandwidthCv(benchmark::State& state) {
  const auto* sets = reference_sets(state);
  if (!sets) return;
  double h = 0;
  for (auto _ : state) {
    dpa::Rng rng(0);
    dpa::learn::GaussianKde kde;  // the reference grid 0.001..0.099, 3 contiguous folds
    kde.fit(sets->effect_1d, rng);
    h = kde.bandwidth();
  }
  state.counters["points"] = double(sets->effect_1d.cols());
  state.counters["h"] = h;
}
BENCHMARK(BM_KdeBandwidthCv)->Unit(benchmark::kMillisecond);

void BM_Dbscan40k(benchmark::State& state) {
  const auto* sets = reference_sets(state);
  if (!sets) return;
  int clusters = 0;
  for (auto _ : state) {
    Labels l = dpa::learn::Dbscan({.eps = 0.05, .min_samples = 5}).cluster(sets->next_xy);
    clusters = l.maxCoeff() + 1;
  }
  state.counters["clusters"] = clusters;
  state.counters["points"] = double(sets->next_xy.cols());
}
BENCHMARK(BM_Dbscan40k)->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
