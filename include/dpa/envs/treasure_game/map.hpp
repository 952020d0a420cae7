// A Treasure Game level: the grid of walls and ladders, the objects (doors, levers, keys, bolts, gold)
// and the links that let levers and bolts open or close doors, read from one plain-text file.
// Every fault in a map text is a dpa::Error naming the input, the line, the column and the fault.
#pragma once

#include <algorithm>
#include <charconv>
#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "dpa/core/error.hpp"
#include "dpa/detail/regular_file.hpp"

namespace dpa::envs::treasure_game {

// The map format (one file; '#' starts a comment line outside the grid; blank lines are ignored):
//
//   name domain-1                  optional header lines, before the first section
//   toggle_probability 0.8         probability that a lever pull flips the lever (the original: 0.8)
//   [grid]
//   ////L/////////                 one line per row, all of the same width: '/' wall, 'L' ladder,
//   /............/                 ' ' or '.' open space ('.' survives editors that strip spaces)
//   //////////////
//   [objects]                      one object per line; file order fixes the state-vector order
//   lever 1 1 up                   lever cx cy up|down
//   key 3 1                        key cx cy
//   bolt 5 1 locked                bolt cx cy locked|unlocked
//   gold 7 1                       gold cx cy
//   door 9 1 closed                door cx cy open|closed (doors are not in the state vector)
//   [links]                        when the source takes a value, set the target to a value
//   lever 0 down -> door 0 open    kind index value [->] kind index value; indices count objects of
//   bolt 0 unlocked -> door 1 open that kind in file order; kinds lever, bolt, door
//
// The reference spelling is accepted too: `handle` for lever, `True`/`False` for up/locked/closed, and
// link lines `handle 0 True door 0 True`. Cells are (column, row) from the top-left; row 0 must be
// wall except the home ladder, which is the first non-wall cell in row-major order (the start).

inline constexpr int cell_px = 48;

enum class Tile : std::uint8_t { open, wall, ladder, closed_door };

enum class ObjectKind : std::uint8_t { door, lever, key, bolt, gold };

inline std::string_view kind_name(ObjectKind kind) {
  switch (kind) {
    case ObjectKind::door: return "door";
    case ObjectKind::lever: return "lever";
    case ObjectKind::key: return "key";
    case ObjectKind::bolt: return "bolt";
    case ObjectKind::gold: return "gold";
  }
  return "?";
}

struct MapObject {
  ObjectKind kind = ObjectKind::door;
  int cx = 0, cy = 0;
  bool value = false;  // door: closed; lever: up; bolt: locked; unused for key and gold
  int kind_index = 0;  // index among the objects of the same kind, in file order
};

// "When `source` takes `source_value`, set `target` to `target_value`" (object indices into objects).
struct Link {
  int source = 0;
  bool source_value = false;
  int target = 0;
  bool target_value = false;
};

struct Map {
  std::string name;
  std::string source;  // where it was read from, for messages
  int width = 0, height = 0;
  std::vector<Tile> tiles;  // row-major; never closed_door (doors live in `objects`)
  std::vector<MapObject> objects;
  std::vector<Link> links;
  double toggle_probability = 0.8;
  int start_cx = 0, start_cy = 0;

  Tile tile(int cx, int cy) const {
    if (cx < 0 || cy < 0 || cx >= width || cy >= height) return Tile::wall;
    return tiles[static_cast<std::size_t>(cy * width + cx)];
  }
  int count(ObjectKind kind) const {
    return static_cast<int>(std::count_if(objects.begin(), objects.end(), [&](const MapObject& o) { return o.kind == kind; }));
  }
  // The object index of the k-th object of a kind, or -1.
  int find(ObjectKind kind, int k) const {
    for (std::size_t i = 0; i < objects.size(); ++i)
      if (objects[i].kind == kind && objects[i].kind_index == k) return static_cast<int>(i);
    return -1;
  }
  // The map in the file format above (parse_map(to_text()) gives the same map).
  std::string to_text() const;
};

namespace detail {

inline std::vector<std::pair<std::string_view, int>> tokens(std::string_view line) {
  std::vector<std::pair<std::string_view, int>> out;  // token, 1-based column
  std::size_t i = 0;
  while (i < line.size()) {
    while (i < line.size() && (line[i] == ' ' || line[i] == '\t')) ++i;
    std::size_t start = i;
    while (i < line.size() && line[i] != ' ' && line[i] != '\t') ++i;
    if (i > start) out.emplace_back(line.substr(start, i - start), static_cast<int>(start) + 1);
  }
  return out;
}

inline std::string_view trim(std::string_view s) {
  while (!s.empty() && (s.front() == ' ' || s.front() == '\t')) s.remove_prefix(1);
  while (!s.empty() && (s.back() == ' ' || s.back() == '\t')) s.remove_suffix(1);
  return s;
}

class MapParser {
public:
  MapParser(std::string_view text, std::string source) : text_(text) { map_.source = std::move(source); }

  Map parse() {
    enum class Section { header, grid, objects, links } section = Section::header;
    bool saw_grid = false;
    std::size_t pos = 0;
    while (pos <= text_.size()) {
      std::size_t end = text_.find('\n', pos);
      if (end == std::string_view::npos) end = text_.size();
      std::string_view line = text_.substr(pos, end - pos);
      pos = end + 1;
      ++line_;
      if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
      std::string_view trimmed = trim(line);
      if (!trimmed.empty() && trimmed.front() == '[') {
        if (trimmed == "[grid]") {
          if (saw_grid) error(1, "a second [grid] section");
          section = Section::grid;
          saw_grid = true;
        } else if (trimmed == "[objects]") {
          section = Section::objects;
        } else if (trimmed == "[links]") {
          section = Section::links;
        } else {
          error(1, fmt::format("unknown section '{}' (expected [grid], [objects] or [links])", excerpt(trimmed)));
        }
        continue;
      }
      if (section == Section::grid) {
        if (line.empty()) continue;
        grid_row(line);
        continue;
      }
      if (trimmed.empty() || trimmed.front() == '#') continue;
      switch (section) {
        case Section::header: header(line); break;
        case Section::objects: object(line); break;
        case Section::links: pending_links_.push_back({std::string(line), line_}); break;
        case Section::grid: break;
      }
    }
    if (!saw_grid || map_.height == 0) fail("{}: the map has no [grid] section (or it is empty)", map_.source);
    for (auto& [text, number] : pending_links_) link(text, number);
    check();
    return std::move(map_);
  }

private:
  [[noreturn]] void error(int column, const std::string& what) const { error_at(line_, column, what); }
  [[noreturn]] void error_at(int line, int column, const std::string& what) const {
    fail("{}:{}:{}: {}", map_.source, line, column, what);
  }

  void header(std::string_view line) {
    auto t = tokens(line);
    if (t[0].first == "name") {
      map_.name = std::string(trim(line.substr(static_cast<std::size_t>(t[0].second - 1) + 4)));
    } else if (t[0].first == "toggle_probability") {
      if (t.size() != 2) error(t[0].second, "expected 'toggle_probability <p>'");
      double p = number<double>(t[1]);
      if (!(p >= 0 && p <= 1)) error(t[1].second, fmt::format("toggle_probability {} is not in [0, 1]", p));
      map_.toggle_probability = p;
    } else {
      error(t[0].second, fmt::format("unknown header line '{}' (expected name, toggle_probability or a [section])",
                                     excerpt(t[0].first)));
    }
  }

  void grid_row(std::string_view line) {
    if (map_.height == 0) {
      map_.width = static_cast<int>(line.size());
      grid_first_line_ = line_;
    } else if (static_cast<int>(line.size()) != map_.width) {
      error(static_cast<int>(std::min<std::size_t>(line.size(), static_cast<std::size_t>(map_.width))) + 1,
            fmt::format("grid row {} has {} characters, the first row (line {}) has {}", map_.height, line.size(),
                        grid_first_line_, map_.width));
    }
    for (std::size_t i = 0; i < line.size(); ++i) {
      Tile tile;
      switch (line[i]) {
        case ' ': case '.': tile = Tile::open; break;
        case '/': tile = Tile::wall; break;
        case 'L': tile = Tile::ladder; break;
        default:
          error(static_cast<int>(i) + 1,
                fmt::format("unknown grid character '{}' (expected '/', 'L', ' ' or '.')", excerpt(line.substr(i, 1))));
      }
      map_.tiles.push_back(tile);
    }
    ++map_.height;
  }

  template <typename T>
  T number(std::pair<std::string_view, int> token) const {
    T value{};
    auto [ptr, ec] = std::from_chars(token.first.data(), token.first.data() + token.first.size(), value);
    if (ec != std::errc{} || ptr != token.first.data() + token.first.size())
      error(token.second, fmt::format("'{}' is not a number", excerpt(token.first)));
    return value;
  }

  static std::optional<ObjectKind> kind_of(std::string_view word) {
    if (word == "door") return ObjectKind::door;
    if (word == "lever" || word == "handle") return ObjectKind::lever;
    if (word == "key") return ObjectKind::key;
    if (word == "bolt") return ObjectKind::bolt;
    if (word == "gold") return ObjectKind::gold;
    return std::nullopt;
  }

  // The value word of a kind: door closed/open, lever up/down, bolt locked/unlocked, or True/False.
  std::optional<bool> value_of(ObjectKind kind, std::string_view word) const {
    if (word == "True" || word == "true") return true;
    if (word == "False" || word == "false") return false;
    switch (kind) {
      case ObjectKind::door: if (word == "closed") return true; if (word == "open") return false; break;
      case ObjectKind::lever: if (word == "up") return true; if (word == "down") return false; break;
      case ObjectKind::bolt: if (word == "locked") return true; if (word == "unlocked") return false; break;
      default: break;
    }
    return std::nullopt;
  }
  static std::string_view value_words(ObjectKind kind) {
    switch (kind) {
      case ObjectKind::door: return "closed or open";
      case ObjectKind::lever: return "up or down";
      case ObjectKind::bolt: return "locked or unlocked";
      default: return "";
    }
  }

  void object(std::string_view line) {
    auto t = tokens(line);
    auto kind = kind_of(t[0].first);
    if (!kind) error(t[0].second, fmt::format("unknown object '{}' (expected door, lever, key, bolt or gold)", excerpt(t[0].first)));
    bool has_value = *kind == ObjectKind::door || *kind == ObjectKind::lever || *kind == ObjectKind::bolt;
    std::size_t want = has_value ? 4 : 3;
    if (t.size() != want)
      error(t[0].second, fmt::format("expected '{} cx cy{}'", kind_name(*kind), has_value ? " value" : ""));
    MapObject o;
    o.kind = *kind;
    o.cx = number<int>(t[1]);
    o.cy = number<int>(t[2]);
    if (has_value) {
      auto v = value_of(*kind, t[3].first);
      if (!v) error(t[3].second, fmt::format("'{}' is not a {} state ({})", excerpt(t[3].first), kind_name(*kind), value_words(*kind)));
      o.value = *v;
    }
    if (o.cx < 0 || o.cy < 0 || o.cx >= map_.width || o.cy >= map_.height)
      error(t[1].second, fmt::format("{} at cell ({}, {}) is outside the {} x {} grid", kind_name(o.kind), o.cx, o.cy,
                                     map_.width, map_.height));
    if (map_.tile(o.cx, o.cy) != Tile::open)
      error(t[1].second, fmt::format("{} at cell ({}, {}) is on a {} (objects need an open cell)", kind_name(o.kind),
                                     o.cx, o.cy, map_.tile(o.cx, o.cy) == Tile::wall ? "wall" : "ladder"));
    for (const auto& other : map_.objects)
      if (other.cx == o.cx && other.cy == o.cy)
        error(t[1].second, fmt::format("{} at cell ({}, {}) shares its cell with a {}", kind_name(o.kind), o.cx, o.cy,
                                       kind_name(other.kind)));
    o.kind_index = map_.count(o.kind);
    map_.objects.push_back(o);
  }

  // One end of a link: kind index value, starting at token k.
  std::pair<int, bool> link_end(const std::vector<std::pair<std::string_view, int>>& t, std::size_t k, int line) const {
    auto kind = kind_of(t[k].first);
    if (!kind || *kind == ObjectKind::key || *kind == ObjectKind::gold)
      error_at(line, t[k].second, fmt::format("'{}' cannot be linked (expected lever, bolt or door)", t[k].first));
    int index = number<int>(t[k + 1]);
    int object = map_.find(*kind, index);
    if (object < 0)
      error_at(line, t[k + 1].second, fmt::format("link to a missing {} {} (the map has {} {}{})", kind_name(*kind), index,
                                                  map_.count(*kind), kind_name(*kind), map_.count(*kind) == 1 ? "" : "s"));
    auto value = value_of(*kind, t[k + 2].first);
    if (!value)
      error_at(line, t[k + 2].second,
               fmt::format("'{}' is not a {} state ({})", t[k + 2].first, kind_name(*kind), value_words(*kind)));
    return {object, *value};
  }

  void link(const std::string& text, int line) {
    auto t = tokens(text);
    if (t.size() == 7 && t[3].first == "->") t.erase(t.begin() + 3);
    if (t.size() != 6) error_at(line, t[0].second, "expected a link 'kind index value -> kind index value'");
    auto [source, source_value] = link_end(t, 0, line);
    auto [target, target_value] = link_end(t, 3, line);
    if (source == target) error_at(line, t[3].second, "a link from an object to itself");
    map_.links.push_back({source, source_value, target, target_value});
  }

  void check() {
    const Map& m = map_;
    int start = -1;
    for (int i = 0; i < m.width * m.height && start < 0; ++i)
      if (m.tiles[static_cast<std::size_t>(i)] != Tile::wall) start = i;
    if (start < 0) fail("{}:{}:1: unreachable start: the grid has no open or ladder cell", m.source, grid_first_line_);
    map_.start_cx = start % m.width;
    map_.start_cy = start / m.width;
    int grid_line = grid_first_line_ + map_.start_cy;  // grid rows are consecutive lines
    if (map_.start_cy != 0 || m.tile(map_.start_cx, 0) != Tile::ladder)
      fail("{}:{}:{}: unreachable start: the first non-wall cell ({}, {}) must be the home ladder on row 0 (the goal is "
           "to bring the gold back to it)",
           m.source, grid_line, map_.start_cx + 1, map_.start_cx, map_.start_cy);
    if (m.tile(map_.start_cx, 1) == Tile::wall)
      fail("{}:{}:{}: unreachable start: the home ladder ({}, 0) ends on a wall", m.source, grid_line, map_.start_cx + 1,
           map_.start_cx);
    if (m.count(ObjectKind::gold) == 0) fail("{}: the map has no gold (the goal needs one)", m.source);
    // Every gold must be reachable from the start through non-wall cells, doors counted as passable: a
    // map that fails this can never be solved.
    std::vector<char> seen(static_cast<std::size_t>(m.width * m.height), 0);
    std::vector<int> stack{start};
    seen[static_cast<std::size_t>(start)] = 1;
    while (!stack.empty()) {
      int c = stack.back();
      stack.pop_back();
      int cx = c % m.width, cy = c / m.width;
      const int dx[] = {1, -1, 0, 0}, dy[] = {0, 0, 1, -1};
      for (int k = 0; k < 4; ++k) {
        int nx = cx + dx[k], ny = cy + dy[k];
        if (m.tile(nx, ny) == Tile::wall) continue;
        auto n = static_cast<std::size_t>(ny * m.width + nx);
        if (!seen[n]) { seen[n] = 1; stack.push_back(static_cast<int>(n)); }
      }
    }
    for (const auto& o : m.objects)
      if (!seen[static_cast<std::size_t>(o.cy * m.width + o.cx)])
        fail("{}: unreachable {} at cell ({}, {}): no path of open or ladder cells joins it to the start ({}, {})", m.source,
             kind_name(o.kind), o.cx, o.cy, map_.start_cx, map_.start_cy);
  }

  std::string_view text_;
  Map map_;
  int line_ = 0;
  int grid_first_line_ = 0;
  std::vector<std::pair<std::string, int>> pending_links_;  // links refer to objects, so read them last
};

}  // namespace detail

// Parses a map text; `source` names it in error messages (a file name, or e.g. "domain 3").
inline Map parse_map(std::string_view text, const std::string& source) {
  return detail::MapParser(text, source).parse();
}

// Reads only a regular file: a FIFO or device is refused instead of blocking the read.
inline Map load_map(const std::filesystem::path& path) {
  return parse_map(dpa::detail::read_regular_file(path), path.string());
}

inline std::string Map::to_text() const {
  std::string out;
  if (!name.empty()) out += fmt::format("name {}\n", name);
  out += fmt::format("toggle_probability {}\n[grid]\n", toggle_probability);
  for (int cy = 0; cy < height; ++cy) {
    for (int cx = 0; cx < width; ++cx) {
      Tile t = tile(cx, cy);
      out += t == Tile::wall ? '/' : t == Tile::ladder ? 'L' : '.';
    }
    out += '\n';
  }
  auto value_word = [](ObjectKind kind, bool v) -> std::string_view {
    switch (kind) {
      case ObjectKind::door: return v ? "closed" : "open";
      case ObjectKind::lever: return v ? "up" : "down";
      case ObjectKind::bolt: return v ? "locked" : "unlocked";
      default: return "";
    }
  };
  out += "[objects]\n";
  for (const auto& o : objects) {
    out += fmt::format("{} {} {}", kind_name(o.kind), o.cx, o.cy);
    if (o.kind == ObjectKind::door || o.kind == ObjectKind::lever || o.kind == ObjectKind::bolt)
      out += fmt::format(" {}", value_word(o.kind, o.value));
    out += '\n';
  }
  out += "[links]\n";
  for (const auto& l : links) {
    const auto& s = objects[static_cast<std::size_t>(l.source)];
    const auto& t = objects[static_cast<std::size_t>(l.target)];
    out += fmt::format("{} {} {} -> {} {} {}\n", kind_name(s.kind), s.kind_index, value_word(s.kind, l.source_value),
                       kind_name(t.kind), t.kind_index, value_word(t.kind, l.target_value));
  }
  return out;
}

}  // namespace dpa::envs::treasure_game
