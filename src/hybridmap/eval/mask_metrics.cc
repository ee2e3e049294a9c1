#include "hybridmap/eval/mask_metrics.h"

#include <fmt/format.h>

namespace hybridmap {

namespace {

// The metrics of the pixel counts in `m`.
MaskMetrics FromCounts(MaskMetrics m) {
  const double inter = static_cast<double>(m.intersection_pixels);
  const double uni = static_cast<double>(m.estimate_pixels + m.truth_pixels) - inter;
  m.iou = uni > 0 ? inter / uni : 1.0;
  const double sum = static_cast<double>(m.estimate_pixels + m.truth_pixels);
  m.f1 = sum > 0 ? 2.0 * inter / sum : 1.0;
  m.coverage = m.truth_pixels > 0 ? inter / m.truth_pixels : 1.0;
  m.precision = m.estimate_pixels > 0 ? inter / m.estimate_pixels : 1.0;
  return m;
}

}  // namespace

StatusOr<MaskMetrics> CompareMasks(const Mask& estimate, const Mask& truth) {
  if (estimate.width() != truth.width() || estimate.height() != truth.height()) {
    return InvalidArgumentError(fmt::format("mask sizes differ: estimate {}x{}, truth {}x{}",
                                            estimate.width(), estimate.height(), truth.width(),
                                            truth.height()));
  }
  MaskMetrics m;
  for (size_t i = 0; i < truth.size(); ++i) {
    const bool e = estimate.data()[i] != 0, t = truth.data()[i] != 0;
    m.estimate_pixels += e;
    m.truth_pixels += t;
    m.intersection_pixels += e && t;
  }
  return FromCounts(m);
}

void MaskMetricsAccumulator::Add(const MaskMetrics& m) {
  ++frames_;
  iou_ += m.iou;
  f1_ += m.f1;
  coverage_ += m.coverage;
  precision_ += m.precision;
  estimate_pixels_ += m.estimate_pixels;
  truth_pixels_ += m.truth_pixels;
  intersection_pixels_ += m.intersection_pixels;
}

MaskMetrics MaskMetricsAccumulator::Pooled() const {
  MaskMetrics m;
  if (frames_ == 0) return m;
  m.estimate_pixels = estimate_pixels_;
  m.truth_pixels = truth_pixels_;
  m.intersection_pixels = intersection_pixels_;
  return FromCounts(m);
}

MaskMetrics MaskMetricsAccumulator::Mean() const {
  MaskMetrics m;
  if (frames_ == 0) return m;
  m.iou = iou_ / frames_;
  m.f1 = f1_ / frames_;
  m.coverage = coverage_ / frames_;
  m.precision = precision_ / frames_;
  return m;
}

}  // namespace hybridmap
