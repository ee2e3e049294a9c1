#include "hybridmap/people/posture.h"

#include <algorithm>
#include <cmath>

namespace hybridmap::people {
namespace {

double AngleDeg(const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  const double n = a.norm() * b.norm();
  if (n <= 1e-12) return 0.0;
  return std::acos(std::clamp(a.dot(b) / n, -1.0, 1.0)) * 180.0 / M_PI;
}

}  // namespace

const char* PostureName(Posture p) {
  switch (p) {
    case Posture::kStanding:
      return "standing";
    case Posture::kSitting:
      return "sitting";
    case Posture::kBending:
      return "bending";
    case Posture::kCrouching:
      return "crouching";
    case Posture::kUnknown:
      break;
  }
  return "unknown";
}

Posture PostureOf(KeypointSetId set, const std::vector<Eigen::Vector3d>& points,
                  const Eigen::Vector3d& up, PostureGeometry* geometry) {
  const KeypointSet& names = GetKeypointSet(set);
  if (static_cast<int>(points.size()) != names.size()) return Posture::kUnknown;
  const char* kNames[] = {"left_shoulder", "right_shoulder", "left_hip",   "right_hip",
                          "left_knee",     "right_knee",     "left_ankle", "right_ankle"};
  int index[8];
  for (int i = 0; i < 8; ++i) {
    index[i] = names.Find(kNames[i]);
    if (index[i] < 0) return Posture::kUnknown;
  }
  auto p = [&](int i) -> const Eigen::Vector3d& { return points[static_cast<size_t>(index[i])]; };
  const Eigen::Vector3d shoulder = 0.5 * (p(0) + p(1)), hip = 0.5 * (p(2) + p(3));
  PostureGeometry g;
  g.torso_tilt_deg = AngleDeg(shoulder - hip, up);
  g.thigh_tilt_deg = 0.5 * (AngleDeg(p(4) - p(2), -up) + AngleDeg(p(5) - p(3), -up));
  double leg = 0.0;
  for (int side = 0; side < 2; ++side) {
    leg += 0.5 * ((p(4 + side) - p(2 + side)).norm() + (p(6 + side) - p(4 + side)).norm());
  }
  const int low = p(6).dot(up) <= p(7).dot(up) ? 0 : 1;  // the lower ankle's side
  const double shin = (p(6 + low) - p(4 + low)).norm();
  if (leg < 1e-3 || shin < 1e-3) return Posture::kUnknown;
  g.hip_above_feet = (hip - p(6 + low)).dot(up) / leg;
  g.ankle_below_knee = (p(4 + low) - p(6 + low)).dot(up) / shin;
  g.knee_angle_deg =
      0.5 * (AngleDeg(p(2) - p(4), p(6) - p(4)) + AngleDeg(p(3) - p(5), p(7) - p(5)));
  if (geometry != nullptr) *geometry = g;
  if (g.knee_angle_deg < 75.0 && FeetCarryBody(g) && g.hip_above_feet <= 0.6) {
    return Posture::kCrouching;
  }
  if (g.thigh_tilt_deg > 50.0 && g.torso_tilt_deg < 40.0 && g.hip_above_feet <= 0.7) {
    return Posture::kSitting;
  }
  if (g.hip_above_feet <= 0.6) return Posture::kCrouching;
  if (g.torso_tilt_deg > 40.0 && g.hip_above_feet >= 0.75) return Posture::kBending;
  if (g.torso_tilt_deg < 30.0 && g.thigh_tilt_deg < 35.0 && g.hip_above_feet >= 0.8) {
    return Posture::kStanding;
  }
  return Posture::kUnknown;
}

bool FeetCarryBody(const PostureGeometry& geometry) {
  return geometry.ankle_below_knee >= 0.5 && geometry.hip_above_feet >= 0.25;
}

}  // namespace hybridmap::people
