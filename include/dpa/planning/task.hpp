// A PPDDL domain and problem compiled to a dense task for search: facts are bit indices, a state is a
// few 64-bit words, and every action keeps its precondition and outcome masks next to the link back
// to the option it stands for (so a plan can be executed in the environment).
#pragma once

#include <algorithm>
#include <charconv>
#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <unordered_map>
#include <vector>

#include <fmt/format.h>

#include "dpa/core/error.hpp"
#include "dpa/core/types.hpp"
#include "dpa/ppddl/ast.hpp"

namespace dpa::planning {

using Word = std::uint64_t;
// One state: bit f of word f / 64 is fact f. Always Task::words long.
using StateBits = std::vector<Word>;

struct Outcome {
  double probability = 1;
  std::vector<int> add, del;  // fact indices; applied as delete, then add (an add wins, as in PDDL)
  double reward = 0;
};

struct Action {
  std::string name;
  std::optional<OptionId> option;  // the option this action executes, when known
  std::optional<int> partition;    // the learned operator it was grounded from, when the name says
  std::vector<int> pre_pos, pre_neg;
  std::vector<Outcome> outcomes;
  double noop_probability = 0;  // 1 - sum of the outcomes: PPDDL's "nothing happens"
};

// The compiled task. Plain data plus the bit operations search needs; the masks are flat arrays of
// `words` words per action (preconditions) and per outcome (effects), so the hot loop touches no
// vector of vectors.
class Task {
public:
  std::vector<std::string> facts;
  std::vector<Action> actions;
  StateBits init;
  std::vector<int> goal_pos, goal_neg;

  std::size_t words() const { return words_; }
  std::size_t fact_count() const { return facts.size(); }
  std::size_t action_count() const { return actions.size(); }

  // The index of a fact by name, or -1.
  int fact(std::string_view name) const {
    auto it = fact_index_.find(std::string(name));
    return it == fact_index_.end() ? -1 : it->second;
  }

  static bool test(const Word* s, int f) { return (s[f / 64] >> (f % 64)) & 1U; }
  static void set(Word* s, int f, bool value) {
    if (value)
      s[f / 64] |= Word{1} << (f % 64);
    else
      s[f / 64] &= ~(Word{1} << (f % 64));
  }

  bool applicable(const Word* s, std::size_t a) const {
    const Word* pos = &pre_pos_[a * words_];
    const Word* neg = &pre_neg_[a * words_];
    for (std::size_t w = 0; w < words_; ++w)
      if ((s[w] & pos[w]) != pos[w] || (s[w] & neg[w]) != 0) return false;
    return true;
  }

  // out = the state after outcome o of action a from s (out may alias s).
  void apply(const Word* s, std::size_t a, std::size_t o, Word* out) const {
    std::size_t k = (outcome_offset_[a] + o) * words_;
    for (std::size_t w = 0; w < words_; ++w) out[w] = (s[w] & ~del_[k + w]) | add_[k + w];
  }

  bool is_goal(const Word* s) const {
    for (std::size_t w = 0; w < words_; ++w)
      if ((s[w] & goal_pos_mask_[w]) != goal_pos_mask_[w] || (s[w] & goal_neg_mask_[w]) != 0) return false;
    return true;
  }

  // The fact names true in s, in fact order (for messages and examples).
  std::vector<std::string> true_facts(const StateBits& s) const {
    std::vector<std::string> out;
    for (std::size_t f = 0; f < facts.size(); ++f)
      if (test(s.data(), static_cast<int>(f))) out.push_back(facts[f]);
    return out;
  }

  // Builds the masks from the vectors above; compile() calls it, and so must anyone who edits a task.
  void finalize() {
    words_ = std::max<std::size_t>(1, (facts.size() + 63) / 64);
    fact_index_.clear();
    for (std::size_t f = 0; f < facts.size(); ++f) fact_index_.emplace(facts[f], static_cast<int>(f));
    auto check = [&](int f, std::string_view where) {
      if (f < 0 || static_cast<std::size_t>(f) >= facts.size()) fail("planning::Task: {} refers to fact {} of {}", where, f, facts.size());
    };
    pre_pos_.assign(actions.size() * words_, 0);
    pre_neg_.assign(actions.size() * words_, 0);
    outcome_offset_.assign(actions.size() + 1, 0);
    for (std::size_t a = 0; a < actions.size(); ++a) outcome_offset_[a + 1] = outcome_offset_[a] + actions[a].outcomes.size();
    add_.assign(outcome_offset_.back() * words_, 0);
    del_.assign(outcome_offset_.back() * words_, 0);
    for (std::size_t a = 0; a < actions.size(); ++a) {
      const auto& act = actions[a];
      for (int f : act.pre_pos) check(f, act.name), set(&pre_pos_[a * words_], f, true);
      for (int f : act.pre_neg) check(f, act.name), set(&pre_neg_[a * words_], f, true);
      for (std::size_t o = 0; o < act.outcomes.size(); ++o) {
        std::size_t k = (outcome_offset_[a] + o) * words_;
        for (int f : act.outcomes[o].del) check(f, act.name), set(&del_[k], f, true);
        for (int f : act.outcomes[o].add) check(f, act.name), set(&add_[k], f, true), set(&del_[k], f, false);
      }
    }
    goal_pos_mask_.assign(words_, 0);
    goal_neg_mask_.assign(words_, 0);
    for (int f : goal_pos) check(f, "the goal"), set(goal_pos_mask_.data(), f, true);
    for (int f : goal_neg) check(f, "the goal"), set(goal_neg_mask_.data(), f, true);
    if (init.size() != words_) init.resize(words_, 0);
  }

private:
  std::size_t words_ = 1;
  std::unordered_map<std::string, int> fact_index_;
  std::vector<Word> pre_pos_, pre_neg_, add_, del_, goal_pos_mask_, goal_neg_mask_;
  std::vector<std::size_t> outcome_offset_;
};

// How actions map back to options. The name forms of the reference and of DPA are understood
// without help; a caller can name its options or map action names directly.
struct CompileOptions {
  // option_names[i] is the name of option i: "go_left_option-partition-0-12" -> option of that name.
  std::vector<std::string> option_names{};
  // Explicit action name -> option id; wins over everything else.
  std::unordered_map<std::string, OptionId> option_of_action{};
};

namespace detail {

inline std::optional<int> leading_integer(std::string_view& text) {
  int value = 0;
  auto [ptr, ec] = std::from_chars(text.data(), text.data() + text.size(), value);
  if (ec != std::errc{} || ptr == text.data()) return std::nullopt;
  text.remove_prefix(static_cast<std::size_t>(ptr - text.data()));
  return value;
}

// "...-partition-<p>-<k>" -> p.
inline std::optional<int> partition_from_name(std::string_view name) {
  auto at = name.rfind("-partition-");
  if (at == std::string_view::npos) return std::nullopt;
  auto rest = name.substr(at + 11);
  return leading_integer(rest);
}

}  // namespace detail

// "option-10-partition-3-715" -> 10 (the DPA form). The reference form "go_left_option-partition-0-12"
// names its option by name only, so it yields nothing here (see CompileOptions::option_names).
inline std::optional<OptionId> option_from_name(std::string_view name) {
  constexpr std::string_view prefix = "option-";
  if (name.substr(0, prefix.size()) != prefix) return std::nullopt;
  auto rest = name.substr(prefix.size());
  auto id = detail::leading_integer(rest);
  if (!id || *id < 0 || (!rest.empty() && rest.front() != '-')) return std::nullopt;
  return static_cast<OptionId>(*id);
}

// Compiles a domain and a problem. Throws dpa::Error when the problem is for another domain or when a
// name is not a declared predicate (naming the action or section), or a probability is invalid.
inline Task compile(const ppddl::Domain& domain, const ppddl::Problem& problem, const CompileOptions& options = {}) {
  Task task;
  task.facts = domain.predicates;
  std::unordered_map<std::string, int> index;
  for (std::size_t f = 0; f < task.facts.size(); ++f)
    if (!index.emplace(task.facts[f], static_cast<int>(f)).second)
      fail("planning::compile: domain '{}' declares predicate '{}' twice", domain.name, task.facts[f]);
  if (!problem.domain.empty() && problem.domain != domain.name)
    fail("planning::compile: problem '{}' is for domain '{}', not '{}'", problem.name, problem.domain, domain.name);
  auto fact = [&](const std::string& name, std::string_view where) {
    auto it = index.find(name);
    if (it == index.end()) fail("planning::compile: {} uses '{}', which domain '{}' does not declare", where, name, domain.name);
    return it->second;
  };

  task.actions.reserve(domain.actions.size());
  for (const auto& a : domain.actions) {
    const std::string where = fmt::format("action '{}'", a.name);
    Action act;
    act.name = a.name;
    if (auto it = options.option_of_action.find(a.name); it != options.option_of_action.end()) {
      act.option = it->second;
    } else if (auto id = option_from_name(a.name)) {
      act.option = id;
    } else {
      for (std::size_t i = 0; i < options.option_names.size(); ++i) {
        const auto& prefix = options.option_names[i];
        if (!prefix.empty() && a.name.size() > prefix.size() && a.name.compare(0, prefix.size(), prefix) == 0 &&
            a.name[prefix.size()] == '-') {
          act.option = static_cast<OptionId>(i);
          break;
        }
      }
    }
    act.partition = detail::partition_from_name(a.name);
    for (const auto& l : a.precondition) (l.positive ? act.pre_pos : act.pre_neg).push_back(fact(l.predicate, where));
    double total = 0;
    for (std::size_t j = 0; j < a.outcomes.size(); ++j) {
      const auto& o = a.outcomes[j];
      if (!(o.probability >= 0 && o.probability <= 1))
        fail("planning::compile: {}: outcome {} has probability {}, outside [0, 1]", where, j, o.probability);
      total += o.probability;
      Outcome out;
      out.probability = o.probability;
      out.reward = o.reward.value_or(0);
      for (const auto& p : o.add) out.add.push_back(fact(p, where));
      for (const auto& p : o.del) out.del.push_back(fact(p, where));
      act.outcomes.push_back(std::move(out));
    }
    if (total > 1 + 1e-6) fail("planning::compile: {}: outcome probabilities sum to {} > 1", where, total);
    act.noop_probability = std::max(0.0, 1 - total);
    task.actions.push_back(std::move(act));
  }
  task.finalize();
  for (const auto& p : problem.init) Task::set(task.init.data(), fact(p, fmt::format("problem '{}', :init", problem.name)), true);
  for (const auto& l : problem.goal)
    (l.positive ? task.goal_pos : task.goal_neg).push_back(fact(l.predicate, fmt::format("problem '{}', :goal", problem.name)));
  task.finalize();
  return task;
}

}  // namespace dpa::planning
