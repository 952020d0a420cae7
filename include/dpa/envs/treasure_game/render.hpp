// Pictures of the Treasure Game: the map as SVG (flat colours per sprite role), an overlay of many
// sampled states (what a symbol means, as in the paper's figures), an SVG animation of a recorded
// run, and a compact ASCII rendering for terminals and test failure messages.
#pragma once

#include <algorithm>
#include <cmath>
#include <numbers>
#include <span>
#include <string>
#include <vector>

#include "dpa/core/error.hpp"
#include "dpa/core/types.hpp"
#include "dpa/envs/treasure_game/game.hpp"
#include "dpa/envs/treasure_game/map.hpp"
#include "dpa/io/svg.hpp"

namespace dpa::envs::treasure_game {

// One colour per sprite role of the original renderer; swap any of them.
struct Palette {
  std::string background = "#1a1a2e";
  std::string wall = "#6b4f3a";
  std::string floor = "#4caf50";  // the grass top of a wall under an open cell
  std::string ladder = "#d9a441";
  std::string door_closed = "#8b2e16";
  std::string door_open = "#8b2e16";  // drawn faint
  std::string key = "#f2d16b";
  std::string gold = "#ffcc00";
  std::string bolt_locked = "#c62828";
  std::string bolt_open = "#2e7d32";
  std::string lever = "#2f4f4f";  // the reference's (47, 79, 79)
  std::string lever_knob = "#ff0000";
  std::string lever_base = "#9e9e9e";
  std::string player = "#4fc3f7";
};

struct RenderOptions {
  Palette palette{};
  bool grid = false;   // thin cell outlines
  bool title = true;   // the map's name as the document's <title>
};

// What one instant looks like: the player and every object's visible state.
struct Snapshot {
  struct Object {
    bool value = false;  // door closed / lever up / bolt locked
    double angle = 0;    // lever
    int x = 0, y = 0;    // pixel anchor (keys and gold move)
    ItemPlace place = ItemPlace::map;
  };
  int x = 0, y = 0;
  bool facing_right = true;
  std::vector<Object> objects;
};

inline Snapshot snapshot(const TreasureGame& game) {
  Snapshot s;
  s.x = game.x();
  s.y = game.y();
  s.facing_right = game.facing_right();
  for (int i = 0; i < static_cast<int>(game.map().objects.size()); ++i)
    s.objects.push_back({game.value(i), game.angle(i), game.object_x(i), game.object_y(i), game.place(i)});
  return s;
}

// The snapshot a state vector describes. Doors are not in the state: they are recomputed by setting
// each lever and bolt to the value the state gives it (through the map's links), starting from the
// map's initial values, which is exact for maps whose doors follow their levers and bolts.
inline Snapshot snapshot_of_state(const Map& map, const Eigen::Ref<const State>& s) {
  TreasureGame game(map, GameConfig{.toggle_probability = 1.0, .start_noise = false});
  if (s.size() != game.state_dim())
    fail("treasure_game::snapshot_of_state: a state of dimension {} for a map whose states have {}", s.size(),
         game.state_dim());
  Rng rng(0);
  game.reset(rng);
  const double w = game.width_px(), h = game.height_px();
  Snapshot snap = snapshot(game);
  snap.x = static_cast<int>(std::lround(s(0) * w));
  snap.y = static_cast<int>(std::lround(s(1) * h));
  Index k = 2;
  for (std::size_t i = 0; i < map.objects.size(); ++i) {
    auto& o = snap.objects[i];
    switch (map.objects[i].kind) {
      case ObjectKind::lever:
        o.angle = s(k++);
        game.set_value(static_cast<int>(i), o.angle > 0.5, rng);
        break;
      case ObjectKind::bolt:
        game.set_value(static_cast<int>(i), s(k++) > 0.5, rng);
        break;
      case ObjectKind::key: case ObjectKind::gold:
        o.x = static_cast<int>(std::lround(s(k) * w));
        o.y = static_cast<int>(std::lround(s(k + 1) * h));
        o.place = o.x < 0 ? ItemPlace::used : (o.x == map.objects[i].cx * cell_px && o.y == map.objects[i].cy * cell_px)
                                                  ? ItemPlace::map
                                                  : ItemPlace::bag;
        k += 2;
        break;
      case ObjectKind::door: break;
    }
  }
  for (std::size_t i = 0; i < map.objects.size(); ++i) {
    auto kind = map.objects[i].kind;
    if (kind == ObjectKind::door || kind == ObjectKind::bolt) snap.objects[i].value = game.value(static_cast<int>(i));
    if (kind == ObjectKind::lever) snap.objects[i].value = snap.objects[i].angle > 0.5;
  }
  return snap;
}

// A TreasureGame that keeps a snapshot after every reset and primitive step, and labels (e.g. the
// option about to run) at frame positions, for render_animation. It is an Environment like the game.
class RecordingGame : public TreasureGame {
public:
  using TreasureGame::TreasureGame;
  explicit RecordingGame(TreasureGame game) : TreasureGame(std::move(game)) { frames_.push_back(snapshot(*this)); }

  State reset(Rng& rng) {
    State s = TreasureGame::reset(rng);
    frames_.push_back(snapshot(*this));
    return s;
  }
  Scalar step(int i, Rng& rng) {
    Scalar r = TreasureGame::step(i, rng);
    frames_.push_back(snapshot(*this));
    return r;
  }
  // Labels the frames from now on (until the next label).
  void label(std::string text) { labels_.emplace_back(frames_.empty() ? 0 : frames_.size() - 1, std::move(text)); }
  void clear() {
    frames_.clear();
    labels_.clear();
    frames_.push_back(snapshot(*this));
  }

  const std::vector<Snapshot>& frames() const { return frames_; }
  const std::vector<std::pair<std::size_t, std::string>>& labels() const { return labels_; }

private:
  std::vector<Snapshot> frames_;
  std::vector<std::pair<std::size_t, std::string>> labels_;
};

namespace detail {

namespace svg = dpa::io::svg;
constexpr double px = cell_px;

inline void draw_tiles(svg::Element& g, const Map& map, const RenderOptions& opt) {
  const auto& p = opt.palette;
  for (int cy = 0; cy < map.height; ++cy) {
    for (int cx = 0; cx < map.width; ++cx) {
      double x = cx * px, y = cy * px;
      switch (map.tile(cx, cy)) {
        case Tile::wall:
          g.add(svg::rect(x, y, px, px).fill(p.wall));
          if (cy > 0 && map.tile(cx, cy - 1) != Tile::wall) g.add(svg::rect(x, y, px, 6).fill(p.floor));
          break;
        case Tile::ladder: {
          auto& l = g.add(svg::group()).stroke(p.ladder, 3);
          l.add(svg::line(x + 10, y, x + 10, y + px));
          l.add(svg::line(x + 38, y, x + 38, y + px));
          for (int r = 0; r < 4; ++r) l.add(svg::line(x + 10, y + 6 + 12 * r, x + 38, y + 6 + 12 * r));
          break;
        }
        default: break;
      }
      if (opt.grid) g.add(svg::rect(x, y, px, px).fill("none").stroke("#ffffff", 0.2));
    }
  }
}

inline svg::Point lever_tip(const Snapshot::Object& o) {
  // The reference: a 36 px stick from (x + 24, y + 48) at theta = (pi/2) angle + pi/4, y up on screen.
  double theta = std::numbers::pi / 2 * o.angle + std::numbers::pi / 4;
  return {o.x + 24 + 36 * std::cos(theta), o.y + 48 - 36 * std::sin(theta)};
}

inline svg::Element key_shape(const Palette& p) {
  auto g = svg::group();
  g.add(svg::circle(16, 24, 7).fill("none").stroke(p.key, 4));
  g.add(svg::rect(22, 22, 18, 4).fill(p.key));
  g.add(svg::rect(34, 26, 4, 6).fill(p.key));
  return g;
}
inline svg::Element gold_shape(const Palette& p) {
  auto g = svg::group();
  g.add(svg::circle(24, 26, 14).fill(p.gold).stroke("#b8860b", 2));
  g.add(svg::text(24, 32, "$", 18, "middle").fill("#7a5a00"));
  return g;
}

// An item (key or gold) inside a nested <svg> whose x and y can be animated with <animate>.
inline svg::Element item(svg::Element shape, int x, int y) {
  svg::Element e("svg");
  e.attr("x", x).attr("y", y).attr("width", px).attr("height", px).attr("overflow", "visible");
  e.add(std::move(shape));
  return e;
}

struct Drawn {  // the elements an animation changes, by object
  std::vector<svg::Element*> door, lever_stick, lever_knob, bolt, item;
  svg::Element *body = nullptr, *eye = nullptr;
};

inline void draw_state(svg::Element& g, const Map& map, const Snapshot& s, const RenderOptions& opt, Drawn* drawn,
                       double object_opacity = 1.0, double player_opacity = 1.0, bool draw_objects = true,
                       bool draw_player = true) {
  const auto& p = opt.palette;
  if (drawn) {
    auto n = map.objects.size();
    drawn->door.assign(n, nullptr);
    drawn->lever_stick.assign(n, nullptr);
    drawn->lever_knob.assign(n, nullptr);
    drawn->bolt.assign(n, nullptr);
    drawn->item.assign(n, nullptr);
  }
  auto& objects = g.add(svg::group());
  if (object_opacity < 1) objects.opacity(object_opacity);
  for (std::size_t i = 0; i < map.objects.size() && draw_objects; ++i) {
    const auto& o = s.objects[i];
    const auto& m = map.objects[i];
    double x = m.cx * px, y = m.cy * px;
    switch (m.kind) {
      case ObjectKind::door: {
        auto& d = objects.add(svg::rect(x + 4, y, px - 8, px).fill(o.value ? p.door_closed : p.door_open));
        d.opacity(o.value ? 1.0 : 0.2).title(fmt::format("door {}", m.kind_index));
        if (drawn) drawn->door[i] = &d;
        break;
      }
      case ObjectKind::lever: {
        auto tip = lever_tip(o);
        auto& stick = objects.add(svg::line(x + 24, y + 48, tip.x, tip.y).stroke(p.lever, 5));
        auto& knob = objects.add(svg::circle(tip.x, tip.y, 4).fill(p.lever_knob));
        objects.add(svg::rect(x + 14, y + 40, 20, 8).fill(p.lever_base)).title(fmt::format("lever {}", m.kind_index));
        if (drawn) { drawn->lever_stick[i] = &stick; drawn->lever_knob[i] = &knob; }
        break;
      }
      case ObjectKind::bolt: {
        auto& b = objects.add(svg::rect(x + 12, y + 14, 24, 22).fill(o.value ? p.bolt_locked : p.bolt_open));
        b.title(fmt::format("bolt {}", m.kind_index));
        objects.add(svg::path(fmt::format("M {} {} v -6 a 7 7 0 0 1 14 0 v 6", x + 17, y + 14))
                        .fill("none")
                        .stroke("#dddddd", 3));
        if (drawn) drawn->bolt[i] = &b;
        break;
      }
      case ObjectKind::key: case ObjectKind::gold: {
        if (o.place == ItemPlace::used && !drawn) break;
        auto shape = m.kind == ObjectKind::key ? key_shape(p) : gold_shape(p);
        auto& e = objects.add(item(std::move(shape), o.x, o.y));
        if (drawn) drawn->item[i] = &e;
        break;
      }
    }
  }
  if (!draw_player) return;
  auto& player = g.add(svg::group());
  if (player_opacity < 1) player.opacity(player_opacity);
  auto& body = player.add(svg::rect(s.x - 12, s.y, 24, 48).fill(p.player).attr("rx", 5));
  auto& eye = player.add(svg::circle(s.x + (s.facing_right ? 6 : -6), s.y + 12, 3).fill("#000000"));
  if (drawn) { drawn->body = &body; drawn->eye = &eye; }
}

inline svg::Document canvas(const Map& map, const RenderOptions& opt) {
  svg::Document doc(map.width * px, map.height * px);
  if (opt.title && !map.name.empty()) doc.add(svg::Element("title")).text(map.name);
  doc.background(opt.palette.background);
  draw_tiles(doc.add(svg::group()).id("tiles"), map, opt);
  return doc;
}

}  // namespace detail

// The game as it is now.
inline io::svg::Document render(const TreasureGame& game, const RenderOptions& options = {}) {
  auto doc = detail::canvas(game.map(), options);
  detail::draw_state(doc.add(io::svg::group()).id("state"), game.map(), snapshot(game), options, nullptr);
  return doc;
}

// The map at its start (player at the home ladder's centre).
inline io::svg::Document render(const Map& map, const RenderOptions& options = {}) {
  TreasureGame game(map, GameConfig{.start_noise = false});
  return render(game, options);
}

struct SampleOptions {
  RenderOptions render{};
  double player_opacity = 0.5;      // as the reference's symbol pictures
  double object_opacity = -1;       // < 0: 1 / N, as the reference
  bool draw_objects = true;
};

// Many states (one per column of `states`) drawn over the map: what a symbol's samples look like.
inline io::svg::Document render_samples(const Map& map, const Eigen::Ref<const Points>& states,
                                        const SampleOptions& options = {}) {
  auto doc = detail::canvas(map, options.render);
  auto& layer = doc.add(io::svg::group()).id("samples");
  const auto n = states.cols();
  double object_opacity = options.object_opacity >= 0 ? options.object_opacity : n > 0 ? 1.0 / double(n) : 1.0;
  for (Index j = 0; j < n; ++j) {
    auto snap = snapshot_of_state(map, states.col(j));
    detail::draw_state(layer, map, snap, options.render, nullptr, object_opacity, options.player_opacity,
                       options.draw_objects, true);
  }
  return doc;
}

struct AnimationOptions {
  RenderOptions render{};
  double seconds_per_frame = 0.04;
  int stride = 1;  // keep every stride-th frame (and always the last)
};

// An animation of recorded frames (RecordingGame::frames()), with optional labels shown from their
// frame on (RecordingGame::labels()). Loops forever; discrete frames, so positions never blur.
inline io::svg::Document render_animation(const Map& map, std::span<const Snapshot> frames,
                                          std::span<const std::pair<std::size_t, std::string>> labels = {},
                                          const AnimationOptions& options = {}) {
  namespace svg = io::svg;
  if (frames.empty()) fail("treasure_game::render_animation: no frames");
  if (options.stride < 1 || !(options.seconds_per_frame > 0))
    fail("treasure_game::render_animation: stride {} must be >= 1 and seconds_per_frame {} > 0", options.stride,
         options.seconds_per_frame);
  std::vector<std::size_t> keep;
  for (std::size_t f = 0; f < frames.size(); f += static_cast<std::size_t>(options.stride)) keep.push_back(f);
  if (keep.back() != frames.size() - 1) keep.push_back(frames.size() - 1);
  const double duration = static_cast<double>(keep.size()) * options.seconds_per_frame;

  auto doc = detail::canvas(map, options.render);
  detail::Drawn drawn;
  detail::draw_state(doc.add(svg::group()).id("state"), map, frames.front(), options.render, &drawn);
  if (keep.size() == 1) return doc;

  auto values_of = [&](auto value) {
    std::vector<std::string> v;
    v.reserve(keep.size());
    for (std::size_t f : keep) v.push_back(value(frames[f]));
    return v;
  };
  auto animate = [&](svg::Element* e, const std::string& attribute, auto value) {
    if (!e) return;
    auto v = values_of(value);
    bool constant = std::all_of(v.begin(), v.end(), [&](const std::string& s) { return s == v.front(); });
    if (!constant) e->animate({.attribute = attribute, .values = std::move(v), .duration = duration, .discrete = true});
  };
  const auto& p = options.render.palette;
  animate(drawn.body, "x", [](const Snapshot& s) { return svg::number(s.x - 12); });
  animate(drawn.body, "y", [](const Snapshot& s) { return svg::number(s.y); });
  animate(drawn.eye, "cx", [](const Snapshot& s) { return svg::number(s.x + (s.facing_right ? 6 : -6)); });
  animate(drawn.eye, "cy", [](const Snapshot& s) { return svg::number(s.y + 12); });
  for (std::size_t i = 0; i < map.objects.size(); ++i) {
    animate(drawn.door[i], "opacity", [i](const Snapshot& s) { return s.objects[i].value ? "1" : "0.2"; });
    animate(drawn.bolt[i], "fill", [&, i](const Snapshot& s) { return s.objects[i].value ? p.bolt_locked : p.bolt_open; });
    animate(drawn.item[i], "x", [i](const Snapshot& s) { return svg::number(s.objects[i].x); });
    animate(drawn.item[i], "y", [i](const Snapshot& s) { return svg::number(s.objects[i].y); });
    animate(drawn.lever_stick[i], "x2", [i](const Snapshot& s) { return svg::number(detail::lever_tip(s.objects[i]).x); });
    animate(drawn.lever_stick[i], "y2", [i](const Snapshot& s) { return svg::number(detail::lever_tip(s.objects[i]).y); });
    animate(drawn.lever_knob[i], "cx", [i](const Snapshot& s) { return svg::number(detail::lever_tip(s.objects[i]).x); });
    animate(drawn.lever_knob[i], "cy", [i](const Snapshot& s) { return svg::number(detail::lever_tip(s.objects[i]).y); });
  }
  // Labels: each visible from its frame to the next label's, via a discrete opacity animation.
  auto& caption = doc.add(svg::group()).id("labels");
  for (std::size_t k = 0; k < labels.size(); ++k) {
    auto frame_time = [&](std::size_t frame) {
      auto it = std::lower_bound(keep.begin(), keep.end(), frame);
      return static_cast<double>(it - keep.begin()) / static_cast<double>(keep.size());
    };
    double t0 = frame_time(labels[k].first);
    double t1 = k + 1 < labels.size() ? frame_time(labels[k + 1].first) : 1.0;
    auto& t = caption.add(svg::text(8, 18, labels[k].second, 14).fill("#ffffff"));
    t.opacity(0);
    std::vector<std::string> values{"0", "1", "0"};
    std::vector<double> times{0, t0, t1};
    if (t0 <= 0) { values = {"1", "0"}; times = {0, t1}; }
    if (t1 >= 1) { values.pop_back(); times.pop_back(); }
    if (values.size() == 1) { t.opacity(1); continue; }
    t.animate({.attribute = "opacity", .values = values, .duration = duration, .discrete = true, .key_times = times});
  }
  return doc;
}

// ASCII: '/' wall, 'L' ladder, 'D' closed door, 'd' open door, '^'/'v' lever up/down, 'k' key,
// 'B'/'b' bolt locked/open, '$' gold, '@' player; items in the bag show in the bottom row's slots.
inline std::string ascii(const TreasureGame& game) {
  const Map& m = game.map();
  std::vector<std::string> rows(static_cast<std::size_t>(m.height), std::string(static_cast<std::size_t>(m.width), ' '));
  for (int cy = 0; cy < m.height; ++cy)
    for (int cx = 0; cx < m.width; ++cx) {
      Tile t = m.tile(cx, cy);
      rows[static_cast<std::size_t>(cy)][static_cast<std::size_t>(cx)] = t == Tile::wall ? '/' : t == Tile::ladder ? 'L' : ' ';
    }
  auto put = [&](int px_x, int px_y, char c) {
    int cx = px_x >= 0 ? px_x / cell_px : -1, cy = px_y >= 0 ? px_y / cell_px : -1;
    if (cx >= 0 && cy >= 0 && cx < m.width && cy < m.height)
      rows[static_cast<std::size_t>(cy)][static_cast<std::size_t>(cx)] = c;
  };
  for (int i = 0; i < static_cast<int>(m.objects.size()); ++i) {
    const auto& o = m.objects[static_cast<std::size_t>(i)];
    switch (o.kind) {
      case ObjectKind::door: put(o.cx * cell_px, o.cy * cell_px, game.value(i) ? 'D' : 'd'); break;
      case ObjectKind::lever: put(o.cx * cell_px, o.cy * cell_px, game.value(i) ? '^' : 'v'); break;
      case ObjectKind::bolt: put(o.cx * cell_px, o.cy * cell_px, game.value(i) ? 'B' : 'b'); break;
      case ObjectKind::key: put(game.object_x(i), game.object_y(i), 'k'); break;
      case ObjectKind::gold: put(game.object_x(i), game.object_y(i), '$'); break;
    }
  }
  put(game.x(), game.y() + cell_px / 2, '@');
  std::string out;
  for (const auto& r : rows) out += r + "\n";
  out += fmt::format("player x={} y={} cell=({}, {}) bag={}{}\n", game.x(), game.y(), game.cell_x(), game.cell_y(),
                     game.bag().size(), game.goal_reached() ? " GOAL" : "");
  return out;
}

inline std::string ascii(const Map& map) {
  TreasureGame game(map, GameConfig{.start_noise = false});
  return ascii(game);
}

}  // namespace dpa::envs::treasure_game
