// Reading and writing the dataset interchange format (the published Treasure Game dataset's; columns in the README):
// a transitions table and an initiation table, comma-separated, one header line.
// Reading is one pass, over text in memory or over a file read a chunk at a time, std::from_chars per
// field and no per-row allocation; every fault is a dpa::Error naming the file, the line and the column.
#pragma once

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <limits>
#include <optional>
#include <set>
#include <span>
#include <string>
#include <string_view>
#include <system_error>
#include <vector>

#include "dpa/core/dataset.hpp"
#include "dpa/core/error.hpp"
#include "dpa/core/types.hpp"
#include "dpa/detail/atomic_file.hpp"
#include "dpa/detail/regular_file.hpp"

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

// How much of a file the reader holds at a time: large enough that reads are few, small enough to
// stay in cache and to reuse the same pages (a whole table in memory would fault in every page).
inline constexpr std::size_t read_chunk_bytes = std::size_t{1} << 18;

// Splits the text into lines on the fly, keeping line numbers for messages. The text is either all in
// memory or read from a file a chunk at a time into one buffer, which grows only for a longer line.
class Cursor {
public:
  Cursor(std::string_view text, std::string source) : text_(text), source_(std::move(source)) { skip_bom(); }
  Cursor(dpa::detail::RegularFile& file, std::string source, std::size_t chunk_bytes = read_chunk_bytes)
      : file_(&file), buffer_(std::max(chunk_bytes, utf8_bom.size())), source_(std::move(source)) {
    refill();
    skip_bom();
  }

  const std::string& source() const { return source_; }
  std::size_t line_number() const { return line_; }

  // The next line without its terminator, valid until the next call; nullopt at the end. A last
  // empty line is the end.
  std::optional<std::string_view> next_line() {
    std::size_t end = text_.find('\n', pos_);
    while (end == std::string_view::npos) {
      const std::size_t scanned = text_.size() - std::min(pos_, text_.size());
      if (!refill()) break;
      end = text_.find('\n', scanned);
    }
    if (pos_ >= text_.size()) return std::nullopt;
    if (end == std::string_view::npos) end = text_.size();
    std::string_view line = text_.substr(pos_, end - pos_);
    if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
    pos_ = end + 1;
    ++line_;
    return line;
  }

  // An estimate of the row count from the text's whole size and the next line's length, to reserve
  // storage without a pass over the text (too many rows reserved cost no page faults, only addresses).
  Index estimated_rows(std::size_t text_bytes) const {
    const auto end = text_.find('\n', pos_);
    if (end == std::string_view::npos) return 1;
    const auto row_bytes = std::max<std::size_t>(end + 1 - pos_, 8);
    return static_cast<Index>(text_bytes / row_bytes * 5 / 4 + 16);
  }

  [[noreturn]] void error(std::size_t column, std::string_view column_name, const std::string& what) const {
    if (column_name.empty()) fail("{}:{}: {}", source_, line_, what);
    fail("{}:{}:{} (column '{}'): {}", source_, line_, column, excerpt(column_name), what);
  }

private:
  void skip_bom() {
    if (text_.starts_with(utf8_bom)) pos_ = utf8_bom.size();
  }

  // Moves the unread rest of the buffer to its front and fills the buffer after it from the file;
  // false when nothing more was read.
  bool refill() {
    if (!file_) return false;
    const std::size_t rest = text_.size() - std::min(pos_, text_.size());
    std::memmove(buffer_.data(), buffer_.data() + (text_.size() - rest), rest);
    if (rest == buffer_.size()) buffer_.resize(2 * buffer_.size());  // a line longer than the buffer
    std::size_t used = rest;
    while (used < buffer_.size()) {
      const std::size_t n = file_->read_some(buffer_.data() + used, buffer_.size() - used);
      if (n == 0) break;
      used += n;
    }
    text_ = std::string_view(buffer_.data(), used);
    pos_ = 0;
    return used > rest;
  }

  std::string_view text_;
  dpa::detail::RegularFile* file_ = nullptr;  // none: text_ is the whole text
  std::vector<char> buffer_;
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

struct Header {
  std::vector<Column> columns;
  int state_dim = 0;
  // The column of s_0 when s_0 ... s_{n-1} stand side by side in that order (then a row's state can
  // be compared as one run of text), else none.
  std::size_t state_run = std::string_view::npos;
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
  auto is_state = [&](std::size_t c, int k) {
    return c < header.columns.size() && header.columns[c].field == Field::state && header.columns[c].index == k;
  };
  std::size_t first = 0;
  while (!is_state(first, 0)) ++first;  // s_0 is there (checked above)
  int k = 1;
  while (k < header.state_dim && is_state(first + static_cast<std::size_t>(k), k)) ++k;
  if (k == header.state_dim) header.state_run = first;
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
  if (text.size() == 1 && (text[0] == '0' || text[0] == '1')) return text[0] == '1';
  cursor.error(column, name, fmt::format("'{}' is not a flag; expected 0 or 1", excerpt(text)));
}

// True if `rest` begins with the whole field or run of fields `text` (not empty): a comma or the end
// of the line follows it.
inline bool starts_with_fields(std::string_view rest, std::string_view text) {
  return !text.empty() && rest.starts_with(text) && (rest.size() == text.size() || rest[text.size()] == ',');
}

// The fields of one state as a row spells them, s_0 ... s_{n-1} joined by commas, kept for the next
// row: a field (or, with the state columns side by side, the whole run) spelt the same has the same value.
class StateText {
public:
  explicit StateText(std::size_t dim) : fields_(dim) {}
  StateText(const StateText&) = delete;  // the fields point into the text
  StateText& operator=(const StateText&) = delete;

  std::string_view run() const { return text_; }
  std::string_view field(std::size_t k) const { return fields_[k]; }  // empty until a state has been read
  const std::vector<std::string_view>& fields() const { return fields_; }

  // Keeps a copy of these fields (the row's line does not outlive the next line read).
  void assign(std::span<const std::string_view> fields) {
    text_.clear();
    for (std::size_t k = 0; k < fields.size(); ++k) {
      if (k > 0) text_ += ',';
      text_ += fields[k];
    }
    std::size_t start = 0;  // the views are taken once the text has stopped growing
    for (std::size_t k = 0; k < fields.size(); ++k) {
      fields_[k] = std::string_view(text_).substr(start, fields[k].size());
      start += fields[k].size() + 1;
    }
  }

private:
  std::string text_;
  std::vector<std::string_view> fields_;
};

// What a field callback consumed: characters up to a comma or the end of the line, and columns (a
// repeated run of state columns is taken in one step).
struct Taken {
  std::size_t length;
  std::size_t columns = 1;
};

// Walks the fields of one data line, reporting ragged rows. The callback gets the column and the rest
// of the line from the field's first character and says what it took, so that a number is scanned once.
template <typename OnField>
void for_each_field(const Cursor& cursor, std::string_view line, std::size_t expected, OnField&& on_field) {
  std::size_t start = 0;
  for (std::size_t c = 0; c < expected;) {
    if (start > line.size()) cursor.error(c + 1, "", fmt::format("ragged row: {} fields, the header has {}", c, expected));
    const Taken taken = on_field(c, line.substr(start));
    c += taken.columns;  // the fields read so far
    const std::size_t end = start + taken.length;
    if (c == expected && end < line.size()) {
      std::size_t fields = expected + 1;
      for (std::size_t p = end + 1; p < line.size(); ++p) fields += line[p] == ',';
      cursor.error(expected, "", fmt::format("ragged row: {} fields, the header has {}", fields, expected));
    }
    if (c < expected && end >= line.size()) cursor.error(c, "", fmt::format("ragged row: {} fields, the header has {}", c, expected));
    start = end + 1;
  }
}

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

// Reads a transitions table from `cursor`; `text_bytes`, the whole text's size, sizes the storage.
inline TransitionData read_transition_rows(Cursor& cursor, std::size_t text_bytes, Scalar mask_tolerance) {
  auto header = parse_header(cursor, true);
  const auto n = static_cast<Index>(header.state_dim);
  const auto dim = static_cast<std::size_t>(n);
  TransitionData data(n, mask_tolerance);
  data.reserve(cursor.estimated_rows(text_bytes));
  State s(n), s_next(n), s_next_before(n);
  std::vector<OptionId> next_options;
  // A row's start state is mostly the row before's next state, and most of its next state's fields
  // are its own start state's: a field spelt as the one it would repeat takes that value unparsed.
  StateText next_before(dim);
  std::vector<std::string_view> state_text(dim), next_text(dim);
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
    std::fill(state_text.begin(), state_text.end(), std::string_view{});  // none of this row's read yet
    for_each_field(cursor, *line, header.columns.size(), [&](std::size_t c, std::string_view rest) -> Taken {
      const auto& column = header.columns[c];
      const auto k = static_cast<std::size_t>(column.index);
      if (c == header.state_run && starts_with_fields(rest, next_before.run())) {
        s = s_next_before;
        state_text = next_before.fields();
        return {next_before.run().size(), dim};
      }
      if (column.field == Field::state) {
        std::size_t length = 0;
        if (starts_with_fields(rest, next_before.field(k))) {
          s(column.index) = s_next_before(column.index);
          length = next_before.field(k).size();
        } else {
          length = parse_double_field(cursor, c + 1, column.name, rest, s(column.index));
        }
        state_text[k] = rest.substr(0, length);
        return {length};
      }
      if (column.field == Field::next_state) {
        std::size_t length = 0;
        if (starts_with_fields(rest, state_text[k])) {
          s_next(column.index) = s(column.index);
          length = state_text[k].size();
        } else {
          length = parse_double_field(cursor, c + 1, column.name, rest, s_next(column.index));
        }
        next_text[k] = rest.substr(0, length);
        return {length};
      }
      const auto length = field_length(rest);
      const auto value = rest.substr(0, length);
      switch (column.field) {
        case Field::option: option = parse_option(cursor, c + 1, column.name, value); break;
        case Field::episode: episode = parse_integer(cursor, c + 1, column.name, value); break;
        case Field::reward: reward = parse_double(cursor, c + 1, column.name, value); break;
        case Field::done: done = parse_flag(cursor, c + 1, column.name, value); break;
        case Field::goal: goal = parse_flag(cursor, c + 1, column.name, value); break;
        case Field::next_options: {
          std::size_t start = 0;
          while (start < value.size()) {
            std::size_t end = value.find(' ', start);
            if (end == std::string_view::npos) end = value.size();
            if (end > start) next_options.push_back(parse_option(cursor, c + 1, column.name, value.substr(start, end - start)));
            start = end + 1;
          }
          break;
        }
        case Field::feasible:
        case Field::state:
        case Field::next_state: break;  // not a transitions column / parsed above
      }
      return {length};
    });
    data.append(option, s, s_next, reward, episode, done, goal, next_options);
    next_before.assign(next_text);
    s_next_before = s_next;
  }
  return data;
}

// Reads an initiation table from `cursor`; `text_bytes`, the whole text's size, sizes the storage.
inline InitiationData read_initiation_rows(Cursor& cursor, std::size_t text_bytes) {
  auto header = parse_header(cursor, false);
  const auto n = static_cast<Index>(header.state_dim);
  const auto dim = static_cast<std::size_t>(n);
  InitiationData data(n);
  data.reserve(cursor.estimated_rows(text_bytes));
  State s(n);
  // Rows come in runs that ask about one state for every option, and a new run's state differs from
  // the last in a few fields: a field (or the whole run of them) spelt as the row before's keeps its value.
  StateText before(dim);
  std::vector<std::string_view> state_text(dim);
  while (auto line = cursor.next_line()) {
    if (line->empty()) {
      if (cursor.next_line()) cursor.error(0, "", "empty line inside the table");
      break;
    }
    OptionId option = 0;
    bool feasible = false;
    bool state_read = false;  // some state field of this row was read, not taken as a whole run
    for_each_field(cursor, *line, header.columns.size(), [&](std::size_t c, std::string_view rest) -> Taken {
      const auto& column = header.columns[c];
      if (c == header.state_run && starts_with_fields(rest, before.run()))
        return {before.run().size(), dim};  // s still holds the row before's state
      if (column.field == Field::state) {
        const auto k = static_cast<std::size_t>(column.index);
        std::size_t length = before.field(k).size();
        if (!starts_with_fields(rest, before.field(k)))  // else s(k) still holds its value
          length = parse_double_field(cursor, c + 1, column.name, rest, s(column.index));
        state_text[k] = rest.substr(0, length);
        state_read = true;
        return {length};
      }
      const auto length = field_length(rest);
      const auto value = rest.substr(0, length);
      switch (column.field) {
        case Field::option: option = parse_option(cursor, c + 1, column.name, value); break;
        case Field::feasible: feasible = parse_flag(cursor, c + 1, column.name, value); break;
        default: break;  // the header admits no other column here
      }
      return {length};
    });
    if (state_read) before.assign(state_text);
    data.append(s, option, feasible);
  }
  return data;
}

}  // namespace detail

// Parses a transitions table held in memory; `source` names it in messages (usually the file path).
inline TransitionData parse_transitions(std::string_view text, const std::string& source,
                                        Scalar mask_tolerance = default_mask_tolerance) {
  detail::Cursor cursor(text, source);
  return detail::read_transition_rows(cursor, text.size(), mask_tolerance);
}

inline InitiationData parse_initiation(std::string_view text, const std::string& source) {
  detail::Cursor cursor(text, source);
  return detail::read_initiation_rows(cursor, text.size());
}

// Reading a file goes through a buffer of a few hundred kilobytes, not a copy or mapping of the file.
inline TransitionData read_transitions(const std::filesystem::path& path, Scalar mask_tolerance = default_mask_tolerance) {
  dpa::detail::RegularFile file(path);  // refuses a FIFO, device or folder without blocking
  detail::Cursor cursor(file, path.string());
  return detail::read_transition_rows(cursor, file.size(), mask_tolerance);
}

inline InitiationData read_initiation(const std::filesystem::path& path) {
  dpa::detail::RegularFile file(path);
  detail::Cursor cursor(file, path.string());
  return detail::read_initiation_rows(cursor, file.size());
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
