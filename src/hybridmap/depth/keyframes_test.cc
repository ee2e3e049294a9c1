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

}  // namespace
}  // namespace hybridmap
