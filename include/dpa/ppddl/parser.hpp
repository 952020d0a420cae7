// The PPDDL parser: reads the propositional subset that dpa's writer and the skills-to-symbols
// reference emit, in any case and whitespace. Everything outside that subset (types, parameters,
// quantifiers, conditional effects, fluents, ...) is refused with a dpa::Error naming the construct,
// the line and the column, so that a model is never silently mis-read.
#pragma once

#include <algorithm>
#include <array>
#include <charconv>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <exception>
#include <filesystem>
#include <iterator>
#include <map>
#include <memory>
#include <memory_resource>
#include <optional>
#include <set>
#include <span>
#include <string>
#include <string_view>
#include <system_error>
#include <type_traits>
#include <unordered_set>
#include <vector>

#include <fmt/format.h>

#include "dpa/core/error.hpp"
#include "dpa/detail/regular_file.hpp"
#include "dpa/ppddl/ast.hpp"

namespace dpa::ppddl::detail {

// Where a fault is, as a message names it: "action 'NAME'", "action 'NAME', :effect" or a section
// ("':goal'"). Formatted only when a message is built, not once per action parsed.
struct Context {
  std::string_view action;  // the action's name; empty outside an action
  std::string_view part;    // ":precondition", ":effect" or a section; empty for the whole action
};

}  // namespace dpa::ppddl::detail

template <>
struct fmt::formatter<dpa::ppddl::detail::Context> {
  constexpr auto parse(format_parse_context& ctx) { return ctx.begin(); }
  auto format(const dpa::ppddl::detail::Context& c, format_context& ctx) const {
    if (c.action.empty()) return fmt::format_to(ctx.out(), "{}", c.part);
    if (c.part.empty()) return fmt::format_to(ctx.out(), "action '{}'", dpa::excerpt(c.action));
    return fmt::format_to(ctx.out(), "action '{}', {}", dpa::excerpt(c.action), c.part);
  }
};

namespace dpa::ppddl {

// Limits that keep hostile input (fuzzers, corrupt files) from exhausting the stack or memory.
inline constexpr int max_nesting_depth = 256;
inline constexpr std::size_t max_outcomes_per_action = 4096;

namespace detail {

// One node of the S-expression tree: an atom (a word or number) or a parenthesised list. The nodes
// live in the Reader's arena, each list's items contiguous (one allocation per block, not per list).
struct Node {
  bool is_list = false;
  std::string_view atom;
  std::span<const Node> items;
  std::size_t line = 0, column = 0;
};

static_assert(std::is_trivially_destructible_v<Node>, "the arena never runs destructors");

// ASCII lower case (one table lookup: names are hashed and compared by it byte by byte).
inline char lower(char c) {
  static constexpr auto table = [] {
    std::array<char, 256> t{};
    for (int i = 0; i < 256; ++i) t[i] = static_cast<char>(i >= 'A' && i <= 'Z' ? i - 'A' + 'a' : i);
    return t;
  }();
  return table[static_cast<unsigned char>(c)];
}

inline bool iequals(std::string_view a, std::string_view b) {
  if (a.size() != b.size()) return false;
  for (std::size_t i = 0; i < a.size(); ++i)
    if (a[i] != b[i] && lower(a[i]) != lower(b[i])) return false;
  return true;
}

inline std::string lowered(std::string_view s) {
  std::string out(s);
  for (auto& c : out) c = lower(c);
  return out;
}

// Hashing and equality that ignore case, so that names are looked up as the text spells them.
struct CaseInsensitiveHash {
  std::size_t operator()(std::string_view s) const {
    std::uint64_t h = 14695981039346656037u;  // FNV-1a over the lower-cased bytes
    for (char c : s) h = (h ^ static_cast<unsigned char>(lower(c))) * 1099511628211u;
    return static_cast<std::size_t>(h);
  }
};
struct CaseInsensitiveEqual {
  bool operator()(std::string_view a, std::string_view b) const { return iequals(a, b); }
};

// Names as first spelt (views into the text or the domain), found in any case: the predicates
// declared, the actions defined.
using NameSet = std::unordered_set<std::string_view, CaseInsensitiveHash, CaseInsensitiveEqual>;

class Reader {
public:
  Reader(std::string_view text, std::string source) : text_(text), source_(std::move(source)) {
    // A UTF-8 byte order mark (some editors write one) is not part of the text; columns start after it.
    if (text_.starts_with("\xEF\xBB\xBF")) pos_ = line_start_ = 3;
  }
  Reader(const Reader&) = delete;
  Reader& operator=(const Reader&) = delete;

  [[noreturn]] void error(std::size_t line, std::size_t column, const std::string& what) const {
    fail("{}:{}:{}: {}", source_, line, column, printable(what));
  }

  // Messages quote the input; bytes a terminal would mangle (a NUL, escape codes) print as \xHH.
  static std::string printable(std::string_view text) {
    std::string out;
    out.reserve(text.size());
    for (char c : text) {
      auto u = static_cast<unsigned char>(c);
      if (u < 0x20 || u >= 0x7f)
        out += fmt::format("\\x{:02x}", u);
      else
        out += c;
    }
    return out;
  }
  [[noreturn]] void error(const Node& at, const std::string& what) const { error(at.line, at.column, what); }

  // Reads the whole text as one top-level list; refuses unbalanced parentheses, stray text around it
  // and nesting beyond max_nesting_depth (iterative, so the depth limit is the only stack bound).
  // Each item goes out as it closes, the first `header_items` together to on_header (as the top
  // list's items, fewer if the list has fewer), each later one to on_item, and is dropped after:
  // memory holds one item, not the file. A dpa::Error from them waits until the whole text has read
  // well, so that a syntax fault comes first, as before. Returns the top list without its items.
  template <typename OnHeader, typename OnItem>
  Node read_top(std::string_view expected, std::size_t header_items, OnHeader on_header, OnItem on_item) {
    std::vector<Node> pending;        // the items of the open lists, innermost last
    std::vector<std::size_t> opened;  // per open list: its node's position in `pending`
    std::optional<Node> top;
    std::size_t top_items = 0;       // the top list's items read so far
    std::exception_ptr first_fault;  // the first fault on_header or on_item found
    auto interpret = [&](auto&& call) {
      if (first_fault) return;  // interpreting stops at the first fault; reading goes on
      try {
        call();
      } catch (const Error&) {
        first_fault = std::current_exception();
      }
    };
    auto header = [&] {  // the top list holding the items kept after it in `pending`
      Node list = pending.front();
      list.items = std::span<const Node>(pending).subspan(1);
      return list;
    };
    // An item of the top list is complete, last in `pending` (after the top list and the header so far).
    auto item_read = [&] {
      if (++top_items < header_items) return;
      if (top_items == header_items)
        interpret([&] { on_header(header()); });
      else
        interpret([&] { on_item(pending.back()); });
      pending.resize(1);
      arena_.release();
    };
    while (true) {
      skip_space_and_comments();
      if (pos_ >= text_.size()) break;
      const char c = text_[pos_];
      const std::size_t line = line_, column = pos_ - line_start_ + 1;
      if (c == '(') {
        if (top) error(line, column, fmt::format("unexpected text after the end of the {}", expected));
        if (opened.size() >= static_cast<std::size_t>(max_nesting_depth))
          error(line, column, fmt::format("nesting deeper than {} levels", max_nesting_depth));
        opened.push_back(pending.size());
        Node& node = pending.emplace_back();
        node.is_list = true;
        node.line = line;
        node.column = column;
        ++pos_;
      } else if (c == ')') {
        if (opened.empty()) error(line, column, "unbalanced ')': no '(' is open here");
        ++pos_;
        const std::size_t at = opened.back();
        opened.pop_back();
        if (opened.empty()) {  // the top list: its items are out already, bar a short header
          if (top_items < header_items) interpret([&] { on_header(header()); });
          top = pending.front();
          pending.clear();
          arena_.release();
          continue;
        }
        Node& list = pending[at];
        const std::size_t n = pending.size() - at - 1;
        if (n > 0) {
          auto* block = static_cast<Node*>(arena_.allocate(n * sizeof(Node), alignof(Node)));
          std::uninitialized_copy(pending.begin() + static_cast<std::ptrdiff_t>(at + 1), pending.end(), block);
          list.items = std::span<const Node>(block, n);
        }
        pending.resize(at + 1);
        if (opened.size() == 1) item_read();
      } else {
        const std::size_t start = pos_;
        pos_ = atom_end(pos_);  // no line break inside an atom
        const std::string_view atom = text_.substr(start, pos_ - start);
        if (opened.empty()) {
          if (top) error(line, column, fmt::format("unexpected text '{}' after the end of the {}", excerpt(atom), expected));
          error(line, column, fmt::format("expected '(' to open the {}, found '{}'", expected, excerpt(atom)));
        }
        Node& node = pending.emplace_back();
        node.atom = atom;
        node.line = line;
        node.column = column;
        if (opened.size() == 1) item_read();
      }
    }
    if (!opened.empty())
      error(line_, pos_ - line_start_ + 1,
            fmt::format("unexpected end of input (truncated file?): the '(' opened at line {}, column {} is not closed",
                        pending[opened.back()].line, pending[opened.back()].column));
    if (!top) error(line_, pos_ - line_start_ + 1, fmt::format("the input is empty; expected a {}", expected));
    if (first_fault) std::rethrow_exception(first_fault);
    return *top;
  }

private:
  // What a byte is to the reader (one table lookup per byte). All but `atom` end an atom.
  enum class Byte : std::uint8_t { atom, space, newline, comment, paren };
  static Byte byte_kind(char c) {
    static constexpr auto table = [] {
      std::array<Byte, 256> t{};
      for (unsigned char d : {' ', '\t', '\r', '\f', '\v'}) t[d] = Byte::space;
      t['\n'] = Byte::newline;
      t[';'] = Byte::comment;
      t['('] = t[')'] = Byte::paren;
      return t;
    }();
    return table[static_cast<unsigned char>(c)];
  }
  // Where the atom starting at `from` ends. The scans keep their position in locals: a byte read
  // through a char may alias the members, so a loop over pos_ would store it at every byte.
  std::size_t atom_end(std::size_t from) const {
    std::size_t pos = from;
    while (pos < text_.size() && byte_kind(text_[pos]) == Byte::atom) ++pos;
    return pos;
  }
  void skip_space_and_comments() {
    std::size_t pos = pos_;
    while (pos < text_.size()) {
      const Byte b = byte_kind(text_[pos]);
      if (b == Byte::space) {
        ++pos;
      } else if (b == Byte::newline) {
        ++pos;
        ++line_;
        line_start_ = pos;
      } else if (b == Byte::comment) {
        while (pos < text_.size() && text_[pos] != '\n') ++pos;
      } else {
        break;
      }
    }
    pos_ = pos;
  }

  std::string_view text_;
  std::string source_;
  std::size_t pos_ = 0, line_ = 1, line_start_ = 0;  // a column is pos_ - line_start_ + 1
  // The nodes of the item being read, each list's items one block (Node is trivially destructible).
  // Released after each item, so a first block of its own serves a usual item without the heap.
  static constexpr std::size_t first_block_size = 16 * 1024;
  std::unique_ptr<std::byte[]> first_block_ = std::make_unique_for_overwrite<std::byte[]>(first_block_size);
  std::pmr::monotonic_buffer_resource arena_{first_block_.get(), first_block_size};
};

// What a head word means, for messages that name a construct outside the subset.
inline std::optional<std::string> unsupported_construct(std::string_view head) {
  static const std::map<std::string, std::string, std::less<>> known = {
      {"or", "disjunctive conditions ('or')"},
      {"imply", "implications ('imply')"},
      {"exists", "existential quantifiers ('exists')"},
      {"forall", "universal quantifiers ('forall')"},
      {"when", "conditional effects ('when')"},
      {"=", "equality or numeric comparison ('=')"},
      {"<", "numeric comparisons ('<')"},
      {">", "numeric comparisons ('>')"},
      {"<=", "numeric comparisons ('<=')"},
      {">=", "numeric comparisons ('>=')"},
      {"assign", "numeric assignment ('assign')"},
      {"scale-up", "numeric effects ('scale-up')"},
      {"scale-down", "numeric effects ('scale-down')"},
      {"oneof", "non-deterministic effects ('oneof')"},
  };
  auto it = known.find(lowered(head));
  if (it == known.end()) return std::nullopt;
  return it->second;
}

class Interpreter {
public:
  explicit Interpreter(const Reader& reader) : reader_(reader) {}

  [[noreturn]] void error(const Node& at, const std::string& what) const { reader_.error(at, what); }

  std::string_view head(const Node& list) const {
    if (list.items.empty() || list.items.front().is_list) return {};
    return list.items.front().atom;
  }

  std::string name(const Node& node, std::string_view what) const {
    if (node.is_list) error(node, fmt::format("expected the {}, found a list", what));
    if (!node.atom.empty() && node.atom.front() == '?')
      error(node, fmt::format("{}: variables ('{}') are not supported; dpa reads propositional PPDDL", what, excerpt(node.atom)));
    if (!is_name(node.atom)) error(node, fmt::format("'{}' is not a valid {}", excerpt(node.atom), what));
    return std::string(node.atom);
  }

  // (define (<kind> NAME) ...): returns the name and checks the head.
  std::string define_header(const Node& top, std::string_view kind) const {
    if (!iequals(head(top), "define")) error(top, fmt::format("expected '(define ({} ...)', found '({}'", kind, excerpt(head(top))));
    if (top.items.size() < 2 || !top.items[1].is_list) error(top, fmt::format("'define' needs '({} NAME)' next", kind));
    const Node& header = top.items[1];
    if (!iequals(head(header), kind))
      error(header, fmt::format("expected '({} NAME)', found '({}'", kind, excerpt(head(header))));
    if (header.items.size() != 2) error(header, fmt::format("'({} NAME)' takes exactly one name", kind));
    return name(header.items[1], fmt::format("{} name", kind));
  }

  // A 0-ary atom "(p)", resolved against the declared predicates when there are any.
  std::string_view atom(const Node& node, Context context) const {
    if (!node.is_list) error(node, fmt::format("{}: expected '(predicate)', found '{}'", context, excerpt(node.atom)));
    if (node.items.empty()) error(node, fmt::format("{}: empty '()' where a '(predicate)' belongs", context));
    if (node.items.front().is_list) error(node, fmt::format("{}: expected a predicate name after '('", context));
    if (predicates_ && node.items.size() == 1) {  // the common case, without building messages
      auto it = predicates_->find(node.items.front().atom);
      if (it != predicates_->end()) return *it;
    }
    if (auto what = unsupported_construct(head(node)))
      error(node, fmt::format("{}: {} are not supported", context, *what));
    if (node.items.size() > 1)
      error(node.items[1], fmt::format("{}: predicate '{}' has arguments; only 0-ary predicates are supported", context,
                                       excerpt(node.items.front().atom)));
    name(node.items.front(), "predicate name");  // refuses what is not a name
    return resolve(node.items.front().atom, node.items.front(), context);
  }

  std::string_view resolve(std::string_view p, const Node& at, Context context) const {
    if (!predicates_) return p;
    auto it = predicates_->find(p);
    if (it == predicates_->end()) error(at, fmt::format("{}: unknown predicate '{}' (not declared in :predicates)", context, excerpt(p)));
    return *it;  // the declared spelling, so that case differences never make two facts
  }

  Literal literal(const Node& node, Context context) const {
    if (node.is_list && iequals(head(node), "not")) {
      if (node.items.size() != 2) error(node, fmt::format("{}: 'not' takes exactly one atom", context));
      return {std::string(atom(node.items[1], context)), false};
    }
    return {std::string(atom(node, context)), true};
  }

  // A conjunction of literals: (and l ...), a single literal, or () / (and) for "true".
  void conjunction(const Node& node, Context context, std::vector<Literal>& out) const {
    if (node.is_list && node.items.empty()) return;
    if (node.is_list && iequals(head(node), "and")) {
      if (out.empty()) out.reserve(node.items.size() - 1);  // the outermost 'and': one literal per item, usually
      for (std::size_t i = 1; i < node.items.size(); ++i) conjunction(node.items[i], context, out);
      return;
    }
    out.push_back(literal(node, context));
  }

  // A probability: a decimal ("0.25", "1", ".5") or a fraction ("1/3").
  double probability(const Node& node) const {
    if (node.is_list) error(node, "expected a probability before each outcome of 'probabilistic', found a list");
    auto text = node.atom;
    double value = 0;
    if (auto slash = text.find('/'); slash != std::string_view::npos) {
      auto numerator = integer(text.substr(0, slash));
      auto denominator = integer(text.substr(slash + 1));
      if (!numerator || !denominator) error(node, fmt::format("'{}' is not a probability", excerpt(text)));
      if (*denominator == 0) error(node, fmt::format("probability '{}' divides by zero", excerpt(text)));
      value = static_cast<double>(*numerator) / static_cast<double>(*denominator);
    } else {
      NumberFault fault{};
      auto parsed = number(text, &fault);
      if (fault == NumberFault::out_of_range) error(node, fmt::format("probability {} is outside [0, 1]", excerpt(text)));
      if (!parsed) error(node, fmt::format("'{}' is not a probability", excerpt(text)));
      value = *parsed;
    }
    if (!(value >= 0 && value <= 1)) error(node, fmt::format("probability {} is outside [0, 1]", excerpt(text)));
    return value;
  }

  static std::optional<std::int64_t> integer(std::string_view text) {
    std::int64_t value = 0;
    auto [ptr, ec] = std::from_chars(text.data(), text.data() + text.size(), value);
    if (ec != std::errc{} || ptr != text.data() + text.size() || text.empty()) return std::nullopt;
    return value;
  }

  // Why number() found no value: not a decimal at all, or one beyond what a double holds.
  enum class NumberFault { not_a_number, out_of_range };

  static std::optional<double> number(std::string_view text, NumberFault* fault = nullptr) {
    if (fault) *fault = NumberFault::not_a_number;
    if (text.empty()) return std::nullopt;
    std::string copy(text);  // from_chars for double wants no leading '+', and ".5" must work
    if (copy.front() == '+') copy.erase(0, 1);
    if (!copy.empty() && copy.front() == '.') copy.insert(0, "0");
    if (copy.size() > 1 && copy[0] == '-' && copy[1] == '.') copy.insert(1, "0");
    double value = 0;
    auto [ptr, ec] = std::from_chars(copy.data(), copy.data() + copy.size(), value, std::chars_format::fixed);
    const bool whole = ptr == copy.data() + copy.size();
    if (fault && whole && (ec == std::errc::result_out_of_range || (ec == std::errc{} && !std::isfinite(value))))
      *fault = NumberFault::out_of_range;
    if (ec != std::errc{} || !whole || !std::isfinite(value)) return std::nullopt;
    return value;
  }

  // An effect as a complete distribution over outcomes (probabilities summing to 1, with explicit
  // "nothing happens" parts), so that 'and' can combine independent choices by their product.
  using Distribution = std::vector<Outcome>;

  // What an effect is, as effect() tells it by the head word.
  enum class Effect { not_a_list, nothing, conjunction, choice, reward, literal };

  Effect kind(const Node& node) const {
    if (!node.is_list) return Effect::not_a_list;
    if (node.items.empty()) return Effect::nothing;
    const auto h = head(node);
    if (iequals(h, "and")) return Effect::conjunction;
    if (iequals(h, "probabilistic")) return Effect::choice;
    if (iequals(h, "increase") || iequals(h, "decrease")) return Effect::reward;
    return Effect::literal;  // (p), (not (p)), or a construct that literal() names and refuses
  }

  // Appends the distribution of an effect to `out`, leaving the outcomes before it alone (so that no
  // vector is built per part of an effect).
  void effect(const Node& node, Context context, Distribution& out) const {
    switch (kind(node)) {
      case Effect::not_a_list:
        error(node, fmt::format("{}: expected an effect, found '{}'", context, excerpt(node.atom)));
      case Effect::nothing:
        out.emplace_back();
        return;
      case Effect::conjunction:
        conjunction_effect(node, context, out);
        return;
      case Effect::choice: {
        double total = branches(node, context, out);
        if (total < 1) out.push_back(Outcome{1 - total, {}, {}, std::nullopt});
        return;
      }
      case Effect::reward: {
        const double amount = reward(node, iequals(head(node), "increase"));
        out.emplace_back().reward = amount;
        return;
      }
      case Effect::literal: {
        Literal l = literal(node, context);
        Outcome& o = out.emplace_back();
        (l.positive ? o.add : o.del).push_back(std::move(l.predicate));
        return;
      }
    }
  }

  // (and e1 e2 ...), appended to `out`: the product of the parts. A literal or a reward change is added
  // to every outcome so far (a product with one certain outcome) without a distribution of its own.
  void conjunction_effect(const Node& node, Context context, Distribution& out) const {
    const std::size_t first = out.size();  // this effect's outcomes are out[first, end)
    out.emplace_back();
    for (std::size_t i = 1; i < node.items.size(); ++i) {
      const Node& item = node.items[i];
      const auto outcomes = std::span<Outcome>(out).subspan(first);
      const Effect k = kind(item);
      if (k == Effect::literal) {
        const Literal l = literal(item, context);
        for (auto& o : outcomes) (l.positive ? o.add : o.del).push_back(l.predicate);
      } else if (k == Effect::reward) {
        const double amount = reward(item, iequals(head(item), "increase"));
        for (auto& o : outcomes) o.reward = o.reward.value_or(0) + amount;
      } else {
        Distribution part;
        effect(item, context, part);
        if (part.size() == 1 && part.front().probability == 1) {
          merge_into(outcomes, part.front());
        } else {
          Distribution mixed = product(outcomes, part, item);
          out.erase(out.begin() + static_cast<std::ptrdiff_t>(first), out.end());
          out.insert(out.end(), std::make_move_iterator(mixed.begin()), std::make_move_iterator(mixed.end()));
        }
      }
    }
  }

  // The branches of (probabilistic p1 e1 p2 e2 ...), each expanded, scaled and appended to `out`;
  // returns sum of p_i.
  double branches(const Node& node, Context context, Distribution& out) const {
    if (node.items.size() < 3 || node.items.size() % 2 == 0)
      error(node, fmt::format("{}: 'probabilistic' needs pairs of a probability and an effect", context));
    const std::size_t first = out.size();  // this choice's outcomes are out[first, end)
    double total = 0;
    for (std::size_t i = 1; i + 1 < node.items.size(); i += 2) {
      double p = probability(node.items[i]);
      total += p;
      // 1e-9 absorbs the binary rounding of decimals such as 0.1 + 0.2 + 0.7; real excess is refused.
      if (total > 1 + 1e-9)
        error(node.items[i], fmt::format("{}: the probabilities of 'probabilistic' sum to {} > 1", context, total));
      const std::size_t branch = out.size();
      effect(node.items[i + 1], context, out);
      for (std::size_t k = branch; k < out.size(); ++k) out[k].probability *= p;
      check_size(out.size() - first, node);
    }
    return total;
  }

  double reward(const Node& node, bool increase) const {
    const auto& h = node.items.front().atom;
    if (node.items.size() != 3) error(node, fmt::format("'({} (reward) x)' takes a fluent and a number", h));
    const Node& fluent = node.items[1];
    if (!fluent.is_list || fluent.items.size() != 1 || fluent.items[0].is_list || !iequals(fluent.items[0].atom, "reward"))
      error(fluent, fmt::format("'{}': only the '(reward)' fluent is supported", h));
    const Node& amount = node.items[2];
    NumberFault fault = NumberFault::not_a_number;
    std::optional<double> value = amount.is_list ? std::nullopt : number(amount.atom, &fault);
    if (!value && fault == NumberFault::out_of_range)
      error(amount, fmt::format("'{}': the amount '{}' is a number out of the range of a double", h, excerpt(amount.atom)));
    if (!value) error(amount, fmt::format("'{}': the amount must be a number (numeric expressions are not supported)", h));
    return increase ? *value : -*value;
  }

  void check_size(std::size_t n, const Node& at) const {
    if (n > max_outcomes_per_action)
      error(at, fmt::format("the effect expands to more than {} outcomes", max_outcomes_per_action));
  }

  static void merge_into(std::span<Outcome> into, const Outcome& y) {
    for (auto& o : into) {
      o.add.insert(o.add.end(), y.add.begin(), y.add.end());
      o.del.insert(o.del.end(), y.del.begin(), y.del.end());
      if (y.reward) o.reward = o.reward.value_or(0) + *y.reward;
    }
  }

  Distribution product(std::span<const Outcome> a, const Distribution& b, const Node& at) const {
    check_size(a.size() * b.size(), at);
    Distribution out;
    out.reserve(a.size() * b.size());
    for (const auto& x : a) {
      for (const auto& y : b) {
        Outcome o = x;
        o.probability = x.probability * y.probability;
        o.add.insert(o.add.end(), y.add.begin(), y.add.end());
        o.del.insert(o.del.end(), y.del.begin(), y.del.end());
        if (y.reward) o.reward = o.reward.value_or(0) + *y.reward;
        out.push_back(std::move(o));
      }
    }
    return out;
  }

  // The outcomes of an action's :effect. A top-level 'probabilistic' keeps its branches as written and
  // leaves its remainder implicit (PPDDL's "nothing happens"); any other effect is its distribution.
  std::vector<Outcome> action_effect(const Node& node, Context context) const {
    Distribution out;
    if (kind(node) == Effect::choice) {
      out.reserve(std::min((node.items.size() - 1) / 2, max_outcomes_per_action));  // usually one per branch
      branches(node, context, out);
    } else {
      effect(node, context, out);
    }
    return out;
  }

  void set_predicates(const NameSet* predicates) { predicates_ = predicates; }

private:
  const Reader& reader_;
  const NameSet* predicates_ = nullptr;  // the declared spellings
};

inline bool is_keyword(const Node& node, std::string_view keyword) { return !node.is_list && iequals(node.atom, keyword); }

inline const std::set<std::string, std::less<>>& supported_requirements() {
  static const std::set<std::string, std::less<>> r = {":strips", ":negative-preconditions", ":probabilistic-effects",
                                                        ":rewards", ":mdp"};
  return r;
}

// The file's text; a FIFO, device or folder is refused rather than read (it could block forever).
inline std::string read_file(const std::filesystem::path& path) { return dpa::detail::read_regular_file(path); }

}  // namespace detail

// Parses a domain. `source` names the input in messages ("domain.ppddl:12:5: ...").
// Checks: the subset above, requirements dpa understands, predicates declared once and before use,
// action names unique, outcome probabilities in [0, 1] summing to at most 1.
inline Domain parse_domain(std::string_view text, const std::string& source) {
  detail::Reader reader(text, source);
  detail::Interpreter in(reader);
  Domain domain;
  auto read_header = [&](const detail::Node& top) {
    domain.name = in.define_header(top, "domain");
    domain.requirements.clear();
  };

  detail::NameSet declared, action_names;  // the spellings in the text (which outlives the parse)
  bool seen_predicates = false, seen_requirements = false;
  auto read_section = [&](const detail::Node& section) {
    if (!section.is_list) in.error(section, fmt::format("expected a '(:section ...)' in the domain, found '{}'", excerpt(section.atom)));
    std::string keyword = detail::lowered(in.head(section));
    if (keyword == ":requirements") {
      if (seen_requirements) in.error(section, "':requirements' appears twice");
      seen_requirements = true;
      for (std::size_t k = 1; k < section.items.size(); ++k) {
        const auto& r = section.items[k];
        if (r.is_list) in.error(r, "':requirements' lists keywords, not lists");
        std::string req = detail::lowered(r.atom);
        if (!detail::supported_requirements().count(req))
          in.error(r, fmt::format("requirement '{}' is not supported (dpa reads propositional PPDDL: :strips, "
                                  ":negative-preconditions, :probabilistic-effects, :rewards)",
                                  excerpt(r.atom)));
        domain.requirements.emplace_back(r.atom);
      }
    } else if (keyword == ":predicates") {
      if (seen_predicates) in.error(section, "':predicates' appears twice");
      if (!domain.actions.empty()) in.error(section, "':predicates' must come before the actions");
      seen_predicates = true;
      for (std::size_t k = 1; k < section.items.size(); ++k) {
        const auto& p = section.items[k];
        if (!p.is_list || p.items.empty() || p.items.front().is_list)
          in.error(p, "':predicates' holds one '(name)' per predicate");
        if (p.items.size() > 1)
          in.error(p.items[1], fmt::format("predicate '{}' has parameters; only 0-ary predicates are supported",
                                           excerpt(p.items.front().atom)));
        std::string name = in.name(p.items.front(), "predicate name");
        if (!declared.insert(p.items.front().atom).second)
          in.error(p, fmt::format("predicate '{}' is declared twice", excerpt(name)));
        domain.predicates.push_back(std::move(name));
      }
      in.set_predicates(&declared);
    } else if (keyword == ":action") {
      if (!seen_predicates) in.error(section, "':action' before ':predicates'; declare the predicates first");
      if (section.items.size() < 2) in.error(section, "':action' needs a name");
      Action action;
      action.name = in.name(section.items[1], "action name");
      if (!action_names.insert(section.items[1].atom).second)
        in.error(section.items[1], fmt::format("action '{}' is defined twice", excerpt(action.name)));
      const detail::Context context{action.name, {}};
      bool have_parameters = false, have_precondition = false, have_effect = false;
      for (std::size_t k = 2; k < section.items.size(); k += 2) {
        const auto& key = section.items[k];
        if (key.is_list || key.atom.empty() || key.atom.front() != ':')
          in.error(key, fmt::format("{}: expected ':parameters', ':precondition' or ':effect'", context));
        if (k + 1 >= section.items.size()) in.error(key, fmt::format("{}: '{}' has no value", context, excerpt(key.atom)));
        const auto& value = section.items[k + 1];
        std::string field = detail::lowered(key.atom);
        auto once = [&](bool& seen) {
          if (seen) in.error(key, fmt::format("{}: '{}' appears twice", context, excerpt(key.atom)));
          seen = true;
        };
        if (field == ":parameters") {
          once(have_parameters);
          if (!value.is_list) in.error(value, fmt::format("{}: ':parameters' must be a list", context));
          if (!value.items.empty())
            in.error(value, fmt::format("{}: action parameters are not supported; dpa reads propositional PPDDL "
                                        "(':parameters ()')",
                                        context));
        } else if (field == ":precondition") {
          once(have_precondition);
          in.conjunction(value, {action.name, ":precondition"}, action.precondition);
        } else if (field == ":effect") {
          once(have_effect);
          action.outcomes = in.action_effect(value, {action.name, ":effect"});
        } else {
          in.error(key, fmt::format("{}: '{}' is not supported (only :parameters, :precondition, :effect)", context, excerpt(key.atom)));
        }
      }
      if (!have_effect) action.outcomes = {Outcome{}};
      domain.actions.push_back(std::move(action));
    } else if (keyword.empty()) {
      in.error(section, "expected a '(:section ...)' in the domain");
    } else {
      in.error(section, fmt::format("'{}' is not supported (dpa reads propositional PPDDL: :requirements, "
                                    ":predicates and :action only)",
                                    excerpt(in.head(section))));
    }
  };
  reader.read_top("domain", 2, read_header, read_section);
  return domain;
}

// Parses a problem. Without a domain, predicate names are taken as written; with one, each must be
// declared there (and is spelt as declared) and the problem must name that domain.
inline Problem parse_problem(std::string_view text, const std::string& source, const Domain* domain = nullptr) {
  detail::Reader reader(text, source);
  detail::Interpreter in(reader);
  detail::NameSet declared;
  if (domain) {
    for (const auto& p : domain->predicates) declared.insert(p);
    in.set_predicates(&declared);
  }
  Problem problem;
  auto read_header = [&](const detail::Node& top) { problem.name = in.define_header(top, "problem"); };
  bool seen_domain = false, seen_init = false, seen_goal = false;
  std::set<std::string> init;
  auto read_section = [&](const detail::Node& section) {
    if (!section.is_list) in.error(section, fmt::format("expected a '(:section ...)' in the problem, found '{}'", excerpt(section.atom)));
    std::string keyword = detail::lowered(in.head(section));
    auto once = [&](bool& seen) {
      if (seen) in.error(section, fmt::format("'{}' appears twice", excerpt(in.head(section))));
      seen = true;
    };
    if (keyword == ":domain") {
      once(seen_domain);
      if (section.items.size() != 2) in.error(section, "'(:domain NAME)' takes exactly one name");
      problem.domain = in.name(section.items[1], "domain name");
      if (domain && !detail::iequals(problem.domain, domain->name))
        in.error(section.items[1], fmt::format("the problem is for domain '{}', not '{}'", excerpt(problem.domain), excerpt(domain->name)));
    } else if (keyword == ":objects") {
      if (section.items.size() > 1) in.error(section, "objects are not supported; dpa reads propositional PPDDL");
    } else if (keyword == ":init") {
      once(seen_init);
      for (std::size_t k = 1; k < section.items.size(); ++k) {
        const auto& fact = section.items[k];
        if (fact.is_list && detail::iequals(in.head(fact), "not"))
          in.error(fact, "':init': negative facts are not needed (every fact not listed is false)");
        if (fact.is_list && !fact.items.empty() && detail::iequals(in.head(fact), "="))
          in.error(fact, "':init': numeric fluents ('=') are not supported");
        std::string p(in.atom(fact, {{}, "':init'"}));
        if (!init.insert(detail::lowered(p)).second) in.error(fact, fmt::format("':init': fact '{}' is listed twice", excerpt(p)));
        problem.init.push_back(std::move(p));
      }
    } else if (keyword == ":goal") {
      once(seen_goal);
      if (section.items.size() != 2) in.error(section, "'(:goal ...)' takes exactly one condition");
      in.conjunction(section.items[1], {{}, "':goal'"}, problem.goal);
    } else if (keyword == ":metric") {
      // The reference's problems carry none; mdpsim-style ones say "maximize (reward)", which is what
      // the rewards already mean. Anything else would change the task and is refused.
      bool reward_metric = section.items.size() == 3 && detail::is_keyword(section.items[1], "maximize") &&
                           section.items[2].is_list && section.items[2].items.size() == 1 &&
                           detail::is_keyword(section.items[2].items[0], "reward");
      if (!reward_metric) in.error(section, "only '(:metric maximize (reward))' is supported");
    } else if (keyword.empty()) {
      in.error(section, "expected a '(:section ...)' in the problem");
    } else {
      in.error(section, fmt::format("'{}' is not supported (dpa reads :domain, :init, :goal)", excerpt(in.head(section))));
    }
  };
  const detail::Node top = reader.read_top("problem", 2, read_header, read_section);
  if (!seen_domain) in.error(top, "the problem has no '(:domain NAME)'");
  if (!seen_goal) in.error(top, "the problem has no '(:goal ...)'");
  return problem;
}

inline Domain read_domain(const std::filesystem::path& path) { return parse_domain(detail::read_file(path), path.string()); }
inline Problem read_problem(const std::filesystem::path& path, const Domain* domain = nullptr) {
  return parse_problem(detail::read_file(path), path.string(), domain);
}

}  // namespace dpa::ppddl
