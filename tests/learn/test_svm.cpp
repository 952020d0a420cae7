#include <dpa/learn/svm.hpp>

#include <algorithm>
#include <cmath>
#include <map>
#include <random>
#include <vector>

#include <catch2/catch.hpp>

#include <dpa/core/concepts.hpp>

#if DPA_HAVE_LIBSVM
#include <libsvm/svm.h>
#endif

// The file's own namespace: the layer's test files compile as one translation unit.
namespace test_svm {

namespace {

using dpa::Index;
using dpa::Labels;
using dpa::Points;
using dpa::learn::RbfSvm;
using dpa::learn::RbfSvmConfig;

struct Problem {
  Points X;
  Labels y;
};

// Two Gaussian blobs in `dim` dimensions, `gap` apart along the first axis, n_pos positives first
// mixed in at random positions.
Problem blobs(Index dim, Index n_pos, Index n_neg, double gap, double sd, dpa::Rng& rng) {
  std::normal_distribution<double> g(0, sd);
  const Index n = n_pos + n_neg;
  Problem p{Points(dim, n), Labels(n)};
  std::vector<int> labels(static_cast<std::size_t>(n), 0);
  std::fill(labels.begin(), labels.begin() + n_pos, 1);
  std::shuffle(labels.begin(), labels.end(), rng);
  for (Index i = 0; i < n; ++i) {
    p.y(i) = labels[static_cast<std::size_t>(i)];
    for (Index d = 0; d < dim; ++d) p.X(d, i) = 0.5 + g(rng) + (d == 0 ? (p.y(i) ? gap / 2 : -gap / 2) : 0.0);
  }
  return p;
}

#if DPA_HAVE_LIBSVM
// libsvm on the same data: labels +1 (class 1) and -1 (class 0), per-class weights as ours.
class Libsvm {
public:
  Libsvm(const Problem& p, const RbfSvm& ours, bool shrinking) {
    svm_set_print_string_function([](const char*) {});
    const Index n = p.X.cols(), d = p.X.rows();
    nodes_.resize(static_cast<std::size_t>(n * (d + 1)));
    rows_.resize(static_cast<std::size_t>(n));
    labels_.resize(static_cast<std::size_t>(n));
    for (Index i = 0; i < n; ++i) {
      svm_node* row = &nodes_[static_cast<std::size_t>(i * (d + 1))];
      for (Index k = 0; k < d; ++k) row[k] = {static_cast<int>(k + 1), p.X(k, i)};
      row[d] = {-1, 0};
      rows_[static_cast<std::size_t>(i)] = row;
      labels_[static_cast<std::size_t>(i)] = p.y(i) == 1 ? 1.0 : -1.0;
    }
    problem_ = {static_cast<int>(n), labels_.data(), rows_.data()};
    const auto& c = ours.config();
    param_ = {};
    param_.svm_type = C_SVC;
    param_.kernel_type = c.kernel == RbfSvmConfig::Kernel::rbf ? RBF : LINEAR;
    param_.gamma = c.gamma;
    param_.cache_size = 100;
    param_.eps = c.tolerance;
    param_.C = 1.0;  // the class bounds below are the whole C_k
    param_.shrinking = shrinking ? 1 : 0;
    param_.probability = 0;
    weights_ = {ours.c_positive(), ours.c_negative()};
    param_.nr_weight = 2;
    param_.weight_label = weight_labels_;
    param_.weight = weights_.data();
    REQUIRE(svm_check_parameter(&problem_, &param_) == nullptr);
    model_ = svm_train(&problem_, &param_);
    REQUIRE(model_->label[0] == 1);  // decision values oriented to class 1, as ours
  }
  ~Libsvm() { svm_free_and_destroy_model(&model_); }
  Libsvm(const Libsvm&) = delete;
  Libsvm& operator=(const Libsvm&) = delete;

  double rho() const { return model_->rho[0]; }
  // Training index -> coefficient.
  std::map<Index, double> coefficients() const {
    std::map<Index, double> out;
    for (int s = 0; s < model_->l; ++s) out[model_->sv_indices[s] - 1] = model_->sv_coef[0][s];
    return out;
  }
  double decision(const Points& X, Index col) const {
    std::vector<svm_node> x;
    for (Index k = 0; k < X.rows(); ++k) x.push_back({static_cast<int>(k + 1), X(k, col)});
    x.push_back({-1, 0});
    double v = 0;
    svm_predict_values(model_, x.data(), &v);
    return v;
  }

private:
  std::vector<svm_node> nodes_;
  std::vector<svm_node*> rows_;
  std::vector<double> labels_;
  int weight_labels_[2] = {1, -1};
  std::vector<double> weights_;
  svm_problem problem_{};
  svm_parameter param_{};
  svm_model* model_ = nullptr;
};

void compare_with_libsvm(const Problem& train, const Problem& test, RbfSvmConfig config) {
  config.probability = false;
  dpa::Rng rng(1);
  RbfSvm ours(config);
  ours.fit(train.X, train.y, rng);
  Libsvm ref(train, ours, config.shrinking);
  INFO("C " << config.c << " gamma " << config.gamma << " shrinking " << config.shrinking << " rho ours "
            << ours.rho() << " libsvm " << ref.rho());
  CHECK(ours.rho() == Approx(ref.rho()).margin(1e-4));
  // The same support vectors with the same coefficients.
  auto theirs = ref.coefficients();
  REQUIRE(ours.support_indices().size() == theirs.size());
  const double c_max = std::max(ours.c_positive(), ours.c_negative());
  for (std::size_t s = 0; s < ours.support_indices().size(); ++s) {
    const Index i = ours.support_indices()[s];
    REQUIRE(theirs.count(i) == 1);
    CHECK(ours.coefficients()(static_cast<Index>(s)) == Approx(theirs[i]).margin(1e-4 * c_max));
  }
  // Decision values within 1e-3 and the same predicted labels on held-out and training points.
  for (const Problem* p : {&test, &train}) {
    Eigen::VectorXd f = ours.decision_values(p->X);
    for (Index k = 0; k < p->X.cols(); ++k) {
      const double g = ref.decision(p->X, k);
      CHECK(f(k) == Approx(g).margin(1e-3));
      if (std::abs(g) > 1e-3) CHECK((f(k) > 0) == (g > 0));
      if (k < 20) CHECK(ours.decision_value(dpa::State(p->X.col(k))) == Approx(f(k)).margin(1e-9));
    }
  }
}
#endif

}  // namespace

TEST_CASE("RbfSvm is a ProbabilisticClassifier", "[svm]") {
  STATIC_REQUIRE(dpa::check_probabilistic_classifier<RbfSvm>());
}

#if DPA_HAVE_LIBSVM
TEST_CASE("RbfSvm agrees with libsvm 3.24: separable, overlapping, imbalanced, linear", "[svm][libsvm]") {
  dpa::Rng rng(42);
  SECTION("linearly separable") {
    auto train = blobs(2, 150, 150, 3.0, 0.3, rng), test = blobs(2, 50, 50, 3.0, 0.3, rng);
    for (bool shrinking : {true, false}) {
      compare_with_libsvm(train, test, {.c = 1, .gamma = 4, .shrinking = shrinking});
      compare_with_libsvm(train, test, {.c = 15, .gamma = 20, .shrinking = shrinking});
    }
  }
  SECTION("overlapping") {
    auto train = blobs(3, 250, 250, 0.5, 0.3, rng), test = blobs(3, 100, 100, 0.5, 0.3, rng);
    for (bool shrinking : {true, false}) {
      compare_with_libsvm(train, test, {.c = 1, .gamma = 4, .shrinking = shrinking});
      compare_with_libsvm(train, test, {.c = 15, .gamma = 20, .shrinking = shrinking});
    }
  }
  SECTION("imbalanced 1:10, balanced and explicit weights") {
    auto train = blobs(9, 60, 600, 1.0, 0.3, rng), test = blobs(9, 50, 50, 1.0, 0.3, rng);
    compare_with_libsvm(train, test, {.c = 3, .gamma = 6});
    compare_with_libsvm(train, test, {.c = 13, .gamma = 16});
    compare_with_libsvm(train, test, {.c = 2, .gamma = 4, .balanced = false, .positive_weight = 5, .negative_weight = 0.5});
  }
  SECTION("linear kernel") {
    auto train = blobs(4, 200, 200, 0.8, 0.3, rng), test = blobs(4, 50, 50, 0.8, 0.3, rng);
    compare_with_libsvm(train, test, {.c = 1, .kernel = RbfSvmConfig::Kernel::linear});
    compare_with_libsvm(train, test, {.c = 10, .kernel = RbfSvmConfig::Kernel::linear, .shrinking = false});
  }
}
#endif

TEST_CASE("RbfSvm balanced class bounds are C n / (2 n_k)", "[svm]") {
  RbfSvm svm({.c = 1});
  auto [cp, cn] = svm.class_bounds(40, 9960);
  CHECK(cp == Approx(125.0));
  CHECK(cn == Approx(10000.0 / (2 * 9960)));
}

TEST_CASE("RbfSvm probabilities: in [0, 1], monotone in the decision value, reproducible for a seed", "[svm]") {
  dpa::Rng data_rng(8);
  auto train = blobs(2, 100, 300, 1.0, 0.4, data_rng), test = blobs(2, 200, 200, 1.0, 0.4, data_rng);
  dpa::Rng rng(5);
  RbfSvm svm({.c = 2, .gamma = 4});
  svm.fit(train.X, train.y, rng);
  REQUIRE(svm.has_probability());
  CHECK(svm.platt_a() < 0);  // larger decision values mean class 1
  Eigen::VectorXd p = svm.probabilities(test.X), f = svm.decision_values(test.X);
  std::vector<std::pair<double, double>> fp;
  for (Index k = 0; k < p.size(); ++k) {
    CHECK(p(k) >= 0);
    CHECK(p(k) <= 1);
    fp.emplace_back(f(k), p(k));
    if (k < 10) CHECK(svm.probability(dpa::State(test.X.col(k))) == Approx(p(k)).margin(1e-12));
  }
  std::sort(fp.begin(), fp.end());
  for (std::size_t k = 1; k < fp.size(); ++k) CHECK(fp[k].second >= fp[k - 1].second);
  // Calibration: the mean probability over a balanced held-out set tracks the share of positives
  // (the training prior is 1:3, but the classifier separates the blobs well enough to recover 1:1).
  double accuracy = 0;
  for (Index k = 0; k < p.size(); ++k) accuracy += (p(k) > 0.5) == (test.y(k) == 1);
  CHECK(accuracy / double(p.size()) > 0.8);

  dpa::Rng again(5);
  RbfSvm twin({.c = 2, .gamma = 4});
  twin.fit(train.X, train.y, again);
  CHECK(twin.platt_a() == svm.platt_a());
  CHECK(twin.platt_b() == svm.platt_b());
  CHECK(twin.probabilities(test.X) == p);
  dpa::Rng other(6);
  RbfSvm third({.c = 2, .gamma = 4});
  third.fit(train.X, train.y, other);
  CHECK(third.platt_a() != svm.platt_a());  // the folds come from the generator
}

TEST_CASE("Platt's sigmoid fit recovers a known sigmoid", "[svm]") {
  // Labels drawn from P(y=1|f) = 1/(1+exp(-2f + 0.5)).
  dpa::Rng rng(3);
  std::uniform_real_distribution<double> u(-3, 3), v(0, 1);
  std::vector<double> f;
  std::vector<std::int8_t> y;
  for (int i = 0; i < 20000; ++i) {
    f.push_back(u(rng));
    y.push_back(v(rng) < 1 / (1 + std::exp(-2 * f.back() + 0.5)) ? 1 : -1);
  }
  auto [A, B] = dpa::learn::detail::fit_sigmoid(f, y);
  CHECK(A == Approx(-2).margin(0.1));
  CHECK(B == Approx(0.5).margin(0.1));
}

TEST_CASE("RbfSvm rejects bad input", "[svm]") {
  dpa::Rng rng(1);
  RbfSvm svm;
  Points X = Points::Random(2, 6);
  Labels y(6);
  y << 0, 1, 0, 1, 0, 1;
  CHECK_THROWS_WITH(svm.probability(dpa::State::Zero(2)), Catch::Contains("before fit"));
  CHECK_THROWS_WITH(svm.fit(X, Labels::Zero(6), rng), Catch::Contains("single class"));
  CHECK_THROWS_WITH(svm.fit(Points(2, 0), Labels(0), rng), Catch::Contains("empty"));
  CHECK_THROWS_WITH(svm.fit(X, Labels::Ones(5), rng), Catch::Contains("5 labels for 6 points"));
  Labels bad = y;
  bad(3) = 2;
  CHECK_THROWS_WITH(svm.fit(X, bad, rng), Catch::Contains("label 2 at index 3"));
  Points nan = X;
  nan(1, 4) = std::nan("");
  CHECK_THROWS_WITH(svm.fit(nan, y, rng), Catch::Contains("NaN"));
  Points huge = X;
  huge(0, 2) = 1e300;  // finite, but its square overflows: SMO would iterate on NaN to its limit
  CHECK_THROWS_WITH(svm.fit(huge, y, rng), Catch::Contains("point 2") && Catch::Contains("max_magnitude"));
  CHECK_THROWS_AS(RbfSvm({.c = 0}), dpa::Error);
  CHECK_THROWS_AS(RbfSvm({.gamma = -1}), dpa::Error);
  CHECK_THROWS_AS(RbfSvm({.platt_folds = 1}), dpa::Error);
  svm.fit(X, y, rng);
  CHECK_THROWS_WITH(svm.decision_values(Points::Zero(3, 2)), Catch::Contains("dimension 3"));
  RbfSvm hard({.probability = false});
  hard.fit(X, y, rng);
  CHECK_THROWS_WITH(hard.probabilities(X), Catch::Contains("probability = false"));
  CHECK(hard.predict(X).size() == 6);
}

}  // namespace test_svm
