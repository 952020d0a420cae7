// Heuristic values remembered across the searches of one task. A state's estimate depends on the
// task's actions and goal only, never on where a search started, so the replanning executor, which
// searches the same task again from every state it reaches, can take most of its estimates from the
// searches before instead of exploring the relaxation again (the exploration is nearly all of a
// search's time on a learned model of thousands of actions). StateIndex, the table of states under
// both, is the search's state store too.
#pragma once

#include <algorithm>
#include <bit>
#include <cstdint>
#include <optional>
#include <utility>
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

// States of `words` words in one flat pool, numbered in insertion order and found through an
// open-addressing table (the search's state store and the memo below).
class StateIndex {
public:
  static constexpr std::uint32_t none = 0xffffffffU;
  explicit StateIndex(std::size_t words = 0) : words_(words), table_(1024, none) {}

  std::size_t words() const { return words_; }
  std::size_t size() const { return count_; }
  const Word* state(std::uint32_t id) const { return &pool_[static_cast<std::size_t>(id) * words_]; }

  std::uint32_t find(const Word* s) const {
    const std::size_t mask = table_.size() - 1;
    for (std::size_t slot = hash(s) & mask;; slot = (slot + 1) & mask) {
      const std::uint32_t id = table_[slot];
      if (id == none || same(s, id)) return id;
    }
  }
  // The state's id, and whether it was new (then it has the next id).
  std::pair<std::uint32_t, bool> find_or_insert(const Word* s) {
    if ((count_ + 1) * 2 > table_.size()) grow();
    const std::size_t mask = table_.size() - 1;
    for (std::size_t slot = hash(s) & mask;; slot = (slot + 1) & mask) {
      std::uint32_t id = table_[slot];
      if (id == none) {
        id = static_cast<std::uint32_t>(count_++);
        table_[slot] = id;
        pool_.insert(pool_.end(), s, s + words_);
        return {id, true};
      }
      if (same(s, id)) return {id, false};
    }
  }
  // Empty, for states of `words` words.
  void clear(std::size_t words) {
    words_ = words, count_ = 0;
    pool_.clear();
    table_.assign(1024, none);
  }

private:
  std::uint64_t hash(const Word* s) const {
    std::uint64_t h = 0;
    for (std::size_t w = 0; w < words_; ++w) h = splitmix64(h ^ s[w]);
    return h;
  }
  bool same(const Word* s, std::uint32_t id) const {
    const Word* t = state(id);
    for (std::size_t w = 0; w < words_; ++w)
      if (s[w] != t[w]) return false;
    return true;
  }
  void grow() {
    std::vector<std::uint32_t> bigger(table_.size() * 2, none);
    const std::size_t mask = bigger.size() - 1;
    for (std::uint32_t id = 0; id < count_; ++id) {
      std::size_t slot = hash(state(id)) & mask;
      while (bigger[slot] != none) slot = (slot + 1) & mask;
      bigger[slot] = id;
    }
    table_.swap(bigger);
  }

  std::size_t words_;
  std::size_t count_ = 0;
  std::vector<Word> pool_;
  std::vector<std::uint32_t> table_;
};

// State -> heuristic value for one task; cleared when it reaches `cap` states, so that its memory
// stays bounded.
class HeuristicMemo {
public:
  explicit HeuristicMemo(std::size_t cap = std::size_t{1} << 20) : cap_(cap) {}

  // Forgets everything unless the values are for `key` already (states of `words` words).
  void use_for(std::uint64_t key, std::size_t words) {
    if (valid_ && key == key_ && words == states_.words()) return;
    valid_ = true, key_ = key;
    states_.clear(words);
    values_.clear();
  }
  std::optional<double> find(const Word* s) const {
    if (!valid_) return std::nullopt;
    const std::uint32_t id = states_.find(s);
    if (id == StateIndex::none) return std::nullopt;
    return values_[id];
  }
  void insert(const Word* s, double value) {
    if (!valid_) return;
    if (values_.size() >= cap_) states_.clear(states_.words()), values_.clear();
    if (states_.find_or_insert(s).second) values_.push_back(value);
  }
  std::size_t size() const { return values_.size(); }

private:
  std::size_t cap_;
  bool valid_ = false;
  std::uint64_t key_ = 0;
  StateIndex states_;
  std::vector<double> values_;
};

}  // namespace dpa::planning
