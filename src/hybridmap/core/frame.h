#pragma once
/// A frame: a colour image with its pose, intrinsics, timestamp and index, and optionally a
/// sensor depth image (which may have its own size and intrinsics, registered to the colour
/// camera: same pose).

#include <optional>

#include "hybridmap/core/camera.h"
#include "hybridmap/core/image.h"
#include "hybridmap/core/transform.h"

namespace hybridmap {

struct Frame {
  int index = 0;
  double timestamp_s = 0.0;
  ColorImage color;  // RGB
  PinholeCamera color_camera;
  std::optional<DepthImage> depth;  // metres, 0 = invalid
  PinholeCamera depth_camera;       // valid when depth is set
  Rigid3d world_from_camera;
  /// World z points up and z = 0 is the floor (what the run's or the session's settings say:
  /// people.floor_known, a gravity-aligned client), for the people maskers.
  bool floor_known = false;
  /// People mask (0/255, the colour image's size) when the sequence ships one (ground truth of
  /// synthetic sequences: frame-%06d.mask.png), for evaluation and ground-truth depopulation.
  std::optional<Mask> people_mask;
};

}  // namespace hybridmap
