#pragma once
/// Is a world skeleton a plausible human body? A body fitted (body_fitting.h) to a skeleton
/// whose keypoints are wrong (a point on the wall behind the person, legs folded into the
/// knees, a torso lying across a table) is drawn and published as if it were a person; the
/// check says which skeletons should get no body. It looks at what the fitter uses: the
/// keypoints scored at least the fitter's min_score (and finite), named as in COCO-17,
/// BlazePose-33, SMPL-24, LCR-Net 15 and XNect 19 (shoulders, elbows, wrists, hips, knees,
/// ankles). In order, the first failure is the reason:
///
///  1. keypoints: at least `min_torso_keypoints` of the 4 torso keypoints (shoulders, hips) and
///     `min_limb_keypoints` of the 8 limb keypoints (elbows, wrists, knees, ankles) confident
///     (scored at least `min_score`): a body made mostly of guessed points is a guess.
///  2. not_upright (only where the world's up axis is known): the torso, mid-hip to
///     mid-shoulder, within `max_torso_tilt_deg` of up, and no ankle more than
///     `max_ankle_above_hip_m` above the mid-hip (legs folded up over the hips).
///  3. bone_length: torso, upper arms, forearms, thighs and shins within their absolute ranges
///     (metres; a bone is checked where both its ends are used).
///  4. proportions: each leg (thigh + shin) over the torso within [min_leg_to_torso,
///     max_leg_to_torso].
///  5. joint_angle: the knee (hip-knee-ankle), hip (knee-hip-shoulder) and elbow
///     (shoulder-elbow-wrist) angles at least their minimum (180 degrees = straight).
///
/// The defaults hold for every ground-truth skeleton of the simulator's walkers with margin
/// for people who sit, squat or bend (docs/evaluation/skeletons.md, "Body plausibility").
/// Thread-safe (pure functions).

#include <Eigen/Core>
#include <optional>
#include <string>

#include "hybridmap/core/status.h"
#include "hybridmap/people/skeleton.h"

namespace hybridmap::people {

struct BodyPlausibilityOptions {
  /// False: every skeleton is plausible.
  bool enabled = true;
  /// A keypoint scored at least this is confident (step 1).
  double min_score = 0.3;
  int min_torso_keypoints = 2;  // of 4
  int min_limb_keypoints = 2;   // of 8
  /// Step 2, when the up axis is known (degrees).
  double max_torso_tilt_deg = 60.0;
  double max_ankle_above_hip_m = 0.2;
  /// Step 3 (metres).
  double min_torso_m = 0.25, max_torso_m = 0.95;
  double min_upper_arm_m = 0.03, max_upper_arm_m = 0.45;
  double min_forearm_m = 0.03, max_forearm_m = 0.45;
  double min_thigh_m = 0.12, max_thigh_m = 0.90;
  double min_shin_m = 0.12, max_shin_m = 0.65;
  /// Step 4.
  double min_leg_to_torso = 1.0, max_leg_to_torso = 2.6;
  /// Step 5 (degrees).
  double min_knee_angle_deg = 30.0;
  double min_hip_angle_deg = 40.0;
  double min_elbow_angle_deg = 20.0;

  template <typename V>
  void Visit(V& v) {
    v("enabled", enabled, "skeletons that fail the check get no body");
    v("min_score", min_score, "keypoints scored at least this are confident");
    v("min_torso_keypoints", min_torso_keypoints, "confident shoulders and hips needed (0-4)");
    v("min_limb_keypoints", min_limb_keypoints,
      "confident elbows, wrists, knees, ankles needed (0-8)");
    v("max_torso_tilt_deg", max_torso_tilt_deg, "torso from the up axis at most (degrees)");
    v("max_ankle_above_hip_m", max_ankle_above_hip_m,
      "an ankle above the mid-hip (along up) at most (m)");
    v("min_torso_m", min_torso_m, "mid-hip to mid-shoulder at least (m)");
    v("max_torso_m", max_torso_m, "mid-hip to mid-shoulder at most (m)");
    v("min_upper_arm_m", min_upper_arm_m, "shoulder to elbow at least (m)");
    v("max_upper_arm_m", max_upper_arm_m, "shoulder to elbow at most (m)");
    v("min_forearm_m", min_forearm_m, "elbow to wrist at least (m)");
    v("max_forearm_m", max_forearm_m, "elbow to wrist at most (m)");
    v("min_thigh_m", min_thigh_m, "hip to knee at least (m)");
    v("max_thigh_m", max_thigh_m, "hip to knee at most (m)");
    v("min_shin_m", min_shin_m, "knee to ankle at least (m)");
    v("max_shin_m", max_shin_m, "knee to ankle at most (m)");
    v("min_leg_to_torso", min_leg_to_torso, "thigh + shin over the torso at least");
    v("max_leg_to_torso", max_leg_to_torso, "thigh + shin over the torso at most");
    v("min_knee_angle_deg", min_knee_angle_deg, "hip-knee-ankle angle at least (degrees)");
    v("min_hip_angle_deg", min_hip_angle_deg, "knee-hip-shoulder angle at least (degrees)");
    v("min_elbow_angle_deg", min_elbow_angle_deg, "shoulder-elbow-wrist angle at least (degrees)");
  }
  Status Validate() const;
};

/// Why a skeleton is implausible (the first failing step).
enum class Implausibility {
  kNone,
  kKeypoints,
  kNotUpright,
  kBoneLength,
  kProportions,
  kJointAngle
};
inline constexpr int kImplausibilityCount = 6;
/// "plausible", "keypoints", "not_upright", "bone_length", "proportions", "joint_angle".
const char* ImplausibilityName(Implausibility reason);

struct PlausibilityResult {
  Implausibility reason = Implausibility::kNone;
  /// What failed, with the value and the bound (empty when plausible).
  std::string detail;
  bool plausible() const { return reason == Implausibility::kNone; }
};

/// Checks `skeleton` (keypoints scored below `used_min_score` or not finite are not used: pass
/// the fitter's min_score). `up`: the world's up axis (unit), when known (a sequence with
/// floor_known: +z). A skeleton whose keypoint set has none of the named keypoints, or whose
/// points and scores disagree in number, is left to the fitter (plausible). `options` must be
/// valid.
PlausibilityResult CheckBodyPlausibility(const Skeleton& skeleton,
                                         const BodyPlausibilityOptions& options,
                                         double used_min_score,
                                         const std::optional<Eigen::Vector3d>& up);

}  // namespace hybridmap::people
