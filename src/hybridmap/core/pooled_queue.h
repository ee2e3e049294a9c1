#pragma once
/// The pooled queue between a session's receiver and its static mapping worker (the paper's
/// Fig. 2, after Golodetz et al. 2018): a fixed pool of pre-allocated elements (frames whose
/// buffers are reused, so the steady state allocates nothing) and a FIFO of filled ones.
///
/// Pushing is two-phase: BeginPush() takes a free element out of the pool; the producer fills it
/// in place; the handle's destruction (or Commit()) appends it to the queue. When the pool is
/// empty, the strategy decides:
///   - kReplaceRandom (the paper's default): a uniformly random queued element (seeded RNG) is
///     dropped and its storage reused. Unlike the original, the order of the other queued
///     elements is kept (the original swapped the oldest into the hole);
///   - kDiscard: the new element is dropped (an empty handle);
///   - kWait: the producer blocks until the consumer frees an element (lossless back-pressure),
///     or until Shutdown();
///   - kGrow: a new element is made (the queue is unbounded).
/// Popping hands out the oldest element; the PopHandle gives it back to the pool when destroyed.
/// Shutdown() wakes every waiter: pushes then fail, pops drain what is queued and then return
/// empty handles, so nothing committed is lost and nothing deadlocks on an empty queue (the
/// original's peek/pop spun forever when the producer vanished).
///
/// Thread-safe: any number of producers and consumers. The queue must outlive every handle.

#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <deque>
#include <functional>
#include <memory>
#include <mutex>
#include <random>
#include <string_view>
#include <vector>

namespace hybridmap {

enum class PoolFullStrategy { kReplaceRandom, kDiscard, kWait, kGrow };

/// "replace_random", "discard", "wait", "grow" (the original system's names).
std::string_view PoolFullStrategyName(PoolFullStrategy strategy);
bool ParsePoolFullStrategy(std::string_view name, PoolFullStrategy* strategy);

struct PooledQueueCounters {
  std::uint64_t pushed = 0;     // elements committed to the queue
  std::uint64_t popped = 0;     // elements handed to consumers
  std::uint64_t discarded = 0;  // new elements dropped (kDiscard, or a push after shutdown)
  std::uint64_t replaced = 0;   // queued elements dropped to make room (kReplaceRandom)
  std::uint64_t cancelled = 0;  // pushes abandoned by the producer
  std::uint64_t waits = 0;      // pushes that had to wait for a free element (kWait)
  std::uint64_t grown = 0;      // elements made beyond the initial capacity (kGrow)
  size_t queued = 0;            // elements in the queue now
  size_t elements = 0;          // elements in existence (capacity, more after growth)
};

template <typename T>
class PooledQueue {
 private:
  struct Element {
    T value;
  };

 public:
  /// Fills one element in place; commits on destruction unless cancelled. Empty (element() is
  /// null) when the push was refused (kDiscard with a full pool, or after shutdown).
  class PushHandle {
   public:
    PushHandle() = default;
    PushHandle(PushHandle&& other) noexcept { *this = std::move(other); }
    PushHandle& operator=(PushHandle&& other) noexcept {
      if (this != &other) {
        Commit();
        queue_ = other.queue_;
        element_ = other.element_;
        other.queue_ = nullptr;
        other.element_ = nullptr;
      }
      return *this;
    }
    ~PushHandle() { Commit(); }

    T* element() const { return element_ == nullptr ? nullptr : &element_->value; }
    explicit operator bool() const { return element_ != nullptr; }
    /// Appends the element to the queue now.
    void Commit() {
      if (element_ != nullptr) queue_->FinishPush(element_, /*commit=*/true);
      element_ = nullptr;
    }
    /// Gives the element back to the pool without queueing it.
    void Cancel() {
      if (element_ != nullptr) queue_->FinishPush(element_, /*commit=*/false);
      element_ = nullptr;
    }

   private:
    friend class PooledQueue;
    PushHandle(PooledQueue* queue, Element* element) : queue_(queue), element_(element) {}
    PooledQueue* queue_ = nullptr;
    Element* element_ = nullptr;
  };

  /// Holds a popped element; gives it back to the pool on destruction. Empty when nothing came.
  class PopHandle {
   public:
    PopHandle() = default;
    PopHandle(PopHandle&& other) noexcept { *this = std::move(other); }
    PopHandle& operator=(PopHandle&& other) noexcept {
      if (this != &other) {
        Release();
        queue_ = other.queue_;
        element_ = other.element_;
        other.queue_ = nullptr;
        other.element_ = nullptr;
      }
      return *this;
    }
    ~PopHandle() { Release(); }

    T* element() const { return element_ == nullptr ? nullptr : &element_->value; }
    T& operator*() const { return element_->value; }
    T* operator->() const { return &element_->value; }
    explicit operator bool() const { return element_ != nullptr; }
    void Release() {
      if (element_ != nullptr) queue_->Recycle(element_);
      element_ = nullptr;
    }

   private:
    friend class PooledQueue;
    PopHandle(PooledQueue* queue, Element* element) : queue_(queue), element_(element) {}
    PooledQueue* queue_ = nullptr;
    Element* element_ = nullptr;
  };

  /// `capacity` >= 1 elements made by `maker` up front. `seed` drives kReplaceRandom.
  PooledQueue(
      size_t capacity, PoolFullStrategy strategy, std::uint64_t seed = 12345,
      std::function<T()> maker = [] { return T(); })
      : strategy_(strategy), maker_(std::move(maker)), rng_(seed) {
    if (capacity == 0) capacity = 1;
    for (size_t i = 0; i < capacity; ++i) {
      storage_.push_back(std::make_unique<Element>(Element{maker_()}));
      pool_.push_back(storage_.back().get());
    }
  }
  PooledQueue(const PooledQueue&) = delete;
  PooledQueue& operator=(const PooledQueue&) = delete;

  /// Takes a free element according to the strategy (may block with kWait).
  PushHandle BeginPush() {
    std::unique_lock<std::mutex> lock(mutex_);
    if (shutdown_) {
      ++counters_.discarded;
      return {};
    }
    if (pool_.empty()) {
      switch (strategy_) {
        case PoolFullStrategy::kDiscard:
          ++counters_.discarded;
          return {};
        case PoolFullStrategy::kGrow:
          storage_.push_back(std::make_unique<Element>(Element{maker_()}));
          pool_.push_back(storage_.back().get());
          ++counters_.grown;
          break;
        case PoolFullStrategy::kWait:
          ++counters_.waits;
          pool_cv_.wait(lock, [&] { return shutdown_ || !pool_.empty(); });
          if (shutdown_) {
            ++counters_.discarded;
            return {};
          }
          break;
        case PoolFullStrategy::kReplaceRandom:
          if (queue_.empty()) {
            // Every element is being filled or consumed right now: nothing to replace.
            ++counters_.discarded;
            return {};
          }
          {
            std::uniform_int_distribution<size_t> pick(0, queue_.size() - 1);
            const auto it = queue_.begin() + static_cast<std::ptrdiff_t>(pick(rng_));
            pool_.push_back(*it);
            queue_.erase(it);
            ++counters_.replaced;
          }
          break;
      }
    }
    Element* e = pool_.back();
    pool_.pop_back();
    return PushHandle(this, e);
  }

  /// Blocks until an element is queued (returns it) or the queue is shut down and empty
  /// (returns an empty handle).
  PopHandle Pop() {
    std::unique_lock<std::mutex> lock(mutex_);
    queue_cv_.wait(lock, [&] { return shutdown_ || !queue_.empty(); });
    return TakeLocked();
  }

  /// Like Pop() but gives up after `timeout`.
  template <typename Rep, typename Period>
  PopHandle PopFor(std::chrono::duration<Rep, Period> timeout) {
    std::unique_lock<std::mutex> lock(mutex_);
    queue_cv_.wait_for(lock, timeout, [&] { return shutdown_ || !queue_.empty(); });
    return TakeLocked();
  }

  /// Never blocks.
  PopHandle TryPop() {
    std::lock_guard<std::mutex> lock(mutex_);
    return TakeLocked();
  }

  /// Refuses further pushes and wakes every waiting producer and consumer.
  void Shutdown() {
    {
      std::lock_guard<std::mutex> lock(mutex_);
      shutdown_ = true;
    }
    pool_cv_.notify_all();
    queue_cv_.notify_all();
  }

  bool is_shut_down() const {
    std::lock_guard<std::mutex> lock(mutex_);
    return shutdown_;
  }
  size_t size() const {
    std::lock_guard<std::mutex> lock(mutex_);
    return queue_.size();
  }
  PooledQueueCounters counters() const {
    std::lock_guard<std::mutex> lock(mutex_);
    PooledQueueCounters c = counters_;
    c.queued = queue_.size();
    c.elements = storage_.size();
    return c;
  }
  PoolFullStrategy strategy() const { return strategy_; }

 private:
  PopHandle TakeLocked() {
    if (queue_.empty()) return {};
    Element* e = queue_.front();
    queue_.pop_front();
    ++counters_.popped;
    return PopHandle(this, e);
  }

  void FinishPush(Element* e, bool commit) {
    {
      std::lock_guard<std::mutex> lock(mutex_);
      if (commit) {
        queue_.push_back(e);
        ++counters_.pushed;
      } else {
        pool_.push_back(e);
        ++counters_.cancelled;
      }
    }
    if (commit) {
      queue_cv_.notify_one();
    } else {
      pool_cv_.notify_one();
    }
  }

  void Recycle(Element* e) {
    {
      std::lock_guard<std::mutex> lock(mutex_);
      pool_.push_back(e);
    }
    pool_cv_.notify_one();
  }

  const PoolFullStrategy strategy_;
  const std::function<T()> maker_;
  mutable std::mutex mutex_;
  std::condition_variable pool_cv_;   // signalled when an element returns to the pool
  std::condition_variable queue_cv_;  // signalled when an element is queued
  // All below guarded by mutex_.
  std::vector<std::unique_ptr<Element>> storage_;
  std::vector<Element*> pool_;
  std::deque<Element*> queue_;
  std::mt19937_64 rng_;
  PooledQueueCounters counters_;
  bool shutdown_ = false;
};

inline std::string_view PoolFullStrategyName(PoolFullStrategy strategy) {
  switch (strategy) {
    case PoolFullStrategy::kReplaceRandom:
      return "replace_random";
    case PoolFullStrategy::kDiscard:
      return "discard";
    case PoolFullStrategy::kWait:
      return "wait";
    case PoolFullStrategy::kGrow:
      return "grow";
  }
  return "unknown";
}

inline bool ParsePoolFullStrategy(std::string_view name, PoolFullStrategy* strategy) {
  for (PoolFullStrategy s : {PoolFullStrategy::kReplaceRandom, PoolFullStrategy::kDiscard,
                             PoolFullStrategy::kWait, PoolFullStrategy::kGrow}) {
    if (PoolFullStrategyName(s) == name) {
      *strategy = s;
      return true;
    }
  }
  return false;
}

}  // namespace hybridmap
