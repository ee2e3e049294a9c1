#pragma once
/// Camera trajectory accuracy, as the SLAM literature reports it (Sturm et al., IROS 2012; the
/// TUM RGB-D and EuRoC benchmarks): the estimate's poses are associated with the reference's by
/// time, aligned to them (a rigid SE(3) alignment, or a similarity Sim(3) one for monocular
/// estimates, whose scale is arbitrary; Umeyama, PAMI 1991), then
/// - the absolute trajectory error (ATE): the aligned positions' distances to the reference's;
/// - the relative pose error (RPE): the error of the motion between two poses a path length (per
///   metre: drift) or a time apart (per second), translation and rotation;
/// - the scale the Sim(3) alignment found (1 for an estimate of metric scale).

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "hybridmap/core/status.h"
#include "hybridmap/io/trajectory_io.h"

namespace hybridmap {

struct TrajectoryEvalOptions {
  /// An estimated pose is matched to the reference pose nearest in time within this (s).
  double max_time_difference_s = 0.02;
  /// RPE over pairs of poses this far apart along the reference path (m), and this far apart in
  /// time (s).
  double rpe_delta_m = 1.0;
  double rpe_delta_s = 1.0;
  /// Consecutive estimated poses further apart in time than this are a loss of tracking (s).
  double max_gap_s = 1.0;
  Status Validate() const;
};

/// reference ~= scale * rotation * estimate + translation.
struct Similarity3 {
  Eigen::Matrix3d rotation = Eigen::Matrix3d::Identity();
  Eigen::Vector3d translation = Eigen::Vector3d::Zero();
  double scale = 1.0;
  Eigen::Vector3d Apply(const Eigen::Vector3d& p) const {
    return scale * rotation * p + translation;
  }
};

/// A similarity from a JSON file: `rotation` (3 rows of 3), `translation` (3) and `scale` (1 if
/// absent) at its top level, or eval-trajectory's output, whose `se3_alignment` is taken (a
/// map or skeletons made in a drone client's own world frame, moved to where its trajectory
/// aligns with the truth's). InvalidArgument naming the file for anything else.
StatusOr<Similarity3> ReadSimilarityFile(const std::filesystem::path& path);

/// Least-squares alignment of `from` onto `to` (corresponding points, at least 3 not on one
/// line), with the scale when `with_scale`. InvalidArgument for degenerate input.
StatusOr<Similarity3> AlignUmeyama(const std::vector<Eigen::Vector3d>& from,
                                   const std::vector<Eigen::Vector3d>& to, bool with_scale);

struct ErrorStats {
  size_t count = 0;
  double rmse = 0, mean = 0, median = 0, max = 0;
};
ErrorStats ComputeErrorStats(std::vector<double> values);

struct TrajectoryEval {
  size_t estimate_poses = 0, reference_poses = 0;
  size_t matched = 0;  // estimated poses with a reference pose in time
  /// The share of the reference's time span the estimate covers: the time between consecutive
  /// estimated poses less than max_gap_s apart, over the reference's first to last pose.
  double tracked_fraction = 0;
  /// The longest time without an estimated pose within the reference's span (s), its start and
  /// end included: how long tracking was lost at worst.
  double longest_gap_s = 0;
  double path_length_m = 0;  // of the reference, over the matched poses
  Similarity3 se3, sim3;
  ErrorStats ate_se3_m, ate_sim3_m;
  double ate_sim3_percent_of_path = 0;
  /// sim3.scale; the estimate's scale error is 1 / scale - 1 (0 for a metric estimate).
  double scale = 1.0;
  double scale_error = 0;
  /// The angle (degrees) between the estimate's world z and the reference's as each camera
  /// sees them, without alignment: how well a gravity-aligned (z up) estimate found the up axis.
  ErrorStats up_error_deg;
  /// After the Sim(3) scale: translation error per metre of path (a share, 0.01 = 1 %) and
  /// rotation error in degrees per metre, over pairs rpe_delta_m apart; the same per second.
  ErrorStats rpe_translation_per_m, rpe_rotation_deg_per_m;
  ErrorStats rpe_translation_m_per_s, rpe_rotation_deg_per_s;
  /// The matched pairs (estimate, reference), for plots.
  std::vector<std::pair<TimedPose, TimedPose>> pairs;
};

/// Scores `estimate` against `reference` (both time-sorted). Fails with InvalidArgument when
/// fewer than 3 poses match or the matched positions are degenerate.
StatusOr<TrajectoryEval> EvaluateTrajectory(const Trajectory& estimate, const Trajectory& reference,
                                            const TrajectoryEvalOptions& options = {});

/// The figures as JSON (the pairs left out).
nlohmann::json TrajectoryEvalJson(const TrajectoryEval& eval);

/// A picture of both trajectories after `alignment` (the estimate moved onto the reference):
/// from above (x, y) and from the side (x, z), the reference in black, the estimate in red.
Status WriteTrajectoryPlot(const TrajectoryEval& eval, const Similarity3& alignment,
                           const std::filesystem::path& path, int width_px = 1200,
                           int height_px = 600);

}  // namespace hybridmap
