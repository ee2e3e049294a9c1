#pragma once
/// Depth metrics against ground truth (Eigen et al. 2014): over the pixels where both the
/// estimate and the ground truth are valid (and the ground truth is within [min, max] depth),
/// abs-rel = mean |e - g| / g, abs = mean |e - g| (m), sq-rel = mean (e - g)^2 / g, RMSE (m),
/// delta_k = share with max(e / g, g / e) < 1.25^k, and the share of ground-truth pixels that have
/// an estimate (`valid_fraction`).

#include <cstddef>
#include <string>

#include "hybridmap/core/image.h"
#include "hybridmap/core/status.h"

namespace hybridmap {

struct DepthMetricsOptions {
  double min_depth_m = 0.1;
  double max_depth_m = 10.0;
};

struct DepthMetrics {
  size_t gt_pixels = 0;       // valid ground truth in range
  size_t pixels = 0;          // of those, with an estimate (the pixels scored)
  double valid_fraction = 0;  // pixels / gt_pixels
  double abs_rel = 0, abs_m = 0, sq_rel = 0, rmse_m = 0;
  double delta1 = 0, delta2 = 0, delta3 = 0;
};

/// Sums over pixels, so that frames can be pooled into a sequence figure (pixel-weighted).
class DepthMetricsAccumulator {
 public:
  explicit DepthMetricsAccumulator(const DepthMetricsOptions& options = {}) : options_(options) {}
  /// Adds one frame; the ground truth is resampled (nearest) when its size differs.
  /// Returns that frame's metrics.
  DepthMetrics Add(const DepthImage& estimate, const DepthImage& ground_truth);
  /// Adds a frame with no estimate at all (its ground-truth pixels count as missing).
  void AddMissing(const DepthImage& ground_truth, int width, int height);
  /// The pooled metrics over every pixel added.
  DepthMetrics Total() const;
  size_t frames() const { return frames_; }

 private:
  struct Sums {
    size_t gt = 0, n = 0, d1 = 0, d2 = 0, d3 = 0;
    double abs_rel = 0, abs = 0, sq_rel = 0, sq = 0;
  };
  static DepthMetrics ToMetrics(const Sums& s);
  Sums Accumulate(const DepthImage& estimate, const DepthImage& ground_truth) const;
  DepthMetricsOptions options_;
  Sums total_;
  size_t frames_ = 0;
};

/// The metrics of one frame.
DepthMetrics ComputeDepthMetrics(const DepthImage& estimate, const DepthImage& ground_truth,
                                 const DepthMetricsOptions& options = {});

/// {"abs_rel": ..., "abs_m": ..., ...} (one JSON object).
std::string ToJson(const DepthMetrics& m);

}  // namespace hybridmap
