// Line charts with confidence bands, in the form of the paper's Figure 6: one line per series (a
// strategy) over the x axis (cycles), a shaded band per series (e.g. the 95% Wilson interval of the
// success ratio over trials), axes, grid and legend. Plain data in, an io::svg::Document out.
#pragma once

#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

#include <fmt/format.h>

#include "dpa/core/error.hpp"
#include "dpa/io/svg.hpp"

namespace dpa::io::chart {

struct Series {
  std::string name;
  std::vector<double> x, y;
  std::vector<double> low{}, high{};  // the band; both empty = no band
  std::string color{};                // empty = the next colour of the palette
  bool dashed = false;                // a dashed line (two measures of one series in one chart)
};

struct ChartConfig {
  std::string title{};
  std::string x_label = "cycle";
  std::string y_label = "success ratio";
  double width = 640, height = 400;
  // The y range; the default suits ratios. With percent, tick labels read "80%".
  double y_min = 0, y_max = 1;
  bool percent = true;
  double band_opacity = 0.18;
};

// Colour-blind-safe (Okabe-Ito), in the order the series come.
inline const std::vector<std::string>& palette() {
  static const std::vector<std::string> colors{"#0072b2", "#d55e00", "#009e73", "#cc79a7", "#e69f00", "#56b4e9", "#000000"};
  return colors;
}

namespace detail {

inline void check_series(const Series& s, std::size_t k) {
  const std::string who = s.name.empty() ? fmt::format("series {}", k) : fmt::format("series '{}'", s.name);
  if (s.x.size() != s.y.size()) fail("chart: {} has {} x values and {} y values", who, s.x.size(), s.y.size());
  if (s.low.size() != s.high.size() || (!s.low.empty() && s.low.size() != s.y.size()))
    fail("chart: {} has {} points but a band of {} low and {} high values", who, s.y.size(), s.low.size(), s.high.size());
  for (std::size_t i = 0; i < s.y.size(); ++i) {
    if (!std::isfinite(s.x[i]) || !std::isfinite(s.y[i])) fail("chart: {} point {} is not finite", who, i);
    if (!s.low.empty() && !(s.low[i] <= s.y[i] + 1e-12 && s.y[i] <= s.high[i] + 1e-12))
      fail("chart: {} point {}: the band [{}, {}] does not contain y = {}", who, i, s.low[i], s.high[i], s.y[i]);
  }
}

// Round tick steps (1, 2, 5 × 10^k) giving about `target` intervals.
inline double nice_step(double span, int target) {
  const double raw = span / std::max(target, 1);
  const double p = std::pow(10.0, std::floor(std::log10(raw)));
  for (double m : {1.0, 2.0, 5.0, 10.0})
    if (m * p >= raw) return m * p;
  return 10 * p;
}

}  // namespace detail

inline svg::Document line_chart(const std::vector<Series>& series, const ChartConfig& config) {
  if (series.empty()) fail("chart '{}': no series", config.title);
  if (!(config.y_max > config.y_min)) fail("chart '{}': y range [{}, {}] is empty", config.title, config.y_min, config.y_max);
  double x_min = INFINITY, x_max = -INFINITY;
  for (std::size_t k = 0; k < series.size(); ++k) {
    detail::check_series(series[k], k);
    for (double x : series[k].x) {
      x_min = std::min(x_min, x);
      x_max = std::max(x_max, x);
    }
  }
  if (!std::isfinite(x_min)) fail("chart '{}': every series is empty", config.title);
  if (x_max == x_min) {  // one point: give it some room
    x_min -= 0.5;
    x_max += 0.5;
  }
  const double left = 64, right = 150, top = config.title.empty() ? 20 : 40, bottom = 50;
  const double pw = config.width - left - right, ph = config.height - top - bottom;
  if (pw < 50 || ph < 50) fail("chart '{}': {} x {} px leaves no room to plot", config.title, config.width, config.height);
  auto X = [&](double x) { return left + (x - x_min) / (x_max - x_min) * pw; };
  auto Y = [&](double y) {
    y = std::clamp(y, config.y_min, config.y_max);
    return top + (config.y_max - y) / (config.y_max - config.y_min) * ph;
  };

  svg::Document doc(config.width, config.height);
  doc.background("#ffffff");
  if (!config.title.empty()) doc.add(svg::text(config.width / 2, 24, config.title, 15, "middle")).attr("font-weight", "bold");

  // grid and ticks
  auto& axes = doc.add(svg::group()).class_name("axes");
  const double ys = detail::nice_step(config.y_max - config.y_min, 5);
  for (double y = std::ceil(config.y_min / ys) * ys; y <= config.y_max + 1e-9; y += ys) {
    axes.add(svg::line(left, Y(y), left + pw, Y(y))).stroke("#e0e0e0");
    const std::string label = config.percent ? fmt::format("{:.0f}%", 100 * y) : svg::number(std::round(y * 1e6) / 1e6);
    axes.add(svg::text(left - 8, Y(y) + 4, label, 11, "end"));
  }
  const double xs = std::max(1.0, detail::nice_step(x_max - x_min, 10));
  for (double x = std::ceil(x_min / xs) * xs; x <= x_max + 1e-9; x += xs) {
    axes.add(svg::line(X(x), top + ph, X(x), top + ph + 5)).stroke("#000000");
    axes.add(svg::text(X(x), top + ph + 18, svg::number(std::round(x * 1e6) / 1e6), 11, "middle"));
  }
  axes.add(svg::rect(left, top, pw, ph)).fill("none").stroke("#000000");
  axes.add(svg::text(left + pw / 2, config.height - 12, config.x_label, 12, "middle"));
  axes.add(svg::text(16, top + ph / 2, config.y_label, 12, "middle"))
      .transform(fmt::format("rotate(-90 16 {})", svg::number(top + ph / 2)));

  // bands under lines, so that no band hides another series' line
  for (std::size_t k = 0; k < series.size(); ++k) {
    const auto& s = series[k];
    if (s.low.empty() || s.y.empty()) continue;
    const std::string color = s.color.empty() ? palette()[k % palette().size()] : s.color;
    std::vector<svg::Point> band;
    for (std::size_t i = 0; i < s.x.size(); ++i) band.push_back({X(s.x[i]), Y(s.high[i])});
    for (std::size_t i = s.x.size(); i-- > 0;) band.push_back({X(s.x[i]), Y(s.low[i])});
    doc.add(svg::polygon(band)).fill(color).opacity(config.band_opacity).class_name("band").title(s.name + " (band)");
  }
  for (std::size_t k = 0; k < series.size(); ++k) {
    const auto& s = series[k];
    const std::string color = s.color.empty() ? palette()[k % palette().size()] : s.color;
    auto& g = doc.add(svg::group()).class_name("series");
    g.title(s.name);
    std::vector<svg::Point> pts;
    for (std::size_t i = 0; i < s.x.size(); ++i) pts.push_back({X(s.x[i]), Y(s.y[i])});
    auto& line = g.add(svg::polyline(pts)).stroke(color, 2);
    if (s.dashed) line.attr("stroke-dasharray", "6 4");
    for (std::size_t i = 0; i < pts.size(); ++i)
      g.add(svg::circle(pts[i].x, pts[i].y, 3)).fill(color).title(fmt::format("{} at {}: {}", s.name, s.x[i], s.y[i]));
    // legend
    const double ly = top + 10 + 20 * static_cast<double>(k);
    auto& key = doc.add(svg::line(left + pw + 14, ly, left + pw + 38, ly)).stroke(color, 2);
    if (s.dashed) key.attr("stroke-dasharray", "6 4");
    doc.add(svg::text(left + pw + 44, ly + 4, s.name, 12));
  }
  return doc;
}

}  // namespace dpa::io::chart
