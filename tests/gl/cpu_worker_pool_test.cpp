// The CPU backend's worker pool (renderer/cpu/worker_pool.h): every index once, whatever the
// sizes; the caller waits for every chunk; an exception reaches the caller and leaves the pool
// usable; workers take part and are kept from loop to loop.
#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <condition_variable>
#include <mutex>
#include <stdexcept>
#include <thread>
#include <vector>

#include "renderer/cpu/worker_pool.h"

namespace arealight::cpu {
namespace {

// Waits (up to a bound far past any scheduling delay) until `flag` is set; false if it never was.
bool wait_for(const std::atomic<bool>& flag) {
  const auto until = std::chrono::steady_clock::now() + std::chrono::seconds(20);
  while (!flag.load()) {
    if (std::chrono::steady_clock::now() > until) return false;
    std::this_thread::yield();
  }
  return true;
}

TEST(CpuWorkerPool, EveryIndexRunsExactlyOnceAndHasEndedWhenRunReturns) {
  WorkerPool pool;
  const std::thread::id caller = std::this_thread::get_id();
  for (int n : {0, 1, 2, 3, 7, 63, 64, 65, 1000, 4097}) {
    for (int grain : {1, 3, 64, 1000, 5000}) {
      for (int threads : {1, 2, 3, 5, 8}) {
        SCOPED_TRACE(::testing::Message() << "n " << n << " grain " << grain << " threads " << threads);
        std::vector<std::atomic<int>> count(std::size_t(n) + 1);
        std::atomic<bool> bad_chunk{false};
        pool.run(n, grain, threads, [&](int b, int e) {
          if (b < 0 || e > n || b >= e || e - b > grain || b % grain != 0) bad_chunk = true;
          // Chunks on workers end late: run must still wait for them.
          if (std::this_thread::get_id() != caller)
            std::this_thread::sleep_for(std::chrono::microseconds(200));
          for (int i = b; i < e; ++i) ++count[std::size_t(i)];
        });
        EXPECT_FALSE(bad_chunk);
        int wrong = 0;
        for (int i = 0; i < n; ++i) wrong += count[std::size_t(i)].load() != 1;
        EXPECT_EQ(wrong, 0) << "indices not run exactly once by the time run returned";
        EXPECT_EQ(count[std::size_t(n)].load(), 0);
      }
    }
  }
  // Threads are started once and kept: at most the most helpers any loop asked for (7).
  EXPECT_GE(pool.workers(), 1);
  EXPECT_LE(pool.workers(), 7);
  const int kept = pool.workers();
  for (int k = 0; k < 50; ++k) pool.run(64, 1, 8, [](int, int) {});
  EXPECT_EQ(pool.workers(), kept) << "no new thread per loop";
}

TEST(CpuWorkerPool, WorkersTakePart) {
  // Two chunks, the one on the caller waits for the other to have run elsewhere: a pool that ran
  // every chunk on the caller would never see it.
  WorkerPool pool;
  const std::thread::id caller = std::this_thread::get_id();
  for (int round = 0; round < 20; ++round) {
    std::atomic<bool> elsewhere{false}, waited{true};
    pool.run(2, 1, 2, [&](int, int) {
      if (std::this_thread::get_id() != caller)
        elsewhere = true;
      else if (!wait_for(elsewhere))
        waited = false;
    });
    ASSERT_TRUE(waited) << "round " << round << ": no worker ran a chunk";
  }
  EXPECT_EQ(pool.workers(), 1);
}

TEST(CpuWorkerPool, AnExceptionInOneChunkReachesTheCallerAndThePoolStaysUsable) {
  WorkerPool pool;
  const std::thread::id caller = std::this_thread::get_id();
  // Thrown on the caller, and (second) on a worker while the caller waits for it.
  try {
    pool.run(100, 1, 2, [](int b, int) {
      if (b == 37) throw std::runtime_error("chunk 37");
    });
    ADD_FAILURE() << "no exception reached the caller";
  } catch (const std::runtime_error& e) {
    EXPECT_STREQ(e.what(), "chunk 37");
  }
  for (int round = 0; round < 5; ++round) {
    std::atomic<bool> thrown{false};
    try {
      pool.run(2, 1, 2, [&](int, int) {
        if (std::this_thread::get_id() != caller) {
          thrown = true;
          throw std::runtime_error("on a worker");
        }
        wait_for(thrown);
      });
      ADD_FAILURE() << "no exception reached the caller";
    } catch (const std::runtime_error& e) {
      EXPECT_STREQ(e.what(), "on a worker");
    }
  }
  // Usable afterwards: every index once again.
  std::vector<std::atomic<int>> count(1000);
  pool.run(1000, 7, 2, [&](int b, int e) {
    for (int i = b; i < e; ++i) ++count[std::size_t(i)];
  });
  int wrong = 0;
  for (const std::atomic<int>& c : count) wrong += c.load() != 1;
  EXPECT_EQ(wrong, 0);
}

TEST(CpuWorkerPool, ALoopInsideAChunkRunsOnItsCaller) {
  // A nested loop would wait on the pool it runs in; it runs alone instead, every index once.
  WorkerPool pool;
  std::vector<std::atomic<int>> count(64 * 64);
  pool.run(64, 1, 2, [&](int b, int e) {
    for (int i = b; i < e; ++i) {
      const std::thread::id here = std::this_thread::get_id();
      std::atomic<bool> moved{false};
      thread_pool().run(64, 4, 2, [&](int b2, int e2) {
        if (std::this_thread::get_id() != here) moved = true;
        for (int j = b2; j < e2; ++j) ++count[std::size_t(i * 64 + j)];
      });
      EXPECT_FALSE(moved);
    }
  });
  int wrong = 0;
  for (const std::atomic<int>& c : count) wrong += c.load() != 1;
  EXPECT_EQ(wrong, 0);
}

}  // namespace
}  // namespace arealight::cpu
