// The project's one worker pool (the sim's batched envs, the trainer's model and rollouts): the caller
// creates it and passes it to whatever should run in parallel (no hidden threads). parallel_for hands
// out indices dynamically; callers make each index's work independent, so results do not depend on
// which thread ran an index (the trainer's splits depend only on the thread count). Dispatch allocates
// nothing.
#pragma once

#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <mutex>
#include <thread>
#include <type_traits>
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

  // Calls f(i) for i in [0, n) the same way (f is any callable, also a temporary lambda).
  template <typename F>
  void parallel_for(int n, F&& f) {
    using Fn = std::remove_reference_t<F>;
    parallel_for(
        n, [](void* c, int i) { (*static_cast<Fn*>(c))(i); },
        const_cast<void*>(static_cast<const void*>(&f)));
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
