#pragma once
/// The comparison backend: a source keyframe and the reference frame are rectified with their
/// relative pose (OpenCV stereoRectify), matched with OpenCV's semi-global block matching, and
/// the disparity turned back into depth in the reference camera. Where rectification
/// degenerates (motion mostly along the optical axis) it answers "not ready".

#include <optional>

#include "hybridmap/core/camera.h"
#include "hybridmap/core/image.h"
#include "hybridmap/core/status.h"
#include "hybridmap/depth/keyframes.h"
#include "hybridmap/depth/plane_sweep.h"

namespace hybridmap {

struct SgbmOptions {
  /// Depth range (m): sets the disparity search range from the rectified baseline.
  double min_depth_m = 0.3;
  double max_depth_m = 5.0;
  int block_size_px = 5;
  int uniqueness_ratio = 10;
  /// Rectification is refused when the baseline's angle to the image plane exceeds this
  /// (degrees; forward motion).
  double max_baseline_angle_deg = 45.0;
  /// Refused when the disparity range would exceed this many pixels.
  int max_disparities = 256;

  template <typename V>
  void Visit(V& v) {
    v("min_depth_m", min_depth_m, "nearest depth searched (m)");
    v("max_depth_m", max_depth_m, "farthest depth searched (m)");
    v("block_size_px", block_size_px, "SGBM block size (odd pixels)");
    v("uniqueness_ratio", uniqueness_ratio, "SGBM uniqueness ratio (percent)");
    v("max_baseline_angle_deg", max_baseline_angle_deg,
      "refuse pairs whose baseline is steeper than this to the image plane (degrees)");
    v("max_disparities", max_disparities, "refuse pairs needing a larger disparity range");
  }
  Status Validate() const;
};

/// Not thread-safe.
class SgbmStereo {
 public:
  explicit SgbmStereo(const SgbmOptions& options) : options_(options) {}
  /// Depth of `reference` from the pair (reference, source), or an empty optional when the pair
  /// cannot be rectified usefully. Errors only for bad input or an OpenCV failure.
  StatusOr<std::optional<DepthImage>> Compute(const StereoView& reference,
                                              const StereoView& source);

 private:
  SgbmOptions options_;
};

}  // namespace hybridmap
