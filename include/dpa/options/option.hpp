// Options o(a_p, a_t) of the Discover-Plan-Act paper: repeat primitive a_p until a_p is no longer
// available or a_t becomes available (a rising edge between two consecutive steps), and the
// append-only OptionSet whose ids the datasets, the PPDDL and the plans refer to.
#pragma once

#include <algorithm>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "dpa/core/concepts.hpp"
#include "dpa/core/error.hpp"
#include "dpa/core/types.hpp"

namespace dpa::options {

// The step cap tau_max of every option execution: the paper mentions a maximum number of time steps
// without a value. 500 primitive steps is ten times the longest corridor walk of the built-in maps,
// so it only stops an option that would otherwise never end.
inline constexpr int default_max_steps = 500;

struct Option {
  int primitive = 0;                 // a_p
  std::optional<int> terminator{};  // a_t; nullopt is the paper's {}

  friend bool operator==(const Option&, const Option&) = default;
  template <typename Archive>
  void serialize(Archive& ar) {
    ar(primitive, terminator);
  }

  // The paper's spelling: "(go_left,go_up)", "(interact,{})".
  template <typename Env>
  std::string name(const Env& env) const {
    return "(" + env.primitive_name(primitive) + "," + (terminator ? env.primitive_name(*terminator) : std::string("{}")) +
           ")";
  }
};

// Options keep their id forever: add() appends or returns the id the option already has.
class OptionSet {
public:
  OptionSet() = default;
  OptionSet(std::initializer_list<Option> options) {
    for (const auto& o : options) add(o);
  }

  OptionId add(const Option& option) {
    if (auto id = find(option)) return *id;
    options_.push_back(option);
    return static_cast<OptionId>(options_.size() - 1);
  }
  std::optional<OptionId> find(const Option& option) const {
    auto it = std::find(options_.begin(), options_.end(), option);
    if (it == options_.end()) return std::nullopt;
    return static_cast<OptionId>(it - options_.begin());
  }
  // Adds every option of `other` (in its order); returns how many were new.
  int merge(const OptionSet& other) {
    auto before = options_.size();
    for (const auto& o : other.options_) add(o);
    return static_cast<int>(options_.size() - before);
  }

  std::size_t size() const { return options_.size(); }
  bool empty() const { return options_.empty(); }
  const Option& operator[](OptionId id) const { return options_[static_cast<std::size_t>(id)]; }
  const Option& at(OptionId id) const {
    if (id < 0 || static_cast<std::size_t>(id) >= options_.size())
      fail("OptionSet: option id {} is out of range (the set has {} options)", id, options_.size());
    return options_[static_cast<std::size_t>(id)];
  }
  std::vector<Option>::const_iterator begin() const { return options_.begin(); }
  std::vector<Option>::const_iterator end() const { return options_.end(); }

  template <typename Env>
  std::vector<std::string> names(const Env& env) const {
    std::vector<std::string> out;
    for (const auto& o : options_) out.push_back(o.name(env));
    return out;
  }

  template <typename Archive>
  void serialize(Archive& ar) {
    ar(options_);
  }

private:
  std::vector<Option> options_;
};

// Parses "(go_left,go_up)" or "(interact,{})" against the environment's primitive names.
template <Environment Env>
Option parse_option(const Env& env, const std::string& text) {
  auto comma = text.find(',');
  if (text.size() < 5 || text.front() != '(' || text.back() != ')' || comma == std::string::npos)
    fail("option '{}': expected '(primitive,primitive)' or '(primitive,{{}})'", text);
  auto lookup = [&](const std::string& name) {
    for (int i = 0; i < env.primitive_count(); ++i)
      if (env.primitive_name(i) == name) return i;
    fail("option '{}': unknown primitive '{}'", text, name);
  };
  Option o;
  o.primitive = lookup(text.substr(1, comma - 1));
  auto t = text.substr(comma + 1, text.size() - comma - 2);
  if (t != "{}") o.terminator = lookup(t);
  return o;
}

// The options of a plan spelled as names separated by spaces, looked up in (or added to) a set.
template <Environment Env>
std::vector<OptionId> parse_plan(const Env& env, OptionSet& options, const std::string& text) {
  std::vector<OptionId> plan;
  std::size_t i = 0;
  while (i < text.size()) {
    while (i < text.size() && (text[i] == ' ' || text[i] == '\n' || text[i] == '\t')) ++i;
    if (i >= text.size()) break;
    auto j = text.find_first_of(" \n\t", i);
    if (j == std::string::npos) j = text.size();
    plan.push_back(options.add(parse_option(env, text.substr(i, j - i))));
    i = j;
  }
  return plan;
}

namespace detail {

// Environments may provide `available_mask()` (bit i = primitive i) to answer five questions with
// one call, and `one_shot(i)` for primitives whose option acts exactly once (the Treasure Game's
// interact, as the paper runs it). Without them, available(i) is asked per primitive and every
// option repeats its primitive.
template <typename Env>
std::uint64_t available_mask(const Env& env) {
  if constexpr (EnvironmentAvailableMask<Env>) {
    return static_cast<std::uint64_t>(env.available_mask());
  } else {
    std::uint64_t mask = 0;
    for (int i = 0; i < env.primitive_count(); ++i)
      if (env.available(i)) mask |= std::uint64_t{1} << i;
    return mask;
  }
}

template <typename Env>
bool one_shot(const Env& env, int primitive) {
  if constexpr (EnvironmentOneShot<Env>) {
    return env.one_shot(primitive);
  } else {
    return false;
  }
}

template <typename Env>
void check_primitive_count(const Env& env) {
  if (env.primitive_count() > 64)
    fail("options: the environment has {} primitives; at most 64 are supported", env.primitive_count());
}

// execute_plan's default before_option: nothing.
struct NoHook {
  void operator()(std::size_t, bool) const {}
};

}  // namespace detail

struct OptionResult {
  State start;
  State end;
  Scalar reward = 0;
  int steps = 0;
  bool executed = false;  // false: a_p was not available, nothing ran
  bool capped = false;    // stopped by max_steps rather than by beta
};

// The initiation set: a_p is available now.
template <Environment Env>
bool can_execute(const Env& env, const Option& option) {
  return env.available(option.primitive);
}

// Runs the option until beta: a_p unavailable, a_t newly available (not available before the last
// step, available after it), one step for a one-shot primitive, or max_steps. Nothing is checked
// before the first step, so an a_t that is available at the start must go away and come back.
template <Environment Env>
int run(Env& env, const Option& option, Rng& rng, int max_steps, Scalar* reward_out, bool* capped_out) {
  Scalar reward = 0;
  int steps = 0;
  bool capped = false;
  if (env.available(option.primitive)) {
    const std::uint64_t self = std::uint64_t{1} << option.primitive;
    const std::uint64_t watch = option.terminator ? (std::uint64_t{1} << *option.terminator) & ~self : 0;
    const bool once = detail::one_shot(env, option.primitive);
    std::uint64_t before = detail::available_mask(env);
    while (true) {
      reward += env.step(option.primitive, rng);
      ++steps;
      std::uint64_t after = detail::available_mask(env);
      if (once || !(after & self) || (after & ~before & watch)) break;
      if (steps >= max_steps) { capped = true; break; }
      before = after;
    }
  }
  if (reward_out) *reward_out = reward;
  if (capped_out) *capped_out = capped;
  return steps;
}

template <Environment Env>
OptionResult execute(Env& env, const Option& option, Rng& rng, int max_steps = default_max_steps) {
  OptionResult r;
  r.start = env.state();
  r.executed = env.available(option.primitive);
  r.steps = run(env, option, rng, max_steps, &r.reward, &r.capped);
  r.end = r.executed ? env.state() : r.start;
  return r;
}

struct PlanResult {
  int executed = 0;       // options that could run
  int skipped = 0;        // options that could not run when their turn came
  int primitive_steps = 0;
  Scalar reward = 0;
  bool goal_reached = false;
  int goal_after = -1;    // index of the option after which the goal first held, or -1
};

// Executes a plan open-loop: each option from wherever the previous one left; an option that cannot
// run is skipped, as in the paper's check runs. With stop_at_goal the plan ends once the goal holds.
// before_option(k, can_start) is called before option k runs or is skipped, with the environment in
// the state the option meets (agent::trace_plan records it there); it must not change the environment.
template <Environment Env, typename BeforeOption = detail::NoHook>
PlanResult execute_plan(Env& env, const OptionSet& options, const std::vector<OptionId>& plan, Rng& rng,
                        int max_steps = default_max_steps, bool stop_at_goal = true, BeforeOption&& before_option = {}) {
  PlanResult result;
  for (std::size_t k = 0; k < plan.size(); ++k) {
    const Option& o = options.at(plan[k]);
    const bool can_start = can_execute(env, o);
    before_option(k, can_start);
    if (!can_start) { ++result.skipped; continue; }
    Scalar reward = 0;
    result.primitive_steps += run(env, o, rng, max_steps, &reward, nullptr);
    result.reward += reward;
    ++result.executed;
    if (env.goal_reached() && result.goal_after < 0) {
      result.goal_after = static_cast<int>(k);
      result.goal_reached = true;
      if (stop_at_goal) break;
    }
  }
  result.goal_reached = result.goal_reached || env.goal_reached();
  return result;
}

// Every option the primitives allow: (a_p, {}) and (a_p, a_t) for a_t != a_p, but only (a_p, {}) for
// one-shot primitives, whose option ends after one step whatever a_t is.
template <Environment Env>
OptionSet all_options(const Env& env) {
  OptionSet set;
  for (int p = 0; p < env.primitive_count(); ++p) {
    set.add({p, std::nullopt});
    if (detail::one_shot(env, p)) continue;
    for (int t = 0; t < env.primitive_count(); ++t)
      if (t != p) set.add({p, t});
  }
  return set;
}

}  // namespace dpa::options
