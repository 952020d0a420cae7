// Heuristic values remembered across the searches of one task. A state's estimate depends on the
// task's actions and goal only, never on where a search started, so the replanning executor, which
// searches the same task again from every state it reaches, can take most of its estimates from the
// searches before instead of exploring the relaxation again (the exploration is nearly all of a
// search's time on a learned model of thousands of actions).
#pragma once

#include <algorithm>
#include <bit>
#include <cstdint>
#include <optional>
#include <vector>

#include "dpa/core/random.hpp"
#include "dpa/planning/task.hpp"

namespace dpa::planning {

// A 64-bit fingerprint of what a heuristic reads: facts, goal, and each action's preconditions and
// outcomes (probabilities, adds, deletes). The initial state is left out.
inline std::uint64_t task_fingerprint(const Task& task, std::uint64_t salt) {
  std::uint64_t h = splitmix64(salt ^ task.fact_count());
  auto mix = [&h](std::uint64_t v) { h = splitmix64(h ^ v); };
  auto mix_list = [&](const std::vector<int>& v) {
    mix(v.size());
    for (int x : v) mix(static_cast<std::uint64_t>(x));
  };
  mix_list(task.goal_pos);
  mix_list(task.goal_neg);
  mix(task.action_count());
  for (const auto& a : task.actions) {
    mix_list(a.pre_pos);
    mix_list(a.pre_neg);
    mix(a.outcomes.size());
    for (const auto& o : a.outcomes) {
      mix(std::bit_cast<std::uint64_t>(o.probability));
      mix_list(o.add);
      mix_list(o.del);
    }
  }
  return h;
}

// State -> value, in one flat pool behind an open-addressing table; cleared when it reaches `cap`
// states, so its memory stays bounded.
class HeuristicMemo {
public:
  explicit HeuristicMemo(std::size_t cap = std::size_t{1} << 20) : cap_(cap) {}

  // Forgets everything unless the values are for `key` already (states of `words` words).
  void use_for(std::uint64_t key, std::size_t words) {
    if (valid_ && key == key_ && words == words_) return;
    valid_ = true, key_ = key, words_ = words;
    clear();
  }
  std::optional<double> find(const Word* s) const {
    if (table_.empty()) return std::nullopt;
    const std::size_t mask = table_.size() - 1;
    for (std::size_t slot = hash(s) & mask;; slot = (slot + 1) & mask) {
      const std::uint32_t id = table_[slot];
      if (id == none) return std::nullopt;
      if (same(s, id)) return values_[id];
    }
  }
  void insert(const Word* s, double value) {
    if (values_.size() >= cap_) clear();
    if ((values_.size() + 1) * 2 > table_.size()) grow();
    const std::size_t mask = table_.size() - 1;
    std::size_t slot = hash(s) & mask;
    while (table_[slot] != none) {
      if (same(s, table_[slot])) return;
      slot = (slot + 1) & mask;
    }
    table_[slot] = static_cast<std::uint32_t>(values_.size());
    pool_.insert(pool_.end(), s, s + words_);
    values_.push_back(value);
  }
  std::size_t size() const { return values_.size(); }

private:
  static constexpr std::uint32_t none = 0xffffffffU;
  std::uint64_t hash(const Word* s) const {
    std::uint64_t h = 0;
    for (std::size_t w = 0; w < words_; ++w) h = splitmix64(h ^ s[w]);
    return h;
  }
  bool same(const Word* s, std::uint32_t id) const {
    const Word* t = &pool_[static_cast<std::size_t>(id) * words_];
    for (std::size_t w = 0; w < words_; ++w)
      if (s[w] != t[w]) return false;
    return true;
  }
  void clear() {
    pool_.clear();
    values_.clear();
    table_.assign(1024, none);
  }
  void grow() {
    std::vector<std::uint32_t> bigger(std::max<std::size_t>(table_.size() * 2, 1024), none);
    const std::size_t mask = bigger.size() - 1;
    for (std::uint32_t id = 0; id < values_.size(); ++id) {
      std::size_t slot = hash(&pool_[static_cast<std::size_t>(id) * words_]) & mask;
      while (bigger[slot] != none) slot = (slot + 1) & mask;
      bigger[slot] = id;
    }
    table_.swap(bigger);
  }

  std::size_t cap_;
  bool valid_ = false;
  std::uint64_t key_ = 0;
  std::size_t words_ = 0;
  std::vector<Word> pool_;
  std::vector<double> values_;
  std::vector<std::uint32_t> table_;
};

}  // namespace dpa::planning
