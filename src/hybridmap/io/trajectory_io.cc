#include "hybridmap/io/trajectory_io.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>

#include "hybridmap/io/file_io.h"
#include "hybridmap/io/text_util.h"

namespace hybridmap {

namespace fs = std::filesystem;
using io_internal::DataLines;
using io_internal::ParseDouble;
using io_internal::Quoted;
using io_internal::ReadTextFile;

namespace io_internal {

std::vector<std::pair<int, std::vector<std::string_view>>> DataLines(std::string_view text) {
  std::vector<std::pair<int, std::vector<std::string_view>>> out;
  const std::vector<std::string_view> lines = SplitLines(text);
  for (size_t l = 0; l < lines.size(); ++l) {
    std::string_view line = lines[l];
    const size_t hash = line.find('#');
    if (hash != std::string_view::npos) line = line.substr(0, hash);
    std::vector<std::string_view> tokens = SplitWhitespace(line);
    if (!tokens.empty()) out.emplace_back(static_cast<int>(l) + 1, std::move(tokens));
  }
  return out;
}

}  // namespace io_internal

namespace {

void SortByTime(Trajectory* t) {
  std::stable_sort(t->begin(), t->end(),
                   [](const TimedPose& a, const TimedPose& b) { return a.t < b.t; });
}

// A pose from a position and a quaternion, failing on a quaternion far from unit length.
StatusOr<Rigid3d> PoseOf(const Eigen::Vector3d& p, const Eigen::Quaterniond& q,
                         const std::string& where) {
  if (std::abs(q.norm() - 1.0) > 1e-2)
    return InvalidArgumentError(fmt::format("{}: quaternion norm {:g} is not 1", where, q.norm()));
  return Rigid3d(q.normalized(), p);
}

}  // namespace

StatusOr<Trajectory> ReadTumTrajectory(const fs::path& path) {
  HM_ASSIGN_OR_RETURN(const std::string text, ReadTextFile(path));
  Trajectory trajectory;
  for (const auto& [line, tokens] : DataLines(text)) {
    const std::string where = path.string() + ":" + std::to_string(line);
    double v[8];
    bool ok = tokens.size() == 8;
    for (size_t k = 0; ok && k < 8; ++k) ok = ParseDouble(tokens[k], &v[k]) && std::isfinite(v[k]);
    if (!ok) return DataLossError(where + ": expected 't tx ty tz qx qy qz qw' (8 finite numbers)");
    HM_ASSIGN_OR_RETURN(Rigid3d pose, PoseOf(Eigen::Vector3d(v[1], v[2], v[3]),
                                             Eigen::Quaterniond(v[7], v[4], v[5], v[6]), where));
    trajectory.push_back({v[0], pose});
  }
  if (trajectory.empty()) return DataLossError(Quoted(path) + " has no poses");
  SortByTime(&trajectory);
  return trajectory;
}

Status WriteTumTrajectory(const fs::path& path, const Trajectory& trajectory) {
  std::string text = "# timestamp tx ty tz qx qy qz qw\n";
  for (const TimedPose& p : trajectory) {
    const Eigen::Vector3d& t = p.pose.translation();
    const Eigen::Quaterniond& q = p.pose.rotation();
    text += fmt::format("{:.6f} {:.9g} {:.9g} {:.9g} {:.9g} {:.9g} {:.9g} {:.9g}\n", p.t, t.x(),
                        t.y(), t.z(), q.x(), q.y(), q.z(), q.w());
  }
  return WriteFileAtomic(path, text);
}

StatusOr<Trajectory> ReadEurocTrajectory(const fs::path& path) {
  HM_ASSIGN_OR_RETURN(std::string text, ReadTextFile(path));
  std::replace(text.begin(), text.end(), ',', ' ');
  Trajectory trajectory;
  for (const auto& [line, tokens] : DataLines(text)) {
    const std::string where = path.string() + ":" + std::to_string(line);
    double v[8];
    bool ok = tokens.size() >= 8;
    for (size_t k = 0; ok && k < 8; ++k) ok = ParseDouble(tokens[k], &v[k]) && std::isfinite(v[k]);
    if (!ok) {
      return DataLossError(where +
                           ": expected 'timestamp_ns, p_x, p_y, p_z, q_w, q_x, q_y, q_z, ...'");
    }
    HM_ASSIGN_OR_RETURN(Rigid3d pose, PoseOf(Eigen::Vector3d(v[1], v[2], v[3]),
                                             Eigen::Quaterniond(v[4], v[5], v[6], v[7]), where));
    trajectory.push_back({v[0] * 1e-9, pose});
  }
  if (trajectory.empty()) return DataLossError(Quoted(path) + " has no poses");
  SortByTime(&trajectory);
  return trajectory;
}

StatusOr<Trajectory> ReadTrajectoryFile(const fs::path& path) {
  HM_ASSIGN_OR_RETURN(const std::string text, ReadTextFile(path));
  const auto lines = DataLines(text);
  if (!lines.empty() && lines.front().second.front().find(',') != std::string_view::npos)
    return ReadEurocTrajectory(path);
  return ReadTumTrajectory(path);
}

bool InterpolatePose(const Trajectory& poses, double t, Rigid3d* pose) {
  if (poses.empty() || t < poses.front().t || t > poses.back().t) return false;
  const auto after = std::lower_bound(poses.begin(), poses.end(), t,
                                      [](const TimedPose& p, double time) { return p.t < time; });
  if (after->t == t || after == poses.begin()) {
    *pose = after->pose;
    return true;
  }
  const TimedPose& b = *after;
  const TimedPose& a = *(after - 1);
  const double s = (t - a.t) / (b.t - a.t);
  *pose = Rigid3d(a.pose.rotation().slerp(s, b.pose.rotation()),
                  (1.0 - s) * a.pose.translation() + s * b.pose.translation());
  return true;
}

}  // namespace hybridmap
