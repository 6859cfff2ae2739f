// The one thread pool: data-parallel loops (parallel_for) and loops started in the background
// (start) on a fixed set of worker threads that live as long as the pool.
//
// A loop over [0, n) is cut into ranges of `grain` items (the last may be shorter) that the
// calling thread and the workers claim one at a time, so uneven ranges balance themselves and
// the calling thread always takes part: a loop started from inside a worker, or on a pool whose
// workers are all busy, still finishes (the caller runs what nobody else claims). Which thread
// runs which range, and how many run at once, depends on timing, so a loop body must give
// per-item results that do not depend on the range it is handed (write per item, reduce after
// the loop in index order): that is how the codec stays deterministic for any thread count.
//
// Thread safety: any number of threads may run loops on one pool at the same time.
#pragma once

#include <condition_variable>
#include <cstddef>
#include <deque>
#include <functional>
#include <memory>
#include <mutex>
#include <thread>
#include <vector>

namespace mocast {

// fn(begin, end, slot): items [begin, end); `slot` in [0, ThreadPool::size()) is distinct among
// the threads running the same loop at the same time (the calling thread is slot 0), so a loop
// can index per-thread scratch memory with it.
using RangeTask = std::function<void(size_t begin, size_t end, int slot)>;

class ParallelJob;

class ThreadPool {
 public:
  // `threads` counts the calling thread: threads - 1 workers are started. threads <= 0 means
  // std::thread::hardware_concurrency(); 1 runs every loop on the calling thread.
  explicit ThreadPool(int threads = 0);
  // Joins the workers. Every loop must be finished (ParallelJob's destructor sees to it).
  ~ThreadPool();
  ThreadPool(const ThreadPool&) = delete;
  ThreadPool& operator=(const ThreadPool&) = delete;

  // Threads that can work on one loop, the caller included.
  int size() const { return int(workers_.size()) + 1; }

  // Runs fn over [0, n) in ranges of `grain` items (>= 1) and returns when all are done. With
  // n <= grain, or one thread, it is a plain call fn(0, n, 0). Choose `grain` so a range is
  // worth a wake-up (~10 us): 1 for heavy items, more for cheap ones.
  void parallel_for(size_t n, size_t grain, const RangeTask& fn);
  void parallel_for(size_t n, size_t grain, const std::function<void(size_t, size_t)>& fn);

  // A grain that gives every thread one range of [0, n), but at least `min_grain` items: for
  // loops of many cheap, even items (k-means assignments, frames of features).
  size_t even_grain(size_t n, size_t min_grain) const {
    const size_t share = (n + size_t(size()) - 1) / size_t(size());
    return share > min_grain ? share : min_grain;
  }

  // The same loop, started on the workers now; the calling thread joins in at wait(). Lets a
  // caller with other work use every core meanwhile (the decoder's bases while it decodes SPIHT).
  // `fn` is copied; whatever it references must outlive the job.
  ParallelJob start(size_t n, size_t grain, RangeTask fn);

 private:
  friend class ParallelJob;
  struct Loop;
  void post(std::function<void()> task);
  void worker_loop();

  std::vector<std::thread> workers_;
  std::mutex mutex_;
  std::condition_variable wake_;
  std::deque<std::function<void()>> tasks_;
  bool stop_ = false;
};

// A loop started by ThreadPool::start.
class ParallelJob {
 public:
  ParallelJob() = default;
  ParallelJob(ParallelJob&&) noexcept = default;
  ParallelJob& operator=(ParallelJob&& other) noexcept;
  // An unwaited job is abandoned: no new range starts, the ranges in progress are waited for.
  ~ParallelJob();

  // The calling thread works on the remaining ranges (as slot 0), then waits for the others.
  // Once; a default-constructed job returns at once. The first exception a range threw (on
  // any thread) is rethrown here, after every range has finished; an abandoned job drops it.
  void wait();

 private:
  friend class ThreadPool;
  explicit ParallelJob(std::shared_ptr<ThreadPool::Loop> loop) : loop_(std::move(loop)) {}
  void abandon();
  std::shared_ptr<ThreadPool::Loop> loop_;
};

}  // namespace mocast
