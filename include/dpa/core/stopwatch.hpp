// Wall-clock seconds since construction (a steady clock), for the per-stage and per-cycle timings.
#pragma once

#include <chrono>

namespace dpa {

class Stopwatch {
public:
  double seconds() const { return std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count(); }

private:
  std::chrono::steady_clock::time_point start_ = std::chrono::steady_clock::now();
};

}  // namespace dpa
