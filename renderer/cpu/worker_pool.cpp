#include "renderer/cpu/worker_pool.h"

#include <algorithm>

namespace arealight::cpu {

namespace {

// Set while this thread runs a loop's chunks: a loop started inside one runs alone.
thread_local bool t_in_loop = false;

struct InLoop {
  bool was = t_in_loop;
  InLoop() { t_in_loop = true; }
  ~InLoop() { t_in_loop = was; }
};

}  // namespace

WorkerPool::~WorkerPool() {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    stop_ = true;
  }
  wake_.notify_all();
  for (std::thread& t : threads_) t.join();
}

int WorkerPool::workers() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return int(threads_.size());
}

void WorkerPool::grow(int count) {
  std::lock_guard<std::mutex> lock(mutex_);
  while (int(threads_.size()) < count) {
    const int index = int(threads_.size());
    threads_.emplace_back([this, index] { work(index); });
  }
}

void WorkerPool::run_alone(int n, int grain, const std::function<void(int, int)>& fn) {
  InLoop guard;
  for (std::int64_t b = 0; b < n; b += grain) fn(int(b), int(std::min<std::int64_t>(n, b + grain)));
}

void WorkerPool::claim_chunks(const std::function<void(int, int)>& fn, int n, int grain) {
  InLoop guard;
  for (;;) {
    const std::int64_t b = next_.fetch_add(grain);
    if (b >= n) return;
    try {
      fn(int(b), int(std::min<std::int64_t>(n, b + grain)));
    } catch (...) {
      std::lock_guard<std::mutex> lock(mutex_);
      if (!error_) error_ = std::current_exception();
      next_.store(n);  // the chunks not claimed yet are dropped
    }
  }
}

void WorkerPool::run(int n, int grain, int threads, const std::function<void(int, int)>& fn) {
  if (n <= 0) return;
  grain = std::max(1, grain);
  const int chunks = (n - 1) / grain + 1;
  const int helpers = std::clamp(threads, 1, chunks) - 1;
  if (helpers == 0 || t_in_loop) {
    run_alone(n, grain, fn);
    return;
  }
  grow(helpers);
  {
    std::lock_guard<std::mutex> lock(mutex_);
    fn_ = &fn;
    n_ = n;
    grain_ = grain;
    helpers_ = helpers;
    error_ = nullptr;
    next_.store(0);
    open_ = true;
    ++generation_;
  }
  wake_.notify_all();
  claim_chunks(fn, n, grain);
  std::unique_lock<std::mutex> lock(mutex_);
  open_ = false;  // every chunk is claimed: a worker that wakes now stays out
  done_.wait(lock, [this] { return inside_ == 0; });
  fn_ = nullptr;
  if (error_) {
    const std::exception_ptr e = error_;
    error_ = nullptr;
    std::rethrow_exception(e);
  }
}

void WorkerPool::work(int index) {
  std::uint64_t seen = 0;
  std::unique_lock<std::mutex> lock(mutex_);
  for (;;) {
    wake_.wait(lock, [&] { return stop_ || generation_ != seen; });
    if (stop_) return;
    seen = generation_;
    if (!open_ || index >= helpers_) continue;
    ++inside_;
    const std::function<void(int, int)>& fn = *fn_;
    const int n = n_, grain = grain_;
    lock.unlock();
    claim_chunks(fn, n, grain);
    lock.lock();
    if (--inside_ == 0) done_.notify_one();
  }
}

WorkerPool& thread_pool() {
  thread_local WorkerPool pool;
  return pool;
}

}  // namespace arealight::cpu
