// core/parallel.hpp: the loop runs every task once and rethrows the lowest task's error; ThreadLimit
// caps the calling thread's OpenMP teams (nested loops included), restores the old cap, and leaves
// other threads alone.
#include <dpa/core/parallel.hpp>

#include <algorithm>
#include <atomic>
#include <set>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

#include <catch2/catch.hpp>

#include <dpa/core/error.hpp>

#ifdef _OPENMP
#include <omp.h>

// The file's own namespace: the layer's test files compile as one translation unit.
namespace test_parallel {
#endif

TEST_CASE("parallel_for runs every task once, on any thread count", "[core][parallel]") {
  for (int threads : {0, 1, 2, 3}) {
    std::vector<int> hits(97, 0);
    dpa::parallel_for(97, threads, [&](dpa::Index i) { ++hits[static_cast<std::size_t>(i)]; });
    CHECK(std::all_of(hits.begin(), hits.end(), [](int h) { return h == 1; }));
  }
  int calls = 0;
  dpa::parallel_for(0, 2, [&](dpa::Index) { ++calls; });
  CHECK(calls == 0);
}

TEST_CASE("parallel_for rethrows the error of the lowest failing task", "[core][parallel]") {
  for (int threads : {1, 2}) {
    std::atomic<int> ran{0};
    try {
      dpa::parallel_for(40, threads, [&](dpa::Index i) {
        ++ran;
        if (i == 31 || i == 7) dpa::fail("task {} failed", i);
      });
      FAIL("no error");
    } catch (const dpa::Error& e) {
      CHECK(std::string(e.what()) == "task 7 failed");
    }
    CHECK(ran.load() == 40);  // the other tasks still ran: none is silently skipped
  }
}

#ifdef _OPENMP
TEST_CASE("ThreadLimit caps the calling thread's OpenMP loops and restores the cap", "[core][parallel]") {
  const dpa::ThreadLimit wide(4);  // so that the test means the same on a machine of any size
  REQUIRE(dpa::ThreadLimit::current() == 4);
  {
    const dpa::ThreadLimit one(1);
    CHECK(dpa::ThreadLimit::current() == 1);
    // A loop asking for the default team, and a loop nested in a one-thread loop (how an
    // abstraction with threads = 1 calls a learner), both run on this thread only.
    std::vector<int> team(8, -1), nested(8, -1);
    dpa::parallel_for(8, 0, [&](dpa::Index i) { team[static_cast<std::size_t>(i)] = omp_get_num_threads(); });
    dpa::parallel_for(2, 1, [&](dpa::Index) {
      dpa::parallel_for(8, 0, [&](dpa::Index i) { nested[static_cast<std::size_t>(i)] = omp_get_num_threads(); });
    });
    CHECK(std::set<int>(team.begin(), team.end()) == std::set<int>{1});
    CHECK(std::set<int>(nested.begin(), nested.end()) == std::set<int>{1});
    { const dpa::ThreadLimit zero(0); CHECK(dpa::ThreadLimit::current() == 1); }  // 0 changes nothing
  }
  CHECK(dpa::ThreadLimit::current() == 4);
  int seen_elsewhere = 0;
  std::thread other([&] {
    const dpa::ThreadLimit two(2);
    seen_elsewhere = dpa::ThreadLimit::current();
  });
  other.join();
  CHECK(seen_elsewhere == 2);
  CHECK(dpa::ThreadLimit::current() == 4);  // a cap set in another thread does not reach this one
}
#endif

}  // namespace test_parallel
