#include <dpa/ppddl/writer.hpp>
#include <dpa/ppddl/parser.hpp>

#include <filesystem>
#include <random>

#include <catch2/catch.hpp>

#include "support/reference_data.hpp"

// The file's own namespace: the layer's test files compile as one translation unit.
namespace test_writer {

namespace pp = dpa::ppddl;

namespace {

std::optional<std::filesystem::path> reference_ppddl(const char* file) {
  auto path = dpa::test::reference_data_root() / "s2s-treasure-game" / file;
  if (std::filesystem::exists(path)) return path;
  WARN("SKIPPED: the reference PPDDL file is absent at " << path.string());
  return std::nullopt;
}

std::string slurp(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

pp::Action action(std::string name, std::vector<pp::Outcome> outcomes) {
  return pp::Action{std::move(name), {{"notfailed", true}, {"a", true}}, std::move(outcomes)};
}

// A random but valid model, to round-trip what the reference files do not exercise.
pp::Domain random_domain(std::mt19937_64& rng) {
  pp::Domain d;
  d.name = "Random";
  std::uniform_int_distribution<int> n_pred(1, 12), n_out(1, 4), n_lit(0, 4), coin(0, 1);
  int predicates = n_pred(rng);
  for (int i = 0; i < predicates; ++i) d.predicates.push_back("p_" + std::to_string(i));
  std::uniform_int_distribution<int> pick(0, predicates - 1);
  for (int a = 0; a < 20; ++a) {
    pp::Action act;
    act.name = "option-" + std::to_string(a % 3) + "-partition-0-" + std::to_string(a);
    for (int k = n_lit(rng); k > 0; --k) act.precondition.push_back({d.predicates[pick(rng)], coin(rng) == 1});
    int outcomes = n_out(rng);
    // Thousandths that sum to 1000, so that the text holds exactly these values.
    std::vector<int> cuts{0, 1000};
    for (int k = 1; k < outcomes; ++k) cuts.push_back(std::uniform_int_distribution<int>(1, 999)(rng));
    std::sort(cuts.begin(), cuts.end());
    for (int k = 0; k < outcomes; ++k) {
      pp::Outcome o;
      o.probability = (cuts[k + 1] - cuts[k]) / 1000.0;
      for (int j = n_lit(rng); j > 0; --j) (coin(rng) ? o.add : o.del).push_back(d.predicates[pick(rng)]);
      if (coin(rng)) o.reward = std::round(std::uniform_real_distribution<double>(-100, 100)(rng) * 100) / 100;
      act.outcomes.push_back(o);
    }
    d.actions.push_back(act);
  }
  return d;
}

}  // namespace

TEST_CASE("Writing the parsed reference domain reproduces the file byte for byte", "[ppddl][writer]") {
  auto path = reference_ppddl("reference-domain.ppddl");
  if (!path) return;
  std::string text = slurp(*path);
  pp::Domain domain = pp::parse_domain(text, path->string());
  CHECK(domain.predicates.size() == 31);
  CHECK(domain.actions.size() == 372);
  std::string written = pp::to_text(domain);
  REQUIRE(written.size() == text.size());
  CHECK(written == text);
  CHECK(pp::parse_domain(written, "written") == domain);
}

TEST_CASE("Writing the parsed reference problem reproduces the file byte for byte", "[ppddl][writer]") {
  auto path = reference_ppddl("reference-problem.ppddl");
  if (!path) return;
  std::string text = slurp(*path);
  pp::Problem problem = pp::parse_problem(text, path->string());
  CHECK(problem.init.size() == 8);
  CHECK(problem.goal.size() == 4);
  CHECK(pp::to_text(problem) == text);
  CHECK(text.front() == ' ');
  CHECK(text.back() == ')');
}

TEST_CASE("Generated domains round-trip: parse(write(d)) == d", "[ppddl][writer]") {
  std::mt19937_64 rng(7);
  for (int round = 0; round < 25; ++round) {
    pp::Domain d = random_domain(rng);
    std::string text = pp::to_text(d);
    pp::Domain back = pp::parse_domain(text, "generated");
    REQUIRE(back.actions.size() == d.actions.size());
    for (std::size_t a = 0; a < d.actions.size(); ++a) {
      const auto& x = d.actions[a];
      const auto& y = back.actions[a];
      CHECK(x.name == y.name);
      CHECK(x.precondition == y.precondition);
      REQUIRE(x.outcomes.size() == y.outcomes.size());
      for (std::size_t j = 0; j < x.outcomes.size(); ++j) {
        CHECK(x.outcomes[j].probability == Approx(y.outcomes[j].probability).margin(1e-12));
        CHECK(x.outcomes[j].add == y.outcomes[j].add);
        CHECK(x.outcomes[j].del == y.outcomes[j].del);
        CHECK(x.outcomes[j].reward.has_value() == y.outcomes[j].reward.has_value());
        if (x.outcomes[j].reward) CHECK(*x.outcomes[j].reward == Approx(*y.outcomes[j].reward).margin(1e-9));
      }
    }
    CHECK(pp::to_text(back) == text);  // and writing is a fixed point
  }
}

TEST_CASE("Probabilities print as shortest 3-decimal values that sum to exactly 1", "[ppddl][writer]") {
  SECTION("largest remainder: thirds") {
    auto units = pp::detail::round_to_units({1.0 / 3, 1.0 / 3, 1.0 / 3});
    CHECK(units == std::vector<std::int64_t>{334, 333, 333});
  }
  SECTION("double rounding of the reference would print 1.001; ours prints 1") {
    // 0.1235 + 0.2235 + 0.653 = 1: each rounds up on its own (0.124 + 0.224 + 0.653 = 1.001).
    auto units = pp::detail::round_to_units({0.1235, 0.2235, 0.653});
    CHECK(units[0] + units[1] + units[2] == 1000);
    CHECK(std::abs(units[0] - 123.5) <= 0.5);
    CHECK(std::abs(units[1] - 223.5) <= 0.5);
  }
  SECTION("a sum below 1 keeps its rounded remainder (the implicit no-op outcome)") {
    auto units = pp::detail::round_to_units({0.2, 0.3});
    CHECK(units == std::vector<std::int64_t>{200, 300});
  }
  SECTION("binary representation error never costs a unit") {
    auto units = pp::detail::round_to_units({0.289, 0.711});
    CHECK(units == std::vector<std::int64_t>{289, 711});
  }
  CHECK(pp::detail::format_units(170) == "0.17");
  CHECK(pp::detail::format_units(5) == "0.005");
  CHECK(pp::detail::format_units(500) == "0.5");
  CHECK(pp::detail::format_units(1000) == "1");
  CHECK(pp::detail::format_units(0) == "0");

  pp::Domain d;
  d.name = "D";
  d.predicates = {"notfailed", "a", "b"};
  d.actions.push_back(action("thirds", {{1.0 / 3, {"b"}, {}, std::nullopt},
                                        {1.0 / 3, {}, {"notfailed"}, std::nullopt},
                                        {1.0 / 3, {"b"}, {"a"}, -2.5}}));
  std::string text = pp::to_text(d);
  CHECK(text.find("\t\t\t\t\t0.334 (b)\n\t\t\t\t\t0.333 (not (notfailed))\n"
                  "\t\t\t\t\t0.333 (and (b) (not (a)) (decrease (reward) 2.50))\n\t\t\t\n\t\t)\n") != std::string::npos);
}

TEST_CASE("The writer prints the reference layout for small models", "[ppddl][writer]") {
  pp::Domain d;
  d.name = "Tiny";
  d.predicates = {"notfailed", "a", "b"};
  d.actions.push_back(action("det", {{1.0, {"b"}, {"a"}, 3.0}}));
  d.actions.push_back(pp::Action{"bare", {{"a", false}}, {{1.0, {"a"}, {}, std::nullopt}}});
  CHECK(pp::to_text(d) ==
        ";Automatically generated Tiny domain PPDDL file.\n"
        "(define (domain Tiny)\n"
        "\t(:requirements :strips :probabilistic-effects :rewards)\n\n"
        "\t(:predicates\n\t\t(notfailed)\n\t\t(a)\n\t\t(b)\n\t)\n\n"
        "\t(:action det\n\t\t:parameters ()\n\t\t:precondition (and (notfailed) (a))\n"
        "\t\t:effect (and (b) (not (a)) (increase (reward) 3.00))\n\t)\n\n"
        "\t(:action bare\n\t\t:parameters ()\n\t\t:precondition (not (a))\n\t\t:effect (a)\n\t)\n)");

  pp::Problem p{"task_goal", "Tiny", {"notfailed"}, {{"b", true}}};
  CHECK(pp::to_text(p) ==
        " (define (problem task_goal)\n\t(:domain Tiny)\n\n\t(:init\n\t\t(notfailed)\n\t)\n\n\t(:goal\n\t\t(b)\n\t)\n)");
}

TEST_CASE("The writer refuses models no reader could take back", "[ppddl][writer]") {
  pp::Domain d;
  d.name = "D";
  d.predicates = {"notfailed", "a", "b"};
  SECTION("probability sum above 1") {
    d.actions.push_back(action("over", {{0.7, {"a"}, {}, std::nullopt}, {0.4, {"b"}, {}, std::nullopt}}));
    CHECK_THROWS_WITH(pp::to_text(d), Catch::Contains("action 'over'") && Catch::Contains("sum to"));
  }
  SECTION("negative probability") {
    d.actions.push_back(action("neg", {{-0.1, {"a"}, {}, std::nullopt}}));
    CHECK_THROWS_WITH(pp::to_text(d), Catch::Contains("action 'neg'") && Catch::Contains("outside [0, 1]"));
  }
  SECTION("a name with a space") {
    d.predicates.push_back("bad name");
    CHECK_THROWS_WITH(pp::to_text(d), Catch::Contains("'bad name'") && Catch::Contains("not a PPDDL name"));
  }
  SECTION("a non-finite reward") {
    d.actions.push_back(action("nan", {{1.0, {"a"}, {}, std::nan("")}}));
    CHECK_THROWS_WITH(pp::to_text(d), Catch::Contains("not finite"));
  }
}

TEST_CASE("write_domain and write_problem replace the file atomically", "[ppddl][writer]") {
  auto dir = std::filesystem::temp_directory_path() / ("dpa_writer_test_" + std::to_string(std::random_device{}()));
  std::filesystem::create_directories(dir);
  pp::Domain d;
  d.name = "D";
  d.predicates = {"notfailed", "a"};
  d.actions.push_back(action("go", {{1.0, {"a"}, {}, std::nullopt}}));
  pp::write_domain(d, dir / "domain.ppddl");
  d.actions.front().name = "again";
  pp::write_domain(d, dir / "domain.ppddl");  // over an existing file
  CHECK(slurp(dir / "domain.ppddl") == pp::to_text(d));
  pp::Problem p{"p1", "D", {"notfailed"}, {{"a", true}, {"notfailed", true}}};
  pp::write_problem(p, dir / "problem.ppddl");
  CHECK(pp::read_problem(dir / "problem.ppddl", &d) == p);
  CHECK(std::distance(std::filesystem::directory_iterator(dir), std::filesystem::directory_iterator()) == 2);
  CHECK_THROWS_WITH(pp::write_domain(d, dir / "missing" / "domain.ppddl"), Catch::Contains("missing"));
  std::filesystem::remove_all(dir);
}

TEST_CASE("to_name makes an option's name a PPDDL name and leaves a valid name as it is", "[ppddl][writer]") {
  using dpa::ppddl::to_name;
  CHECK(to_name("(go_left,interact)") == "go_left_interact");
  CHECK(to_name("(go_up,{})") == "go_up");
  CHECK(to_name("go_left_option") == "go_left_option");
  CHECK(to_name("2 doors") == "o2_doors");
  CHECK(to_name("(,)").empty());
  for (const char* text : {"(go_left,interact)", "a b  c", "-x-", "über-lever", "(1,2)"}) {
    INFO(text);
    CHECK(dpa::ppddl::is_name(to_name(text)));
  }
}

}  // namespace test_writer
