#pragma once
/// A whole sequence through the monocular tracker, then metric scale and gravity from its
/// altitude, and the result written as a posed sequence that `run` maps (`hybridmap track`).
///
/// Output frame: with altitude, metres, z up, z = 0 the floor (the fit of scale_estimator.h);
/// without it, or when the altitude does not determine the scale, the tracker's own frame and
/// unit (the first camera, its first baseline 1), and the result says so (`metric` false and
/// why): never a silently wrong scale.

#include <filesystem>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "hybridmap/core/config.h"
#include "hybridmap/core/status.h"
#include "hybridmap/io/altitude_io.h"
#include "hybridmap/io/sequence.h"
#include "hybridmap/io/trajectory_io.h"
#include "hybridmap/tracking/monocular_tracker.h"
#include "hybridmap/tracking/scale_drift.h"
#include "hybridmap/tracking/scale_estimator.h"

namespace hybridmap::tracking {

struct SequenceTrackingOptions {
  TrackerOptions tracker;
  /// How the altitude gives the scale: "fit" (scale, up axis and floor together, robust),
  /// "paper" (the paper's ratio of summed altitude and position changes) or "none".
  std::string scale = "fit";
  AltitudeFitOptions fit;
  /// The paper's estimator: altitude steps it samples on (m).
  double paper_min_step_m = 0.02;
  /// An altitude sample is used for a frame within this time of it (s).
  double altitude_max_gap_s = 0.5;
  /// The tracker's unit drifts: "floor" follows it by the floor under each keyframe
  /// (scale_drift.h), scales each step of the path by the scale of its time and takes the up
  /// axis from the floors' normals; "none" keeps the fit's one scale and up axis for the whole
  /// flight. With scale "fit" only (the paper's estimator is the paper's: one scale).
  std::string drift = "floor";
  ScaleDriftOptions floor;

  template <typename V>
  void Visit(V& v) {
    v("tracker", tracker, "the monocular tracker");
    v("scale", scale, "metric scale from altitude: fit, paper or none",
      config::OneOf{"fit, paper, none"});
    v("fit_huber_m", fit.huber_m, "altitude fit: residuals beyond this weigh less (m)",
      config::Range{0.001, 1.0});
    v("fit_max_scale_sigma", fit.max_scale_sigma,
      "altitude fit: the scale is determined when its sigma is below this share",
      config::Range{1e-4, 1.0});
    v("fit_max_up_sigma_deg", fit.max_up_sigma_deg,
      "altitude fit: the up axis is determined when its sigma is below this (degrees)",
      config::Range{0.01, 45.0});
    v("paper_min_step_m", paper_min_step_m, "the paper's estimator: altitude step (m)",
      config::Range{0.001, 1.0});
    v("altitude_max_gap_s", altitude_max_gap_s,
      "an altitude is used for a frame within this time of a sample (s)", config::Range{0.0, 10.0});
    v("drift", drift, "the unit's drift: floor (followed by the floor under the keyframes) or none",
      config::OneOf{"floor, none"});
    v("floor", floor, "the drift's floor check");
  }
  Status Validate() const;
};

struct TrackedFrame {
  int position = 0;  // in the source
  int index = 0;     // the dataset's frame number
  double t = 0;
  TrackResult result;  // its pose in the tracker's frame
  std::optional<double> altitude_m;
};

struct SequenceTracking {
  std::vector<TrackedFrame> frames;
  /// The tracked frames' poses in the output frame, and their positions in the source.
  Trajectory poses;
  std::vector<int> posed;
  /// Whether `poses` are metric and gravity-aligned; `scale_note` says why not.
  bool metric = false;
  std::string scale_method;  // "fit", "paper", "none", or set by the caller ("reference")
  std::string scale_note;
  std::optional<AltitudeFit> fit;
  /// With drift "floor": the scale (metres per unit) each pose was scaled by, parallel to
  /// `poses`, and the floors seen and dropped.
  std::vector<double> pose_scale;
  int floor_observations = 0, floor_rejected = 0;
  /// Where the up axis came from: "floor" (the floors' normals) or "altitude" (the fit's).
  std::string up_source = "altitude";
  int altitude_samples = 0;  // frames with a pose and an altitude
  int masked_frames = 0;     // frames tracked with an exclusion mask
  int first_tracked = -1;    // position of the first posed frame
  int tracked = 0, lost = 0;
  double longest_loss_s = 0;  // after the first pose
  double seconds = 0;         // tracking time, wall clock
};

/// A frame's exclusion mask (the people, 255), or nullopt for none.
using ExclusionMasks = std::function<StatusOr<std::optional<Mask>>(const Frame&)>;

/// Tracks every frame of `source` (colour only), then scales with `altitude` (may be null or
/// empty: then not metric). `progress` (optional) after each frame: (done, total, elapsed s).
/// `exclude` (optional): where no feature may be, per frame (people walking through).
StatusOr<SequenceTracking> TrackSequence(const FrameSource& source,
                                         const std::vector<AltitudeSample>* altitude,
                                         const SequenceTrackingOptions& options,
                                         const std::function<void(int, int, double)>& progress = {},
                                         const ExclusionMasks& exclude = {});

/// Applies world_new = scale * rotation * world + translation to every pose.
void TransformPoses(double scale, const Rigid3d& rotation_translation, SequenceTracking* tracking);

/// Writes the tracked frames of `source` as a sequence in the project's layout (io/
/// sequence_writer.h: calib.json, frame-%06d.color.png and .pose.txt, timestamps.txt), plus
///   trajectory.tum    the poses (TUM: t tx ty tz qx qy qz qw)
///   tracking.jsonl    one line per input frame: index, t, state, tracks, inliers, quality,
///                     keyframe, altitude_m
///   tracking.json     the summary: tracked, lost, the scale (method, value, sigma, up axis,
///                     floor, determined and why), metric or not
///   altitude.csv      the altitude used, per posed frame (t, height_m)
/// `dir` must not hold a sequence.
Status WriteTrackedSequence(const FrameSource& source, const SequenceTracking& tracking,
                            const std::filesystem::path& dir);

}  // namespace hybridmap::tracking
