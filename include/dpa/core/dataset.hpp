// InitiationData and TransitionData: the agent's experience as struct-of-arrays.
// id = (s, o, f(s,o)) and td = (s, o, r, s', g, m, O') of the paper. States are stored one per column
// in matrices that grow geometrically, so appending a row is amortised O(state_dim) and the rows of
// one option are an index list into the shared storage, never a copy of all data.
#pragma once

#include <algorithm>
#include <cstdint>
#include <map>
#include <span>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "dpa/core/error.hpp"
#include "dpa/core/types.hpp"
#include "dpa/detail/huge_pages.hpp"

namespace dpa {

namespace detail {

// A dim x capacity matrix whose first `size` columns are in use; doubles its capacity when full.
class ColumnStore {
public:
  explicit ColumnStore(Index dim = 0) : data_(dim, 0) {}

  Index dim() const { return data_.rows(); }
  Index size() const { return size_; }

  void reserve(Index n) {
    if (n > data_.cols()) set_capacity(n);
  }

  template <typename Derived>
  void push_back(const Eigen::MatrixBase<Derived>& column) {
    grow_to(size_ + 1);
    data_.col(size_++) = column;
  }

  template <typename Derived>
  void push_back_block(const Eigen::MatrixBase<Derived>& block) {
    grow_to(size_ + block.cols());
    data_.middleCols(size_, block.cols()) = block;
    size_ += block.cols();
  }

  PointsView all() const { return data_.leftCols(size_); }
  StateView col(Index i) const { return data_.col(i); }

private:
  void grow_to(Index n) {
    if (n > data_.cols()) set_capacity(std::max<Index>(n, 2 * data_.cols() + 16));
  }

  // A large store asks for huge pages: filling it then faults far fewer pages in.
  void set_capacity(Index columns) {
    data_.conservativeResize(Eigen::NoChange, columns);
    advise_huge_pages(data_.data(), sizeof(Scalar) * static_cast<std::size_t>(data_.size()));
  }

  Points data_;
  Index size_ = 0;
};

inline void check_state_dim(Index expected, Index got, const char* what) {
  if (expected != got) fail("{}: state has dimension {}, the dataset has dimension {}", what, got, expected);
}

template <typename Derived>
void check_finite(const Eigen::MatrixBase<Derived>& values, const char* what) {
  if (!values.allFinite()) fail("{}: state holds a NaN or infinite value", what);
}

inline void check_option(OptionId option, const char* what) {
  if (option < 0) fail("{}: option id {} is negative", what, option);
}

// Rows grouped by option id, kept up to date on append.
class RowsByOption {
public:
  RowsByOption() = default;
  // A copy must not remember the original's last list (it would append to the original's rows).
  RowsByOption(const RowsByOption& o) : rows_(o.rows_) {}
  RowsByOption(RowsByOption&& o) noexcept : rows_(std::move(o.rows_)), last_(o.last_), last_option_(o.last_option_) {
    o.last_ = nullptr;
  }
  RowsByOption& operator=(const RowsByOption& o) {
    if (this != &o) rows_ = o.rows_, last_ = nullptr;
    return *this;
  }
  RowsByOption& operator=(RowsByOption&& o) noexcept {
    if (this != &o) rows_ = std::move(o.rows_), last_ = o.last_, last_option_ = o.last_option_, o.last_ = nullptr;
    return *this;
  }

  void add(OptionId option, Index row) {
    // Rows usually arrive in runs of few distinct options: remember the last one to skip the lookup.
    if (!last_ || last_option_ != option) {
      last_ = &rows_[option];
      last_option_ = option;
    }
    last_->push_back(row);
  }
  std::span<const Index> rows(OptionId option) const {
    auto it = rows_.find(option);
    if (it == rows_.end()) return {};
    return it->second;
  }
  std::vector<OptionId> ids() const {
    std::vector<OptionId> out;
    for (const auto& [id, rows] : rows_) out.push_back(id);
    return out;
  }

private:
  std::map<OptionId, std::vector<Index>> rows_;  // node-based: last_ stays valid on insert
  std::vector<Index>* last_ = nullptr;
  OptionId last_option_ = 0;
};

}  // namespace detail

// Copies the given columns of `points` into a new matrix (the one place where data is copied).
template <typename Derived>
Points gather_columns(const Eigen::MatrixBase<Derived>& points, std::span<const Index> columns) {
  Points out(points.rows(), static_cast<Index>(columns.size()));
  for (std::size_t k = 0; k < columns.size(); ++k) out.col(static_cast<Index>(k)) = points.col(columns[k]);
  return out;
}

// Feasibility samples: at a visited state s, could option o run? One row per (state, option).
class InitiationData {
public:
  explicit InitiationData(Index state_dim = 0) : states_(state_dim) {}

  Index size() const { return states_.size(); }
  bool empty() const { return size() == 0; }
  Index state_dim() const { return states_.dim(); }
  void reserve(Index rows) {
    states_.reserve(rows);
    options_.reserve(static_cast<std::size_t>(rows));
    feasible_.reserve(static_cast<std::size_t>(rows));
  }

  template <typename Derived>
  void append(const Eigen::MatrixBase<Derived>& state, OptionId option, bool feasible) {
    detail::check_state_dim(state_dim(), state.size(), "InitiationData::append");
    detail::check_finite(state, "InitiationData::append");
    detail::check_option(option, "InitiationData::append");
    by_option_.add(option, size());
    states_.push_back(state);
    options_.push_back(option);
    feasible_.push_back(feasible ? 1 : 0);
  }

  // Appends a block: one state per column of `states`, with its option and feasibility.
  template <typename Derived>
  void append(const Eigen::MatrixBase<Derived>& states, std::span<const OptionId> options,
              std::span<const std::uint8_t> feasible) {
    if (static_cast<std::size_t>(states.cols()) != options.size() || options.size() != feasible.size())
      fail("InitiationData::append: {} states, {} options and {} feasibility flags (all must be equal)",
           states.cols(), options.size(), feasible.size());
    detail::check_state_dim(state_dim(), states.rows(), "InitiationData::append");
    detail::check_finite(states, "InitiationData::append");
    for (std::size_t k = 0; k < options.size(); ++k) {
      detail::check_option(options[k], "InitiationData::append");
      by_option_.add(options[k], size() + static_cast<Index>(k));
    }
    states_.push_back_block(states);
    options_.insert(options_.end(), options.begin(), options.end());
    for (auto f : feasible) feasible_.push_back(f ? 1 : 0);
  }

  void append(const InitiationData& other) {
    if (other.empty()) return;
    append(other.states(), other.options(), other.feasible_flags());
  }

  PointsView states() const { return states_.all(); }
  StateView state(Index row) const { return states_.col(row); }
  OptionId option(Index row) const { return options_[static_cast<std::size_t>(row)]; }
  bool feasible(Index row) const { return feasible_[static_cast<std::size_t>(row)] != 0; }
  std::span<const OptionId> options() const { return options_; }
  std::span<const std::uint8_t> feasible_flags() const { return feasible_; }

  // The rows that ask about `option`, in row order (empty if none).
  std::span<const Index> rows_of(OptionId option) const { return by_option_.rows(option); }
  // The distinct option ids present, ascending.
  std::vector<OptionId> option_ids() const { return by_option_.ids(); }

  // Saves or restores every row (core/archive.hpp). Rows come in runs asking about one state for
  // many options, so a state is written once per run.
  template <typename Archive>
  void serialize(Archive& ar) {
    Index dim = state_dim(), rows = size();
    ar(dim, rows, options_, feasible_);
    if constexpr (Archive::loading) {
      if (dim < 0 || rows < 0 || options_.size() != static_cast<std::size_t>(rows) || feasible_.size() != options_.size())
        ar.corrupt("initiation rows of inconsistent sizes");
      const auto options = std::move(options_);
      const auto feasible = std::move(feasible_);
      *this = InitiationData(dim);
      reserve(rows);
      State s(dim);
      for (Index r = 0; r < rows; ++r) {
        bool fresh = false;
        ar(fresh);
        if (fresh || r == 0) ar.raw(s.data(), sizeof(Scalar) * static_cast<std::size_t>(dim));
        append(s, options[static_cast<std::size_t>(r)], feasible[static_cast<std::size_t>(r)] != 0);
      }
    } else {
      for (Index r = 0; r < rows; ++r) {
        const bool fresh = r == 0 || state(r) != state(r - 1);
        ar(fresh);
        if (fresh) {
          const State s = state(r);
          ar.raw(s.data(), sizeof(Scalar) * static_cast<std::size_t>(dim));
        }
      }
    }
  }

private:
  detail::ColumnStore states_;
  std::vector<OptionId> options_;
  std::vector<std::uint8_t> feasible_;
  detail::RowsByOption by_option_;
};

// One option execution, as handed to TransitionData::append.
struct Transition {
  OptionId option = 0;
  State state;
  State next_state;
  Scalar reward = 0;
  std::int64_t episode = 0;
  bool done = false;
  bool goal = false;                     // the task goal held at next_state
  std::vector<OptionId> next_options{};  // O': the options executable at next_state
};

// Option executions that changed the state. The mask of each row is computed on append with an
// absolute tolerance (default_mask_tolerance unless the constructor says otherwise).
class TransitionData {
public:
  explicit TransitionData(Index state_dim = 0, Scalar mask_tolerance = default_mask_tolerance)
      : states_(state_dim), next_states_(state_dim), tolerance_(mask_tolerance) {
    if (!(mask_tolerance >= 0)) fail("TransitionData: mask tolerance {} must be >= 0", mask_tolerance);
    next_offsets_.push_back(0);
  }

  Index size() const { return states_.size(); }
  bool empty() const { return size() == 0; }
  Index state_dim() const { return states_.dim(); }
  Scalar mask_tolerance() const { return tolerance_; }
  // Room for `rows` rows in every per-row array, so that reading a table does not copy them as they grow.
  void reserve(Index rows) {
    states_.reserve(rows);
    next_states_.reserve(rows);
    const auto n = u(rows);
    options_.reserve(n);
    rewards_.reserve(n);
    episodes_.reserve(n);
    done_.reserve(n);
    goal_.reserve(n);
    next_offsets_.reserve(n + 1);
    mask_ids_.reserve(n);
  }

  // Records that an episode starts from `initial_state` (the reset state). Rows appended for a new
  // episode id without this call start their episode from their own pre-state.
  template <typename Derived>
  void begin_episode(std::int64_t episode, const Eigen::MatrixBase<Derived>& initial_state) {
    detail::check_state_dim(state_dim(), initial_state.size(), "TransitionData::begin_episode");
    detail::check_finite(initial_state, "TransitionData::begin_episode");
    initial_states_.push_back(initial_state);
    initial_episode_ids_.push_back(episode);
    initial_first_rows_.push_back(size());
  }

  void append(const Transition& t) {
    append(t.option, t.state, t.next_state, t.reward, t.episode, t.done, t.goal, t.next_options);
  }

  template <typename DerivedA, typename DerivedB>
  void append(OptionId option, const Eigen::MatrixBase<DerivedA>& state, const Eigen::MatrixBase<DerivedB>& next_state,
              Scalar reward, std::int64_t episode = 0, bool done = false, bool goal = false,
              std::span<const OptionId> next_options = {}) {
    detail::check_state_dim(state_dim(), state.size(), "TransitionData::append (state)");
    detail::check_state_dim(state_dim(), next_state.size(), "TransitionData::append (next state)");
    detail::check_finite(state, "TransitionData::append (state)");
    detail::check_finite(next_state, "TransitionData::append (next state)");
    detail::check_option(option, "TransitionData::append");
    if (!std::isfinite(reward)) fail("TransitionData::append: reward {} is not finite", reward);
    for (auto o : next_options) detail::check_option(o, "TransitionData::append (next options)");
    if (initial_episode_ids_.empty() || initial_episode_ids_.back() != episode) begin_episode(episode, state);
    by_option_.add(option, size());
    mask_ids_.push_back(intern_mask(changed_variables(state, next_state, tolerance_)));
    states_.push_back(state);
    next_states_.push_back(next_state);
    options_.push_back(option);
    rewards_.push_back(reward);
    episodes_.push_back(episode);
    done_.push_back(done ? 1 : 0);
    goal_.push_back(goal ? 1 : 0);
    next_values_.insert(next_values_.end(), next_options.begin(), next_options.end());
    next_offsets_.push_back(next_values_.size());
  }

  // Appends every row of `other` (for instance the data of a new cycle), with its episodes.
  void append(const TransitionData& other) {
    if (other.state_dim() != state_dim())
      fail("TransitionData::append: the other dataset has dimension {}, this one {}", other.state_dim(), state_dim());
    std::size_t k = 0;  // the other's initial states, each replayed just before the row it preceded
    auto replay_initial_states_up_to = [&](Index row) {
      for (; k < other.initial_first_rows_.size() && other.initial_first_rows_[k] <= row; ++k)
        begin_episode(other.initial_episode_ids_[k], other.initial_states_.col(static_cast<Index>(k)));
    };
    for (Index i = 0; i < other.size(); ++i) {
      replay_initial_states_up_to(i);
      append(other.option(i), other.state(i), other.next_state(i), other.reward(i), other.episode(i), other.done(i),
             other.goal(i), other.next_options(i));
    }
    replay_initial_states_up_to(other.size());
  }

  PointsView states() const { return states_.all(); }
  PointsView next_states() const { return next_states_.all(); }
  StateView state(Index row) const { return states_.col(row); }
  StateView next_state(Index row) const { return next_states_.col(row); }
  OptionId option(Index row) const { return options_[u(row)]; }
  Scalar reward(Index row) const { return rewards_[u(row)]; }
  std::int64_t episode(Index row) const { return episodes_[u(row)]; }
  bool done(Index row) const { return done_[u(row)] != 0; }
  bool goal(Index row) const { return goal_[u(row)] != 0; }
  std::span<const OptionId> next_options(Index row) const {
    return std::span<const OptionId>(next_values_).subspan(next_offsets_[u(row)],
                                                           next_offsets_[u(row) + 1] - next_offsets_[u(row)]);
  }
  bool has_next_options() const { return !next_values_.empty(); }

  std::span<const OptionId> options() const { return options_; }
  std::span<const Scalar> rewards() const { return rewards_; }
  std::span<const std::int64_t> episodes() const { return episodes_; }
  std::span<const std::uint8_t> done_flags() const { return done_; }
  std::span<const std::uint8_t> goal_flags() const { return goal_; }

  // The mask of a row, and the table of distinct masks (in order of first appearance).
  const Mask& mask(Index row) const { return masks_[static_cast<std::size_t>(mask_ids_[u(row)])]; }
  int mask_id(Index row) const { return mask_ids_[u(row)]; }
  const std::vector<Mask>& distinct_masks() const { return masks_; }

  std::span<const Index> rows_of(OptionId option) const { return by_option_.rows(option); }
  std::vector<OptionId> option_ids() const { return by_option_.ids(); }

  // The reset state of each episode, one per column, in episode order.
  PointsView initial_states() const { return initial_states_.all(); }
  std::span<const std::int64_t> initial_state_episodes() const { return initial_episode_ids_; }

  // Saves or restores every row and reset state (core/archive.hpp); restoring appends them again,
  // so the masks and the per-option index are recomputed as they were.
  template <typename Archive>
  void serialize(Archive& ar) {
    Index dim = state_dim();
    Scalar tolerance = tolerance_;
    Points starts = states(), ends = next_states(), initial = initial_states();
    ar(dim, tolerance, starts, ends, options_, rewards_, episodes_, done_, goal_, next_offsets_, next_values_, initial,
       initial_episode_ids_, initial_first_rows_);
    if constexpr (Archive::loading) {
      const auto n = static_cast<std::size_t>(starts.cols());
      if (starts.rows() != dim || ends.rows() != dim || ends.cols() != starts.cols() || options_.size() != n ||
          rewards_.size() != n || episodes_.size() != n || done_.size() != n || goal_.size() != n ||
          next_offsets_.size() != n + 1 || next_offsets_.back() != next_values_.size() ||
          initial.cols() != static_cast<Index>(initial_episode_ids_.size()) ||
          initial_first_rows_.size() != initial_episode_ids_.size() || (initial.cols() && initial.rows() != dim))
        ar.corrupt("transition rows of inconsistent sizes");
      TransitionData t(dim, tolerance);
      t.reserve(static_cast<Index>(n));
      std::size_t k = 0;
      auto replay_initial_states_up_to = [&](std::size_t row) {
        for (; k < initial_first_rows_.size() && static_cast<std::size_t>(initial_first_rows_[k]) <= row; ++k)
          t.begin_episode(initial_episode_ids_[k], initial.col(static_cast<Index>(k)));
      };
      for (std::size_t i = 0; i < n; ++i) {
        replay_initial_states_up_to(i);
        if (next_offsets_[i] > next_offsets_[i + 1]) ar.corrupt("transition rows of inconsistent sizes");
        const std::span<const OptionId> next(next_values_.data() + next_offsets_[i], next_offsets_[i + 1] - next_offsets_[i]);
        t.append(options_[i], starts.col(static_cast<Index>(i)), ends.col(static_cast<Index>(i)), rewards_[i], episodes_[i],
                 done_[i] != 0, goal_[i] != 0, next);
      }
      replay_initial_states_up_to(n);
      *this = std::move(t);
    }
  }

private:
  static std::size_t u(Index i) { return static_cast<std::size_t>(i); }

  int intern_mask(Mask&& mask) {
    auto it = std::find(masks_.begin(), masks_.end(), mask);
    if (it != masks_.end()) return static_cast<int>(it - masks_.begin());
    masks_.push_back(std::move(mask));
    return static_cast<int>(masks_.size() - 1);
  }

  detail::ColumnStore states_, next_states_;
  Scalar tolerance_;
  std::vector<OptionId> options_;
  std::vector<Scalar> rewards_;
  std::vector<std::int64_t> episodes_;
  std::vector<std::uint8_t> done_, goal_;
  std::vector<std::size_t> next_offsets_;
  std::vector<OptionId> next_values_;
  std::vector<int> mask_ids_;
  std::vector<Mask> masks_;
  detail::RowsByOption by_option_;
  detail::ColumnStore initial_states_{state_dim()};
  std::vector<std::int64_t> initial_episode_ids_;
  std::vector<Index> initial_first_rows_;
};

}  // namespace dpa
