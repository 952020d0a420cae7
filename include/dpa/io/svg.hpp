// A small SVG document builder for every picture dpa draws (maps, symbol overlays, charts): a tree of
// elements with escaped attributes and text, shape factories, SMIL animation (<animate>, <set>), and
// an atomic save (write a temporary file, then rename), so a reader never sees half a picture.
#pragma once

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <memory>
#include <span>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include <fmt/format.h>

#include "dpa/core/error.hpp"
#include "dpa/detail/atomic_file.hpp"

namespace dpa::io::svg {

// Shortest text that reads back as the same double ("12", "0.5", "1e-07"); NaN/inf are an error,
// since no SVG reader accepts them.
inline std::string number(double v) {
  if (!std::isfinite(v)) fail("svg: the number {} is not finite", v);
  if (v == 0) return "0";  // also for -0
  return fmt::format("{}", v);
}

// "#rrggbb" from 0..255 components.
inline std::string rgb(int r, int g, int b) {
  auto clamp = [](int c) { return c < 0 ? 0 : c > 255 ? 255 : c; };
  return fmt::format("#{:02x}{:02x}{:02x}", clamp(r), clamp(g), clamp(b));
}

// Escapes &, <, >, " and ' for text and attribute values.
inline std::string escape(std::string_view text) {
  std::string out;
  out.reserve(text.size());
  for (char c : text) {
    switch (c) {
      case '&': out += "&amp;"; break;
      case '<': out += "&lt;"; break;
      case '>': out += "&gt;"; break;
      case '"': out += "&quot;"; break;
      case '\'': out += "&apos;"; break;
      default: out += c;
    }
  }
  return out;
}

struct Point {
  double x = 0, y = 0;
};

// One SMIL animation of an attribute through `values` over `duration` seconds.
struct Animation {
  std::string attribute;
  std::vector<std::string> values;
  double duration = 1;               // seconds for one pass
  double begin = 0;                  // seconds
  bool discrete = false;             // jump between values (calcMode="discrete") instead of interpolating
  bool repeat = true;                // repeatCount="indefinite"; otherwise one pass, then freeze
  std::vector<double> key_times{};   // optional, in [0, 1], one per value, starting at 0
};

class Element {
public:
  explicit Element(std::string tag) : tag_(std::move(tag)) {}
  Element(Element&&) noexcept = default;
  Element& operator=(Element&&) noexcept = default;
  Element(const Element& other) : tag_(other.tag_), attributes_(other.attributes_), text_(other.text_) {
    for (const auto& c : other.children_) children_.push_back(std::make_unique<Element>(*c));
  }
  Element& operator=(const Element& other) {
    if (this != &other) *this = Element(other);
    return *this;
  }

  const std::string& tag() const { return tag_; }

  // Sets (or replaces) an attribute; the value is escaped on output.
  Element& attr(std::string_view name, std::string_view value) {
    for (auto& [n, v] : attributes_)
      if (n == name) { v = std::string(value); return *this; }
    attributes_.emplace_back(std::string(name), std::string(value));
    return *this;
  }
  Element& attr(std::string_view name, const char* value) { return attr(name, std::string_view(value)); }
  Element& attr(std::string_view name, const std::string& value) { return attr(name, std::string_view(value)); }
  Element& attr(std::string_view name, double value) { return attr(name, number(value)); }
  Element& attr(std::string_view name, int value) { return attr(name, std::to_string(value)); }
  const std::string* find_attr(std::string_view name) const {
    for (const auto& [n, v] : attributes_)
      if (n == name) return &v;
    return nullptr;
  }

  Element& fill(std::string_view color) { return attr("fill", color); }
  Element& stroke(std::string_view color, double width = 1) { attr("stroke", color); return attr("stroke-width", width); }
  Element& opacity(double o) { return attr("opacity", o); }
  Element& id(std::string_view id) { return attr("id", id); }
  Element& class_name(std::string_view name) { return attr("class", name); }
  Element& transform(std::string_view t) { return attr("transform", t); }
  Element& text(std::string_view content) { text_ = std::string(content); return *this; }
  // A <title> child: the tooltip viewers show.
  Element& title(std::string_view content) { add(Element("title")).text(content); return *this; }

  // Adds a child and returns it (stable: children are held by pointer).
  Element& add(Element child) {
    children_.push_back(std::make_unique<Element>(std::move(child)));
    return *children_.back();
  }
  std::size_t child_count() const { return children_.size(); }
  const Element& child(std::size_t i) const { return *children_.at(i); }
  Element& child(std::size_t i) { return *children_.at(i); }

  Element& animate(const Animation& a) {
    if (a.values.empty()) fail("svg: animation of '{}' has no values", a.attribute);
    if (!(a.duration > 0)) fail("svg: animation of '{}' has duration {} (must be > 0)", a.attribute, a.duration);
    if (!a.key_times.empty() && a.key_times.size() != a.values.size())
      fail("svg: animation of '{}' has {} key times for {} values", a.attribute, a.key_times.size(), a.values.size());
    Element e("animate");
    e.attr("attributeName", a.attribute);
    std::string values;
    for (std::size_t i = 0; i < a.values.size(); ++i) values += (i ? ";" : "") + a.values[i];
    e.attr("values", values);
    e.attr("dur", number(a.duration) + "s");
    if (a.begin != 0) e.attr("begin", number(a.begin) + "s");
    if (a.discrete) e.attr("calcMode", "discrete");
    if (!a.key_times.empty()) {
      std::string times;
      for (std::size_t i = 0; i < a.key_times.size(); ++i) times += (i ? ";" : "") + number(a.key_times[i]);
      e.attr("keyTimes", times);
    }
    if (a.repeat) e.attr("repeatCount", "indefinite");
    else e.attr("fill", "freeze");
    add(std::move(e));
    return *this;
  }
  // <set>: the attribute takes `value` at `begin` seconds (and keeps it).
  Element& set(std::string_view attribute, std::string_view value, double begin) {
    Element e("set");
    e.attr("attributeName", attribute).attr("to", value).attr("begin", number(begin) + "s").attr("fill", "freeze");
    add(std::move(e));
    return *this;
  }

  void write(std::string& out, int depth = 0) const {
    out.append(static_cast<std::size_t>(2 * depth), ' ');
    out += '<';
    out += tag_;
    for (const auto& [n, v] : attributes_) {
      out += ' ';
      out += n;
      out += "=\"";
      out += escape(v);
      out += '"';
    }
    if (children_.empty() && text_.empty()) {
      out += "/>\n";
      return;
    }
    out += '>';
    out += escape(text_);
    if (!children_.empty()) {
      out += '\n';
      for (const auto& c : children_) c->write(out, depth + 1);
      out.append(static_cast<std::size_t>(2 * depth), ' ');
    }
    out += "</";
    out += tag_;
    out += ">\n";
  }

private:
  std::string tag_;
  std::vector<std::pair<std::string, std::string>> attributes_;
  std::string text_;
  std::vector<std::unique_ptr<Element>> children_;
};

// ---- shape factories -----------------------------------------------------------------------

inline Element rect(double x, double y, double width, double height) {
  Element e("rect");
  e.attr("x", x).attr("y", y).attr("width", width).attr("height", height);
  return e;
}
inline Element line(double x1, double y1, double x2, double y2) {
  Element e("line");
  e.attr("x1", x1).attr("y1", y1).attr("x2", x2).attr("y2", y2);
  return e;
}
inline Element circle(double cx, double cy, double r) {
  Element e("circle");
  e.attr("cx", cx).attr("cy", cy).attr("r", r);
  return e;
}
inline Element ellipse(double cx, double cy, double rx, double ry) {
  Element e("ellipse");
  e.attr("cx", cx).attr("cy", cy).attr("rx", rx).attr("ry", ry);
  return e;
}
inline std::string points_text(std::span<const Point> points) {
  std::string s;
  for (std::size_t i = 0; i < points.size(); ++i) s += (i ? " " : "") + number(points[i].x) + "," + number(points[i].y);
  return s;
}
inline Element polyline(std::span<const Point> points) {
  Element e("polyline");
  e.attr("points", points_text(points)).attr("fill", "none");
  return e;
}
inline Element polygon(std::span<const Point> points) {
  Element e("polygon");
  e.attr("points", points_text(points));
  return e;
}
inline Element path(std::string_view d) {
  Element e("path");
  e.attr("d", d);
  return e;
}
// Text anchored at (x, y) (the baseline); anchor is "start", "middle" or "end".
inline Element text(double x, double y, std::string_view content, double size = 12, std::string_view anchor = "start") {
  Element e("text");
  e.attr("x", x).attr("y", y).attr("font-size", size).attr("font-family", "sans-serif");
  if (anchor != "start") e.attr("text-anchor", anchor);
  e.text(content);
  return e;
}
inline Element group() { return Element("g"); }

// ---- the document --------------------------------------------------------------------------

class Document {
public:
  Document(double width, double height) : root_("svg") {
    if (!(width > 0 && height > 0)) fail("svg: document size {} x {} must be positive", width, height);
    root_.attr("xmlns", "http://www.w3.org/2000/svg");
    root_.attr("width", width).attr("height", height);
    root_.attr("viewBox", "0 0 " + number(width) + " " + number(height));
    width_ = width;
    height_ = height;
  }

  double width() const { return width_; }
  double height() const { return height_; }
  Element& root() { return root_; }
  const Element& root() const { return root_; }
  Element& add(Element e) { return root_.add(std::move(e)); }
  // Fills the whole canvas (added as the next child, so call it first).
  Element& background(std::string_view color) { return add(rect(0, 0, width_, height_).fill(color)); }

  std::string str() const {
    std::string out = "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n";
    root_.write(out);
    return out;
  }

  // Writes the document to `path` atomically: a temporary file next to it, then a rename.
  void save(const std::filesystem::path& path) const { write_file_atomically(path, str()); }

  static void write_file_atomically(const std::filesystem::path& path, std::string_view text) {
    dpa::detail::write_file_atomically(path, text);
  }

private:
  Element root_;
  double width_ = 0, height_ = 0;
};

}  // namespace dpa::io::svg
