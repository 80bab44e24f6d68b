// An explicit worker pool: the caller creates it and passes it to whatever
// should run in parallel (no hidden threads). parallel_for hands out indices
// dynamically; callers make each index's work independent so results do not
// depend on the thread count. Dispatch allocates nothing.
#pragma once

#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <mutex>
#include <thread>
#include <vector>

namespace dtppo::sim {

class ThreadPool {
 public:
  // threads <= 1: no workers, parallel_for runs inline.
  explicit ThreadPool(int threads);
  ~ThreadPool();
  ThreadPool(const ThreadPool&) = delete;
  ThreadPool& operator=(const ThreadPool&) = delete;

  int threads() const { return static_cast<int>(workers_.size()) + 1; }

  // Calls fn(ctx, i) for i in [0, n) on the workers and the calling thread; returns when all are done.
  void parallel_for(int n, void (*fn)(void*, int), void* ctx);

  template <typename F>
  void parallel_for(int n, F& f) {
    parallel_for(
        n, [](void* c, int i) { (*static_cast<F*>(c))(i); }, &f);
  }

 private:
  void worker_loop();
  void run_items();

  std::vector<std::thread> workers_;
  std::mutex mu_;
  std::condition_variable start_cv_, done_cv_;
  std::uint64_t generation_ = 0;
  int busy_ = 0;
  bool stop_ = false;
  int n_ = 0;
  void (*fn_)(void*, int) = nullptr;
  void* ctx_ = nullptr;
  std::atomic<int> next_{0};
};

}  // namespace dtppo::sim
