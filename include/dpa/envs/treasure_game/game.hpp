// The Treasure Game (Konidaris et al. 2018) with the Discover-Plan-Act primitives: go_up, go_down,
// go_left, go_right, interact (no jump, no NOP). The physics is the reference game's, pixel for pixel
// of the original Treasure Game; `interact` also picks up the key and the gold.
#pragma once

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "dpa/core/concepts.hpp"
#include "dpa/core/error.hpp"
#include "dpa/core/random.hpp"
#include "dpa/core/types.hpp"
#include "dpa/envs/treasure_game/map.hpp"

namespace dpa::envs {

namespace treasure_game {

// Knobs that the paper's game does not have but tests and the option-level search need.
struct GameConfig {
  // Overrides the map's lever toggle probability (1 = every pull flips the lever).
  std::optional<double> toggle_probability{};
  // 0: moves are 2, 3 or 4 px with probability 0.25 / 0.5 / 0.25 (the reference; the paper says
  // "uniform 2-4", the reference's rounding gives these weights). 2..4: every move is exactly that.
  int fixed_step = 0;
  // false: reset puts the player exactly at the home ladder's centre (48 cx + 24, 0).
  bool start_noise = true;
};

// Where a key or a gold is: on the map, in the bag (drawn in the bottom row), or used (a key after it
// opened a bolt; moved to cell (-1, -1) as in the reference).
enum class ItemPlace : std::uint8_t { map, bag, used };

}  // namespace treasure_game

class TreasureGame {
public:
  using Map = treasure_game::Map;
  using Tile = treasure_game::Tile;
  using ObjectKind = treasure_game::ObjectKind;
  using ItemPlace = treasure_game::ItemPlace;
  static constexpr int cell = treasure_game::cell_px;

  enum Primitive : int { go_up = 0, go_down = 1, go_left = 2, go_right = 3, interact = 4 };
  static constexpr int primitive_count_v = 5;

  explicit TreasureGame(Map map, treasure_game::GameConfig config = {})
      : map_(std::make_shared<const Map>(std::move(map))), config_(config) {
    if (config_.fixed_step != 0 && (config_.fixed_step < 2 || config_.fixed_step > 4))
      fail("TreasureGame: fixed_step {} must be 0 (noisy) or 2..4 px", config_.fixed_step);
    toggle_probability_ = config_.toggle_probability.value_or(map_->toggle_probability);
    if (!(toggle_probability_ >= 0 && toggle_probability_ <= 1))
      fail("TreasureGame: toggle probability {} is not in [0, 1]", toggle_probability_);
    const Map& m = *map_;
    width_px_ = m.width * cell;
    height_px_ = m.height * cell;
    objects_.resize(m.objects.size());
    sources_.resize(m.objects.size());
    for (std::size_t i = 0; i < m.links.size(); ++i) sources_[static_cast<std::size_t>(m.links[i].source)].push_back(i);
    state_dim_ = 2;
    for (std::size_t i = 0; i < m.objects.size(); ++i) {
      switch (m.objects[i].kind) {
        case ObjectKind::lever: state_offset_.push_back(state_dim_); state_dim_ += 1; break;
        case ObjectKind::bolt: state_offset_.push_back(state_dim_); state_dim_ += 1; break;
        case ObjectKind::key: case ObjectKind::gold: state_offset_.push_back(state_dim_); state_dim_ += 2; break;
        case ObjectKind::door: state_offset_.push_back(-1); break;
      }
    }
    Rng rng(0);
    reset(rng);
  }

  // ---- the Environment concept -------------------------------------------------------------
  Index state_dim() const { return state_dim_; }
  int primitive_count() const { return primitive_count_v; }
  std::string primitive_name(int i) const {
    static constexpr std::array<const char*, 5> names{"go_up", "go_down", "go_left", "go_right", "interact"};
    check_primitive(i);
    return names[static_cast<std::size_t>(i)];
  }
  // interact acts once per option (as the paper runs it): the options layer asks this.
  bool one_shot(int i) const { return i == interact; }

  State reset(Rng& rng) {
    const Map& m = *map_;
    tiles_ = m.tiles;
    bag_.clear();
    facing_right_ = true;
    for (std::size_t i = 0; i < m.objects.size(); ++i) {
      const auto& o = m.objects[i];
      auto& s = objects_[i];
      s.value = o.value;
      s.x = o.cx * cell;
      s.y = o.cy * cell;
      s.place = ItemPlace::map;
      s.in_propagation = false;
      if (o.kind == ObjectKind::lever) s.angle = draw_angle(s.value, rng);
      if (o.kind == ObjectKind::door) paint_door(i);
    }
    x_ = m.start_cx * cell + cell / 2;
    y_ = m.start_cy * cell;
    if (config_.start_noise) {
      // The reference: x + trunc(N(0, 48/24)), y + trunc(|N(0, 48/36)|).
      PolarNormal nx(0.0, 2.0), ny(0.0, 48.0 / 36.0);
      x_ += static_cast<int>(std::trunc(nx(rng)));
      y_ += static_cast<int>(std::trunc(std::abs(ny(rng))));
    }
    return state();
  }

  // Saves or restores the game's dynamic state (the map and configuration are the constructor's).
  template <typename Archive>
  void serialize(Archive& ar) {
    ar(tiles_, bag_, x_, y_, facing_right_);
    std::size_t n = objects_.size();
    ar(n);
    if constexpr (Archive::loading)
      if (n != objects_.size()) ar.corrupt("a game with another number of objects than this map's");
    for (auto& o : objects_) ar(o.value, o.in_propagation, o.place, o.angle, o.x, o.y);
    if constexpr (Archive::loading) {
      if (tiles_.size() != map_->tiles.size()) ar.corrupt("a game of another map size");
      for (int b : bag_)
        if (b < 0 || static_cast<std::size_t>(b) >= objects_.size()) ar.corrupt("a carried object this map does not have");
    }
  }

  State state() const {
    State s(state_dim_);
    write_state(s.data());
    return s;
  }
  // Writes the state vector into `out` (state_dim() values), without allocating.
  void write_state(Scalar* out) const {
    const double w = width_px_, h = height_px_;
    out[0] = x_ / w;
    out[1] = y_ / h;
    const Map& m = *map_;
    for (std::size_t i = 0; i < m.objects.size(); ++i) {
      int k = state_offset_[i];
      if (k < 0) continue;
      const auto& s = objects_[i];
      switch (m.objects[i].kind) {
        case ObjectKind::lever: out[k] = s.angle; break;
        case ObjectKind::bolt: out[k] = s.value ? 1.0 : 0.0; break;  // 1 = locked, as the reference
        default: out[k] = s.x / w; out[k + 1] = s.y / h; break;
      }
    }
  }

  bool available(int i) const {
    switch (i) {
      case go_up: return can_go_up();
      case go_down: return can_go_down();
      case go_left: return can_go_left();
      case go_right: return can_go_right();
      case interact: return interact_target() >= 0;
      default: check_primitive(i); return false;
    }
  }
  // Bit i set iff primitive i is available; one call instead of five for option termination.
  std::uint32_t available_mask() const {
    return (can_go_up() ? 1u : 0u) | (can_go_down() ? 2u : 0u) | (can_go_left() ? 4u : 0u) |
           (can_go_right() ? 8u : 0u) | (interact_target() >= 0 ? 16u : 0u);
  }

  // One primitive step (the original's, without jump). An unavailable move does nothing, but
  // gravity still runs and the step still costs -1, as in the reference.
  Scalar step(int i, Rng& rng) {
    int dx = 0, dy = 0;
    switch (i) {
      case go_up: if (can_go_up()) dy = -magnitude(rng); break;
      case go_down: if (can_go_down()) dy = magnitude(rng); break;
      case go_left: if (can_go_left()) { dx = -magnitude(rng); facing_right_ = false; } break;
      case go_right: if (can_go_right()) { dx = magnitude(rng); facing_right_ = true; } break;
      case interact: do_interact(rng); break;
      default: check_primitive(i);
    }
    if (can_fall()) dy = 4;  // gravity replaces any ladder move
    x_ += dx;
    if (dy > 0 && can_fall()) {
      for (int k = 0; k < dy; ++k) {  // pixel by pixel, so a fall stops on contact
        ++y_;
        if (!can_fall()) break;
      }
    } else {
      y_ += dy;
    }
    ++steps_;
    return -1.0;
  }

  // The task goal: all gold in the bag and the player's body centre on row 0 (the home ladder).
  bool goal_reached() const {
    for (std::size_t i = 0; i < objects_.size(); ++i)
      if (map_->objects[i].kind == ObjectKind::gold && objects_[i].place != ItemPlace::bag) return false;
    return floor_div(y_ + cell / 2, cell) == 0;
  }

  // ---- inspection and set-up (tests, rendering, search) -------------------------------------
  const Map& map() const { return *map_; }
  const treasure_game::GameConfig& config() const { return config_; }
  double toggle_probability() const { return toggle_probability_; }
  int x() const { return x_; }  // horizontal centre of the 24 x 48 px body
  int y() const { return y_; }  // top of the body
  int cell_x() const { return floor_div(x_, cell); }
  int cell_y() const { return floor_div(y_ + cell / 2, cell); }
  bool facing_right() const { return facing_right_; }
  int width_px() const { return width_px_; }
  int height_px() const { return height_px_; }
  std::int64_t steps() const { return steps_; }  // primitive steps since construction

  Tile tile_at_px(int px, int py) const {
    if (px < 0 || py < 0 || px >= width_px_ || py >= height_px_) return Tile::wall;
    return tiles_[static_cast<std::size_t>((py / cell) * map_->width + px / cell)];
  }
  Tile tile(int cx, int cy) const { return tile_at_px(cx * cell, cy * cell); }

  // Object i (index into map().objects): its value (door closed, lever up, bolt locked), lever angle,
  // current pixel anchor (top-left) and place (keys and gold).
  bool value(int i) const { return obj(i).value; }
  double angle(int i) const { return obj(i).angle; }
  int object_x(int i) const { return obj(i).x; }
  int object_y(int i) const { return obj(i).y; }
  ItemPlace place(int i) const { return obj(i).place; }
  const std::vector<int>& bag() const { return bag_; }

  void place_player(int px, int py) { x_ = px; y_ = py; }
  // Sets object i's value as an interaction would (fires links), e.g. to open a door in a test.
  void set_value(int i, bool v, Rng& rng) { check_object(i); assign(static_cast<std::size_t>(i), v, rng); }

  // A compact key of everything that decides the game's future except lever angles and the facing:
  // the player's pixel position (or only its cell when by_cell), object values and item places. Two
  // states with the same key behave the same under the noise-free game (fixed_step, toggle 1).
  std::string key(bool by_cell = false) const {
    std::string k;
    auto put = [&](int v) { k.push_back(static_cast<char>(v & 0xff)); k.push_back(static_cast<char>((v >> 8) & 0xff)); };
    if (by_cell) { put(cell_x()); put(cell_y()); } else { put(x_); put(y_); }
    for (std::size_t i = 0; i < objects_.size(); ++i) {
      auto kind = map_->objects[i].kind;
      if (kind == ObjectKind::lever || kind == ObjectKind::bolt) k.push_back(objects_[i].value ? '1' : '0');
      if (kind == ObjectKind::key || kind == ObjectKind::gold) { put(objects_[i].x); put(objects_[i].y); }
    }
    return k;
  }

  // ---- probe predicates of the original game ----------------------------------------------
  bool can_go_left() const { return !blocks(tile_at_px(x_ - 16, y_ + 4)) && !blocks(tile_at_px(x_ - 16, y_ + 44)); }
  bool can_go_right() const { return !blocks(tile_at_px(x_ + 16, y_ + 4)) && !blocks(tile_at_px(x_ + 16, y_ + 44)); }
  bool can_go_up() const {
    if (y_ <= 1) return false;
    for (int px : {x_ - 12, x_ + 12})
      for (int dy : {-4, 0, 44})
        if (tile_at_px(px, y_ + dy) == Tile::ladder) return true;
    return false;
  }
  bool can_go_down() const {
    // Pixels y .. y + 51 of the two columns: every cell those rows touch, read once.
    int top = std::max(y_, 0), bottom = std::min(y_ + 51, height_px_ - 1);
    if (top > bottom) return false;
    for (int px : {x_ - 12, x_ + 12}) {
      if (px < 0 || px >= width_px_) continue;
      for (int row = top / cell; row <= bottom / cell; ++row)
        if (tiles_[static_cast<std::size_t>(row * map_->width + px / cell)] == Tile::ladder) return true;
    }
    return false;
  }
  bool can_fall() const {
    return tile_at_px(x_ - 10, y_) == Tile::open && tile_at_px(x_ + 10, y_) == Tile::open &&
           tile_at_px(x_ - 10, y_ + 50) == Tile::open && tile_at_px(x_ + 10, y_ + 50) == Tile::open;
  }

  // The object interact would act on: the nearest in range (ties by file order), or -1. In range: a
  // lever within 36 px, a locked bolt within 24 px while a key is in the bag, a key or gold on the
  // map within 24 px (distances between the player's centre and the object's centre, strict).
  int interact_target() const {
    const Map& m = *map_;
    int best = -1;
    long best_d2 = 0;
    const int px = x_, py = y_ + cell / 2;
    for (std::size_t i = 0; i < objects_.size(); ++i) {
      const auto& s = objects_[i];
      long radius = 24;
      switch (m.objects[i].kind) {
        case ObjectKind::lever: radius = 36; break;
        case ObjectKind::bolt: if (!s.value || !key_in_bag()) continue; break;
        case ObjectKind::key: case ObjectKind::gold: if (s.place != ItemPlace::map) continue; break;
        case ObjectKind::door: continue;
      }
      long dx = s.x + cell / 2 - px, dy = s.y + cell / 2 - py;
      long d2 = dx * dx + dy * dy;
      if (d2 < radius * radius && (best < 0 || d2 < best_d2)) { best = static_cast<int>(i); best_d2 = d2; }
    }
    return best;
  }

private:
  struct ObjectState {
    bool value = false;
    bool in_propagation = false;
    ItemPlace place = ItemPlace::map;
    double angle = 0;
    int x = 0, y = 0;
  };

  static int floor_div(int a, int b) { return a >= 0 ? a / b : -((-a + b - 1) / b); }
  static bool blocks(Tile t) { return t == Tile::wall || t == Tile::closed_door; }
  static void check_primitive(int i) {
    if (i < 0 || i >= primitive_count_v) fail("TreasureGame: primitive {} is out of range 0..4", i);
  }
  void check_object(int i) const {
    if (i < 0 || static_cast<std::size_t>(i) >= objects_.size())
      fail("TreasureGame: object {} is out of range (the map has {})", i, objects_.size());
  }
  const ObjectState& obj(int i) const { check_object(i); return objects_[static_cast<std::size_t>(i)]; }

  int magnitude(Rng& rng) const {
    if (config_.fixed_step != 0) return config_.fixed_step;
    // Two fair bits: 2 px (1/4), 3 px (1/2), 4 px (1/4), as round(uniform(2, 4)).
    auto bits = static_cast<unsigned>(rng() >> 62);
    return bits == 0 ? 2 : bits == 3 ? 4 : 3;
  }
  static double draw_angle(bool up, Rng& rng) {
    double a = uniform_between(rng, 0.0, 0.15);
    return up ? 1.0 - a : a;
  }
  bool key_in_bag() const {
    for (int i : bag_)
      if (map_->objects[static_cast<std::size_t>(i)].kind == ObjectKind::key) return true;
    return false;
  }
  void paint_door(std::size_t i) {
    const auto& o = map_->objects[i];
    tiles_[static_cast<std::size_t>(o.cy * map_->width + o.cx)] = objects_[i].value ? Tile::closed_door : Tile::open;
  }

  // Sets a value; if it changed, fires the object's links for the new value. Objects whose links are
  // firing are skipped, which is what stops two coupled levers from looping.
  void assign(std::size_t i, bool v, Rng& rng) {
    auto& s = objects_[i];
    if (s.value == v) return;
    s.value = v;
    auto kind = map_->objects[i].kind;
    if (kind == ObjectKind::door) paint_door(i);
    if (kind == ObjectKind::lever) s.angle = draw_angle(v, rng);
    s.in_propagation = true;
    for (std::size_t l : sources_[i]) {
      const auto& link = map_->links[l];
      auto t = static_cast<std::size_t>(link.target);
      if (link.source_value == v && !objects_[t].in_propagation) assign(t, link.target_value, rng);
    }
    s.in_propagation = false;
  }

  void do_interact(Rng& rng) {
    int target = interact_target();
    if (target < 0) return;
    auto i = static_cast<std::size_t>(target);
    auto& s = objects_[i];
    switch (map_->objects[i].kind) {
      case ObjectKind::lever: {
        if (uniform_between(rng, 0.0, 1.0) < toggle_probability_) assign(i, !s.value, rng);
        else s.angle = draw_angle(s.value, rng);  // a failed pull still moves the handle
        break;
      }
      case ObjectKind::bolt: {
        assign(i, false, rng);
        for (std::size_t k = 0; k < bag_.size(); ++k) {
          auto& key = objects_[static_cast<std::size_t>(bag_[k])];
          if (map_->objects[static_cast<std::size_t>(bag_[k])].kind != ObjectKind::key) continue;
          key.place = ItemPlace::used;
          key.x = -cell;
          key.y = -cell;
          bag_.erase(bag_.begin() + static_cast<std::ptrdiff_t>(k));
          break;
        }
        break;
      }
      case ObjectKind::key: case ObjectKind::gold:
        // Bag slots fill from the bottom-right corner leftwards, fixed at pick-up.
        s.x = (map_->width - 1 - static_cast<int>(bag_.size())) * cell;
        s.y = (map_->height - 1) * cell;
        s.place = ItemPlace::bag;
        bag_.push_back(target);
        break;
      case ObjectKind::door: break;
    }
  }

  std::shared_ptr<const Map> map_;
  treasure_game::GameConfig config_;
  double toggle_probability_ = 0.8;
  int width_px_ = 0, height_px_ = 0;
  Index state_dim_ = 2;
  std::vector<int> state_offset_;                 // per object: first state entry, -1 for doors
  std::vector<std::vector<std::size_t>> sources_;  // per object: the links it fires
  std::vector<Tile> tiles_;                        // the map's tiles with the doors painted in
  std::vector<ObjectState> objects_;
  std::vector<int> bag_;                           // object indices, in pick-up order
  int x_ = 0, y_ = 0;
  bool facing_right_ = true;
  std::int64_t steps_ = 0;
};

static_assert(check_environment<TreasureGame>());

}  // namespace dpa::envs
