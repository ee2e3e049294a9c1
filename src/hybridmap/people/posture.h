#pragma once
/// A person's posture from their 3D keypoints: standing (or walking), sitting, bending,
/// crouching. It says where a body may be placed by the floor: the feet stand on it in all
/// four, but only a standing person's hips and shoulders are at an adult's usual heights, and
/// a person who sits with the feet up (cross-legged on a sofa) has no foot on the floor.

#include <Eigen/Core>
#include <vector>

#include "hybridmap/core/keypoint_set.h"

namespace hybridmap::people {

enum class Posture { kUnknown, kStanding, kSitting, kBending, kCrouching };
/// "unknown", "standing", "sitting", "bending", "crouching".
const char* PostureName(Posture p);

/// The geometry PostureOf reads, in metres and degrees.
struct PostureGeometry {
  double torso_tilt_deg = 0.0;    // mid-hip -> mid-shoulder from up
  double thigh_tilt_deg = 0.0;    // hip -> knee from down, the two legs averaged
  double hip_above_feet = 0.0;    // mid-hip above the lower ankle, in leg lengths
  double ankle_below_knee = 0.0;  // the lower ankle below its knee, in shin lengths
  double knee_angle_deg = 180.0;  // between thigh and shin, the two legs averaged (180 straight)
};

/// The posture of a body whose keypoints are in any metric frame with `up` its up (unit),
/// named by `set` (COCO-17, BlazePose-33 or SMPL-24: the shoulders, hips, knees and ankles;
/// unknown when a set lacks them). All keypoints are used, seen or guessed (a pose model's
/// guesses of hidden limbs are usually plausible); callers weigh what that is worth.
/// - crouching: knees bent under 75 deg, the feet carrying the body (FeetCarryBody), the
///   mid-hip at most 0.6 leg lengths above the lower ankle;
/// - sitting: thighs more than 50 deg from down, torso within 40 deg of up, the mid-hip no
///   more than 0.7 leg lengths above the lower ankle;
/// - crouching too: the mid-hip at most 0.6 leg lengths above the lower ankle otherwise
///   (kneeling);
/// - bending: torso more than 40 deg from up, the mid-hip at least 0.75 leg lengths up;
/// - standing: torso within 30 deg of up, thighs within 35 deg of down, the mid-hip at least
///   0.8 leg lengths up;
/// - otherwise unknown.
Posture PostureOf(KeypointSetId set, const std::vector<Eigen::Vector3d>& points,
                  const Eigen::Vector3d& up, PostureGeometry* geometry = nullptr);

/// True when the body stands on its lower foot: that ankle is at least 0.5 shin lengths below
/// its knee and the mid-hip at least 0.25 leg lengths above it (standing, bending, crouching,
/// sitting on a chair; not sitting with the feet up or kneeling).
bool FeetCarryBody(const PostureGeometry& geometry);

}  // namespace hybridmap::people
