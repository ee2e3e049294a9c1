#pragma once
/// Pinhole camera intrinsics for one image size. Distortion is removed at the edge (by clients);
/// the mapper only ever sees undistorted pinhole images. Pixel centres are at integer coordinates
/// (OpenCV's convention): pixel (u, v) covers [u - 0.5, u + 0.5).

#include <Eigen/Core>
#include <string>

#include "hybridmap/core/status.h"

namespace hybridmap {

struct PinholeCamera {
  int width = 0;
  int height = 0;
  double fx = 0, fy = 0, cx = 0, cy = 0;

  /// Checks positive size and focal lengths and a principal point inside the image.
  Status Validate() const;

  /// Camera-frame point (z forward, metres) to pixel coordinates. Requires p.z() > 0.
  Eigen::Vector2d Project(const Eigen::Vector3d& p_camera) const {
    return {fx * p_camera.x() / p_camera.z() + cx, fy * p_camera.y() / p_camera.z() + cy};
  }
  /// Pixel (u, v) at depth z (metres along the optical axis) to a camera-frame point.
  Eigen::Vector3d Unproject(double u, double v, double z) const {
    return {(u - cx) / fx * z, (v - cy) / fy * z, z};
  }
  /// The same camera for an image resized to new_width x new_height (pixel centres preserved).
  PinholeCamera Scaled(int new_width, int new_height) const;
  Eigen::Matrix3d K() const;
  std::string ToString() const;

  friend bool operator==(const PinholeCamera&, const PinholeCamera&) = default;
};

}  // namespace hybridmap
