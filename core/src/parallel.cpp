// The thread policy and the static-partition parallel loop (parallel.h): results never depend on
// the thread count.
#include "r2s2/core/parallel.h"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <condition_variable>
#include <deque>
#include <exception>
#include <mutex>
#include <thread>
#include <vector>

namespace r2s2 {

int default_thread_count() {
  unsigned n = std::thread::hardware_concurrency();
  return n == 0 ? 1 : static_cast<int>(n);
}

namespace {

// After finishing work, workers and the caller poll for this long before sleeping: a per-frame chain issues
// parallel_for calls microseconds apart, and a futex sleep/wake round trip costs more than that.
constexpr std::chrono::microseconds kSpinBeforeSleep{100};

inline void cpu_relax() {
#if defined(__x86_64__) || defined(__i386__)
  __builtin_ia32_pause();
#else
  std::this_thread::yield();
#endif
}

// Polls `ready` until it holds or kSpinBeforeSleep has passed; returns whether it held.
template <class Ready>
bool spin_until(Ready&& ready) {
  const auto t0 = std::chrono::steady_clock::now();
  int polls = 0;
  while (!ready()) {
    cpu_relax();
    if (++polls % 64 == 0 && std::chrono::steady_clock::now() - t0 > kSpinBeforeSleep) return false;
  }
  return true;
}

// A persistent worker pool: starting threads on every parallel_for cost tens of microseconds per call,
// which dominated small per-frame chains. Workers never wait on other pool work (nested calls run inline),
// so the pool cannot deadlock.
class Pool {
 public:
  static Pool& instance() {
    static Pool pool;
    return pool;
  }

  void ensure_workers(std::size_t count) {
    std::lock_guard<std::mutex> lock(mutex_);
    while (workers_.size() < count) workers_.emplace_back([this] { work(); });
  }

  void submit(std::function<void()> task) {
    {
      std::lock_guard<std::mutex> lock(mutex_);
      tasks_.push_back(std::move(task));
      queued_.fetch_add(1, std::memory_order_release);
    }
    ready_.notify_one();
  }

  static bool on_worker() { return worker_flag(); }

  ~Pool() {
    {
      std::lock_guard<std::mutex> lock(mutex_);
      stopping_ = true;
    }
    ready_.notify_all();
    for (auto& w : workers_) w.join();
  }

 private:
  static bool& worker_flag() {
    thread_local bool flag = false;
    return flag;
  }

  void work() {
    worker_flag() = true;
    while (true) {
      std::function<void()> task;
      spin_until([this] { return queued_.load(std::memory_order_acquire) > 0 || stopping_.load(); });
      {
        std::unique_lock<std::mutex> lock(mutex_);
        ready_.wait(lock, [this] { return stopping_ || !tasks_.empty(); });
        if (stopping_ && tasks_.empty()) return;
        task = std::move(tasks_.front());
        tasks_.pop_front();
        queued_.fetch_sub(1, std::memory_order_relaxed);
      }
      task();
    }
  }

  std::mutex mutex_;
  std::condition_variable ready_;
  std::deque<std::function<void()>> tasks_;
  std::vector<std::thread> workers_;
  std::atomic<bool> stopping_{false};    // set under mutex_, also read while spinning
  std::atomic<std::size_t> queued_{0};  // tasks_.size(), readable without the lock (for spinning)
};

}  // namespace

void parallel_for(std::size_t n, int threads, const std::function<void(std::size_t, std::size_t)>& body) {
  if (n == 0) return;
  std::size_t t = static_cast<std::size_t>(threads <= 0 ? default_thread_count() : threads);
  t = std::min(t, n);
  if (t <= 1 || Pool::on_worker()) {
    body(0, n);
    return;
  }
  // The same fixed chunks as ever: results never depend on which thread runs a chunk.
  const std::size_t chunk = (n + t - 1) / t;
  std::vector<std::pair<std::size_t, std::size_t>> ranges;
  for (std::size_t begin = 0; begin < n; begin += chunk) ranges.emplace_back(begin, std::min(n, begin + chunk));

  std::mutex done_mutex;
  std::condition_variable done_cv;
  std::atomic<std::size_t> pending{ranges.size() - 1};
  std::exception_ptr first_error;
  auto run = [&](std::size_t i) {
    try {
      body(ranges[i].first, ranges[i].second);
    } catch (...) {
      std::lock_guard<std::mutex> lock(done_mutex);
      if (!first_error) first_error = std::current_exception();
    }
  };
  Pool& pool = Pool::instance();
  pool.ensure_workers(ranges.size() - 1);
  for (std::size_t i = 1; i < ranges.size(); ++i)
    pool.submit([&, i] {
      run(i);
      std::lock_guard<std::mutex> lock(done_mutex);
      if (--pending == 0) done_cv.notify_one();
    });
  run(0);
  spin_until([&] { return pending.load(std::memory_order_acquire) == 0; });
  // Always take the lock: a worker that has just decremented may still hold it, and the mutex lives here.
  std::unique_lock<std::mutex> lock(done_mutex);
  done_cv.wait(lock, [&] { return pending.load(std::memory_order_acquire) == 0; });
  if (first_error) std::rethrow_exception(first_error);
}

}  // namespace r2s2
