#pragma once
/// A fixed pool of worker threads for data-parallel loops. Every user gets an explicit thread
/// budget (on 2 cores nothing takes all cores by default). The calling thread takes part, so a
/// pool of n threads starts n - 1 workers. ParallelFor is not re-entrant from inside its body.

#include <condition_variable>
#include <functional>
#include <mutex>
#include <thread>
#include <vector>

namespace hybridmap {

class ThreadPool {
 public:
  explicit ThreadPool(int num_threads);
  ~ThreadPool();
  ThreadPool(const ThreadPool&) = delete;
  ThreadPool& operator=(const ThreadPool&) = delete;

  int num_threads() const { return static_cast<int>(workers_.size()) + 1; }

  /// Calls body(begin, end) on disjoint ranges covering [0, count), in parallel; returns when all
  /// are done. Ranges are handed out dynamically in chunks of about count / (8 * threads).
  void ParallelFor(int count, const std::function<void(int begin, int end)>& body);

 private:
  void WorkerLoop();
  void RunChunks();

  std::vector<std::thread> workers_;
  std::mutex mutex_;
  std::condition_variable work_cv_;
  std::condition_variable done_cv_;
  // All guarded by mutex_ except the atomic-like chunk counter, which is taken under it too.
  const std::function<void(int, int)>* body_ = nullptr;
  int count_ = 0;
  int chunk_ = 1;
  int next_ = 0;
  int active_ = 0;
  unsigned generation_ = 0;
  bool stop_ = false;
};

}  // namespace hybridmap
