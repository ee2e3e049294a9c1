#pragma once
/// The part of a reference that a sequence saw: the paper's protocol scores a reconstruction
/// against the reference surface the camera observed, not the whole room (most of a room is
/// never in view of a short sequence, and the unseen part would count as missed).

#include "hybridmap/core/mesh.h"
#include "hybridmap/core/status.h"
#include "hybridmap/io/sequence.h"

namespace hybridmap {

struct ObservedPointsOptions {
  /// A point is seen by a frame when its depth is within this of the frame's depth at its pixel.
  double tolerance_m = 0.05;
  /// Only depth in this range counts (the maps fuse 0.1-4 m by default).
  double min_depth_m = 0.1;
  double max_depth_m = 4.0;
  /// Use every n-th frame of the sequence.
  int frame_stride = 1;
};

/// The points of `cloud` (world) that some frame of `source` saw: in front of its camera, inside
/// its depth image, at a depth within tolerance of the depth there. Fails on a frame that cannot
/// be read or a sequence without depth (naming it).
StatusOr<PointCloud> ObservedPoints(const PointCloud& cloud, const FrameSource& source,
                                    const ObservedPointsOptions& options = {});

}  // namespace hybridmap
