#include <dpa/io/chart.hpp>

#include <catch2/catch.hpp>

// The file's own namespace: the layer's test files compile as one translation unit.
namespace test_chart {

using dpa::io::chart::ChartConfig;
using dpa::io::chart::Series;

namespace {

int count(const std::string& text, const std::string& what) {
  int n = 0;
  for (auto p = text.find(what); p != std::string::npos; p = text.find(what, p + 1)) ++n;
  return n;
}

std::vector<Series> strategies() {
  Series ab{"AB", {1, 2, 3}, {0.1, 0.5, 0.6}, {0.0, 0.3, 0.4}, {0.3, 0.7, 0.8}};
  Series db{"DB", {1, 2, 3}, {0.2, 0.8, 1.0}, {0.05, 0.6, 0.72}, {0.45, 0.93, 1.0}};
  return {ab, db};
}

}  // namespace

TEST_CASE("A Figure-6 chart has a band, a line and a legend entry per strategy", "[chart]") {
  auto doc = dpa::io::chart::line_chart(strategies(), {.title = "Domain 1"});
  const auto text = doc.str();
  CHECK(count(text, "<polygon") == 2);
  CHECK(count(text, "<polyline") == 2);
  CHECK(count(text, "<circle") == 6);
  CHECK_THAT(text, Catch::Contains(">Domain 1</text>"));
  CHECK_THAT(text, Catch::Contains(">AB</text>"));
  CHECK_THAT(text, Catch::Contains(">DB</text>"));
  CHECK_THAT(text, Catch::Contains(">100%</text>"));
  CHECK_THAT(text, Catch::Contains(">0%</text>"));
  CHECK_THAT(text, Catch::Contains(">cycle</text>"));
  // series get distinct palette colours, bands the colour of their line
  CHECK_THAT(text, Catch::Contains(dpa::io::chart::palette()[0]));
  CHECK_THAT(text, Catch::Contains(dpa::io::chart::palette()[1]));
  // y = 1.0 of DB lies on the top edge of the plot, y = 0 on the bottom edge
  CHECK_THAT(text, Catch::Contains("points=\"64,"));
}

TEST_CASE("Chart data that cannot be drawn is refused with the series named", "[chart]") {
  auto s = strategies();
  s[1].y.pop_back();
  CHECK_THROWS_WITH(dpa::io::chart::line_chart(s, {}), Catch::Contains("series 'DB' has 3 x values and 2 y values"));
  s = strategies();
  s[0].low[1] = 0.9;
  CHECK_THROWS_WITH(dpa::io::chart::line_chart(s, {}), Catch::Contains("does not contain"));
  s = strategies();
  s[0].y[0] = NAN;
  CHECK_THROWS_WITH(dpa::io::chart::line_chart(s, {}), Catch::Contains("not finite"));
  CHECK_THROWS_WITH(dpa::io::chart::line_chart({}, {}), Catch::Contains("no series"));
  CHECK_THROWS_WITH(dpa::io::chart::line_chart(strategies(), {.y_min = 1, .y_max = 1}), Catch::Contains("empty"));
  CHECK_THROWS_WITH(dpa::io::chart::line_chart(strategies(), {.width = 100}), Catch::Contains("no room"));
}

TEST_CASE("Series without a band and a single point still draw", "[chart]") {
  Series one{"GB", {5}, {0.5}};
  auto text = dpa::io::chart::line_chart({one}, {.percent = false}).str();
  CHECK(count(text, "<polygon") == 0);
  CHECK(count(text, "<circle") == 1);
  CHECK_THAT(text, Catch::Contains(">0.4</text>"));
  CHECK_THAT(text, Catch::Contains(">5</text>"));
}

}  // namespace test_chart
