// Incremental builds along a growing chain of data (the loop's rebuilds: each build is handed the
// previous one's model, built on a prefix of its data) against builds from scratch on the same data
// with the same seed, on the Treasure Game's domain 1, where preconditions are SVM fits over dozens
// of partitions. With the recommended preset the two differ where a precondition was kept or
// refitted with reused settings, so their agreement is measured; with the reference preset nothing
// is reused and the two must be the same model.
#include <dpa/abstraction/abstraction.hpp>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <string>
#include <vector>

#include <catch2/catch.hpp>

#include <dpa/envs/treasure_game/domains.hpp>
#include <dpa/envs/treasure_game/game.hpp>
#include <dpa/learn/precondition_svm.hpp>
#include <dpa/options/discovery.hpp>
#include <dpa/options/explore.hpp>
#include <dpa/ppddl/writer.hpp>

// The file's own namespace: the layer's test files compile as one translation unit.
namespace test_chain_equivalence {

namespace {
using dpa::Index;
using dpa::Rng;
namespace opt = dpa::options;
namespace tg = dpa::envs::treasure_game;
using Model = dpa::Abstraction::Model;

constexpr std::uint64_t collect_seed = 0, build_seed = 7;

// One collection on domain 1: options discovered once, then random episodes of the paper's 50
// options, collected one at a time from one stream (as many as asked for so far), as the loop's data
// grows cycle by cycle.
class Collection {
public:
  static Collection& get() {
    static Collection c;
    return c;
  }
  const opt::CollectedData& episode(int e) {
    while (static_cast<int>(episodes_.size()) <= e) {
      if (episodes_.size() >= 200) dpa::fail("Collection: more than 200 episodes asked for");
      const int next = static_cast<int>(episodes_.size());
      episodes_.push_back(opt::collect(game_, options_,
                                       {.episodes = 1, .steps = tg::paper_dpa_steps[0], .first_episode = next}, rng_));
    }
    return episodes_[static_cast<std::size_t>(e)];
  }
  Index state_dim() const { return game_.state_dim(); }

private:
  Collection() : game_(tg::domain(1)), rng_(collect_seed) { opt::discover(game_, options_, {}, rng_); }
  dpa::envs::TreasureGame game_;
  Rng rng_;
  opt::OptionSet options_;
  std::vector<opt::CollectedData> episodes_;
};

struct Prefix {
  dpa::InitiationData initiation;
  dpa::TransitionData transitions;
  int episodes = 0;
};

// `length` prefixes of the collection: the first at the first whole episode with at least `first`
// transitions, each next one at the first whole episode with 20% more than the one before.
std::vector<Prefix> chain(Index first, std::size_t length) {
  auto& collection = Collection::get();
  Prefix data{dpa::InitiationData(collection.state_dim()), dpa::TransitionData(collection.state_dim())};
  std::vector<Prefix> out;
  auto target = static_cast<double>(first);
  for (int e = 0; out.size() < length; ++e) {
    const auto& episode = collection.episode(e);
    data.transitions.append(episode.transitions);
    data.initiation.append(episode.initiation);
    data.episodes = e + 1;
    if (static_cast<double>(data.transitions.size()) >= target) {
      out.push_back(data);
      target = 1.2 * static_cast<double>(data.transitions.size());
    }
  }
  // Each prefix 15% to 40% larger than the one before (20% plus at most one episode).
  for (std::size_t k = 1; k < out.size(); ++k) {
    const double g = static_cast<double>(out[k].transitions.size()) / static_cast<double>(out[k - 1].transitions.size());
    INFO("prefix " << k << ": " << out[k - 1].transitions.size() << " -> " << out[k].transitions.size() << " transitions");
    REQUIRE(g >= 1.15);
    REQUIRE(g <= 1.40);
  }
  return out;
}

dpa::Abstraction recommended() {
  auto config = dpa::AbstractionConfig::recommended();
  config.threads = 1;
  return dpa::Abstraction(config, dpa::learn::PreconditionSvm(dpa::learn::PreconditionSvmConfig::recommended()));
}
dpa::Abstraction reference() {
  auto config = dpa::AbstractionConfig::reference();
  config.threads = 1;
  return dpa::Abstraction(config, dpa::learn::PreconditionSvm(dpa::learn::PreconditionSvmConfig::reference()));
}

// Empty when the two builds have the same partitions (option, index, and each outcome's mask and
// rows), else the first difference.
std::string partition_difference(const Model& a, const Model& b) {
  if (a.partitions().size() != b.partitions().size())
    return fmt::format("{} partitions against {}", a.partitions().size(), b.partitions().size());
  for (std::size_t k = 0; k < a.partitions().size(); ++k) {
    const auto &p = a.partitions()[k], &q = b.partitions()[k];
    if (p.option != q.option || p.index != q.index || p.outcomes.size() != q.outcomes.size())
      return fmt::format("partition {}: option {} index {} ({} outcomes) against option {} index {} ({})", k, p.option,
                         p.index, p.outcomes.size(), q.option, q.index, q.outcomes.size());
    for (std::size_t j = 0; j < p.outcomes.size(); ++j)
      if (p.outcomes[j].mask != q.outcomes[j].mask || p.outcomes[j].rows != q.outcomes[j].rows)
        return fmt::format("partition {} outcome {}: another mask or other rows", k, j);
  }
  return {};
}

// How often the two builds' preconditions (of partitions with the same index) say the same,
// probability >= 0.5 being "applicable" (the threshold of the library's keep test), on two sets:
// - labelled: the states whose answer the data gives, the option's infeasible initiation rows and
//   its executed starts (the learner's positive and negative candidates);
// - all: every initiation row of the option (one per state the data visited), which adds the states
//   where the option could run but was not run, whose answer no data gives.
struct Agreement {
  Index labelled_same = 0, labelled = 0, all_same = 0, all = 0;
  double labelled_share() const { return static_cast<double>(labelled_same) / static_cast<double>(labelled); }
  double all_share() const { return static_cast<double>(all_same) / static_cast<double>(all); }
};
Index same_answers(const Model& a, const Model& b, std::size_t partition, const dpa::Points& X) {
  const Eigen::VectorXd pa = a.precondition(partition).probabilities(X), pb = b.precondition(partition).probabilities(X);
  return ((pa.array() >= 0.5) == (pb.array() >= 0.5)).count();
}
Agreement precondition_agreement(const Model& a, const Model& b, const Prefix& d) {
  Agreement out;
  const auto init_states = d.initiation.states();
  for (std::size_t k = 0; k < a.partitions().size(); ++k) {
    const auto option = a.partitions()[k].option;
    const auto rows = d.initiation.rows_of(option);
    std::vector<Index> infeasible;
    for (Index r : rows)
      if (!d.initiation.feasible(r)) infeasible.push_back(r);
    const auto starts = d.transitions.rows_of(option);
    const auto ni = static_cast<Index>(infeasible.size()), ns = static_cast<Index>(starts.size());
    dpa::Points labelled(init_states.rows(), ni + ns);
    labelled.leftCols(ni) = dpa::gather_columns(init_states, infeasible);
    labelled.rightCols(ns) = dpa::gather_columns(d.transitions.states(), starts);
    out.labelled_same += same_answers(a, b, k, labelled);
    out.labelled += labelled.cols();
    out.all_same += same_answers(a, b, k, dpa::gather_columns(init_states, rows));
    out.all += static_cast<Index>(rows.size());
  }
  return out;
}

// Whether each partition outcome's effect density is one distribution in the two builds, by two
// criteria on a fixed seed (sound because each has a known value when the two are the same):
// - kl: a Monte Carlo estimate of the symmetrised Kullback-Leibler divergence, each direction from
//   the same samples of one density scored under both. The common samples cancel the sampling
//   noise, so one density twice gives exactly 0, while another bandwidth or other points give a
//   clearly positive value (a bandwidth twice the other's: about 1.1 nats per variable
//   where the points lie apart).
// - z: the largest two-sample z statistic of the per-variable sample means, from independent
//   samples of each: N(0, 1) when they are one distribution, so with the few hundred outcome
//   variables of a chain a bound of 5 errs with probability below 1e-3.
// (Effects do not read `previous`: with the same partitions and seed they are the same fit, and kl
// is then 0; the test measures that rather than assuming it.)
struct EffectDistance {
  double kl = 0;  // the largest |kl| over the build's outcomes
  double z = 0;   // the largest |z| over the build's outcome variables
  Index outcomes = 0;
  bool same_masks = true;
};
constexpr Index effect_samples = 200;
EffectDistance effect_distance(const Model& a, const Model& b, std::uint64_t seed) {
  EffectDistance out;
  std::uint64_t stream = 0;
  const auto n = static_cast<double>(effect_samples);
  for (std::size_t k = 0; k < a.partitions().size(); ++k) {
    const auto &ea = a.effects(k), &eb = b.effects(k);
    if (ea.size() != eb.size()) {
      out.same_masks = false;
      continue;
    }
    for (std::size_t j = 0; j < ea.size(); ++j) {
      if (ea[j].mask != eb[j].mask) {
        out.same_masks = false;
        continue;
      }
      const auto &da = ea[j].density, &db = eb[j].density;
      Rng ra(dpa::splitmix64(seed ^ ++stream)), rb(dpa::splitmix64(seed ^ ++stream));
      const dpa::Points xa = da.sample(effect_samples, ra), xb = db.sample(effect_samples, rb);
      const double kl =
          (da.log_density(xa) - db.log_density(xa)).mean() + (db.log_density(xb) - da.log_density(xb)).mean();
      out.kl = std::max(out.kl, std::abs(kl));
      for (Index v = 0; v < xa.rows(); ++v) {
        const Eigen::ArrayXd ya = xa.row(v).transpose().array(), yb = xb.row(v).transpose().array();
        const double ma = ya.mean(), mb = yb.mean();
        const double va = (ya - ma).square().sum() / (n - 1), vb = (yb - mb).square().sum() / (n - 1);
        out.z = std::max(out.z, std::abs(ma - mb) / std::sqrt(va / n + vb / n));
      }
      ++out.outcomes;
    }
  }
  return out;
}

// The recommended preset along the chain: at each prefix the incremental build (handed the previous
// prefix's incremental model), the build from scratch with the same seed, and, as the yardstick of
// the precondition learner's own variability, a build from scratch with another seed.
void check_recommended_chain(const std::vector<Prefix>& prefixes) {
  const auto abstraction = recommended();
  std::vector<Model> incremental;
  incremental.reserve(prefixes.size());
  int reused = 0, kept = 0;
  for (std::size_t k = 0; k < prefixes.size(); ++k) {
    const auto& d = prefixes[k];
    Rng a(build_seed + k), b(build_seed + k), c(build_seed + k + 1000);
    incremental.push_back(abstraction.build(d.initiation, d.transitions, a, k > 0 ? &incremental[k - 1] : nullptr));
    const Model& inc = incremental.back();
    const Model scratch = abstraction.build(d.initiation, d.transitions, b);
    const Model other_seed = abstraction.build(d.initiation, d.transitions, c);
    const auto& report = inc.report();
    reused += report.preconditions_reused;
    kept += report.preconditions_kept;

    const auto agreement = precondition_agreement(inc, scratch, d);
    const auto noise = precondition_agreement(other_seed, scratch, d);
    const auto effects = effect_distance(inc, scratch, 1000 + k);
    INFO("prefix " << k << ": " << d.transitions.size() << " transitions, " << d.initiation.size()
                   << " initiation rows, " << d.episodes << " episodes; " << inc.partitions().size() << " partitions, "
                   << inc.symbol_count() << " symbols, " << inc.factors().size() << " factors; "
                   << report.preconditions_reused << " preconditions reused, " << report.preconditions_kept
                   << " kept; precondition agreement on labelled rows " << agreement.labelled_same << "/"
                   << agreement.labelled << " = " << agreement.labelled_share() << ", on all initiation rows "
                   << agreement.all_same << "/" << agreement.all << " = " << agreement.all_share()
                   << " (two builds from scratch with other seeds: " << noise.labelled_share() << ", "
                   << noise.all_share() << "); effects over " << effects.outcomes << " outcomes: largest |kl| "
                   << effects.kl << ", largest |z| " << effects.z << "; actions " << inc.actions().size()
                   << " against " << scratch.actions().size() << "; build seconds " << report.seconds.total
                   << " against " << scratch.report().seconds.total);
    CHECK(scratch.report().preconditions_reused + scratch.report().preconditions_kept == 0);
    CHECK(partition_difference(inc, scratch).empty());
    CHECK(inc.symbol_count() == scratch.symbol_count());
    CHECK(inc.factors().factors() == scratch.factors().factors());
    // Where the data gives the answer, the incremental build says what the one from scratch says.
    // Measured: at least 99.18% (short chain, prefix 3) and 99.57% (long chain).
    CHECK(agreement.labelled_share() >= 0.99);
    // Elsewhere no data decides, and even two builds from scratch with other seeds (other folds for
    // Platt's sigmoid) differ on 0.3% to 1.4% of all the initiation rows of these chains. With
    // keep_agreement the keep check draws from a partition's stream before a refit, so a refitted
    // precondition's folds differ from scratch's even where nothing was kept or reused. Measured for
    // the incremental builds: at least 97.0% (short chain, prefix 3: 11 reused, 12 kept) and 98.5%
    // (long chain), below 99% in 3 of the 8 incremental builds: a bound on how far reuse may go.
    CHECK(agreement.all_share() >= 0.96);
    CHECK(effects.same_masks);
    CHECK(effects.kl <= 0.01);
    CHECK(effects.z <= 5);
  }
  INFO("over the chain: " << reused << " preconditions reused, " << kept << " kept");
  CHECK(reused + kept > 0);  // the chain did reuse: the agreement above is not vacuous
}

}  // namespace

TEST_CASE("Incremental builds along a growing chain agree with builds from scratch (recommended preset)",
          "[abstraction][reuse][chain]") {
  check_recommended_chain(chain(300, 5));  // 300 to 750 transitions
}

TEST_CASE("Incremental builds along a longer growing chain agree with builds from scratch (recommended preset)",
          "[abstraction][reuse][chain][.slow]") {
  check_recommended_chain(chain(1000, 5));  // 1000 to about 2100 transitions
}

TEST_CASE("Incremental builds along a growing chain are identical to builds from scratch (reference preset)",
          "[abstraction][reuse][chain]") {
  const auto prefixes = chain(300, 5);
  const auto abstraction = reference();
  std::vector<Model> incremental;
  incremental.reserve(prefixes.size());
  for (std::size_t k = 0; k < prefixes.size(); ++k) {
    const auto& d = prefixes[k];
    Rng a(build_seed + k), b(build_seed + k);
    incremental.push_back(abstraction.build(d.initiation, d.transitions, a, k > 0 ? &incremental[k - 1] : nullptr));
    const Model& inc = incremental.back();
    const Model scratch = abstraction.build(d.initiation, d.transitions, b);
    INFO("prefix " << k << ": " << d.transitions.size() << " transitions; " << inc.partitions().size()
                   << " partitions, " << inc.actions().size() << " actions, " << inc.symbol_count()
                   << " symbols; build seconds " << inc.report().seconds.total);
    CHECK(inc.report().preconditions_reused + inc.report().preconditions_kept == 0);
    CHECK(dpa::ppddl::to_text(inc.domain()) == dpa::ppddl::to_text(scratch.domain()));
  }
}

}  // namespace test_chain_equivalence
