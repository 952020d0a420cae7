// Reading and writing the dataset interchange format (the published Treasure Game dataset's; columns in the README):
// a transitions table and an initiation table, comma-separated, one header line.
// Reading is one pass over the file held in memory, std::from_chars per field and no per-row
// allocation; every fault is a dpa::Error naming the file, the line and the column.
#pragma once

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <limits>
#include <optional>
#include <set>
#include <string>
#include <string_view>
#include <system_error>
#include <vector>

#include "dpa/core/dataset.hpp"
#include "dpa/core/error.hpp"
#include "dpa/core/types.hpp"
#include "dpa/detail/atomic_file.hpp"
#include "dpa/detail/platform.hpp"
#include "dpa/detail/regular_file.hpp"

#if DPA_MMAP_FILES
#include <sys/mman.h>
#endif

namespace dpa::csv {

namespace detail {

// The UTF-8 byte order mark some editors put at the start of a text file; it is skipped.
inline constexpr std::string_view utf8_bom = "\xEF\xBB\xBF";

// What one header column holds.
enum class Field { option, feasible, state, next_state, episode, reward, done, goal, next_options };

struct Column {
  Field field;
  int index = 0;  // the k of s_k / next_s_k
  std::string name;
};

// Splits the text into lines on the fly and fields within a line, keeping line numbers for messages.
class Cursor {
public:
  Cursor(std::string_view text, std::string source) : text_(text), source_(std::move(source)) {
    if (text_.starts_with(utf8_bom)) pos_ = utf8_bom.size();
  }

  const std::string& source() const { return source_; }
  std::size_t line_number() const { return line_; }

  // The next line without its terminator; nullopt at the end. A last empty line is the end.
  std::optional<std::string_view> next_line() {
    if (pos_ >= text_.size()) return std::nullopt;
    std::size_t end = text_.find('\n', pos_);
    if (end == std::string_view::npos) end = text_.size();
    std::string_view line = text_.substr(pos_, end - pos_);
    if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
    pos_ = end + 1;
    ++line_;
    return line;
  }

  [[noreturn]] void error(std::size_t column, std::string_view column_name, const std::string& what) const {
    if (column_name.empty()) fail("{}:{}: {}", source_, line_, what);
    fail("{}:{}:{} (column '{}'): {}", source_, line_, column, excerpt(column_name), what);
  }

private:
  std::string_view text_;
  std::string source_;
  std::size_t pos_ = 0;
  std::size_t line_ = 0;
};

inline std::vector<std::string_view> split(std::string_view line, char sep) {
  std::vector<std::string_view> out;
  std::size_t start = 0;
  while (true) {
    std::size_t end = line.find(sep, start);
    if (end == std::string_view::npos) {
      out.push_back(line.substr(start));
      return out;
    }
    out.push_back(line.substr(start, end - start));
    start = end + 1;
  }
}

inline std::optional<int> suffix_index(std::string_view name, std::string_view prefix) {
  if (name.size() <= prefix.size() || name.substr(0, prefix.size()) != prefix) return std::nullopt;
  int value = 0;
  auto digits = name.substr(prefix.size());
  // Digits only: from_chars would take "s_-4" as index -4 and the reader would write before its rows.
  if (digits[0] < '0' || digits[0] > '9' || (digits.size() > 1 && digits[0] == '0')) return std::nullopt;
  auto [ptr, ec] = std::from_chars(digits.data(), digits.data() + digits.size(), value);
  if (ec != std::errc{} || ptr != digits.data() + digits.size()) return std::nullopt;
  return value;
}

// A row-count estimate from the length of the first two lines, to reserve storage without a pass.
inline Index estimated_rows(std::string_view text) {
  auto first = text.find('\n');
  if (first == std::string_view::npos) return 1;
  auto second = text.find('\n', first + 1);
  if (second == std::string_view::npos) return 1;
  auto row_bytes = std::max<std::size_t>(second - first, 8);
  return static_cast<Index>(text.size() / row_bytes * 5 / 4 + 16);
}

struct Header {
  std::vector<Column> columns;
  int state_dim = 0;
};

// Parses and validates the header line against the columns a table allows and requires.
inline Header parse_header(Cursor& cursor, bool transitions) {
  auto line = cursor.next_line();
  if (!line || line->empty()) cursor.error(0, "", "the file is empty; expected a header line");
  Header header;
  std::set<std::string, std::less<>> seen;
  std::set<int> states, next_states;
  auto names = split(*line, ',');
  for (std::size_t c = 0; c < names.size(); ++c) {
    std::string_view name = names[c];
    if (!seen.insert(std::string(name)).second) cursor.error(c + 1, name, "duplicate column");
    Column column{Field::option, 0, std::string(name)};
    if (name == "option") {
      column.field = Field::option;
    } else if (auto k = suffix_index(name, "s_")) {
      column.field = Field::state;
      column.index = *k;
      states.insert(*k);
    } else if (auto k2 = suffix_index(name, "next_s_"); k2 && transitions) {
      column.field = Field::next_state;
      column.index = *k2;
      next_states.insert(*k2);
    } else if (name == "feasible" && !transitions) {
      column.field = Field::feasible;
    } else if (transitions && name == "episode") {
      column.field = Field::episode;
    } else if (transitions && name == "reward") {
      column.field = Field::reward;
    } else if (transitions && name == "done") {
      column.field = Field::done;
    } else if (transitions && name == "goal") {
      column.field = Field::goal;
    } else if (transitions && name == "next_options") {
      column.field = Field::next_options;
    } else {
      cursor.error(c + 1, name, fmt::format("unknown column for a{} table", transitions ? " transitions" : "n initiation"));
    }
    header.columns.push_back(std::move(column));
  }
  if (!seen.contains("option")) cursor.error(0, "", "missing required column 'option'");
  if (!transitions && !seen.contains("feasible")) cursor.error(0, "", "missing required column 'feasible'");
  if (states.empty()) cursor.error(0, "", "missing required state columns s_0 ... s_{n-1}");
  // Every s_k below the largest must be there, so a largest k beyond the column count names a gap
  // (and the dimension below cannot overflow).
  if (static_cast<std::size_t>(*states.rbegin()) >= names.size()) {
    int k = 0;
    while (states.contains(k)) ++k;
    cursor.error(0, "", fmt::format("missing required column 's_{}'", k));
  }
  header.state_dim = *states.rbegin() + 1;
  for (int k = 0; k < header.state_dim; ++k) {
    if (!states.contains(k)) cursor.error(0, "", fmt::format("missing required column 's_{}'", k));
    if (transitions && !next_states.contains(k)) cursor.error(0, "", fmt::format("missing required column 'next_s_{}'", k));
  }
  if (transitions && next_states.size() != states.size())
    cursor.error(0, "", fmt::format("{} next_s_ columns but {} s_ columns", next_states.size(), states.size()));
  return header;
}

// Field parsers: the whole field must be consumed, and a number lie within dpa::max_magnitude (its
// square must not overflow a double in the learners).
inline double parse_double(const Cursor& cursor, std::size_t column, std::string_view name, std::string_view text) {
  double value = 0;
  auto [ptr, ec] = std::from_chars(text.data(), text.data() + text.size(), value);
  if (text.empty()) cursor.error(column, name, "empty value; expected a number");
  if (ec == std::errc::result_out_of_range)
    cursor.error(column, name, fmt::format("value '{}' is out of the range of a double", excerpt(text)));
  if (ec != std::errc{} || ptr != text.data() + text.size())
    cursor.error(column, name, fmt::format("'{}' is not a number", excerpt(text)));
  if (!std::isfinite(value)) cursor.error(column, name, fmt::format("value '{}' is not finite", excerpt(text)));
  if (std::abs(value) > max_magnitude)
    cursor.error(column, name,
                 fmt::format("value '{}' is beyond the limit |v| <= {:g} (its square would overflow a double)",
                             excerpt(text), max_magnitude));
  return value;
}

inline std::size_t field_length(std::string_view rest) {
  std::size_t n = 0;
  while (n < rest.size() && rest[n] != ',') ++n;
  return n;
}

// Parses the number at the start of `rest` up to the next comma in one scan: std::from_chars stops
// at the comma by itself. Anything unusual is handed to parse_double for the message.
inline std::size_t parse_double_field(const Cursor& cursor, std::size_t column, std::string_view name,
                                      std::string_view rest, double& out) {
  auto [ptr, ec] = std::from_chars(rest.data(), rest.data() + rest.size(), out);
  const auto length = static_cast<std::size_t>(ptr - rest.data());
  if (ec == std::errc{} && length > 0 && (length == rest.size() || *ptr == ',') && std::abs(out) <= max_magnitude)
    return length;
  const std::size_t field = field_length(rest);
  out = parse_double(cursor, column, name, rest.substr(0, field));
  return field;
}

inline std::int64_t parse_integer(const Cursor& cursor, std::size_t column, std::string_view name, std::string_view text) {
  std::int64_t value = 0;
  auto [ptr, ec] = std::from_chars(text.data(), text.data() + text.size(), value);
  if (text.empty()) cursor.error(column, name, "empty value; expected an integer");
  if (ec != std::errc{} || ptr != text.data() + text.size())
    cursor.error(column, name, fmt::format("'{}' is not an integer", excerpt(text)));
  return value;
}

inline OptionId parse_option(const Cursor& cursor, std::size_t column, std::string_view name, std::string_view text) {
  auto value = parse_integer(cursor, column, name, text);
  if (value < 0 || value > std::numeric_limits<OptionId>::max())
    cursor.error(column, name, fmt::format("option id {} is not an integer >= 0", value));
  return static_cast<OptionId>(value);
}

inline bool parse_flag(const Cursor& cursor, std::size_t column, std::string_view name, std::string_view text) {
  if (text == "0") return false;
  if (text == "1") return true;
  cursor.error(column, name, fmt::format("'{}' is not a flag; expected 0 or 1", excerpt(text)));
}

// Walks the fields of one data line, reporting ragged rows. The callback gets the rest of the line
// from the field's first character and returns the field's length, so that a number is scanned once.
template <typename OnField>
void for_each_field(const Cursor& cursor, std::string_view line, std::size_t expected, OnField&& on_field) {
  std::size_t start = 0;
  for (std::size_t c = 0; c < expected; ++c) {
    const bool last = c + 1 == expected;
    if (start > line.size()) cursor.error(c + 1, "", fmt::format("ragged row: {} fields, the header has {}", c, expected));
    std::size_t end = start + on_field(c, line.substr(start));
    if (end < line.size() && line[end] != ',') end = start + field_length(line.substr(start));  // callback stopped early
    if (last && end < line.size()) {
      std::size_t fields = expected + 1;
      for (std::size_t p = end + 1; p < line.size(); ++p) fields += line[p] == ',';
      cursor.error(expected, "", fmt::format("ragged row: {} fields, the header has {}", fields, expected));
    }
    if (!last && end >= line.size())
      cursor.error(c + 1, "", fmt::format("ragged row: {} fields, the header has {}", c + 1, expected));
    start = end + 1;
  }
}

// A whole file's bytes, memory-mapped read-only where the system allows it: reading a large table
// through a std::string costs a zero-fill and a copy that can cost more than parsing it.
class FileText {
public:
  explicit FileText(const std::filesystem::path& path) {
#if DPA_MMAP_FILES
    const dpa::detail::RegularFile file(path);  // refuses a FIFO, device or folder without blocking
    size_ = file.size();
    if (size_ > 0) {
#ifdef MAP_POPULATE
      constexpr int flags = MAP_PRIVATE | MAP_POPULATE;  // Linux: read it in now, not page by page
#else
      constexpr int flags = MAP_PRIVATE;
#endif
      void* p = ::mmap(nullptr, size_, PROT_READ, flags, file.descriptor(), 0);
      if (p == MAP_FAILED) fail("{}: cannot map the file into memory", path.string());
      data_ = static_cast<const char*>(p);
    }
#else
    text_ = dpa::detail::read_regular_file(path);
    data_ = text_.data();
    size_ = text_.size();
#endif
  }
  FileText(const FileText&) = delete;
  FileText& operator=(const FileText&) = delete;
  ~FileText() {
#if DPA_MMAP_FILES
    if (data_) ::munmap(const_cast<char*>(data_), size_);
#endif
  }
  std::string_view view() const { return {data_ ? data_ : "", size_}; }

private:
  const char* data_ = nullptr;
  std::size_t size_ = 0;
#if !DPA_MMAP_FILES
  std::string text_;
#endif
};

using dpa::detail::write_file_atomically;

// Appends the shortest text that reads back to the same double (std::to_chars round-trips exactly).
inline void append_double(std::string& out, double value) {
  char buffer[32];
  auto [ptr, ec] = std::to_chars(buffer, buffer + sizeof buffer, value);
  out.append(buffer, ptr);
}

template <typename Integer>
void append_integer(std::string& out, Integer value) {
  char buffer[24];
  auto [ptr, ec] = std::to_chars(buffer, buffer + sizeof buffer, value);
  out.append(buffer, ptr);
}

}  // namespace detail

// Parses a transitions table held in memory; `source` names it in messages (usually the file path).
inline TransitionData parse_transitions(std::string_view text, const std::string& source,
                                        Scalar mask_tolerance = default_mask_tolerance) {
  using detail::Field;
  detail::Cursor cursor(text, source);
  auto header = detail::parse_header(cursor, true);
  const auto n = static_cast<Index>(header.state_dim);
  TransitionData data(n, mask_tolerance);
  data.reserve(detail::estimated_rows(text));
  State s(n), s_next(n), s_next_before(n);
  std::vector<OptionId> next_options;
  // A row's start state is mostly the row before's next state: a state field whose text equals that
  // next state's field takes its value instead of being parsed again.
  std::vector<std::string_view> next_text(static_cast<std::size_t>(n)), next_text_before(static_cast<std::size_t>(n));
  while (auto line = cursor.next_line()) {
    if (line->empty()) {
      if (cursor.next_line()) cursor.error(0, "", "empty line inside the table");
      break;
    }
    OptionId option = 0;
    Scalar reward = 0;
    std::int64_t episode = 0;
    bool done = false, goal = false;
    next_options.clear();
    detail::for_each_field(cursor, *line, header.columns.size(), [&](std::size_t c, std::string_view rest) -> std::size_t {
      const auto& column = header.columns[c];
      if (column.field == Field::state) {
        const std::string_view before = next_text_before[static_cast<std::size_t>(column.index)];
        if (!before.empty() && rest.starts_with(before) && (rest.size() == before.size() || rest[before.size()] == ',')) {
          s(column.index) = s_next_before(column.index);
          return before.size();
        }
        return detail::parse_double_field(cursor, c + 1, column.name, rest, s(column.index));
      }
      if (column.field == Field::next_state) {
        const std::size_t length = detail::parse_double_field(cursor, c + 1, column.name, rest, s_next(column.index));
        next_text[static_cast<std::size_t>(column.index)] = rest.substr(0, length);
        return length;
      }
      const auto length = detail::field_length(rest);
      const auto value = rest.substr(0, length);
      switch (column.field) {
        case Field::option: option = detail::parse_option(cursor, c + 1, column.name, value); break;
        case Field::episode: episode = detail::parse_integer(cursor, c + 1, column.name, value); break;
        case Field::reward: reward = detail::parse_double(cursor, c + 1, column.name, value); break;
        case Field::done: done = detail::parse_flag(cursor, c + 1, column.name, value); break;
        case Field::goal: goal = detail::parse_flag(cursor, c + 1, column.name, value); break;
        case Field::next_options: {
          std::size_t start = 0;
          while (start < value.size()) {
            std::size_t end = value.find(' ', start);
            if (end == std::string_view::npos) end = value.size();
            if (end > start) next_options.push_back(detail::parse_option(cursor, c + 1, column.name, value.substr(start, end - start)));
            start = end + 1;
          }
          break;
        }
        case Field::feasible:
        case Field::state:
        case Field::next_state: break;  // not a transitions column / parsed above
      }
      return length;
    });
    data.append(option, s, s_next, reward, episode, done, goal, next_options);
    std::swap(next_text, next_text_before);
    s_next_before = s_next;
  }
  return data;
}

inline InitiationData parse_initiation(std::string_view text, const std::string& source) {
  using detail::Field;
  detail::Cursor cursor(text, source);
  auto header = detail::parse_header(cursor, false);
  const auto n = static_cast<Index>(header.state_dim);
  InitiationData data(n);
  data.reserve(detail::estimated_rows(text));
  State s(n);
  // Rows come in runs that ask about one state for every option: a state field whose text equals the
  // same column's in the row before (as parsed without a fault) keeps that value instead of being parsed again.
  std::vector<std::string_view> previous(header.columns.size());
  while (auto line = cursor.next_line()) {
    if (line->empty()) {
      if (cursor.next_line()) cursor.error(0, "", "empty line inside the table");
      break;
    }
    OptionId option = 0;
    bool feasible = false;
    detail::for_each_field(cursor, *line, header.columns.size(), [&](std::size_t c, std::string_view rest) -> std::size_t {
      const auto& column = header.columns[c];
      if (column.field == Field::state) {
        const std::string_view before = previous[c];
        if (!before.empty() && rest.starts_with(before) && (rest.size() == before.size() || rest[before.size()] == ','))
          return before.size();  // s(column.index) still holds its value
        const std::size_t length = detail::parse_double_field(cursor, c + 1, column.name, rest, s(column.index));
        previous[c] = rest.substr(0, length);
        return length;
      }
      const auto length = detail::field_length(rest);
      const auto value = rest.substr(0, length);
      switch (column.field) {
        case Field::option: option = detail::parse_option(cursor, c + 1, column.name, value); break;
        case Field::feasible: feasible = detail::parse_flag(cursor, c + 1, column.name, value); break;
        default: break;  // the header admits no other column here
      }
      return length;
    });
    data.append(s, option, feasible);
  }
  return data;
}

inline TransitionData read_transitions(const std::filesystem::path& path, Scalar mask_tolerance = default_mask_tolerance) {
  detail::FileText text(path);
  return parse_transitions(text.view(), path.string(), mask_tolerance);
}

inline InitiationData read_initiation(const std::filesystem::path& path) {
  detail::FileText text(path);
  return parse_initiation(text.view(), path.string());
}

// Both tables of one dataset, read and checked against each other.
struct Dataset {
  TransitionData transitions;
  InitiationData initiation;
};

// Checks what the two tables must agree on: the state dimension, and that every option the
// transitions mention (executed or in O') has initiation rows. An option with initiation rows and no
// transitions is legal: it was known but never ran.
inline void check_consistent(const TransitionData& transitions, const InitiationData& initiation,
                             const std::string& transitions_name, const std::string& initiation_name) {
  if (transitions.state_dim() != initiation.state_dim())
    fail("{}: state dimension {} differs from {} in {}", transitions_name, transitions.state_dim(),
         initiation.state_dim(), initiation_name);
  auto known = initiation.option_ids();
  auto check = [&](OptionId option, Index row, const char* what) {
    if (!std::binary_search(known.begin(), known.end(), option))
      fail("{}:{} (column '{}'): option id {} does not appear in {}", transitions_name, row + 2, what, option,
           initiation_name);
  };
  for (Index row = 0; row < transitions.size(); ++row) {
    check(transitions.option(row), row, "option");
    for (auto o : transitions.next_options(row)) check(o, row, "next_options");
  }
}

inline Dataset read_dataset(const std::filesystem::path& transitions_path, const std::filesystem::path& initiation_path,
                            Scalar mask_tolerance = default_mask_tolerance) {
  Dataset dataset{read_transitions(transitions_path, mask_tolerance), read_initiation(initiation_path)};
  check_consistent(dataset.transitions, dataset.initiation, transitions_path.string(), initiation_path.string());
  return dataset;
}

// The text of a transitions table: episode,option,reward,done,goal,s_*,next_s_*[,next_options].
inline std::string format_transitions(const TransitionData& data) {
  std::string out = "episode,option,reward,done,goal";
  const Index n = data.state_dim();
  for (Index k = 0; k < n; ++k) out += fmt::format(",s_{}", k);
  for (Index k = 0; k < n; ++k) out += fmt::format(",next_s_{}", k);
  const bool with_next = data.has_next_options();
  if (with_next) out += ",next_options";
  out += '\n';
  out.reserve(static_cast<std::size_t>(data.size() * (2 * n + 5) * 12));
  for (Index i = 0; i < data.size(); ++i) {
    detail::append_integer(out, data.episode(i));
    out += ',';
    detail::append_integer(out, data.option(i));
    out += ',';
    detail::append_double(out, data.reward(i));
    out += data.done(i) ? ",1" : ",0";
    out += data.goal(i) ? ",1" : ",0";
    for (Index k = 0; k < n; ++k) {
      out += ',';
      detail::append_double(out, data.state(i)(k));
    }
    for (Index k = 0; k < n; ++k) {
      out += ',';
      detail::append_double(out, data.next_state(i)(k));
    }
    if (with_next) {
      out += ',';
      bool first = true;
      for (auto o : data.next_options(i)) {
        if (!first) out += ' ';
        first = false;
        detail::append_integer(out, o);
      }
    }
    out += '\n';
  }
  return out;
}

inline std::string format_initiation(const InitiationData& data) {
  std::string out = "option,feasible";
  const Index n = data.state_dim();
  for (Index k = 0; k < n; ++k) out += fmt::format(",s_{}", k);
  out += '\n';
  out.reserve(static_cast<std::size_t>(data.size() * (n + 2) * 12));
  for (Index i = 0; i < data.size(); ++i) {
    detail::append_integer(out, data.option(i));
    out += data.feasible(i) ? ",1" : ",0";
    for (Index k = 0; k < n; ++k) {
      out += ',';
      detail::append_double(out, data.state(i)(k));
    }
    out += '\n';
  }
  return out;
}

inline void write_transitions(const TransitionData& data, const std::filesystem::path& path) {
  detail::write_file_atomically(path, format_transitions(data));
}

inline void write_initiation(const InitiationData& data, const std::filesystem::path& path) {
  detail::write_file_atomically(path, format_initiation(data));
}

}  // namespace dpa::csv
