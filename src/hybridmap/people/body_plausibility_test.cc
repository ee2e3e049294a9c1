// The body plausibility check on a true simulated skeleton, on that skeleton bent, folded and
// stretched, and on the two detected skeletons whose fitted bodies were wrong in the demo's
// map.png (out/demo-people: MoveNet + BlazePose on out/demo-sim, frames 73 and 79).

#include "hybridmap/people/body_plausibility.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <tuple>
#include <vector>

#include "hybridmap/core/config.h"
#include "hybridmap/core/keypoint_set.h"
#include "hybridmap/people/body_fitting.h"

namespace hybridmap::people {
namespace {

const Eigen::Vector3d kUp(0, 0, 1);

// A skeleton from rows of x, y, z (world, m) and score.
template <size_t N>
Skeleton FromRows(KeypointSetId set, const double (&rows)[N][4]) {
  Skeleton s;
  s.keypoint_set = set;
  for (const auto& q : rows) {
    s.points_world.emplace_back(q[0], q[1], q[2]);
    s.scores.push_back(static_cast<float>(q[3]));
  }
  return s;
}

// out/demo-sim/skeletons.json, frame 40, person 0: a walker's true COCO-17 world points.
Skeleton TrueWalker() {
  Skeleton s;
  s.keypoint_set = KeypointSetId::kCoco17;
  s.points_world = {{2.688, 0.891, 1.536}, {2.675, 0.858, 1.581}, {2.726, 0.884, 1.579},
                    {2.668, 0.738, 1.594}, {2.829, 0.820, 1.587}, {2.594, 0.689, 1.424},
                    {2.877, 0.869, 1.423}, {2.591, 0.600, 1.201}, {2.955, 0.732, 1.242},
                    {2.439, 0.767, 1.132}, {2.993, 0.791, 1.018}, {2.762, 0.594, 0.920},
                    {2.866, 0.672, 0.916}, {2.806, 0.546, 0.391}, {2.700, 0.857, 0.471},
                    {3.029, 0.337, 0.142}, {2.676, 0.854, 0.078}};
  s.scores.assign(17, 1.0f);
  return s;
}

// Rotates the points `part` (indices) about `pivot` by `angle` (radians) about `axis`.
void Rotate(Skeleton* s, const std::vector<int>& part, const Eigen::Vector3d& pivot,
            const Eigen::Vector3d& axis, double angle) {
  const Eigen::AngleAxisd r(angle, axis.normalized());
  for (int k : part) {
    Eigen::Vector3d& q = s->points_world[static_cast<size_t>(k)];
    q = pivot + r * (q - pivot);
  }
}

Eigen::Vector3d MidHip(const Skeleton& s) {
  return 0.5 * (s.points_world[coco17::kLeftHip] + s.points_world[coco17::kRightHip]);
}

// Everything above the hips (face, arms, shoulders).
const std::vector<int> kUpperBody = {0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10};

TEST(BodyPlausibilityTest, TrueWalkerIsPlausible) {
  const PlausibilityResult r = CheckBodyPlausibility(TrueWalker(), {}, 0.0, kUp);
  EXPECT_TRUE(r.plausible()) << ImplausibilityName(r.reason) << ": " << r.detail;
  EXPECT_TRUE(r.detail.empty());
}

// The walker's torso direction and the axis that tilts it away from up.
Eigen::Vector3d TorsoDirection(const Skeleton& s) {
  const Eigen::Vector3d shoulders =
      0.5 * (s.points_world[coco17::kLeftShoulder] + s.points_world[coco17::kRightShoulder]);
  return (shoulders - MidHip(s)).normalized();
}

double TiltDeg(const Skeleton& s) { return std::acos(TorsoDirection(s).dot(kUp)) * 180.0 / M_PI; }

TEST(BodyPlausibilityTest, LeaningTorsoIsNotUprightWhenUpIsKnown) {
  Skeleton s = TrueWalker();
  const double tilt0 = TiltDeg(s);
  // Rotating about torso x up by -a tilts the torso a further from up.
  const Eigen::Vector3d axis = TorsoDirection(s).cross(kUp);
  // Leant to 75 degrees: a body lying across a table.
  Rotate(&s, kUpperBody, MidHip(s), axis, -(75.0 - tilt0) * M_PI / 180.0);
  ASSERT_NEAR(TiltDeg(s), 75.0, 1e-6);
  const PlausibilityResult r = CheckBodyPlausibility(s, {}, 0.0, kUp);
  EXPECT_EQ(r.reason, Implausibility::kNotUpright) << r.detail;
  EXPECT_NE(r.detail.find("torso 75 degrees"), std::string::npos) << r.detail;
  // Without an up axis the lean cannot be seen (the pose is otherwise a human one).
  EXPECT_TRUE(CheckBodyPlausibility(s, {}, 0.0, std::nullopt).plausible());
  // A 45-degree bow is within the default 60.
  Skeleton bow = TrueWalker();
  Rotate(&bow, kUpperBody, MidHip(bow), axis, -(45.0 - tilt0) * M_PI / 180.0);
  EXPECT_TRUE(CheckBodyPlausibility(bow, {}, 0.0, kUp).plausible());
}

TEST(BodyPlausibilityTest, CrumpledLegsFail) {
  // Knee folded flat: the shin lies along the thigh (knee angle about 10 degrees).
  Skeleton knee = TrueWalker();
  const Eigen::Vector3d lhip = knee.points_world[coco17::kLeftHip];
  const Eigen::Vector3d lknee = knee.points_world[coco17::kLeftKnee];
  const Eigen::Vector3d thigh = (lhip - lknee).normalized();
  const double shin = (knee.points_world[coco17::kLeftAnkle] - lknee).norm();
  knee.points_world[coco17::kLeftAnkle] =
      lknee + shin * (Eigen::AngleAxisd(0.17, thigh.unitOrthogonal()) * thigh);
  PlausibilityResult r = CheckBodyPlausibility(knee, {}, 0.0, std::nullopt);
  EXPECT_EQ(r.reason, Implausibility::kJointAngle) << r.detail;
  EXPECT_NE(r.detail.find("left knee at 10 degrees"), std::string::npos) << r.detail;

  // Thighs folded up against the chest (20 degrees from the torso), shins out in front.
  Skeleton folded = TrueWalker();
  const Eigen::Vector3d t = TorsoDirection(folded);
  const Eigen::Vector3d f = t.cross(kUp).cross(t).normalized();
  const Eigen::Vector3d thigh_dir = std::cos(0.35) * t + std::sin(0.35) * f;
  for (const auto& [hip, knee_k, ankle] :
       {std::tuple{coco17::kLeftHip, coco17::kLeftKnee, coco17::kLeftAnkle},
        std::tuple{coco17::kRightHip, coco17::kRightKnee, coco17::kRightAnkle}}) {
    folded.points_world[knee_k] = folded.points_world[hip] + 0.45 * thigh_dir;
    folded.points_world[ankle] = folded.points_world[knee_k] + 0.40 * f;
  }
  r = CheckBodyPlausibility(folded, {}, 0.0, std::nullopt);
  EXPECT_EQ(r.reason, Implausibility::kJointAngle) << r.detail;
  EXPECT_NE(r.detail.find("hip"), std::string::npos) << r.detail;
  // With up known the ankles above the hips say so first.
  r = CheckBodyPlausibility(folded, {}, 0.0, kUp);
  EXPECT_EQ(r.reason, Implausibility::kNotUpright) << r.detail;
  EXPECT_NE(r.detail.find("ankle"), std::string::npos) << r.detail;
}

TEST(BodyPlausibilityTest, WrongBoneLengthsFail) {
  // A shoulder on the wall behind: the torso 1.2 m long.
  Skeleton torso = TrueWalker();
  for (int k : kUpperBody) torso.points_world[static_cast<size_t>(k)].z() += 0.65;
  PlausibilityResult r = CheckBodyPlausibility(torso, {}, 0.0, kUp);
  EXPECT_EQ(r.reason, Implausibility::kBoneLength) << r.detail;
  EXPECT_NE(r.detail.find("torso"), std::string::npos) << r.detail;

  // The knee on the ankle: a 2 cm shin.
  Skeleton shin = TrueWalker();
  shin.points_world[coco17::kRightAnkle] =
      shin.points_world[coco17::kRightKnee] - Eigen::Vector3d(0, 0, 0.02);
  r = CheckBodyPlausibility(shin, {}, 0.0, kUp);
  EXPECT_EQ(r.reason, Implausibility::kBoneLength) << r.detail;
  EXPECT_NE(r.detail.find("right shin"), std::string::npos) << r.detail;

  // A 0.8 m upper arm (the elbow on the floor behind).
  Skeleton arm = TrueWalker();
  arm.points_world[coco17::kLeftElbow] =
      arm.points_world[coco17::kLeftShoulder] + Eigen::Vector3d(0.3, 0.3, -0.68);
  r = CheckBodyPlausibility(arm, {}, 0.0, kUp);
  EXPECT_EQ(r.reason, Implausibility::kBoneLength) << r.detail;
  EXPECT_NE(r.detail.find("left upper arm"), std::string::npos) << r.detail;

  // Every bone in range, but short legs under a long torso: proportions.
  Skeleton stubby = TrueWalker();
  for (int k : kUpperBody) stubby.points_world[static_cast<size_t>(k)].z() += 0.2;  // 0.73 m
  for (int k : {13, 14}) stubby.points_world[static_cast<size_t>(k)].z() += 0.25;
  for (int k : {15, 16}) stubby.points_world[static_cast<size_t>(k)].z() += 0.5;
  r = CheckBodyPlausibility(stubby, {}, 0.0, kUp);
  EXPECT_EQ(r.reason, Implausibility::kProportions) << r.detail;
}

TEST(BodyPlausibilityTest, KeypointsTheFitterDoesNotUseAreNotChecked) {
  Skeleton s = TrueWalker();
  s.points_world[coco17::kRightKnee] = s.points_world[coco17::kRightAnkle];  // a 0 m shin
  EXPECT_FALSE(CheckBodyPlausibility(s, {}, 0.0, kUp).plausible());
  s.scores[coco17::kRightKnee] = 0.1f;
  // A fitter with min_score 0.2 ignores the knee: nothing left to fail.
  EXPECT_TRUE(CheckBodyPlausibility(s, {}, 0.2, kUp).plausible());
}

TEST(BodyPlausibilityTest, TooFewConfidentKeypointsFail) {
  Skeleton s = TrueWalker();
  // The detector saw the head and one shoulder; the rest are its guesses.
  for (int k = 6; k < 17; ++k) s.scores[static_cast<size_t>(k)] = 0.1f;
  PlausibilityResult r = CheckBodyPlausibility(s, {}, 0.0, kUp);
  EXPECT_EQ(r.reason, Implausibility::kKeypoints) << r.detail;
  EXPECT_NE(r.detail.find("1 of 4 torso and 0 of 8 limb"), std::string::npos) << r.detail;
  // Both shoulders and two limb points seen: enough.
  s.scores[coco17::kRightShoulder] = 0.9f;
  s.scores[coco17::kLeftElbow] = 0.9f;
  s.scores[coco17::kLeftKnee] = 0.9f;
  EXPECT_TRUE(CheckBodyPlausibility(s, {}, 0.0, kUp).plausible());
  BodyPlausibilityOptions strict;
  strict.min_torso_keypoints = 4;
  EXPECT_EQ(CheckBodyPlausibility(s, strict, 0.0, kUp).reason, Implausibility::kKeypoints);
  BodyPlausibilityOptions off;
  off.enabled = false;
  s.scores.assign(17, 0.0f);
  EXPECT_TRUE(CheckBodyPlausibility(s, off, 0.0, kUp).plausible());
}

// The two wrong bodies of the demo's map.png: detected skeletons as skeletons.jsonl has them.
TEST(BodyPlausibilityTest, TheDemosWrongBodiesFail) {
  // Frame 73, track 2 (MoveNet alone, COCO-17): one confident keypoint, the rest the detector's
  // guesses on the far wall; its body leant across the table.
  const double lean[17][4] = {
      {1.999, 3.135, 1.765, 0.11},  {2.036, 3.238, 1.794, 0.06}, {1.997, 3.167, 1.916, 0.05},
      {2.010, 3.218, 1.983, 0.05},  {1.993, 3.159, 1.922, 0.04}, {2.009, 3.145, 1.706, 0.06},
      {2.012, 3.128, 1.604, 0.09},  {2.029, 3.080, 1.252, 0.08}, {1.992, 3.112, 1.206, 0.38},
      {2.043, 3.134, 1.322, 0.11},  {2.063, 3.116, 1.048, 0.06}, {1.865, 2.507, 0.651, 0.12},
      {1.887, 2.555, 0.623, 0.16},  {1.874, 2.385, 0.075, 0.06}, {1.931, 2.510, -0.004, 0.09},
      {1.843, 2.277, -0.026, 0.02}, {1.868, 2.342, -0.028, 0.02}};
  const Skeleton leaning = FromRows(KeypointSetId::kCoco17, lean);
  PlausibilityResult r = CheckBodyPlausibility(leaning, {}, 0.0, kUp);
  EXPECT_EQ(r.reason, Implausibility::kKeypoints) << r.detail;
  // Even taken at its word, its torso is 1.2 m long.
  BodyPlausibilityOptions any_keypoints;
  any_keypoints.min_torso_keypoints = any_keypoints.min_limb_keypoints = 0;
  r = CheckBodyPlausibility(leaning, any_keypoints, 0.0, kUp);
  EXPECT_EQ(r.reason, Implausibility::kBoneLength) << r.detail;
  EXPECT_NE(r.detail.find("torso"), std::string::npos) << r.detail;

  // Frame 79, track 1 (BlazePose-33): the person half hidden, the legs found folded up over
  // the hips; its body was crumpled.
  const double crumple[33][4] = {
      {3.333, 1.896, 1.274, 1.00}, {3.328, 1.900, 1.292, 1.00}, {3.328, 1.901, 1.293, 1.00},
      {3.328, 1.901, 1.293, 1.00}, {3.318, 1.904, 1.290, 1.00}, {3.318, 1.904, 1.291, 1.00},
      {3.317, 1.904, 1.292, 1.00}, {3.350, 1.924, 1.280, 1.00}, {3.305, 1.939, 1.282, 1.00},
      {3.348, 1.904, 1.259, 1.00}, {3.334, 1.907, 1.258, 1.00}, {3.418, 1.878, 1.207, 1.00},
      {3.385, 1.916, 1.203, 1.00}, {3.510, 1.799, 1.078, 0.42}, {3.419, 1.965, 1.055, 0.06},
      {3.564, 1.786, 0.966, 0.64}, {3.462, 1.943, 0.935, 0.16}, {3.577, 1.791, 0.934, 0.60},
      {3.475, 1.942, 0.897, 0.16}, {3.578, 1.790, 0.926, 0.59}, {3.478, 1.925, 0.890, 0.16},
      {3.568, 1.791, 0.950, 0.49}, {3.470, 1.940, 0.926, 0.18}, {3.520, 1.784, 0.974, 1.00},
      {3.495, 1.804, 0.968, 1.00}, {3.533, 1.823, 1.125, 0.82}, {3.463, 1.952, 1.128, 0.16},
      {3.493, 1.912, 1.384, 0.47}, {3.465, 1.949, 1.381, 0.32}, {3.484, 1.925, 1.409, 0.47},
      {3.453, 1.955, 1.401, 0.45}, {3.470, 1.947, 1.482, 0.45}, {3.453, 1.986, 1.478, 0.37}};
  const Skeleton crumpled = FromRows(KeypointSetId::kBlazePose33, crumple);
  r = CheckBodyPlausibility(crumpled, {}, 0.0, kUp);
  EXPECT_EQ(r.reason, Implausibility::kNotUpright) << r.detail;
  EXPECT_NE(r.detail.find("ankle"), std::string::npos) << r.detail;
  // Without up: the hips folded to about 25 degrees.
  r = CheckBodyPlausibility(crumpled, {}, 0.0, std::nullopt);
  EXPECT_EQ(r.reason, Implausibility::kJointAngle) << r.detail;
  EXPECT_NE(r.detail.find("hip"), std::string::npos) << r.detail;
}

TEST(BodyPlausibilityTest, OtherKeypointSetsAreCheckedByName) {
  // The walker as SMPL-24 would be too much to write out; BlazePose-33 holds COCO-17's points.
  const Skeleton coco = TrueWalker();
  Skeleton bp;
  bp.keypoint_set = KeypointSetId::kBlazePose33;
  bp.points_world.assign(33, Eigen::Vector3d(2.7, 0.8, 1.5));
  bp.scores.assign(33, 1.0f);
  const auto map = BlazePose33FromCoco17();
  for (int k = 0; k < coco17::kCount; ++k) {
    bp.points_world[static_cast<size_t>(map[static_cast<size_t>(k)])] =
        coco.points_world[static_cast<size_t>(k)];
  }
  EXPECT_TRUE(CheckBodyPlausibility(bp, {}, 0.0, kUp).plausible());
  bp.points_world[static_cast<size_t>(map[coco17::kLeftKnee])] =
      bp.points_world[static_cast<size_t>(map[coco17::kLeftHip])];
  EXPECT_EQ(CheckBodyPlausibility(bp, {}, 0.0, kUp).reason, Implausibility::kBoneLength);
  // A malformed skeleton is left to the fitter.
  bp.scores.resize(3);
  EXPECT_TRUE(CheckBodyPlausibility(bp, {}, 0.0, kUp).plausible());
}

TEST(BodyPlausibilityTest, OptionsValidate) {
  EXPECT_TRUE(BodyPlausibilityOptions().Validate().ok());
  EXPECT_TRUE(BodyFittingOptions().Validate().ok());
  auto invalid = [](auto change) {
    BodyFittingOptions o;
    change(o.plausibility);
    const Status s = o.Validate();
    EXPECT_FALSE(s.ok());
    return s.ToString();
  };
  EXPECT_NE(invalid([](auto& p) { p.min_score = 1.5; }).find("plausibility: min_score"),
            std::string::npos);
  EXPECT_NE(invalid([](auto& p) { p.min_torso_keypoints = 5; }).find("min_torso_keypoints = 5"),
            std::string::npos);
  EXPECT_NE(invalid([](auto& p) { p.min_limb_keypoints = -1; }).find("min_limb_keypoints"),
            std::string::npos);
  EXPECT_NE(invalid([](auto& p) { p.max_torso_tilt_deg = 0; }).find("max_torso_tilt_deg"),
            std::string::npos);
  EXPECT_NE(invalid([](auto& p) { p.min_thigh_m = 1.0; }).find("thigh_m"), std::string::npos);
  EXPECT_NE(invalid([](auto& p) { p.max_leg_to_torso = 0.5; }).find("leg_to_torso"),
            std::string::npos);
  EXPECT_NE(invalid([](auto& p) { p.min_elbow_angle_deg = 190; }).find("min_elbow_angle_deg"),
            std::string::npos);
  EXPECT_NE(invalid([](auto& p) { p.max_ankle_above_hip_m = 9; }).find("max_ankle_above_hip_m"),
            std::string::npos);
}

TEST(BodyPlausibilityTest, OptionsAreConfigKeys) {
  BodyFittingOptions o;
  for (const char* a : {"plausibility.max_torso_tilt_deg=30", "plausibility.enabled=false"}) {
    const Status s = config::ApplyOverride(a, &o);
    ASSERT_TRUE(s.ok()) << s.ToString();
  }
  EXPECT_EQ(o.plausibility.max_torso_tilt_deg, 30.0);
  EXPECT_FALSE(o.plausibility.enabled);
  EXPECT_FALSE(config::ApplyOverride("plausibility.max_tilt=30", &o).ok());
}

}  // namespace
}  // namespace hybridmap::people
