#include "hybridmap/core/timing.h"

#include <algorithm>

namespace hybridmap {

void StageStats::Add(const std::string& stage, double seconds) {
  std::lock_guard<std::mutex> lock(mutex_);
  samples_s_[stage].push_back(seconds);
}

std::map<std::string, StageSummary> StageStats::Summaries() const {
  std::lock_guard<std::mutex> lock(mutex_);
  std::map<std::string, StageSummary> out;
  for (const auto& [stage, samples] : samples_s_) {
    if (samples.empty()) continue;
    std::vector<double> sorted = samples;
    std::sort(sorted.begin(), sorted.end());
    StageSummary s;
    s.count = sorted.size();
    for (double v : sorted) s.total_s += v;
    s.mean_ms = 1e3 * s.total_s / s.count;
    s.min_ms = 1e3 * sorted.front();
    s.max_ms = 1e3 * sorted.back();
    s.median_ms = 1e3 * sorted[sorted.size() / 2];
    s.p95_ms = 1e3 * sorted[std::min(sorted.size() - 1, sorted.size() * 95 / 100)];
    out[stage] = s;
  }
  return out;
}

}  // namespace hybridmap
