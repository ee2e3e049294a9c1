#pragma once
/// Bundle adjustment of camera poses and 3D points against their pixel observations (Ceres:
/// Levenberg-Marquardt, a Huber loss on the reprojection error, quaternion poses on their
/// manifold). The tracker's local BA: the recent keyframes and the points they see move, the
/// keyframes outside the window that see those points stay fixed.

#include <Eigen/Core>
#include <vector>

#include "hybridmap/core/camera.h"
#include "hybridmap/core/status.h"
#include "hybridmap/core/transform.h"

namespace hybridmap::tracking {

struct BaObservation {
  int camera = 0;
  int point = 0;
  Eigen::Vector2d pixel;
};

struct BaProblem {
  std::vector<Rigid3d> world_from_camera;
  std::vector<bool> camera_fixed;  // parallel to world_from_camera
  std::vector<Eigen::Vector3d> points;
  std::vector<BaObservation> observations;
};

struct BaOptions {
  int max_iterations = 10;
  double huber_px = 2.0;
  int threads = 1;
};

struct BaSummary {
  double initial_rms_px = 0, final_rms_px = 0;
  int iterations = 0;
};

/// Refines the problem's free poses and all its points in place. InvalidArgument for an
/// observation naming a camera or point that is not there.
StatusOr<BaSummary> BundleAdjust(const PinholeCamera& camera, const BaOptions& options,
                                 BaProblem* problem);

/// The reprojection error (pixels) of each observation, with the problem's current values.
std::vector<double> ReprojectionErrors(const PinholeCamera& camera, const BaProblem& problem);

}  // namespace hybridmap::tracking
