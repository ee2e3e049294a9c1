#include "hybridmap/people/body_plausibility.h"

#include <fmt/format.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <numbers>
#include <string_view>
#include <tuple>
#include <utility>

#include "hybridmap/core/keypoint_set.h"

namespace hybridmap::people {
namespace {

enum Part : int {
  kLShoulder,
  kRShoulder,
  kLElbow,
  kRElbow,
  kLWrist,
  kRWrist,
  kLHip,
  kRHip,
  kLKnee,
  kRKnee,
  kLAnkle,
  kRAnkle,
  kPartCount,
};

// Each part's name in the COCO-like and SMPL sets, and in LCR-Net / XNect.
constexpr std::array<std::array<std::string_view, 2>, kPartCount> kPartNames = {{
    {"left_shoulder", "LShoulder"},
    {"right_shoulder", "RShoulder"},
    {"left_elbow", "LElbow"},
    {"right_elbow", "RElbow"},
    {"left_wrist", "LWrist"},
    {"right_wrist", "RWrist"},
    {"left_hip", "LHip"},
    {"right_hip", "RHip"},
    {"left_knee", "LKnee"},
    {"right_knee", "RKnee"},
    {"left_ankle", "LAnkle"},
    {"right_ankle", "RAnkle"},
}};

double AngleDeg(const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  const double c = a.dot(b) / std::max(a.norm() * b.norm(), 1e-12);
  return std::acos(std::clamp(c, -1.0, 1.0)) * 180.0 / std::numbers::pi;
}

Status InRange(std::string_view name, double lo, double hi, double min_lo, double max_hi) {
  if (!(lo >= min_lo && lo <= hi && hi <= max_hi)) {
    return InvalidArgumentError(fmt::format(
        "{}: min {} and max {} must satisfy {} <= min <= max <= {}", name, lo, hi, min_lo, max_hi));
  }
  return Status::Ok();
}

}  // namespace

Status BodyPlausibilityOptions::Validate() const {
  if (!(min_score >= 0 && min_score <= 1))
    return InvalidArgumentError(fmt::format("min_score = {} must be in [0, 1]", min_score));
  if (min_torso_keypoints < 0 || min_torso_keypoints > 4) {
    return InvalidArgumentError(
        fmt::format("min_torso_keypoints = {} must be in 0..4", min_torso_keypoints));
  }
  if (min_limb_keypoints < 0 || min_limb_keypoints > 8) {
    return InvalidArgumentError(
        fmt::format("min_limb_keypoints = {} must be in 0..8", min_limb_keypoints));
  }
  if (!(max_torso_tilt_deg > 0 && max_torso_tilt_deg <= 180)) {
    return InvalidArgumentError(
        fmt::format("max_torso_tilt_deg = {} must be in (0, 180]", max_torso_tilt_deg));
  }
  if (!(max_ankle_above_hip_m >= -2 && max_ankle_above_hip_m <= 5)) {
    return InvalidArgumentError(
        fmt::format("max_ankle_above_hip_m = {} must be in [-2, 5]", max_ankle_above_hip_m));
  }
  HM_RETURN_IF_ERROR(InRange("torso_m", min_torso_m, max_torso_m, 0, 5));
  HM_RETURN_IF_ERROR(InRange("upper_arm_m", min_upper_arm_m, max_upper_arm_m, 0, 5));
  HM_RETURN_IF_ERROR(InRange("forearm_m", min_forearm_m, max_forearm_m, 0, 5));
  HM_RETURN_IF_ERROR(InRange("thigh_m", min_thigh_m, max_thigh_m, 0, 5));
  HM_RETURN_IF_ERROR(InRange("shin_m", min_shin_m, max_shin_m, 0, 5));
  HM_RETURN_IF_ERROR(InRange("leg_to_torso", min_leg_to_torso, max_leg_to_torso, 0, 100));
  for (const auto& [name, value] :
       {std::pair<const char*, double>{"min_knee_angle_deg", min_knee_angle_deg},
        {"min_hip_angle_deg", min_hip_angle_deg},
        {"min_elbow_angle_deg", min_elbow_angle_deg}}) {
    if (!(value >= 0 && value <= 180))
      return InvalidArgumentError(fmt::format("{} = {} must be in [0, 180]", name, value));
  }
  return Status::Ok();
}

const char* ImplausibilityName(Implausibility reason) {
  switch (reason) {
    case Implausibility::kNone:
      return "plausible";
    case Implausibility::kKeypoints:
      return "keypoints";
    case Implausibility::kNotUpright:
      return "not_upright";
    case Implausibility::kBoneLength:
      return "bone_length";
    case Implausibility::kProportions:
      return "proportions";
    case Implausibility::kJointAngle:
      return "joint_angle";
  }
  return "unknown";
}

PlausibilityResult CheckBodyPlausibility(const Skeleton& skeleton,
                                         const BodyPlausibilityOptions& options,
                                         double used_min_score,
                                         const std::optional<Eigen::Vector3d>& up) {
  PlausibilityResult result;
  if (!options.enabled) return result;
  const KeypointSet& set = GetKeypointSet(skeleton.keypoint_set);
  const size_t n = skeleton.points_world.size();
  if (n != static_cast<size_t>(set.size()) ||
      (!skeleton.scores.empty() && skeleton.scores.size() != n))
    return result;  // malformed: the fitter says so
  std::array<Eigen::Vector3d, kPartCount> p;
  std::array<bool, kPartCount> used{}, confident{};
  bool named = false;
  for (int part = 0; part < kPartCount; ++part) {
    int i = -1;
    for (std::string_view name : kPartNames[static_cast<size_t>(part)]) {
      if (i < 0) i = set.Find(name);
    }
    if (i < 0) continue;
    named = true;
    const size_t k = static_cast<size_t>(i);
    const float score = skeleton.scores.empty() ? 1.0f : skeleton.scores[k];
    const bool finite = skeleton.points_world[k].allFinite();
    p[static_cast<size_t>(part)] = skeleton.points_world[k];
    used[static_cast<size_t>(part)] = finite && score >= used_min_score;
    confident[static_cast<size_t>(part)] = finite && score >= options.min_score;
  }
  if (!named) return result;
  auto fail = [&](Implausibility reason, std::string detail) {
    result.reason = reason;
    result.detail = std::move(detail);
    return result;
  };

  // 1. Confident keypoints.
  int torso_seen = 0, limbs_seen = 0;
  for (int part : {kLShoulder, kRShoulder, kLHip, kRHip}) torso_seen += confident[part];
  for (int part : {kLElbow, kRElbow, kLWrist, kRWrist, kLKnee, kRKnee, kLAnkle, kRAnkle})
    limbs_seen += confident[part];
  if (torso_seen < options.min_torso_keypoints || limbs_seen < options.min_limb_keypoints) {
    return fail(
        Implausibility::kKeypoints,
        fmt::format("{} of 4 torso and {} of 8 limb keypoints scored >= {} (need {} and {})",
                    torso_seen, limbs_seen, options.min_score, options.min_torso_keypoints,
                    options.min_limb_keypoints));
  }

  // The torso: mid-hip (or the one hip used) to mid-shoulder.
  auto middle = [&](int a, int b, Eigen::Vector3d* m) {
    if (used[a] && used[b]) {
      *m = 0.5 * (p[a] + p[b]);
    } else if (used[a] || used[b]) {
      *m = used[a] ? p[a] : p[b];
    } else {
      return false;
    }
    return true;
  };
  Eigen::Vector3d hip, shoulder;
  const bool has_torso = middle(kLHip, kRHip, &hip) && middle(kLShoulder, kRShoulder, &shoulder);
  const Eigen::Vector3d torso =
      has_torso ? Eigen::Vector3d(shoulder - hip) : Eigen::Vector3d::Zero();

  // 2. Upright.
  if (has_torso && up.has_value() && torso.norm() > 1e-9) {
    const double tilt = AngleDeg(torso, *up);
    if (tilt > options.max_torso_tilt_deg) {
      return fail(Implausibility::kNotUpright,
                  fmt::format("torso {:.0f} degrees from up (at most {:.0f})", tilt,
                              options.max_torso_tilt_deg));
    }
  }
  if (has_torso && up.has_value()) {
    for (int ankle : {kLAnkle, kRAnkle}) {
      if (!used[ankle]) continue;
      const double above = (p[ankle] - hip).dot(*up);
      if (above > options.max_ankle_above_hip_m) {
        return fail(
            Implausibility::kNotUpright,
            fmt::format("{} ankle {:.2f} m above the hips (at most {:.2f})",
                        ankle == kLAnkle ? "left" : "right", above, options.max_ankle_above_hip_m));
      }
    }
  }

  // 3. Bone lengths.
  auto length_fails = [&](const char* name, double l, double lo, double hi) {
    if (l >= lo && l <= hi) return false;
    fail(Implausibility::kBoneLength,
         fmt::format("{} {:.2f} m outside [{:.2f}, {:.2f}]", name, l, lo, hi));
    return true;
  };
  if (has_torso && length_fails("torso", torso.norm(), options.min_torso_m, options.max_torso_m))
    return result;
  struct BoneDef {
    const char* name;
    int a, b;
    double lo, hi;
  };
  const BoneDef bones[] = {
      {"left upper arm", kLShoulder, kLElbow, options.min_upper_arm_m, options.max_upper_arm_m},
      {"right upper arm", kRShoulder, kRElbow, options.min_upper_arm_m, options.max_upper_arm_m},
      {"left forearm", kLElbow, kLWrist, options.min_forearm_m, options.max_forearm_m},
      {"right forearm", kRElbow, kRWrist, options.min_forearm_m, options.max_forearm_m},
      {"left thigh", kLHip, kLKnee, options.min_thigh_m, options.max_thigh_m},
      {"right thigh", kRHip, kRKnee, options.min_thigh_m, options.max_thigh_m},
      {"left shin", kLKnee, kLAnkle, options.min_shin_m, options.max_shin_m},
      {"right shin", kRKnee, kRAnkle, options.min_shin_m, options.max_shin_m},
  };
  for (const BoneDef& b : bones) {
    if (used[b.a] && used[b.b] && length_fails(b.name, (p[b.b] - p[b.a]).norm(), b.lo, b.hi))
      return result;
  }

  // 4. Leg to torso.
  if (has_torso && torso.norm() > 1e-9) {
    for (const auto& [side, h, k, a] : {std::tuple{"left", kLHip, kLKnee, kLAnkle},
                                        std::tuple{"right", kRHip, kRKnee, kRAnkle}}) {
      if (!used[h] || !used[k] || !used[a]) continue;
      const double ratio = ((p[k] - p[h]).norm() + (p[a] - p[k]).norm()) / torso.norm();
      if (ratio < options.min_leg_to_torso || ratio > options.max_leg_to_torso) {
        return fail(Implausibility::kProportions,
                    fmt::format("{} leg {:.2f} torso lengths, outside [{:.2f}, {:.2f}]", side,
                                ratio, options.min_leg_to_torso, options.max_leg_to_torso));
      }
    }
  }

  // 5. Joint angles.
  struct AngleDef {
    const char* name;
    int a, vertex, b;
    double min_deg;
  };
  const AngleDef angles[] = {
      {"left knee", kLHip, kLKnee, kLAnkle, options.min_knee_angle_deg},
      {"right knee", kRHip, kRKnee, kRAnkle, options.min_knee_angle_deg},
      {"left hip", kLKnee, kLHip, kLShoulder, options.min_hip_angle_deg},
      {"right hip", kRKnee, kRHip, kRShoulder, options.min_hip_angle_deg},
      {"left elbow", kLShoulder, kLElbow, kLWrist, options.min_elbow_angle_deg},
      {"right elbow", kRShoulder, kRElbow, kRWrist, options.min_elbow_angle_deg},
  };
  for (const AngleDef& d : angles) {
    if (!used[d.a] || !used[d.vertex] || !used[d.b]) continue;
    const double angle = AngleDeg(p[d.a] - p[d.vertex], p[d.b] - p[d.vertex]);
    if (angle < d.min_deg) {
      return fail(Implausibility::kJointAngle,
                  fmt::format("{} at {:.0f} degrees (at least {:.0f})", d.name, angle, d.min_deg));
    }
  }
  return result;
}

}  // namespace hybridmap::people
