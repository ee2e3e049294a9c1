#pragma once
/// Logging: a thin layer over spdlog. The library never writes to std::cout; use these.

#include <spdlog/spdlog.h>

#include <chrono>
#include <string_view>

#include "hybridmap/core/status.h"

#define HM_LOG_DEBUG(...) ::spdlog::debug(__VA_ARGS__)
#define HM_LOG_INFO(...) ::spdlog::info(__VA_ARGS__)
#define HM_LOG_WARN(...) ::spdlog::warn(__VA_ARGS__)
#define HM_LOG_ERROR(...) ::spdlog::error(__VA_ARGS__)

namespace hybridmap {

/// Sets the global level from "trace", "debug", "info", "warn", "error" or "off".
Status SetLogLevel(std::string_view level);

/// Lets a message through at most once per `period` (for real-time loops). Not thread-safe: keep
/// one per call site and thread.
class RateLimiter {
 public:
  explicit RateLimiter(std::chrono::steady_clock::duration period) : period_(period) {}
  bool Allow();

 private:
  std::chrono::steady_clock::duration period_;
  std::chrono::steady_clock::time_point last_{};
  bool first_ = true;
};

}  // namespace hybridmap
