#include "hybridmap/depth/keyframes.h"

#include <gtest/gtest.h>

#include <cmath>

namespace hybridmap {
namespace {

Rigid3d At(double x, double yaw_deg = 0) {
  const Eigen::AngleAxisd r(yaw_deg * M_PI / 180.0, Eigen::Vector3d::UnitY());
  return Rigid3d(Eigen::Quaterniond(r), Eigen::Vector3d(x, 0, 0));
}

TEST(KeyframesTest, PaperScore) {
  const KeyframeOptions o;
  EXPECT_DOUBLE_EQ(KeyframeScore({0.4, 0.0}, o), 1.0);
  EXPECT_NEAR(KeyframeScore({0.2, 5.0}, o), std::exp(-1.0), 1e-12);
  EXPECT_EQ(KeyframeScore({0.02, 1.0}, o), 0.0) << "below tau_t = 0.025 m";
  EXPECT_EQ(KeyframeScore({0.3, 21.0}, o), 0.0) << "above tau_theta = 20 degrees";
  EXPECT_GT(KeyframeScore({0.025, 20.0}, o), 0.0) << "the bounds themselves are allowed";
}

TEST(KeyframesTest, LookAngleIgnoresRoll) {
  KeyframeOptions o;
  const Rigid3d a = Rigid3d::Identity();
  const Rigid3d roll(Eigen::Quaterniond(Eigen::AngleAxisd(0.5, Eigen::Vector3d::UnitZ())),
                     Eigen::Vector3d::Zero());
  EXPECT_NEAR(ComputePoseDistance(a, roll, o).angle_deg, 0.0, 1e-9);
  o.angle = "rotation";
  EXPECT_NEAR(ComputePoseDistance(a, roll, o).angle_deg, 0.5 * 180 / M_PI, 1e-9);
  EXPECT_NEAR(ComputePoseDistance(At(0), At(0.3), o).translation_m, 0.3, 1e-12);
}

TEST(KeyframesTest, NewKeyframeRuleAndSelection) {
  KeyframeStore store{KeyframeOptions()};
  EXPECT_TRUE(store.IsNewKeyframe(At(0)));
  EXPECT_TRUE(store.MaybeAdd(0, At(0), {}, GreyImage(4, 4)));
  EXPECT_FALSE(store.MaybeAdd(1, At(0.04), {}, GreyImage(4, 4))) << "4 cm: not new";
  EXPECT_TRUE(store.IsNewKeyframe(At(0.0, 6.0))) << "6 degrees: new";
  EXPECT_TRUE(store.MaybeAdd(2, At(0.06), {}, GreyImage(4, 4)));
  EXPECT_TRUE(store.MaybeAdd(3, At(0.3), {}, GreyImage(4, 4)));
  EXPECT_TRUE(store.MaybeAdd(4, At(0.45), {}, GreyImage(4, 4)));
  // From x = 0.7: baselines 0.7, 0.64, 0.4, 0.25; the best is the one 0.4 m away (x = 0.3).
  const std::vector<int> best = store.SelectBest(At(0.7), 2);
  ASSERT_EQ(best.size(), 2u);
  EXPECT_EQ(store.keyframes()[best[0]].frame_index, 3);
  EXPECT_EQ(store.keyframes()[best[1]].frame_index, 4);
  EXPECT_TRUE(store.SelectBest(At(0.46), 3).size() == 3) << "x = 0.45 is 1 cm away: score 0";
}

TEST(KeyframesTest, BoundedStoreEvictsTheFarthest) {
  KeyframeOptions o;
  o.max_keyframes = 3;
  KeyframeStore store(o);
  for (int i = 0; i < 6; ++i) EXPECT_TRUE(store.MaybeAdd(i, At(0.1 * i), {}, GreyImage(2, 2)));
  EXPECT_EQ(store.size(), 3u);
  EXPECT_EQ(store.keyframes().front().frame_index, 3);
  EXPECT_EQ(store.keyframes().back().frame_index, 5);
}

TEST(KeyframesTest, OptionsValidate) {
  KeyframeOptions o;
  EXPECT_TRUE(o.Validate().ok());
  o.angle = "yaw";
  EXPECT_NE(o.Validate().message().find("keyframes.angle"), std::string::npos);
  o = KeyframeOptions();
  o.max_keyframes = 0;
  EXPECT_FALSE(o.Validate().ok());
}

/// The depth of the plane z = plane_z (world) seen from a camera at `pose` looking along +z.
DepthImage PlaneDepth(const PinholeCamera& cam, const Rigid3d& pose, double plane_z) {
  DepthImage d(cam.width, cam.height);
  const Eigen::Matrix3d r = pose.RotationMatrix();
  for (int y = 0; y < cam.height; ++y) {
    for (int x = 0; x < cam.width; ++x) {
      const Eigen::Vector3d ray = r * cam.Unproject(x, y, 1.0);
      const double t = (plane_z - pose.translation().z()) / ray.z();
      d(x, y) = static_cast<float>(t);  // depth along the optical axis: ray has z = 1 in camera
    }
  }
  return d;
}

TEST(KeyframesTest, FilterByKeyframeDepthsKeepsAgreeingDepth) {
  PinholeCamera cam;
  cam.width = 40;
  cam.height = 30;
  cam.fx = cam.fy = 40;
  cam.cx = 19.5;
  cam.cy = 14.5;
  Keyframe kf;
  kf.world_from_camera = At(0.2, 3.0);
  kf.camera = cam;  // wider, so that it sees all of the frame's plane
  kf.camera.fx = kf.camera.fy = 20;
  kf.depth = PlaneDepth(kf.camera, kf.world_from_camera, 2.0);
  const Rigid3d pose = At(0.0);
  DepthImage depth = PlaneDepth(cam, pose, 2.0);
  const size_t valid = CountValid(depth);
  depth(5, 5) *= 1.1f;  // 10 % off: inconsistent
  depth(20, 15) *= 0.9f;
  Image<float> confidence(cam.width, cam.height, 1.0f);
  std::vector<const Keyframe*> views = {&kf};
  const size_t removed =
      FilterByKeyframeDepths(cam, pose, views, 0.03, 1, true, &depth, &confidence);
  EXPECT_EQ(removed, 2u);
  EXPECT_EQ(depth(5, 5), 0.0f);
  EXPECT_EQ(confidence(20, 15), 0.0f);
  EXPECT_EQ(CountValid(depth), valid - 2);
  EXPECT_GT(depth(10, 10), 0.0f);
  // Pixels that no keyframe depth checks: kept or dropped as asked.
  kf.depth.Fill(0.0f);
  DepthImage unchecked = PlaneDepth(cam, pose, 2.0);
  EXPECT_EQ(FilterByKeyframeDepths(cam, pose, views, 0.03, 1, true, &unchecked, nullptr), 0u);
  EXPECT_EQ(FilterByKeyframeDepths(cam, pose, views, 0.03, 1, false, &unchecked, nullptr), valid);
  // Two keyframes, one of them wrong everywhere: one agreeing suffices unless both must agree.
  Keyframe wrong = kf;
  wrong.depth = PlaneDepth(kf.camera, wrong.world_from_camera, 2.5);
  kf.depth = PlaneDepth(kf.camera, kf.world_from_camera, 2.0);
  views = {&kf, &wrong};
  DepthImage one = PlaneDepth(cam, pose, 2.0), both = one;
  EXPECT_EQ(FilterByKeyframeDepths(cam, pose, views, 0.03, 1, true, &one, nullptr), 0u);
  EXPECT_EQ(FilterByKeyframeDepths(cam, pose, views, 0.03, 2, true, &both, nullptr), valid);
}

}  // namespace
}  // namespace hybridmap
