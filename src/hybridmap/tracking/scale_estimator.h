#pragma once
/// Metric scale and gravity for a monocular tracker, from an altitude sensor (a drone's
/// time-of-flight height, or a barometer): the tracker's positions are in its own unit and
/// frame; the altitude is metres above the floor.
///
/// - The paper's estimator (Golodetz et al., section III-B): lambda = sum |delta altitude| /
///   sum |delta position| over samples taken whenever the altitude moved at least `min_step_m`,
///   during a phase of vertical motion (it takes every position change for a vertical one).
/// - The default, `FitAltitude`: altitude_i = s (u . p_i) + b fitted to all samples at once, as a
///   linear least squares in a = s u and b (then s = |a|, u = a / |a|): the scale, the up axis
///   in the tracker's frame and the floor offset together, robust (Huber, iteratively
///   reweighted), with their uncertainty from the fit's covariance. It needs no separate
///   vertical phase, only motion that excites the vertical: it says when the data do not yet
///   determine the scale.

#include <Eigen/Core>
#include <string>
#include <vector>

#include "hybridmap/core/status.h"
#include "hybridmap/core/transform.h"

namespace hybridmap::tracking {

/// The paper's estimate of metres per tracker unit. InvalidArgument when the sizes differ, and
/// FailedPrecondition when the altitude never moved `min_step_m`.
StatusOr<double> PaperScale(const std::vector<Eigen::Vector3d>& positions,
                            const std::vector<double>& altitudes_m, double min_step_m = 0.02);

struct AltitudeFitOptions {
  /// Residuals beyond this (m) weigh less (Huber): the sensor's glitches.
  double huber_m = 0.03;
  int iterations = 10;
  /// The fit is `determined` when the scale's standard deviation is below this share of it and
  /// the up axis's below `max_up_sigma_deg`.
  double max_scale_sigma = 0.01;
  double max_up_sigma_deg = 2.0;
};

struct AltitudeFit {
  double scale = 0;                               // metres per tracker unit
  Eigen::Vector3d up = Eigen::Vector3d::UnitZ();  // in the tracker's frame
  double floor_offset_m = 0;                      // the altitude of the tracker's origin
  double scale_sigma = 0;                         // standard deviation, as a share of the scale
  double up_sigma_deg = 0;
  double residual_rms_m = 0;
  int samples = 0;
  /// Whether the data determine the scale (its sigma within the options'); otherwise `why`
  /// says what is missing (e.g. no vertical motion yet).
  bool determined = false;
  /// When the scale is determined but the up axis is not (the camera moved along one line
  /// only, as in a training climb): the up axis is that line, the paper's assumption, and `why`
  /// says so. More varied motion later determines it.
  bool up_assumed = false;
  std::string why;

  /// The similarity that takes the tracker's frame to the world's: metres, z up along `up`, z = 0
  /// the floor (the tracker's own x axis kept as level as it can be).
  Rigid3d WorldRotation() const;
  Eigen::Vector3d ToWorld(const Eigen::Vector3d& tracker_position) const;
};

/// Fits the altitudes to the tracker's positions (parallel vectors, 5 samples or more).
StatusOr<AltitudeFit> FitAltitude(const std::vector<Eigen::Vector3d>& positions,
                                  const std::vector<double>& altitudes_m,
                                  const AltitudeFitOptions& options = {});

}  // namespace hybridmap::tracking
