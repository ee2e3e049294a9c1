#pragma once
/// The latest-value slot: one producer's newest value for a consumer that wants only the
/// newest (the live skeleton worker of a `serve` session: the newest frame, never the same one
/// twice, the older ones skipped). Put() replaces what the consumer has not taken yet; Take()
/// waits for a value newer than the last it took, or for Shutdown().
///
/// Thread-safe: any number of producers and consumers (each consumer keeps its own `seen`).

#include <condition_variable>
#include <cstdint>
#include <mutex>
#include <optional>
#include <utility>

namespace hybridmap {

template <typename T>
class LatestSlot {
 public:
  /// Replaces the value; returns its number (1, 2, ...: the count of values put).
  std::uint64_t Put(T value) {
    std::uint64_t number;
    {
      std::lock_guard<std::mutex> lock(mutex_);
      value_ = std::move(value);
      number = ++number_;
    }
    cv_.notify_all();
    return number;
  }

  /// Waits for a value put after number `*seen`, takes it and sets `*seen` to its number;
  /// nullopt once shut down.
  std::optional<T> Take(std::uint64_t* seen) {
    std::unique_lock<std::mutex> lock(mutex_);
    cv_.wait(lock, [&] { return shutdown_ || (number_ != *seen && value_.has_value()); });
    if (shutdown_) return std::nullopt;
    *seen = number_;
    std::optional<T> out = std::move(value_);
    value_.reset();
    return out;
  }

  /// Wakes every Take, which then returns nullopt.
  void Shutdown() {
    {
      std::lock_guard<std::mutex> lock(mutex_);
      shutdown_ = true;
    }
    cv_.notify_all();
  }

 private:
  std::mutex mutex_;
  std::condition_variable cv_;
  std::optional<T> value_;    // guarded by mutex_
  std::uint64_t number_ = 0;  // guarded by mutex_
  bool shutdown_ = false;     // guarded by mutex_
};

}  // namespace hybridmap
