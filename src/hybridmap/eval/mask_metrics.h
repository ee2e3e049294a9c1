#pragma once
/// People-mask quality against a ground-truth mask, as the paper's Table III: IoU, F1 and the
/// coverage ratio (the share of true people pixels the mask covers; what matters for a static
/// map, since an uncovered person leaves a ghost). Per frame, and averaged over frames.

#include <cstddef>

#include "hybridmap/core/image.h"
#include "hybridmap/core/status.h"

namespace hybridmap {

struct MaskMetrics {
  double iou = 0;        // |E and T| / |E or T|; 1 when both are empty
  double f1 = 0;         // 2 |E and T| / (|E| + |T|); 1 when both are empty
  double coverage = 0;   // |E and T| / |T|; 1 when T is empty
  double precision = 0;  // |E and T| / |E|; 1 when E is empty
  size_t estimate_pixels = 0, truth_pixels = 0, intersection_pixels = 0;
};

/// Both masks must have the same size (non-zero pixels count as on).
StatusOr<MaskMetrics> CompareMasks(const Mask& estimate, const Mask& truth);

/// Means over the frames added (the paper averages per frame, then per sequence), and the
/// same metrics over the pixels of all the frames pooled (a frame showing a sliver of a person
/// weighs as much as any other in the mean, by its pixels in the pooled figures).
class MaskMetricsAccumulator {
 public:
  void Add(const MaskMetrics& m);
  size_t frames() const { return frames_; }
  MaskMetrics Mean() const;
  /// From the summed pixel counts (which it also holds).
  MaskMetrics Pooled() const;

 private:
  size_t frames_ = 0;
  double iou_ = 0, f1_ = 0, coverage_ = 0, precision_ = 0;
  size_t estimate_pixels_ = 0, truth_pixels_ = 0, intersection_pixels_ = 0;
};

}  // namespace hybridmap
