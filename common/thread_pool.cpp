#include "common/thread_pool.h"

#include <algorithm>
#include <atomic>
#include <cassert>
#include <exception>
#include <limits>

namespace mocast {

// One loop's shared state. Helpers hold it by shared_ptr, so one that is dequeued after the loop
// finished finds nothing to claim and leaves without touching `fn` or the caller's data.
struct ThreadPool::Loop {
  size_t n = 0, grain = 1;
  RangeTask fn;
  std::atomic<size_t> next{0};      // first unclaimed item (may run past n)
  std::atomic<int> next_slot{1};    // slot 0 is the thread that waits
  std::mutex mutex;
  std::condition_variable finished_cv;
  size_t finished = 0;              // items done (under mutex)
  size_t claimed_limit = std::numeric_limits<size_t>::max();  // set when abandoned (under mutex)
  std::exception_ptr error;         // the first exception a range threw (under mutex)

  // Claims and runs ranges until none is left.
  void work(int slot) {
    for (;;) {
      const size_t begin = next.fetch_add(grain);
      if (begin >= n) return;
      const size_t end = std::min(n, begin + grain);
      std::exception_ptr thrown;
      try {
        fn(begin, end, slot);
      } catch (...) {
        // Kept for wait() to rethrow on the caller's thread: an exception (bad_alloc) escaping
        // a worker thread would end the process with std::terminate.
        thrown = std::current_exception();
      }
      std::lock_guard<std::mutex> lock(mutex);
      if (thrown && !error) error = thrown;
      finished += end - begin;
      if (finished >= std::min(n, claimed_limit)) finished_cv.notify_all();
    }
  }
  void wait_finished() {
    std::unique_lock<std::mutex> lock(mutex);
    finished_cv.wait(lock, [&] { return finished >= std::min(n, claimed_limit); });
  }
};

ThreadPool::ThreadPool(int threads) {
  if (threads <= 0) threads = int(std::max(1u, std::thread::hardware_concurrency()));
  for (int t = 1; t < threads; ++t) workers_.emplace_back([this] { worker_loop(); });
}

ThreadPool::~ThreadPool() {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    stop_ = true;
  }
  wake_.notify_all();
  for (std::thread& t : workers_) t.join();
}

void ThreadPool::post(std::function<void()> task) {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    tasks_.push_back(std::move(task));
  }
  wake_.notify_one();
}

void ThreadPool::worker_loop() {
  for (;;) {
    std::function<void()> task;
    {
      std::unique_lock<std::mutex> lock(mutex_);
      wake_.wait(lock, [&] { return stop_ || !tasks_.empty(); });
      if (tasks_.empty()) return;  // stopping, and nothing queued
      task = std::move(tasks_.front());
      tasks_.pop_front();
    }
    task();
  }
}

ParallelJob ThreadPool::start(size_t n, size_t grain, RangeTask fn) {
  assert(grain >= 1);
  auto loop = std::make_shared<Loop>();
  loop->n = n;
  loop->grain = std::max<size_t>(grain, 1);
  loop->fn = std::move(fn);
  const size_t ranges = (n + loop->grain - 1) / loop->grain;
  // The waiting thread takes one range's share, so one helper fewer than ranges is enough.
  const size_t helpers = std::min(workers_.size(), ranges > 0 ? ranges - 1 : 0);
  for (size_t h = 0; h < helpers; ++h) {
    post([loop] { loop->work(loop->next_slot.fetch_add(1)); });
  }
  return ParallelJob(std::move(loop));
}

void ThreadPool::parallel_for(size_t n, size_t grain, const RangeTask& fn) {
  if (n == 0) return;
  if (n <= grain || workers_.empty()) {
    fn(0, n, 0);
    return;
  }
  // The loop does not outlive this call, so it may refer to `fn` instead of copying it.
  start(n, grain, [&fn](size_t b, size_t e, int slot) { fn(b, e, slot); }).wait();
}

void ThreadPool::parallel_for(size_t n, size_t grain, const std::function<void(size_t, size_t)>& fn) {
  parallel_for(n, grain, RangeTask([&fn](size_t b, size_t e, int) { fn(b, e); }));
}

ParallelJob& ParallelJob::operator=(ParallelJob&& other) noexcept {
  if (this != &other) {
    abandon();
    loop_ = std::move(other.loop_);
  }
  return *this;
}

ParallelJob::~ParallelJob() { abandon(); }

void ParallelJob::wait() {
  if (!loop_) return;
  loop_->work(0);
  loop_->wait_finished();
  std::exception_ptr error;
  {
    std::lock_guard<std::mutex> lock(loop_->mutex);
    error = loop_->error;
  }
  loop_.reset();
  if (error) std::rethrow_exception(error);
}

void ParallelJob::abandon() {
  if (!loop_) return;
  {
    // Every claim before this exchange is counted in `claimed`; later ones start past n.
    const size_t claimed = loop_->next.exchange(std::numeric_limits<size_t>::max() / 2);
    std::lock_guard<std::mutex> lock(loop_->mutex);
    loop_->claimed_limit = claimed;
  }
  loop_->wait_finished();
  loop_.reset();
}

}  // namespace mocast
