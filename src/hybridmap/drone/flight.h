#pragma once
/// The drone client's logic without its links: the paper's three flight phases with the
/// continuous metric-scale estimator, and scripted flights.
///
/// Phases (the paper's state machine, section III-B; `HeightBasedMetricDroneFSM` of the original
/// client): *initial* (fly freely; nothing is sent), *training* (move vertically; the scale is
/// learnt), *metric* (scaled, gravity-aligned frames are streamed; never left). Where the paper
/// learns lambda = sum |delta altitude| / sum |delta position| over the training alone and the
/// user ends it, here every tracked frame with an altitude feeds the robust fit of scale, up
/// axis and floor (tracking/scale_estimator.h), and training ends by itself once the fit is
/// determined (its scale sigma within `fit.max_scale_sigma`, 1.5 %) and the training has flown up
/// and down (`training_legs` vertical legs of `min_climb_m` each, in the training itself: a
/// monocular tracker's errors over a single short climb are correlated, and the fit's sigma
/// then promises more than it holds): the user sees the uncertainty meanwhile. Nothing unscaled is
/// ever called metric: in the metric phase the scale is the one determined when it began (frames
/// already sent keep their frame).

#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "hybridmap/core/status.h"
#include "hybridmap/core/transform.h"
#include "hybridmap/tracking/scale_drift.h"
#include "hybridmap/tracking/scale_estimator.h"

namespace hybridmap::drone {

enum class FlightPhase { kInitial, kTraining, kMetric };
std::string_view FlightPhaseName(FlightPhase phase);

struct MetricTrainerOptions {
  /// The fit; the training ends once its scale sigma is below `fit.max_scale_sigma` (1.5 %
  /// here: with the legs below, the sigma of a whole training rather than of one climb).
  tracking::AltitudeFitOptions fit = [] {
    tracking::AltitudeFitOptions f;
    f.max_scale_sigma = 0.015;
    return f;
  }();
  /// The training must fly `training_legs` vertical legs (up, then down, ...) of at least
  /// `min_climb_m` each, and have this many samples.
  double min_climb_m = 0.3;
  int training_legs = 2;
  int min_samples = 20;
  /// Training ends by itself once the scale is determined; false: only FinishTraining ends it.
  bool auto_metric = true;
  /// The fit is redone every this many samples.
  int refit_every = 5;
  /// In the metric phase, the tracker's unit drifts: "floor" follows it by the floor under each
  /// keyframe (tracking/scale_drift.h, its forward filter: what is known at the time), each step
  /// of the path scaled by the scale then, the height pulled towards the altitude; "none" keeps
  /// the training's scale.
  std::string drift = "floor";
  tracking::ScaleDriftOptions floor;
  /// The share of the difference to the altitude the height moves by at each picture, and the
  /// difference beyond which an altitude is a glitch and ignored (m).
  double height_pull = 0.05;
  double height_gate_m = 0.15;
  Status Validate() const;
};

class MetricTrainer {
 public:
  explicit MetricTrainer(const MetricTrainerOptions& options = {}) : options_(options) {}

  /// initial -> training (nothing happens in the other phases).
  void StartTraining();
  /// training -> metric when the fit is determined; otherwise FailedPrecondition saying what is
  /// missing (the phase does not change).
  Status FinishTraining();
  /// One tracked frame: the tracker's camera position and the altitude then (metres), if any.
  /// Returns true when this sample ended the training (auto_metric).
  bool Observe(const Eigen::Vector3d& tracker_position, std::optional<double> altitude_m);

  FlightPhase phase() const { return phase_; }
  /// The newest fit (in any phase; frozen once metric).
  const std::optional<tracking::AltitudeFit>& fit() const { return fit_; }
  int samples() const { return static_cast<int>(positions_.size()); }
  double climb_m() const { return max_altitude_ - min_altitude_; }
  /// Vertical legs of at least min_climb_m flown in the training so far.
  int legs() const { return legs_; }
  /// What the training still needs, or "" when it could end.
  std::string Missing() const;
  /// The world pose (metres, z up, z = 0 the floor) of a tracker pose by the training's fit;
  /// only in the metric phase.
  std::optional<Rigid3d> ToWorld(const Rigid3d& tracker_world_from_camera) const;
  /// The world pose of the next tracked picture in the metric phase, with the drift followed
  /// (`drift`): call for every tracked picture in time order, with its keyframe points when it
  /// is a keyframe. Nullopt outside the metric phase.
  std::optional<Rigid3d> Follow(double t, const Rigid3d& tracker_world_from_camera,
                                const std::vector<Eigen::Vector3d>* keyframe_points,
                                std::optional<double> altitude_m);
  /// The scale (metres per tracker unit) now: the fit's, followed by the floors.
  std::optional<double> CurrentScale() const;
  int floors() const;

 private:
  void Refit();

  MetricTrainerOptions options_;
  FlightPhase phase_ = FlightPhase::kInitial;
  std::vector<Eigen::Vector3d> positions_;
  std::vector<double> altitudes_;
  double min_altitude_ = 1e9, max_altitude_ = -1e9;
  // The training's legs: where the current one started (or its extreme so far) and its way.
  int legs_ = 0, leg_direction_ = 0;
  double leg_anchor_ = 0;
  bool leg_started_ = false;
  std::optional<tracking::AltitudeFit> fit_;
  // The metric phase's path: the drift, the last tracker and world positions.
  std::optional<tracking::ScaleDrift> drift_;
  std::optional<Eigen::Vector3d> last_tracker_, last_world_;
  double last_scale_ = 0;
};

/// A scripted flight: one action per line, "TIME ACTION", TIME in seconds from the start,
/// '#' starts a comment. An action is a Tello SDK command (checked as the guide says; `rc a b c
/// d` sets the sticks, sent at 20 Hz until the next rc), or one of the client's: `training`
/// (start the training phase), `metric` (end it, if the scale is determined) and `end` (the
/// script is over: land if flying).
struct ScriptStep {
  double time_s = 0;
  std::string action;  // as written, trimmed
  int line = 0;
};
StatusOr<std::vector<ScriptStep>> ParseFlightScript(std::string_view text,
                                                    const std::string& name = "script");

}  // namespace hybridmap::drone
