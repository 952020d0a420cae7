// The PPDDL writer: a Domain or Problem as text in the exact layout of the skills-to-symbols
// reference (tabs, the problem's leading space, no final newline), so that our output diffs cleanly
// against the published run and the tools that read the reference's files read ours.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <numeric>
#include <string>
#include <string_view>
#include <system_error>
#include <vector>

#include <fmt/format.h>

#include "dpa/core/error.hpp"
#include "dpa/detail/atomic_file.hpp"
#include "dpa/ppddl/ast.hpp"

namespace dpa::ppddl {

namespace detail {

// Probabilities print with 3 decimals; this many units make 1.
inline constexpr std::int64_t probability_units = 1000;

// Refuses a name that a PPDDL reader would split or mis-read, so the writer never emits text that
// does not parse back to the same model.
inline void check_name(std::string_view name, std::string_view what, std::string_view where) {
  if (!is_name(name)) fail("{}: {} '{}' is not a PPDDL name (a letter, then letters, digits, '-' or '_')", where, what, name);
}

// Rounds probabilities to thousandths so that they sum to the rounded total: floor each, then hand
// the missing units to the largest remainders (Hamilton's method; ties to the earlier outcome).
// Rounding each value on its own can leave the sum at 1 +- 0.002 (a defect of the reference's
// writer), which a strict reader refuses. When plain rounding already sums right, the result is
// plain rounding.
inline std::vector<std::int64_t> round_to_units(const std::vector<double>& probabilities) {
  std::vector<std::int64_t> units(probabilities.size());
  std::vector<double> remainder(probabilities.size());
  double total = 0;
  std::int64_t floor_sum = 0;
  for (std::size_t i = 0; i < probabilities.size(); ++i) {
    double scaled = probabilities[i] * static_cast<double>(probability_units);
    total += probabilities[i];
    units[i] = static_cast<std::int64_t>(std::floor(scaled));
    remainder[i] = scaled - static_cast<double>(units[i]);
    floor_sum += units[i];
  }
  auto target = static_cast<std::int64_t>(std::llround(total * static_cast<double>(probability_units)));
  std::vector<std::size_t> order(probabilities.size());
  std::iota(order.begin(), order.end(), std::size_t{0});
  std::stable_sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) { return remainder[a] > remainder[b]; });
  for (std::size_t k = 0; floor_sum < target && k < order.size(); ++k, ++floor_sum) ++units[order[k]];
  return units;
}

// The shortest decimal of a multiple of 1/1000: 0.17, not 0.170; 1 and 0 print as integers.
inline std::string format_units(std::int64_t units) {
  if (units % probability_units == 0) return std::to_string(units / probability_units);
  std::string digits = fmt::format("{:03d}", units % probability_units);
  while (digits.back() == '0') digits.pop_back();
  return fmt::format("{}.{}", units / probability_units, digits);
}

inline std::string literal(const std::string& predicate, bool positive) {
  return positive ? fmt::format("({})", predicate) : fmt::format("(not ({}))", predicate);
}

// One element prints bare, several as (and ...), none as (and).
inline std::string conjunction(const std::vector<std::string>& items) {
  if (items.size() == 1) return items.front();
  std::string out = "(and";
  for (const auto& item : items) {
    out += ' ';
    out += item;
  }
  out += ')';
  return out;
}

inline std::string outcome_text(const Outcome& outcome, std::string_view where) {
  std::vector<std::string> items;
  items.reserve(outcome.add.size() + outcome.del.size() + 1);
  for (const auto& p : outcome.add) {
    check_name(p, "add literal", where);
    items.push_back(literal(p, true));
  }
  for (const auto& p : outcome.del) {
    check_name(p, "delete literal", where);
    items.push_back(literal(p, false));
  }
  if (outcome.reward) {
    double r = *outcome.reward;
    if (!std::isfinite(r)) fail("{}: reward {} is not finite", where, r);
    items.push_back(fmt::format("({} (reward) {:.2f})", r >= 0 ? "increase" : "decrease", std::abs(r)));
  }
  return conjunction(items);
}

inline std::string effect_text(const Action& action, std::string_view where) {
  std::vector<double> probabilities;
  double total = 0;
  for (std::size_t j = 0; j < action.outcomes.size(); ++j) {
    double p = action.outcomes[j].probability;
    if (!(p >= 0 && p <= 1)) fail("{}: outcome {} has probability {}, outside [0, 1]", where, j, p);
    probabilities.push_back(p);
    total += p;
  }
  if (total > 1 + 1e-6) fail("{}: outcome probabilities sum to {} > 1", where, total);
  if (action.outcomes.empty()) return "(and)";
  auto units = round_to_units(probabilities);
  // A sure single outcome is a plain effect: the reference prints no probability for it.
  if (action.outcomes.size() == 1 && units.front() == probability_units) return outcome_text(action.outcomes.front(), where);
  std::string out = "(probabilistic \n";
  for (std::size_t j = 0; j < action.outcomes.size(); ++j)
    out += fmt::format("\t\t\t\t\t{} {}\n", format_units(units[j]), outcome_text(action.outcomes[j], where));
  out += "\t\t\t\n\t\t)";
  return out;
}

inline std::string precondition_text(const Action& action, std::string_view where) {
  std::vector<std::string> items;
  items.reserve(action.precondition.size());
  for (const auto& l : action.precondition) {
    check_name(l.predicate, "precondition literal", where);
    items.push_back(literal(l.predicate, l.positive));
  }
  return conjunction(items);
}

// Writes through a temporary file in the same folder and renames it over the target, so that a
// reader (or a crash) never sees half a file.
inline void write_atomically(const std::filesystem::path& path, const std::string& text) {
  dpa::detail::write_file_atomically(path, text);
}

}  // namespace detail

// The domain in the reference layout. Throws dpa::Error for a model no reader could take back:
// a bad name, a probability outside [0, 1], outcome probabilities summing to more than 1.
inline std::string to_text(const Domain& domain) {
  const std::string where = fmt::format("PPDDL domain '{}'", domain.name);
  detail::check_name(domain.name, "domain name", where);
  std::string out = fmt::format(";Automatically generated {} domain PPDDL file.\n(define (domain {})\n", domain.name, domain.name);
  if (!domain.requirements.empty()) {
    out += "\t(:requirements";
    for (const auto& r : domain.requirements) {
      if (r.size() < 2 || r[0] != ':' || !is_name(std::string_view(r).substr(1)))
        fail("{}: requirement '{}' is not a ':name' keyword", where, r);
      out += ' ';
      out += r;
    }
    out += ")\n\n";
  }
  out += "\t(:predicates\n";
  for (const auto& p : domain.predicates) {
    detail::check_name(p, "predicate", where);
    out += fmt::format("\t\t({})\n", p);
  }
  out += "\t)\n";
  for (const auto& action : domain.actions) {
    const std::string action_where = fmt::format("{}, action '{}'", where, action.name);
    detail::check_name(action.name, "action name", action_where);
    out += fmt::format("\n\t(:action {}\n\t\t:parameters ()\n\t\t:precondition {}\n\t\t:effect {}\n\t)\n", action.name,
                       detail::precondition_text(action, action_where), detail::effect_text(action, action_where));
  }
  out += ')';
  return out;
}

// The problem in the reference layout, including the leading space before "(define".
inline std::string to_text(const Problem& problem) {
  const std::string where = fmt::format("PPDDL problem '{}'", problem.name);
  detail::check_name(problem.name, "problem name", where);
  detail::check_name(problem.domain, "domain name", where);
  std::string out = fmt::format(" (define (problem {})\n\t(:domain {})\n\n\t(:init\n", problem.name, problem.domain);
  for (const auto& p : problem.init) {
    detail::check_name(p, "init fact", where);
    out += fmt::format("\t\t({})\n", p);
  }
  std::vector<std::string> goal;
  for (const auto& l : problem.goal) {
    detail::check_name(l.predicate, "goal literal", where);
    goal.push_back(detail::literal(l.predicate, l.positive));
  }
  out += fmt::format("\t)\n\n\t(:goal\n\t\t{}\n\t)\n)", detail::conjunction(goal));
  return out;
}

// Write the text to a file atomically (temporary file + rename). Throws dpa::Error naming the path.
inline void write_domain(const Domain& domain, const std::filesystem::path& path) {
  detail::write_atomically(path, to_text(domain));
}
inline void write_problem(const Problem& problem, const std::filesystem::path& path) {
  detail::write_atomically(path, to_text(problem));
}

}  // namespace dpa::ppddl
