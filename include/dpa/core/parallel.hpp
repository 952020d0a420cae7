// The one OpenMP loop every layer uses, and a cap on how many threads the calling thread's OpenMP
// loops may use. Both compile to plain serial code without OpenMP.
//
// Why the cap: a learner's own loops (a grid search, a feature search) open an OpenMP team of
// omp_get_max_threads() threads wherever they are called from. Inside an abstraction asked for one
// thread, or in one of several trials running at once, that oversubscribes the cores, and idle team
// members spin at the loop's end, costing CPU and wall time. OpenMP keeps the team size per thread,
// so a cap set in one trial's thread leaves the others alone.
#pragma once

#include <algorithm>
#include <exception>
#include <vector>

#ifdef _OPENMP
#include <omp.h>
#endif

#include "dpa/core/types.hpp"

namespace dpa {

// Runs body(i) for i in [0, n) on `threads` OpenMP threads (0: omp_get_max_threads(), the OpenMP
// default or the calling thread's ThreadLimit). Tasks must be independent and write only their own
// slot. An exception in any task is rethrown after the loop, the lowest task index first, so that
// the message does not depend on the schedule either.
template <typename Body>
void parallel_for(Index n, int threads, Body&& body) {
  std::vector<std::exception_ptr> errors(static_cast<std::size_t>(std::max<Index>(n, 0)));
#ifdef _OPENMP
  const int team = threads > 0 ? threads : omp_get_max_threads();
#pragma omp parallel for schedule(dynamic, 1) num_threads(team)
#else
  (void)threads;
#endif
  for (Index i = 0; i < n; ++i) {
    try {
      body(i);
    } catch (...) {
      errors[static_cast<std::size_t>(i)] = std::current_exception();
    }
  }
  for (auto& e : errors)
    if (e) std::rethrow_exception(e);
}

// While alive, the calling thread's OpenMP loops (and those nested in them) use at most `threads`
// threads; threads <= 0 changes nothing. The previous setting comes back on destruction.
class ThreadLimit {
public:
  explicit ThreadLimit(int threads) {
#ifdef _OPENMP
    if (threads > 0) {
      previous_ = omp_get_max_threads();
      omp_set_num_threads(threads);
    }
#else
    (void)threads;
#endif
  }
  ~ThreadLimit() {
#ifdef _OPENMP
    if (previous_ > 0) omp_set_num_threads(previous_);
#endif
  }
  ThreadLimit(const ThreadLimit&) = delete;
  ThreadLimit& operator=(const ThreadLimit&) = delete;

  // The calling thread's current cap on an OpenMP team (1 without OpenMP).
  static int current() {
#ifdef _OPENMP
    return omp_get_max_threads();
#else
    return 1;
#endif
  }

private:
  int previous_ = 0;
};

}  // namespace dpa
