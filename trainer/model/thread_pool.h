// A small fixed thread pool owned by a Workspace (no global threads). run(n, fn) calls fn(0..n-1) and
// returns when all are done; task t always runs the same work whatever thread executes it, so results
// depend only on the thread count (the splits), never on scheduling.
#pragma once

#include <condition_variable>
#include <functional>
#include <mutex>
#include <thread>
#include <vector>

namespace dtppo::trainer {

class ThreadPool {
 public:
  explicit ThreadPool(int n_threads);  // n_threads - 1 workers; the caller is thread 0
  ~ThreadPool();
  ThreadPool(const ThreadPool&) = delete;
  ThreadPool& operator=(const ThreadPool&) = delete;
  int size() const { return n_; }
  void run(int n_tasks, const std::function<void(int)>& fn);

 private:
  void worker(int id);
  int n_;
  std::vector<std::thread> threads_;
  std::mutex mu_;
  std::condition_variable cv_, done_cv_;
  const std::function<void(int)>* fn_ = nullptr;
  int n_tasks_ = 0;
  long generation_ = 0;
  int pending_ = 0;
  bool stop_ = false;
};

}  // namespace dtppo::trainer
