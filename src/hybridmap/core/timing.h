#pragma once
/// Timing: scoped timers feeding per-stage statistics (count, total, mean, percentiles).

#include <chrono>
#include <map>
#include <mutex>
#include <string>
#include <vector>

namespace hybridmap {

struct StageSummary {
  size_t count = 0;
  double total_s = 0;
  double mean_ms = 0, min_ms = 0, max_ms = 0, median_ms = 0, p95_ms = 0;
};

/// Thread-safe collection of durations per named stage.
class StageStats {
 public:
  void Add(const std::string& stage, double seconds);
  std::map<std::string, StageSummary> Summaries() const;

 private:
  mutable std::mutex mutex_;
  std::map<std::string, std::vector<double>> samples_s_;  // guarded by mutex_
};

/// Now on the system clock, in seconds since 1970: time stamps that two processes on one machine
/// share (a live client's capture times, the drone emulator's truth).
inline double SystemClockSeconds() {
  return std::chrono::duration<double>(std::chrono::system_clock::now().time_since_epoch()).count();
}

/// Wall-clock stopwatch.
class Stopwatch {
 public:
  Stopwatch() : start_(std::chrono::steady_clock::now()) {}
  double ElapsedS() const {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
  }
  void Reset() { start_ = std::chrono::steady_clock::now(); }

 private:
  std::chrono::steady_clock::time_point start_;
};

/// Adds the time from construction to destruction to `stats` under `stage` (stats may be null).
class ScopedTimer {
 public:
  ScopedTimer(StageStats* stats, std::string stage) : stats_(stats), stage_(std::move(stage)) {}
  ~ScopedTimer() {
    if (stats_ != nullptr) stats_->Add(stage_, watch_.ElapsedS());
  }
  ScopedTimer(const ScopedTimer&) = delete;
  ScopedTimer& operator=(const ScopedTimer&) = delete;

 private:
  StageStats* stats_;
  std::string stage_;
  Stopwatch watch_;
};

}  // namespace hybridmap
