// The checkpoint archive: values round trip bit for bit, and a truncated or corrupt archive is a
// dpa::Error naming it, never a crash or a runaway allocation. The datasets round trip through it.
#include <dpa/core/archive.hpp>
#include <dpa/core/dataset.hpp>
#include <dpa/core/types.hpp>

#include <catch2/catch.hpp>

#include <limits>
#include <optional>
#include <string>
#include <vector>

// The file's own namespace: the layer's test files compile as one translation unit.
namespace test_archive {

namespace {

struct Pair {
  int a = 0;
  std::vector<double> b;
  template <typename Archive>
  void serialize(Archive& ar) {
    ar(a, b);
  }
};

dpa::TransitionData some_transitions() {
  dpa::TransitionData t(2);
  t.begin_episode(0, dpa::State{{0.5, 0.0}});
  t.append(1, dpa::State{{0.5, 0.0}}, dpa::State{{0.6, 0.0}}, -1.0, 0, false, false, std::vector<dpa::OptionId>{1, 2});
  t.append(2, dpa::State{{0.6, 0.0}}, dpa::State{{0.6, 1.0}}, -2.0, 0, true, true);
  t.begin_episode(1, dpa::State{{0.4, 0.0}});
  t.append(1, dpa::State{{0.4, 0.0}}, dpa::State{{0.45, 0.0}}, -1.5, 1, true, false, std::vector<dpa::OptionId>{0});
  return t;
}

}  // namespace

TEST_CASE("archive: values round trip exactly, a random engine included", "[archive]") {
  dpa::Rng rng(42);
  rng.discard(1000);
  const Eigen::MatrixXd m = (Eigen::MatrixXd(2, 3) << 1, -0.0, std::numeric_limits<double>::denorm_min(), 1e300, -7, 0.1)
                                .finished();
  const std::optional<std::string> some = "text", none;
  const std::vector<Pair> pairs{{1, {0.5}}, {-3, {}}};
  dpa::ArchiveWriter w;
  w(std::int64_t{-5}, 0.1, true, std::string("a\0b", 3), m, some, none, pairs, rng);

  dpa::ArchiveReader r(w.bytes(), "test.bin");
  std::int64_t i = 0;
  double d = 0;
  bool f = false;
  std::string s;
  Eigen::MatrixXd m2;
  std::optional<std::string> some2, none2 = "x";
  std::vector<Pair> pairs2;
  dpa::Rng rng2(1);
  r(i, d, f, s, m2, some2, none2, pairs2, rng2);
  CHECK(r.done());
  CHECK(i == -5);
  CHECK(d == 0.1);
  CHECK(f);
  CHECK(s == std::string("a\0b", 3));
  CHECK(m2 == m);
  CHECK(std::signbit(m2(0, 1)));
  CHECK(some2 == some);
  CHECK_FALSE(none2);
  REQUIRE(pairs2.size() == 2);
  CHECK(pairs2[0].b == std::vector<double>{0.5});
  CHECK(pairs2[1].a == -3);
  CHECK(rng2() == rng());  // the engine goes on where it was saved
}

TEST_CASE("archive: a truncated or corrupt archive is an error that names it", "[archive]") {
  dpa::ArchiveWriter w;
  w(std::vector<double>(100, 1.0), std::string("tail"));
  const std::string bytes = w.bytes();
  for (std::size_t cut : {std::size_t{0}, std::size_t{5}, std::size_t{8}, bytes.size() / 2, bytes.size() - 1}) {
    dpa::ArchiveReader r(std::string_view(bytes).substr(0, cut), "cut.bin");
    std::vector<double> v;
    std::string s;
    CHECK_THROWS_WITH(r(v, s), Catch::Contains("cut.bin") && (Catch::Contains("truncated") || Catch::Contains("corrupt")));
  }
  // A count far beyond the bytes left is refused before anything is allocated.
  std::string huge(8, '\xff');
  dpa::ArchiveReader r(huge, "huge.bin");
  std::vector<int> v;
  CHECK_THROWS_WITH(r(v), Catch::Contains("huge.bin") && Catch::Contains("count"));
  // A flag byte other than 0 or 1.
  const std::string bad_flag(1, '\x07');  // the reader views its bytes: they must outlive it
  dpa::ArchiveReader flag(bad_flag, "flag.bin");
  bool b = false;
  CHECK_THROWS_WITH(flag(b), Catch::Contains("flag.bin") && Catch::Contains("flag"));
}

TEST_CASE("archive: the datasets round trip with their episodes, masks and per-option rows", "[archive]") {
  const auto t = some_transitions();
  dpa::InitiationData init(2);
  init.append(dpa::State{{0.5, 0.0}}, 0, true);
  init.append(dpa::State{{0.5, 0.0}}, 1, false);  // the same state again: written once
  init.append(dpa::State{{0.6, 1.0}}, 2, true);
  dpa::ArchiveWriter w;
  w(t, init);
  dpa::ArchiveReader r(w.bytes(), "data.bin");
  dpa::TransitionData t2;
  dpa::InitiationData init2;
  r(t2, init2);
  CHECK(r.done());
  REQUIRE(t2.size() == t.size());
  CHECK(t2.states() == t.states());
  CHECK(t2.next_states() == t.next_states());
  CHECK(t2.initial_states() == t.initial_states());
  for (dpa::Index row = 0; row < t.size(); ++row) {
    CHECK(t2.mask(row) == t.mask(row));
    CHECK(t2.episode(row) == t.episode(row));
    CHECK(t2.goal(row) == t.goal(row));
    CHECK(std::vector<dpa::OptionId>(t2.next_options(row).begin(), t2.next_options(row).end()) ==
          std::vector<dpa::OptionId>(t.next_options(row).begin(), t.next_options(row).end()));
  }
  CHECK(t2.rows_of(1).size() == 2);
  REQUIRE(init2.size() == 3);
  CHECK(init2.states() == init.states());
  CHECK_FALSE(init2.feasible(1));
  CHECK(init2.rows_of(2).size() == 1);
}

TEST_CASE("dataset: a copy appends to its own rows, not to the original's", "[dataset]") {
  const auto t = some_transitions();
  auto copy = t;
  copy.append(1, dpa::State{{0.1, 0.0}}, dpa::State{{0.2, 0.0}}, -1.0, 2);
  CHECK(copy.rows_of(1).size() == 3);
  CHECK(t.rows_of(1).size() == 2);  // before the fix the copy's last option list was the original's
}

TEST_CASE("archive: empty matrices and strings round trip (their data() may be null)", "[archive]") {
  const Eigen::MatrixXd empty;
  const Eigen::VectorXd none(0);
  dpa::ArchiveWriter w;
  w(empty, none, std::string());
  dpa::ArchiveReader r(w.bytes(), "empty.bin");
  Eigen::MatrixXd a = Eigen::MatrixXd::Ones(2, 2);
  Eigen::VectorXd b = Eigen::VectorXd::Ones(3);
  std::string c = "x";
  r(a, b, c);
  CHECK(r.done());
  CHECK(a.size() == 0);
  CHECK(b.size() == 0);
  CHECK(c.empty());
}

}  // namespace test_archive
