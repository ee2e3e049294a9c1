#include "hybridmap/core/thread_pool.h"

#include <algorithm>

#include "hybridmap/core/check.h"

namespace hybridmap {

ThreadPool::ThreadPool(int num_threads) {
  HM_CHECK(num_threads >= 1) << "thread budget must be at least 1, got " << num_threads;
  for (int i = 1; i < num_threads; ++i) workers_.emplace_back([this] { WorkerLoop(); });
}

ThreadPool::~ThreadPool() {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    stop_ = true;
  }
  work_cv_.notify_all();
  for (std::thread& t : workers_) t.join();
}

void ThreadPool::RunChunks() {
  // Called with mutex_ unlocked; takes chunks until none are left.
  for (;;) {
    int begin;
    const std::function<void(int, int)>* body;
    {
      std::lock_guard<std::mutex> lock(mutex_);
      if (next_ >= count_) return;
      begin = next_;
      next_ = std::min(count_, next_ + chunk_);
      body = body_;
    }
    (*body)(begin, std::min(count_, begin + chunk_));
  }
}

void ThreadPool::WorkerLoop() {
  unsigned seen = 0;
  for (;;) {
    {
      std::unique_lock<std::mutex> lock(mutex_);
      work_cv_.wait(lock, [&] { return stop_ || generation_ != seen; });
      if (stop_) return;
      seen = generation_;
      ++active_;
    }
    RunChunks();
    {
      std::lock_guard<std::mutex> lock(mutex_);
      --active_;
    }
    done_cv_.notify_all();
  }
}

void ThreadPool::ParallelFor(int count, const std::function<void(int, int)>& body) {
  if (count <= 0) return;
  if (workers_.empty() || count == 1) {
    body(0, count);
    return;
  }
  {
    std::lock_guard<std::mutex> lock(mutex_);
    body_ = &body;
    count_ = count;
    next_ = 0;
    chunk_ = std::max(1, count / (8 * num_threads()));
    ++generation_;
  }
  work_cv_.notify_all();
  RunChunks();
  std::unique_lock<std::mutex> lock(mutex_);
  done_cv_.wait(lock, [&] { return next_ >= count_ && active_ == 0; });
  body_ = nullptr;
}

}  // namespace hybridmap
