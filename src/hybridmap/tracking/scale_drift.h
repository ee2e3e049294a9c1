#pragma once
/// The drift of a monocular tracker's unit, measured against the floor.
///
/// A monocular tracker's unit drifts as it flies: each new point is triangulated from poses in
/// the unit of the points before it, and the errors add up (a tenth in a second of level
/// flight on a sim flight). The altitude's changes measure the unit only while the height
/// changes, so a fit of the whole flight (scale_estimator.h) cannot see a drift at constant
/// height. The floor can: the altitude is the camera's height above the floor in metres, and
/// the floor's map points lie that height below the camera in the tracker's unit. At each
/// keyframe, with the up axis known:
///   - each map point below the camera asks for a scale altitude / (up . (camera - point));
///   - the floor's points agree on one (a dense peak among them), walls and furniture do not
///     (a spread, or a peak far from the current scale: a table top or a seat, 1.5-4x off);
///   - the peak is accepted only when dense enough against the points around it.
/// The log scale is then a random walk in time, filtered forward (causal, what an online user
/// has: `Current`) with each keyframe's floor gated against the estimate, and smoothed backward
/// over the whole flight (Rauch-Tung-Striebel: `Smoothed`), anchored by the fit's scale at the
/// time its vertical motion happened.

#include <Eigen/Core>
#include <optional>
#include <vector>

#include "hybridmap/core/config.h"
#include "hybridmap/core/status.h"

namespace hybridmap::tracking {

struct ScaleDriftOptions {
  /// The floor is looked for within this share of the current scale (log, either way).
  double search = 0.3;
  /// The floor's points lie within this share of its distance below the camera.
  double band = 0.03;
  /// A floor needs this many points in its band, and this many times the density of the
  /// points around it within the search window.
  int min_points = 12;
  double min_contrast = 3.0;
  /// The altitude's noise (m): part of each floor observation's uncertainty. And the least
  /// uncertainty of one, `point_sigma` / sqrt(its points) as a share of the scale: its points
  /// are not independent, and a floor of few points is often a wrong one.
  double altitude_sigma_m = 0.01;
  double point_sigma = 0.15;
  /// How fast the unit may drift: the log scale's random walk, per square root of a second.
  double drift_per_sqrt_s = 0.05;
  /// An observation further than this many standard deviations from the estimate is dropped.
  double gate_sigmas = 4.0;
  /// The up axis from the floors: the floors it needs, and the normals it drops (degrees off).
  int min_floors_for_up = 20;
  double up_outlier_deg = 4.0;

  template <typename V>
  void Visit(V& v) {
    v("search", search, "the floor is looked for within this share of the current scale",
      config::Range{0.01, 2.0});
    v("band", band, "the floor's points lie within this share of its distance",
      config::Range{0.001, 0.5});
    v("min_points", min_points, "points a floor needs in its band", config::Range{3, 10000});
    v("min_contrast", min_contrast,
      "a floor's density against the points around it in the search window",
      config::Range{1.0, 100.0});
    v("altitude_sigma_m", altitude_sigma_m, "the altitude's noise (m)", config::Range{0.0, 1.0});
    v("point_sigma", point_sigma,
      "the least uncertainty of one keyframe's floor: this / sqrt(its points), a share of the "
      "scale",
      config::Range{0.0, 10.0});
    v("drift_per_sqrt_s", drift_per_sqrt_s,
      "how fast the unit may drift: log scale per square root of a second",
      config::Range{1e-4, 1.0});
    v("gate_sigmas", gate_sigmas, "an observation further than this many sigmas is dropped",
      config::Range{1.0, 100.0});
    v("min_floors_for_up", min_floors_for_up,
      "floors the up axis from the floors needs (else the altitude fit's)",
      config::Range{1, 100000});
    v("up_outlier_deg", up_outlier_deg,
      "the up axis from the floors drops normals this far (degrees) from their mean",
      config::Range{0.1, 45.0});
  }
  Status Validate() const { return config::CheckDeclared(*this); }
};

/// One keyframe's floor: the scale (metres per tracker unit) it asks for, as a log with its
/// standard deviation.
struct FloorObservation {
  double t = 0;
  double log_scale = 0;
  double sigma = 0;
  int points = 0;                                     // in the floor's band
  Eigen::Vector3d normal = Eigen::Vector3d::UnitZ();  // the floor's, up, in the tracker's frame
};

/// The floor among `points` (the tracker's frame) below the camera at `camera_centre`, whose
/// altitude is `altitude_m`, looked for near `scale`; `up` a unit vector in the tracker's
/// frame. Nullopt when no floor shows.
std::optional<FloorObservation> ObserveFloor(double t, const Eigen::Vector3d& camera_centre,
                                             const std::vector<Eigen::Vector3d>& points,
                                             const Eigen::Vector3d& up, double altitude_m,
                                             double scale, const ScaleDriftOptions& options);

class ScaleDrift {
 public:
  /// `scale` (metres per unit) with its relative standard deviation `sigma`, as the altitude
  /// fit found it from the vertical motion around time `t`; `up` in the tracker's frame.
  ScaleDrift(double t, double scale, double sigma, const Eigen::Vector3d& up,
             const ScaleDriftOptions& options);

  /// A keyframe, in time order: its floor, when one shows and agrees with the estimate, updates
  /// the forward estimate and is returned.
  std::optional<FloorObservation> AddKeyframe(double t, const Eigen::Vector3d& camera_centre,
                                              const std::vector<Eigen::Vector3d>& points,
                                              double altitude_m);

  /// The forward (causal) estimate after the keyframes so far (metres per unit).
  double Current() const;
  /// The up axis in the tracker's frame from the floors seen: the mean of their normals, those
  /// more than `up_outlier_deg` off the first mean dropped; nullopt below `min_floors_for_up`.
  /// Floors are level, so this is gravity, and better than the altitude fit's (which takes it
  /// from the direction the camera moved in while the altitude changed).
  std::optional<Eigen::Vector3d> FloorUp() const;
  /// The scale at each of `times`, smoothed over every observation and the anchor.
  std::vector<double> Smoothed(const std::vector<double>& times) const;

  const std::vector<FloorObservation>& observations() const { return observations_; }
  int rejected() const { return rejected_; }

 private:
  ScaleDriftOptions options_;
  Eigen::Vector3d up_;
  FloorObservation anchor_;
  // The forward filter: log scale and its variance at time t_.
  double mean_ = 0, variance_ = 0, t_ = 0;
  bool anchored_ = false;  // the anchor's time has been passed
  std::vector<FloorObservation> observations_;
  int rejected_ = 0;

  void Predict(double t);
  void Update(double log_scale, double sigma);
};

}  // namespace hybridmap::tracking
