#pragma once
/// Camera trajectories in files: the TUM RGB-D format ("t tx ty tz qx qy qz qw" per line, '#'
/// comments; what ORB-SLAM, evo and most trackers write) and EuRoC / ASL ground truth
/// (state_groundtruth_estimate0/data.csv: nanoseconds, position, quaternion w x y z, ...).
/// Errors name the file and the line.

#include <filesystem>
#include <string_view>
#include <utility>
#include <vector>

#include "hybridmap/core/status.h"
#include "hybridmap/core/transform.h"

namespace hybridmap {

/// One pose of a trajectory: world_from_camera (or world_from_body) at time t (seconds).
struct TimedPose {
  double t = 0;
  Rigid3d pose;
};
using Trajectory = std::vector<TimedPose>;

/// Reads a TUM trajectory, sorted by time. DataLoss naming "file:line" for a malformed line,
/// InvalidArgument for a quaternion whose norm is not 1 (within 1e-2).
StatusOr<Trajectory> ReadTumTrajectory(const std::filesystem::path& path);
/// Writes one "t tx ty tz qx qy qz qw" line per pose (atomically).
Status WriteTumTrajectory(const std::filesystem::path& path, const Trajectory& trajectory);
/// Reads EuRoC's state_groundtruth_estimate0/data.csv (or any CSV whose first 8 columns are
/// "timestamp [ns], p_x, p_y, p_z, q_w, q_x, q_y, q_z"), sorted by time, times in seconds.
StatusOr<Trajectory> ReadEurocTrajectory(const std::filesystem::path& path);
/// Reads either, by content: a CSV with a comma on its first data line is EuRoC's.
StatusOr<Trajectory> ReadTrajectoryFile(const std::filesystem::path& path);

/// The pose at time t of a time-sorted trajectory (translation linear, rotation slerp); false
/// outside its time range.
bool InterpolatePose(const Trajectory& trajectory, double t, Rigid3d* pose);

namespace io_internal {
/// Non-empty lines without their '#' comments, as (line number from 1, tokens).
std::vector<std::pair<int, std::vector<std::string_view>>> DataLines(std::string_view text);
}  // namespace io_internal

}  // namespace hybridmap
