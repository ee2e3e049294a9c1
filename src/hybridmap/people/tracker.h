#pragma once
/// SkeletonTracker: gives world-space skeletons track ids that stay the same across frames.
/// Association is greedy on the distance between each skeleton's root (the mid-hip, else the
/// mean of its scored keypoints) and each track's predicted root (constant velocity for at most
/// `max_prediction_s`), nearest pairs first, within a gate of `max_match_distance_m` that grows
/// by `gate_growth_mps` for every second the track went unseen (a person who left the view for a
/// moment may come back elsewhere); unmatched skeletons start new tracks, and tracks unseen for
/// longer than `max_missed_s` are dropped. Not thread-safe: one worker owns it.

#include <Eigen/Core>
#include <optional>
#include <vector>

#include "hybridmap/core/status.h"
#include "hybridmap/people/skeleton.h"

namespace hybridmap::people {

struct SkeletonTrackerOptions {
  /// A skeleton continues a track when its root is at most this far from the prediction (m).
  double max_match_distance_m = 0.6;
  /// The gate grows by this much per second since the track was last seen (m/s).
  double gate_growth_mps = 0.8;
  /// The constant-velocity prediction stops after this long (s).
  double max_prediction_s = 0.5;
  /// Tracks unseen for longer are dropped (s).
  double max_missed_s = 2.0;
  /// Weight of the newest velocity measurement in the smoothed velocity (0-1).
  double velocity_smoothing = 0.5;

  template <typename V>
  void Visit(V& v) {
    v("max_match_distance_m", max_match_distance_m, "association gate on the root (m)");
    v("gate_growth_mps", gate_growth_mps, "gate growth per second unseen (m/s)");
    v("max_prediction_s", max_prediction_s, "constant-velocity prediction horizon (s)");
    v("max_missed_s", max_missed_s, "tracks unseen for longer are dropped (s)");
    v("velocity_smoothing", velocity_smoothing, "weight of the newest velocity (0-1)");
  }
  Status Validate() const;
};

/// The root of a skeleton (world, m): its mid-hip when both hips are scored, else the mean of
/// its scored keypoints; empty when none is scored.
std::optional<Eigen::Vector3d> SkeletonRoot(const Skeleton& skeleton);

class SkeletonTracker {
 public:
  explicit SkeletonTracker(const SkeletonTrackerOptions& options = {});

  /// Sets `track_id` of every skeleton of the frame at `timestamp_s` (non-decreasing); ids are
  /// 0, 1, 2, ... in order of creation and never reused. Skeletons without a root get -1.
  void Update(double timestamp_s, std::vector<Skeleton>* skeletons);

  /// Tracks alive after the last Update.
  int active_tracks() const { return static_cast<int>(tracks_.size()); }

 private:
  struct Track {
    int id = 0;
    Eigen::Vector3d root = Eigen::Vector3d::Zero();
    Eigen::Vector3d velocity = Eigen::Vector3d::Zero();
    double last_seen_s = 0.0;
    bool has_velocity = false;
  };
  SkeletonTrackerOptions options_;
  std::vector<Track> tracks_;
  int next_id_ = 0;
};

}  // namespace hybridmap::people
