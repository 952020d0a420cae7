// A binary archive for checkpoints: a type writes and reads itself with one member template,
// `template <typename Archive> void serialize(Archive& ar) { ar(a_, b_); }`, called with an
// ArchiveWriter to save and an ArchiveReader to restore (Archive::loading tells them apart). The
// bytes are the machine's own (a checkpoint resumes a run on the machine that wrote it); a reader
// checks every count against the bytes left, so a truncated or foreign file is a dpa::Error naming
// it, never a crash or a huge allocation.
#pragma once

#include <concepts>
#include <cstdint>
#include <cstring>
#include <optional>
#include <random>
#include <sstream>
#include <string>
#include <string_view>
#include <type_traits>
#include <utility>
#include <vector>

#include <Eigen/Core>

#include "dpa/core/error.hpp"

namespace dpa {

class ArchiveWriter;
class ArchiveReader;

// A type that saves and restores itself through serialize(ArchiveWriter&) and serialize(ArchiveReader&).
template <typename T>
concept Serializable = requires(T& t, ArchiveWriter& w, ArchiveReader& r) {
  t.serialize(w);
  t.serialize(r);
};

class ArchiveWriter {
public:
  static constexpr bool loading = false;

  template <typename... T>
  void operator()(const T&... values) {
    (put(values), ...);
  }
  const std::string& bytes() const { return out_; }
  std::string take() { return std::move(out_); }

  void raw(const void* data, std::size_t size) {
    if (size > 0) out_.append(static_cast<const char*>(data), size);  // an empty matrix's data() is null
  }
  void count(std::size_t n) { put(static_cast<std::uint64_t>(n)); }

private:
  template <typename T>
  void put(const T& v) {
    if constexpr (std::is_arithmetic_v<T> || std::is_enum_v<T>) {
      raw(&v, sizeof v);
    } else if constexpr (std::is_same_v<T, std::string>) {
      count(v.size());
      raw(v.data(), v.size());
    } else if constexpr (requires { T::word_size; T::state_size; T::default_seed; }) {  // a <random> engine
      std::ostringstream s;
      s << v;
      put(s.str());
    } else if constexpr (requires { v.rows(); v.cols(); v.data(); }) {  // an Eigen matrix or vector
      count(static_cast<std::size_t>(v.rows()));
      count(static_cast<std::size_t>(v.cols()));
      raw(v.data(), sizeof(typename T::Scalar) * static_cast<std::size_t>(v.size()));
    } else if constexpr (requires { v.has_value(); *v; }) {
      put(v.has_value());
      if (v) put(*v);
    } else if constexpr (requires { v.first; v.second; }) {
      put(v.first);
      put(v.second);
    } else if constexpr (requires { v.size(); v.begin(); typename T::value_type; }) {
      count(v.size());
      for (const auto& x : v) put(x);
    } else {
      static_assert(Serializable<T>, "ArchiveWriter: the type has no serialize(Archive&)");
      const_cast<T&>(v).serialize(*this);  // writing reads the object only
    }
  }

  std::string out_;
};

class ArchiveReader {
public:
  static constexpr bool loading = true;

  // `name` says what is read in messages (a file name). The reader views `bytes`, which must outlive it;
  // a temporary string would dangle, so it is refused at compile time.
  ArchiveReader(std::string_view bytes, std::string name) : in_(bytes), name_(std::move(name)) {}
  ArchiveReader(std::string&& bytes, std::string name) = delete;

  template <typename... T>
  void operator()(T&... values) {
    (get(values), ...);
  }
  const std::string& name() const { return name_; }
  std::size_t position() const { return pos_; }
  bool done() const { return pos_ == in_.size(); }

  void raw(void* data, std::size_t size) {
    need(size, "bytes");
    if (size == 0) return;  // memcpy must not see the null data() of an empty matrix
    std::memcpy(data, in_.data() + pos_, size);
    pos_ += size;
  }
  // A count of elements at least `element_bytes` long each: more than the bytes left is corrupt.
  std::size_t count(std::size_t element_bytes = 1) {
    std::uint64_t n = 0;
    raw(&n, sizeof n);
    if (element_bytes > 0 && n > (in_.size() - pos_) / element_bytes)
      fail("{}: corrupt or truncated at byte {} (a count of {} with {} bytes left)", name_, pos_, n, in_.size() - pos_);
    return static_cast<std::size_t>(n);
  }
  [[noreturn]] void corrupt(std::string_view what) const {
    fail("{}: corrupt at byte {} ({})", name_, pos_, what);
  }

private:
  void need(std::size_t size, const char* what) const {
    if (size > in_.size() - pos_)
      fail("{}: truncated at byte {} ({} {} needed, {} left)", name_, pos_, size, what, in_.size() - pos_);
  }

  template <typename T>
  void get(T& v) {
    if constexpr (std::is_same_v<T, bool>) {
      std::uint8_t b = 0;
      raw(&b, 1);
      if (b > 1) corrupt("a flag that is neither 0 nor 1");
      v = b != 0;
    } else if constexpr (std::is_arithmetic_v<T> || std::is_enum_v<T>) {
      raw(&v, sizeof v);
    } else if constexpr (std::is_same_v<T, std::string>) {
      v.resize(count());
      raw(v.data(), v.size());
    } else if constexpr (requires { T::word_size; T::state_size; T::default_seed; }) {
      std::string text;
      get(text);
      std::istringstream s(text);
      s >> v;
      if (!s) corrupt("a random engine's state");
    } else if constexpr (requires { v.rows(); v.cols(); v.data(); }) {
      const std::size_t rows = count(0), cols = count(0);
      if (rows && cols > (in_.size() - pos_) / rows / sizeof(typename T::Scalar))
        corrupt(fmt::format("a {} x {} matrix larger than the file", rows, cols));
      if ((T::RowsAtCompileTime != Eigen::Dynamic && static_cast<Eigen::Index>(rows) != T::RowsAtCompileTime) ||
          (T::ColsAtCompileTime != Eigen::Dynamic && static_cast<Eigen::Index>(cols) != T::ColsAtCompileTime))
        corrupt(fmt::format("a {} x {} matrix where the type fixes its shape", rows, cols));
      v.resize(static_cast<Eigen::Index>(rows), static_cast<Eigen::Index>(cols));
      raw(v.data(), sizeof(typename T::Scalar) * rows * cols);
    } else if constexpr (requires { v.has_value(); v.emplace(); }) {
      bool present = false;
      get(present);
      if (!present) v.reset();
      else get(v.emplace());
    } else if constexpr (requires { v.first; v.second; }) {
      get(v.first);
      get(v.second);
    } else if constexpr (requires { v.resize(std::size_t{}); typename T::value_type; }) {
      v.clear();
      v.resize(count());
      for (auto& x : v) get(x);
    } else {
      static_assert(Serializable<T>, "ArchiveReader: the type has no serialize(Archive&)");
      v.serialize(*this);
    }
  }

  std::string_view in_;
  std::size_t pos_ = 0;
  std::string name_;
};

// Reads a vector of elements constructed from `prototype` (types without a default constructor, or
// whose configuration the program sets: a fitted policy restores into a copy of its prototype).
template <typename Archive, typename T>
void serialize_from_prototype(Archive& ar, std::vector<T>& v, const T& prototype) {
  if constexpr (Archive::loading) {
    const std::size_t n = ar.count();
    v.clear();
    v.reserve(n);
    for (std::size_t k = 0; k < n; ++k) {
      T x = prototype;
      ar(x);
      v.push_back(std::move(x));
    }
  } else {
    ar(v);
  }
}

}  // namespace dpa
