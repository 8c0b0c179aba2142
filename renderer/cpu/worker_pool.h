// The CPU backend's threads: a pool of workers kept for the life of the thread that renders, parked
// on a condition variable between loops, so a parallel loop costs a wake-up instead of a thread
// start and join (several loops a frame). Internal to renderer/cpu/.
#pragma once

#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <exception>
#include <functional>
#include <mutex>
#include <thread>
#include <vector>

namespace arealight::cpu {

class WorkerPool {
 public:
  WorkerPool() = default;
  WorkerPool(const WorkerPool&) = delete;
  WorkerPool& operator=(const WorkerPool&) = delete;
  ~WorkerPool();

  // Runs fn(b, e) over [0, n) in chunks of `grain` (the last one shorter) on the calling thread
  // and up to threads - 1 workers, each chunk once, and returns when every chunk has ended. The
  // first exception a chunk throws is rethrown here, once every chunk begun has ended (the ones
  // not begun are dropped); the pool stays usable. A worker that wakes after the caller ran out of
  // chunks takes no part: a descheduled worker never holds the loop up. Called from inside fn
  // (on any thread), the nested loop runs on its caller alone. One caller at a time (the pool of
  // thread_pool() is its thread's own).
  void run(int n, int grain, int threads, const std::function<void(int, int)>& fn);

  // Worker threads started so far (they stay until the pool ends).
  int workers() const;

 private:
  void work(int index);
  void claim_chunks(const std::function<void(int, int)>& fn, int n, int grain);
  void run_alone(int n, int grain, const std::function<void(int, int)>& fn);
  void grow(int count);

  mutable std::mutex mutex_;
  std::condition_variable wake_;  // workers: a new loop, or the end
  std::condition_variable done_;  // the caller: the last worker in the loop left it
  std::vector<std::thread> threads_;
  // The loop in progress (guarded by mutex_, but for the chunk counter).
  const std::function<void(int, int)>* fn_ = nullptr;
  int n_ = 0, grain_ = 1, helpers_ = 0;
  std::uint64_t generation_ = 0;  // one per loop
  bool open_ = false;             // workers may still join the loop
  int inside_ = 0;                // workers in the loop now
  std::exception_ptr error_;      // the first chunk's exception
  bool stop_ = false;
  std::atomic<std::int64_t> next_{0};  // the next chunk's first index (64 bits: never wraps)
};

// The pool of the calling thread (made on first use; every thread that renders has its own).
WorkerPool& thread_pool();

}  // namespace arealight::cpu
