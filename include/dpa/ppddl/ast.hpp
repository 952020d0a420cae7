// A propositional PPDDL model: the domain and problem dpa synthesizes, writes, parses and plans in.
// Only what the skills-to-symbols abstraction produces is representable: 0-ary predicates, actions
// without parameters, conjunctive preconditions of literals, and effects that are a probabilistic
// choice among conjunctions of add/delete literals with an optional reward change.
#pragma once

#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace dpa::ppddl {

// A name as dpa reads and writes it: a letter, then letters, digits, '-' or '_'. Narrower than PDDL
// allows, on purpose: every name the abstraction makes fits, and nothing that fits needs quoting.
inline bool is_name(std::string_view name) {
  auto letter = [](char c) { return (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z'); };
  if (name.empty() || !letter(name.front())) return false;
  for (char c : name)
    if (!letter(c) && !(c >= '0' && c <= '9') && c != '-' && c != '_') return false;
  return true;
}

// `text` made a name: every run of other characters becomes one '_', leading and trailing ones are
// dropped, and a name that would not start with a letter gets an "o" in front. "(go_left,interact)"
// -> "go_left_interact"; a valid name is returned as it is. Empty text gives "".
inline std::string to_name(std::string_view text) {
  auto keep = [](char c) {
    return (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') || c == '-' || c == '_';
  };
  std::string out;
  bool gap = false;
  for (char c : text) {
    if (!keep(c)) {
      gap = !out.empty();
      continue;
    }
    if (gap) out += '_';
    gap = false;
    out += c;
  }
  if (!out.empty() && !is_name(out)) out.insert(0, "o");
  return out;
}

struct Literal {
  std::string predicate;
  bool positive = true;
  friend bool operator==(const Literal&, const Literal&) = default;
};

// One outcome of an action: with `probability`, add then delete these predicates and change the
// reward by `reward` (printed as increase for >= 0, decrease for < 0; absent = no reward term).
struct Outcome {
  double probability = 1.0;
  std::vector<std::string> add;
  std::vector<std::string> del;
  std::optional<double> reward;
  friend bool operator==(const Outcome&, const Outcome&) = default;
};

struct Action {
  std::string name;
  std::vector<Literal> precondition;
  // Outcomes in print order; probabilities sum to at most 1 (the rest is "nothing happens", as in
  // PPDDL). A single outcome of probability 1 is a deterministic effect.
  std::vector<Outcome> outcomes;
  friend bool operator==(const Action&, const Action&) = default;
};

struct Domain {
  std::string name;
  std::vector<std::string> requirements{":strips", ":probabilistic-effects", ":rewards"};
  std::vector<std::string> predicates;
  std::vector<Action> actions;
  friend bool operator==(const Domain&, const Domain&) = default;
};

struct Problem {
  std::string name = "p1";
  std::string domain;
  std::vector<std::string> init;  // the predicates true initially (all others false)
  std::vector<Literal> goal;      // a conjunction
  friend bool operator==(const Problem&, const Problem&) = default;
};

}  // namespace dpa::ppddl
