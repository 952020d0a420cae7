#include <dpa/core/csv.hpp>

#include <bit>
#include <fstream>
#include <iterator>
#include <cstring>
#include <limits>
#include <map>
#include <random>
#include <set>

#include <sys/stat.h>
#include <unistd.h>

#include <catch2/catch.hpp>

#include "support/reference_data.hpp"

// The file's own namespace: the layer's test files compile as one translation unit.
namespace test_csv {

using dpa::Index;
using dpa::State;

namespace {

bool bit_identical(double a, double b) { return std::bit_cast<std::uint64_t>(a) == std::bit_cast<std::uint64_t>(b); }

// Doubles that stress the shortest round-trip formatting, within the magnitude the reader accepts.
std::vector<double> awkward_doubles(dpa::Rng& rng) {
  std::vector<double> v{0.0,
                        -0.0,
                        std::numeric_limits<double>::denorm_min(),
                        -std::numeric_limits<double>::denorm_min(),
                        2.2250738585072009e-308,  // largest subnormal
                        std::numeric_limits<double>::min(),
                        dpa::max_magnitude,
                        -dpa::max_magnitude,
                        std::nextafter(dpa::max_magnitude, 0.0),
                        0.1,
                        1.0 / 3.0,
                        0.929,
                        -0.071,
                        1e22,
                        5e-324 * 3};
  std::uniform_int_distribution<std::uint64_t> bits;
  while (v.size() < 64) {
    double d = std::bit_cast<double>(bits(rng));
    if (std::abs(d) <= dpa::max_magnitude) v.push_back(d);
  }
  return v;
}

std::string temp_path(const std::string& name) {
  return (std::filesystem::temp_directory_path() / ("dpa_test_" + std::to_string(::getpid()) + "_" + name)).string();
}

}  // namespace

TEST_CASE("CSV round trip is bit-identical, including subnormals and negative zero", "[csv]") {
  dpa::Rng rng(42);
  auto values = awkward_doubles(rng);
  const Index n = 3;
  dpa::TransitionData t(n);
  dpa::InitiationData init(n);
  for (std::size_t r = 0; r + 2 * n < values.size(); ++r) {
    State s(n), s2(n);
    for (Index k = 0; k < n; ++k) {
      s(k) = values[r + static_cast<std::size_t>(k)];
      s2(k) = values[r + static_cast<std::size_t>(n + k)];
    }
    std::vector<dpa::OptionId> next{static_cast<dpa::OptionId>(r % 3), 7};
    t.append(static_cast<dpa::OptionId>(r % 4), s, s2, values[r], static_cast<std::int64_t>(r / 10), r % 10 == 9,
             r % 7 == 0, next);
    init.append(s, static_cast<dpa::OptionId>(r % 4), r % 2 == 0);
  }
  auto tp = temp_path("t.csv"), ip = temp_path("i.csv");
  dpa::csv::write_transitions(t, tp);
  dpa::csv::write_initiation(init, ip);
  auto t2 = dpa::csv::read_transitions(tp);
  auto i2 = dpa::csv::read_initiation(ip);
  std::filesystem::remove(tp);
  std::filesystem::remove(ip);
  REQUIRE(t2.size() == t.size());
  REQUIRE(i2.size() == init.size());
  for (Index r = 0; r < t.size(); ++r) {
    for (Index k = 0; k < n; ++k) {
      REQUIRE(bit_identical(t.state(r)(k), t2.state(r)(k)));
      REQUIRE(bit_identical(t.next_state(r)(k), t2.next_state(r)(k)));
      REQUIRE(bit_identical(init.state(r)(k), i2.state(r)(k)));
    }
    REQUIRE(bit_identical(t.reward(r), t2.reward(r)));
    REQUIRE(t.option(r) == t2.option(r));
    REQUIRE(t.episode(r) == t2.episode(r));
    REQUIRE(t.done(r) == t2.done(r));
    REQUIRE(t.goal(r) == t2.goal(r));
    REQUIRE(std::equal(t.next_options(r).begin(), t.next_options(r).end(), t2.next_options(r).begin(),
                       t2.next_options(r).end()));
    REQUIRE(init.option(r) == i2.option(r));
    REQUIRE(init.feasible(r) == i2.feasible(r));
  }
  CHECK(std::signbit(t2.state(1)(0)));  // the -0.0 survived
  CHECK(dpa::csv::format_transitions(t2) == dpa::csv::format_transitions(t));
}

TEST_CASE("CSV reader accepts free column order, CRLF, and optional columns", "[csv]") {
  auto t = dpa::csv::parse_transitions("next_s_1,s_1,option,next_s_0,s_0\r\n0.5,0.25,2,1,0\r\n", "mem.csv");
  REQUIRE(t.size() == 1);
  CHECK(t.option(0) == 2);
  CHECK(t.state(0)(0) == 0.0);
  CHECK(t.state(0)(1) == 0.25);
  CHECK(t.next_state(0)(1) == 0.5);
  CHECK(t.reward(0) == 0.0);
  CHECK(t.episode(0) == 0);
  CHECK(t.mask(0) == dpa::Mask{0, 1});
  auto i = dpa::csv::parse_initiation("s_0,feasible,option\n1e-3,1,0\n2.5,0,1", "mem.csv");
  REQUIRE(i.size() == 2);
  CHECK(i.state(1)(0) == 2.5);
  CHECK(!i.feasible(1));
}

// Every error case of the format page: the message names the file, the line, the column and the fault.
TEST_CASE("CSV reader reports each bad input with file, line and column", "[csv]") {
  using Catch::Contains;
  auto t = [](const char* text) { return dpa::csv::parse_transitions(text, "t.csv"); };
  auto i = [](const char* text) { return dpa::csv::parse_initiation(text, "i.csv"); };
  CHECK_THROWS_WITH(t(""), Contains("t.csv") && Contains("empty"));
  CHECK_THROWS_WITH(t("s_0,next_s_0\n0,1\n"), Contains("missing required column 'option'"));
  CHECK_THROWS_WITH(t("option,s_0,next_s_0,s_2,next_s_2,s_1\n"), Contains("missing required column 'next_s_1'"));
  CHECK_THROWS_WITH(t("option,s_0,next_s_0,s_2,next_s_2,next_s_1\n"), Contains("missing required column 's_1'"));
  CHECK_THROWS_WITH(t("option,next_s_0\n"), Contains("state columns"));
  CHECK_THROWS_WITH(t("option,s_0,next_s_0,colour\n"), Contains("t.csv:1:4") && Contains("'colour'") && Contains("unknown column"));
  CHECK_THROWS_WITH(t("option,s_0,next_s_0,s_0\n"), Contains("duplicate column"));
  // a negative or signed index is no state column (found by the CSV fuzz target: "s_-4" wrote out of bounds)
  CHECK_THROWS_WITH(t("option,s_0,next_s_0,s_-4\n0,1,2,3\n"), Contains("'s_-4'") && Contains("unknown column"));
  CHECK_THROWS_WITH(t("option,s_0,next_s_0,s_+1\n0,1,2,3\n"), Contains("unknown column"));
  CHECK_THROWS_WITH(i("option,s_0\n"), Contains("missing required column 'feasible'"));
  CHECK_THROWS_WITH(i("option,feasible,s_0,reward\n"), Contains("unknown column"));
  // ragged rows
  CHECK_THROWS_WITH(t("option,s_0,next_s_0\n0,1,2\n0,1\n"), Contains("t.csv:3") && Contains("ragged row: 2 fields, the header has 3"));
  CHECK_THROWS_WITH(t("option,s_0,next_s_0\n0,1,2,3\n"), Contains("t.csv:2") && Contains("ragged row: 4 fields"));
  // non-numeric and non-finite values
  CHECK_THROWS_WITH(t("option,s_0,next_s_0\n0,abc,2\n"), Contains("t.csv:2:2 (column 's_0')") && Contains("'abc' is not a number"));
  CHECK_THROWS_WITH(t("option,s_0,next_s_0\n0,1.5x,2\n"), Contains("not a number"));
  CHECK_THROWS_WITH(t("option,s_0,next_s_0\n0,nan,2\n"), Contains("t.csv:2:2") && Contains("not finite"));
  CHECK_THROWS_WITH(t("option,s_0,next_s_0\n0,1,inf\n"), Contains("column 'next_s_0'") && Contains("not finite"));
  CHECK_THROWS_WITH(t("option,s_0,next_s_0\n0,,2\n"), Contains("empty value"));
  CHECK_THROWS_WITH(t("option,s_0,next_s_0\nx,1,2\n"), Contains("column 'option'") && Contains("not an integer"));
  CHECK_THROWS_WITH(t("option,s_0,next_s_0\n-3,1,2\n"), Contains("option id -3"));
  CHECK_THROWS_WITH(t("option,s_0,next_s_0,done\n0,1,2,2\n"), Contains("column 'done'") && Contains("expected 0 or 1"));
  CHECK_THROWS_WITH(t("option,s_0,next_s_0,next_options\n0,1,2,1 x\n"), Contains("column 'next_options'"));
  CHECK_THROWS_WITH(t("option,s_0,next_s_0\n0,1,2\n\n0,1,2\n"), Contains("empty line"));
  CHECK_THROWS_WITH(i("option,feasible,s_0\n0,yes,1\n"), Contains("i.csv:2:2 (column 'feasible')"));
  // finite values whose squares would overflow the learners
  CHECK_THROWS_WITH(t("option,s_0,next_s_0\n0,1e300,2\n"), Contains("t.csv:2:2 (column 's_0')") && Contains("beyond the limit"));
  CHECK_NOTHROW(t("option,s_0,next_s_0\n0,1e149,2\n"));
  // a long or binary field is quoted as a short, escaped excerpt
  const std::string long_field = "option,s_0,next_s_0\n0," + std::string(100000, 'x') + ",2\n";
  try {
    t(long_field.c_str());
    FAIL("a 100,000-byte field was accepted");
  } catch (const dpa::Error& e) {
    CHECK(std::string(e.what()).size() < 400);
    CHECK_THAT(e.what(), Contains("... (100000 bytes)"));
  }
  CHECK_THROWS_WITH(t("option,s_0,next_s_0\n0,\x01\xff,2\n"), Contains("'\\x01\\xff' is not a number"));
  CHECK_THROWS_WITH(dpa::csv::read_transitions("/nonexistent/dir/t.csv"), Contains("/nonexistent/dir/t.csv") && Contains("cannot open"));
}

TEST_CASE("CSV reader refuses a FIFO without blocking on it", "[csv]") {
  const std::string fifo = temp_path("fifo.csv");
  std::filesystem::remove(fifo);
  REQUIRE(::mkfifo(fifo.c_str(), 0600) == 0);
  CHECK_THROWS_WITH(dpa::csv::read_transitions(fifo), Catch::Contains("FIFO"));  // nobody writes: a read would block
  std::filesystem::remove(fifo);
}

TEST_CASE("CSV reader skips a UTF-8 byte order mark", "[csv]") {
  auto t = dpa::csv::parse_transitions("\xEF\xBB\xBFoption,s_0,next_s_0\n0,1,2\n", "t.csv");
  REQUIRE(t.size() == 1);
  CHECK(t.state(0)(0) == 1.0);
}

TEST_CASE("The two tables of a dataset must agree", "[csv]") {
  using Catch::Contains;
  auto t = dpa::csv::parse_transitions("option,s_0,next_s_0,next_options\n0,1,2,0\n1,1,2,0 5\n", "t.csv");
  auto i1 = dpa::csv::parse_initiation("option,feasible,s_0,s_1\n0,1,0,0\n", "i.csv");
  CHECK_THROWS_WITH(dpa::csv::check_consistent(t, i1, "t.csv", "i.csv"), Contains("dimension 1 differs from 2"));
  auto i2 = dpa::csv::parse_initiation("option,feasible,s_0\n0,1,0\n", "i.csv");
  CHECK_THROWS_WITH(dpa::csv::check_consistent(t, i2, "t.csv", "i.csv"),
                    Contains("t.csv:3 (column 'option'): option id 1 does not appear in i.csv"));
  auto i3 = dpa::csv::parse_initiation("option,feasible,s_0\n0,1,0\n1,0,0\n", "i.csv");
  CHECK_THROWS_WITH(dpa::csv::check_consistent(t, i3, "t.csv", "i.csv"), Contains("'next_options'") && Contains("option id 5"));
  auto i4 = dpa::csv::parse_initiation("option,feasible,s_0\n0,1,0\n1,0,0\n5,0,0\n9,1,0\n", "i.csv");
  CHECK_NOTHROW(dpa::csv::check_consistent(t, i4, "t.csv", "i.csv"));  // option 9 known but never run: legal
}

TEST_CASE("A failed write leaves no partial file", "[csv]") {
  dpa::TransitionData t(1);
  t.append(0, State::Zero(1), State::Ones(1), -1);
  CHECK_THROWS_WITH(dpa::csv::write_transitions(t, "/nonexistent/dir/t.csv"), Catch::Contains("cannot open for writing"));
  CHECK(!std::filesystem::exists("/nonexistent/dir/t.csv.tmp"));
}

TEST_CASE("Files written together change all or none when one cannot be written", "[csv][atomic]") {
  const std::filesystem::path dir = temp_path("together");
  std::filesystem::create_directories(dir);
  dpa::detail::write_file_atomically(dir / "domain.ppddl", "old domain");
  const std::vector<dpa::detail::OutputFile> files{{dir / "domain.ppddl", "new domain"},
                                                   {dir / "missing" / "model.txt", "new model"}};
  CHECK_THROWS_WITH(dpa::detail::write_files_atomically(files), Catch::Contains("model.txt"));
  std::ifstream in(dir / "domain.ppddl");
  std::string kept((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  CHECK(kept == "old domain");  // not replaced: its partner failed before any rename
  CHECK(std::distance(std::filesystem::directory_iterator(dir), std::filesystem::directory_iterator{}) == 1);
  dpa::detail::write_files_atomically({{dir / "domain.ppddl", "new domain"}, {dir / "model.txt", "new model"}});
  std::ifstream again(dir / "domain.ppddl");
  std::string now((std::istreambuf_iterator<char>(again)), std::istreambuf_iterator<char>());
  CHECK(now == "new domain");
  CHECK(std::filesystem::exists(dir / "model.txt"));
  std::filesystem::remove_all(dir);
}

TEST_CASE("The published Treasure Game dataset reads with the counts of its README", "[csv][reference]") {
  auto dir = dpa::test::treasure_game_data();
  if (!dir) return;
  auto data = dpa::csv::read_dataset(*dir / "transitions.csv", *dir / "initiation.csv");
  const auto& t = data.transitions;
  const auto& init = data.initiation;
  REQUIRE(t.size() == 40000);
  REQUIRE(init.size() == 360000);
  CHECK(t.state_dim() == 9);
  const std::vector<Index> rows{10262, 10309, 3181, 3484, 2205, 3821, 866, 1516, 4356};
  const std::vector<Index> feasible{21901, 22148, 9352, 6766, 4437, 8345, 2687, 3973, 9764};
  for (dpa::OptionId o = 0; o < 9; ++o) {
    CHECK(static_cast<Index>(t.rows_of(o).size()) == rows[static_cast<std::size_t>(o)]);
    Index f = 0;
    for (auto r : init.rows_of(o)) f += init.feasible(r);
    CHECK(f == feasible[static_cast<std::size_t>(o)]);
  }
  Index goals = 0, dones = 0;
  std::set<std::int64_t> goal_episodes;
  for (Index r = 0; r < t.size(); ++r) {
    goals += t.goal(r);
    dones += t.done(r);
    if (t.goal(r)) goal_episodes.insert(t.episode(r));
  }
  CHECK(goals == 223);
  CHECK(goal_episodes.size() == 16);
  CHECK(dones == 40);
  CHECK(t.initial_states().cols() == 40);
  // group k of the initiation table holds the pre-state of transition row k
  CHECK(init.state(9 * 1234 + 5) == t.state(1234));

  // Masks: a go_left execution changes x (and picks up the key, mask {0,4,5}, 40 rows); the interact
  // option's masks include the lever and the key/bolt variables.
  std::map<dpa::Mask, Index> left;
  for (auto r : t.rows_of(0)) ++left[t.mask(r)];
  CHECK(left[dpa::Mask{0}] > 10000);
  CHECK(left[dpa::Mask{0, 4, 5}] == 40);
  for (const auto& [mask, count] : left) CHECK(std::find(mask.begin(), mask.end(), 0) != mask.end());
  std::set<dpa::Mask> interact;
  for (auto r : t.rows_of(4)) interact.insert(t.mask(r));
  CHECK(interact.contains(dpa::Mask{2, 3}));
  CHECK(interact.contains(dpa::Mask{2}));
  CHECK(interact.contains(dpa::Mask{4, 5, 6}));
  CHECK(interact.contains(dpa::Mask{3}));
}

}  // namespace test_csv
