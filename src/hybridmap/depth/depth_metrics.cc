#include "hybridmap/depth/depth_metrics.h"

#include <algorithm>
#include <cmath>
#include <nlohmann/json.hpp>

namespace hybridmap {

DepthMetricsAccumulator::Sums DepthMetricsAccumulator::Accumulate(
    const DepthImage& estimate, const DepthImage& ground_truth) const {
  Sums s;
  const int w = estimate.width(), h = estimate.height();
  const bool same = ground_truth.width() == w && ground_truth.height() == h;
  for (int y = 0; y < h; ++y) {
    for (int x = 0; x < w; ++x) {
      float g;
      if (same) {
        g = ground_truth(x, y);
      } else {
        // Nearest ground-truth pixel to this pixel's centre (pixel centres at integers).
        g = ground_truth(NearestIndex(x, w, ground_truth.width()),
                         NearestIndex(y, h, ground_truth.height()));
      }
      if (!(g >= options_.min_depth_m && g <= options_.max_depth_m)) continue;
      ++s.gt;
      const float e = estimate(x, y);
      if (!(e > 0.0f)) continue;
      ++s.n;
      const double diff = static_cast<double>(e) - g;
      s.abs_rel += std::abs(diff) / g;
      s.abs += std::abs(diff);
      s.sq_rel += diff * diff / g;
      s.sq += diff * diff;
      const double ratio = std::max(e / g, g / e);
      s.d1 += ratio < 1.25;
      s.d2 += ratio < 1.25 * 1.25;
      s.d3 += ratio < 1.25 * 1.25 * 1.25;
    }
  }
  return s;
}

DepthMetrics DepthMetricsAccumulator::ToMetrics(const Sums& s) {
  DepthMetrics m;
  m.gt_pixels = s.gt;
  m.pixels = s.n;
  m.valid_fraction = s.gt > 0 ? static_cast<double>(s.n) / s.gt : 0.0;
  if (s.n == 0) return m;
  const double n = static_cast<double>(s.n);
  m.abs_rel = s.abs_rel / n;
  m.abs_m = s.abs / n;
  m.sq_rel = s.sq_rel / n;
  m.rmse_m = std::sqrt(s.sq / n);
  m.delta1 = s.d1 / n;
  m.delta2 = s.d2 / n;
  m.delta3 = s.d3 / n;
  return m;
}

DepthMetrics DepthMetricsAccumulator::Add(const DepthImage& estimate,
                                          const DepthImage& ground_truth) {
  const Sums s = Accumulate(estimate, ground_truth);
  total_.gt += s.gt;
  total_.n += s.n;
  total_.d1 += s.d1;
  total_.d2 += s.d2;
  total_.d3 += s.d3;
  total_.abs_rel += s.abs_rel;
  total_.abs += s.abs;
  total_.sq_rel += s.sq_rel;
  total_.sq += s.sq;
  ++frames_;
  return ToMetrics(s);
}

void DepthMetricsAccumulator::AddMissing(const DepthImage& ground_truth, int width, int height) {
  Add(DepthImage(width, height), ground_truth);
}

DepthMetrics DepthMetricsAccumulator::Total() const { return ToMetrics(total_); }

DepthMetrics ComputeDepthMetrics(const DepthImage& estimate, const DepthImage& ground_truth,
                                 const DepthMetricsOptions& options) {
  DepthMetricsAccumulator acc(options);
  return acc.Add(estimate, ground_truth);
}

std::string ToJson(const DepthMetrics& m) {
  const nlohmann::json j = {{"abs_rel", m.abs_rel}, {"abs_m", m.abs_m},
                            {"sq_rel", m.sq_rel},   {"rmse_m", m.rmse_m},
                            {"delta1", m.delta1},   {"delta2", m.delta2},
                            {"delta3", m.delta3},   {"valid_fraction", m.valid_fraction},
                            {"pixels", m.pixels},   {"gt_pixels", m.gt_pixels}};
  return j.dump();
}

}  // namespace hybridmap
