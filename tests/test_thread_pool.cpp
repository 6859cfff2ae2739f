// common/thread_pool.h: every item exactly once, distinct slots, loops from inside loops and
// from several threads at once, background jobs waited for or abandoned.
#include <catch2/catch.hpp>

#include <atomic>
#include <chrono>
#include <thread>
#include <vector>

#include "common/thread_pool.h"

using namespace mocast;

TEST_CASE("parallel_for runs every item exactly once, on distinct slots", "[thread_pool]") {
  for (int threads : {1, 2, 4}) {
    ThreadPool pool(threads);
    REQUIRE(pool.size() == threads);
    for (size_t n : {size_t(0), size_t(1), size_t(7), size_t(1000)}) {
      for (size_t grain : {size_t(1), size_t(3), size_t(64), size_t(5000)}) {
        std::vector<std::atomic<int>> hits(n);
        std::vector<std::atomic<int>> in_slot(size_t(pool.size()));
        std::atomic<bool> shared_slot{false}, bad_slot{false}, long_range{false};
        // Catch2's assertions are not thread-safe: the loop body only records.
        pool.parallel_for(n, grain, [&](size_t begin, size_t end, int slot) {
          if (slot < 0 || slot >= pool.size()) {
            bad_slot = true;
            return;
          }
          // One thread, or n <= grain, is a single call over everything.
          if (end - begin > grain && !(begin == 0 && end == n)) long_range = true;
          if (in_slot[size_t(slot)].fetch_add(1) != 0) shared_slot = true;
          for (size_t i = begin; i < end; ++i) hits[i].fetch_add(1);
          std::this_thread::yield();
          in_slot[size_t(slot)].fetch_sub(1);
        });
        CHECK_FALSE(bad_slot);
        CHECK_FALSE(long_range);
        CHECK_FALSE(shared_slot);
        for (size_t i = 0; i < n; ++i) REQUIRE(hits[i] == 1);
      }
    }
  }
}

TEST_CASE("loops started from inside a loop, and from several threads, finish", "[thread_pool]") {
  ThreadPool pool(3);
  std::atomic<size_t> total{0};
  // Every worker is busy with the outer loop: the inner loops are run by their callers.
  pool.parallel_for(6, 1, [&](size_t, size_t) {
    pool.parallel_for(100, 1, [&](size_t b, size_t e) { total += e - b; });
  });
  CHECK(total == 600);
  total = 0;
  std::vector<std::thread> callers;
  for (int t = 0; t < 4; ++t) {
    callers.emplace_back([&] {
      for (int r = 0; r < 20; ++r) pool.parallel_for(50, 2, [&](size_t b, size_t e) { total += e - b; });
    });
  }
  for (std::thread& t : callers) t.join();
  CHECK(total == 4 * 20 * 50);
}

TEST_CASE("a background job runs while the caller works; an abandoned one stops", "[thread_pool]") {
  ThreadPool pool(2);
  std::vector<int> done(40, 0);
  ParallelJob job = pool.start(done.size(), 1, [&](size_t b, size_t e, int) {
    for (size_t i = b; i < e; ++i) done[i] = 1;
  });
  job.wait();
  for (int d : done) REQUIRE(d == 1);

  std::atomic<int> started{0};
  {
    ParallelJob slow = pool.start(1000, 1, [&](size_t, size_t, int) {
      ++started;
      std::this_thread::sleep_for(std::chrono::milliseconds(2));
    });
    while (started == 0) std::this_thread::yield();
  }  // abandoned: waits for the range in progress, starts no more
  const int after = started;
  CHECK(after < 1000);
  std::this_thread::sleep_for(std::chrono::milliseconds(20));
  CHECK(started == after);

  ThreadPool serial(1);  // no workers: the job runs entirely in wait(), or not at all
  std::atomic<int> ran{0};
  { ParallelJob never = serial.start(10, 1, [&](size_t, size_t, int) { ++ran; }); }
  CHECK(ran == 0);
}
