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
/// determined (its scale sigma within `fit.max_scale_sigma`) over enough climb: the user sees
/// the uncertainty meanwhile. Nothing unscaled is ever called metric: in the metric phase the
/// scale is the one determined when it began (frames already sent keep their frame).

#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "hybridmap/core/status.h"
#include "hybridmap/core/transform.h"
#include "hybridmap/tracking/scale_estimator.h"

namespace hybridmap::drone {

enum class FlightPhase { kInitial, kTraining, kMetric };
std::string_view FlightPhaseName(FlightPhase phase);

struct MetricTrainerOptions {
  tracking::AltitudeFitOptions fit;
  /// The training must have seen the altitude span this much (m) and this many samples.
  double min_climb_m = 0.3;
  int min_samples = 20;
  /// Training ends by itself once the scale is determined; false: only FinishTraining ends it.
  bool auto_metric = true;
  /// The fit is redone every this many samples.
  int refit_every = 5;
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
  /// What the training still needs, or "" when it could end.
  std::string Missing() const;
  /// The world pose (metres, z up, z = 0 the floor) of a tracker pose; only in the metric phase.
  std::optional<Rigid3d> ToWorld(const Rigid3d& tracker_world_from_camera) const;

 private:
  void Refit();

  MetricTrainerOptions options_;
  FlightPhase phase_ = FlightPhase::kInitial;
  std::vector<Eigen::Vector3d> positions_;
  std::vector<double> altitudes_;
  double min_altitude_ = 1e9, max_altitude_ = -1e9;
  std::optional<tracking::AltitudeFit> fit_;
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
