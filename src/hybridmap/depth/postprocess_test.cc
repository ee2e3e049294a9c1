#include "hybridmap/depth/postprocess.h"

#include <gtest/gtest.h>

#include "hybridmap/depth/textured_scene_testing.h"

namespace hybridmap {
namespace {

TEST(PostProcessTest, BorderAndTruncation) {
  DepthImage d(10, 8, 2.0f);
  ZeroBorder(2, &d);
  EXPECT_EQ(d(1, 4), 0.0f);
  EXPECT_EQ(d(4, 7), 0.0f);
  EXPECT_EQ(d(2, 2), 2.0f);
  EXPECT_EQ(CountValid(d), 6u * 4u);
  d(3, 3) = 4.5f;
  TruncateDepth(4.0, &d);
  EXPECT_EQ(d(3, 3), 0.0f);
  EXPECT_EQ(d(4, 4), 2.0f);
}

TEST(PostProcessTest, TemporalFilterKeepsConsistentAndDropsInconsistentDepth) {
  const testing::TexturedScene scene = testing::DefaultTexturedScene();
  const PinholeCamera cam = testing::TestCamera(90, 60);
  const Rigid3d prev_pose = testing::LookAt({0, -1.8, 1.3}, {0, 1, 0.8});
  const Rigid3d cur_pose = testing::LookAt({0.1, -1.8, 1.3}, {0, 1, 0.8});
  const DepthImage prev = *testing::RenderTexturedFrame(scene, cam, prev_pose, 0).depth;
  DepthImage cur = *testing::RenderTexturedFrame(scene, cam, cur_pose, 1).depth;
  const size_t valid = CountValid(cur);
  DepthImage wrong = cur;
  for (int x = 0; x < 30; ++x)
    for (int y = 20; y < 40; ++y) wrong(x, y) += 0.3f;
  FilterTemporalInconsistencies(prev, prev_pose, cur_pose, cam, 0.1, &cur);
  EXPECT_GT(CountValid(cur), valid * 9 / 10) << "exact depth is consistent";
  FilterTemporalInconsistencies(prev, prev_pose, cur_pose, cam, 0.1, &wrong);
  for (int x = 0; x < 30; ++x)
    for (int y = 20; y < 40; ++y) EXPECT_EQ(wrong(x, y), 0.0f) << x << "," << y;
}

TEST(PostProcessTest, MultiFrameTemporalFilterNeedsEnoughAgreement) {
  const PinholeCamera cam = testing::TestCamera(60, 40);
  PostProcessOptions o = PostProcessOptions::None();
  o.temporal_filter = true;
  o.temporal_frames = 3;
  o.temporal_min_consistent = 2;
  DepthPostProcessor p(o);
  // Three frames at 2 m, then one where the left half agrees with only the last of them.
  for (int i = 0; i < 3; ++i) {
    DepthImage d(60, 40, 2.0f);
    if (i < 2)
      for (int y = 0; y < 40; ++y)
        for (int x = 0; x < 30; ++x) d(x, y) = 3.0f;
    ASSERT_TRUE(p.Process(Rigid3d::Identity(), cam, &d).ok());
  }
  DepthImage d(60, 40, 2.0f);
  ASSERT_TRUE(p.Process(Rigid3d::Identity(), cam, &d).ok());
  EXPECT_EQ(d(10, 20), 0.0f) << "consistent with 1 of 3 previous depths only";
  EXPECT_EQ(d(45, 20), 2.0f) << "consistent with all 3";
  o.temporal_min_consistent = 4;
  EXPECT_NE(o.Validate().message().find("temporal_min_consistent"), std::string::npos);
}

TEST(PostProcessTest, SmallRegionsAreRemovedAndHolesMatter) {
  DepthImage d(60, 60, 2.0f);
  for (int y = 5; y < 10; ++y)
    for (int x = 5; x < 10; ++x) d(x, y) = 1.0f;  // a 5x5 island in front
  ASSERT_TRUE(RemoveSmallRegions(5, 0.05, 100, false, &d).ok());
  EXPECT_EQ(d(7, 7), 0.0f) << "island removed";
  EXPECT_EQ(d(40, 40), 2.0f) << "large region kept";
  EXPECT_EQ(d(11, 7), 0.0f) << "edge pixels are dropped";
  // A grid of single-pixel holes (as the HoloLens ground truth has).
  DepthImage holes(60, 60, 2.0f);
  for (int y = 0; y < 60; y += 4)
    for (int x = 0; x < 60; x += 4) holes(x, y) = 0.0f;
  DepthImage shattered = holes;
  ASSERT_TRUE(RemoveSmallRegions(5, 0.05, 100, true, &shattered).ok());
  ASSERT_TRUE(RemoveSmallRegions(5, 0.05, 100, false, &holes).ok());
  EXPECT_LT(CountValid(shattered), 200u) << "invalid neighbours as edges shatter the image";
  EXPECT_GT(CountValid(holes), 3000u);
}

TEST(PostProcessTest, MedianRemovesSpikesAndThresholdScales) {
  DepthImage d(20, 20, 2.0f);
  d(10, 10) = 3.0f;
  d(3, 3) = 0.0f;
  DepthImage opencv = d;
  ASSERT_TRUE(MedianFilter(5, true, &d).ok());
  EXPECT_FLOAT_EQ(d(10, 10), 2.0f);
  EXPECT_EQ(d(3, 3), 0.0f) << "holes stay holes";
  EXPECT_EQ(CountValid(d), 399u);
  ASSERT_TRUE(MedianFilter(5, false, &opencv).ok());
  EXPECT_FLOAT_EQ(opencv(10, 10), 2.0f);
  PostProcessOptions o;
  EXPECT_EQ(ScaledMinRegionPx(o, 640 * 480), 5000);
  EXPECT_EQ(ScaledMinRegionPx(o, 320 * 240), 1250);
  o.min_region_reference_pixels = 0;
  EXPECT_EQ(ScaledMinRegionPx(o, 320 * 240), 5000);
}

TEST(PostProcessTest, ProcessorDropsFirstOnlyWhenAsked) {
  const PinholeCamera cam = testing::TestCamera(90, 60);
  DepthImage d(120, 100, 2.0f);
  PostProcessOptions original = PostProcessOptions::Original();
  original.min_region_px = 100;
  DepthPostProcessor p(original);
  auto r = p.Process(Rigid3d::Identity(), cam, &d);
  ASSERT_TRUE(r.ok());
  EXPECT_FALSE(*r);
  d = DepthImage(120, 100, 2.0f);
  r = p.Process(Rigid3d::Identity(), cam, &d);
  ASSERT_TRUE(r.ok() && *r);
  EXPECT_EQ(d(5, 5), 0.0f) << "40 px border";
  EXPECT_EQ(d(60, 50), 2.0f);
  DepthPostProcessor ours{PostProcessOptions()};
  d = DepthImage(90, 60, 2.0f);
  r = ours.Process(Rigid3d::Identity(), cam, &d);
  ASSERT_TRUE(r.ok() && *r);
  EXPECT_EQ(d(45, 30), 2.0f);
  PostProcessOptions bad;
  bad.median_px = 7;
  EXPECT_NE(bad.Validate().message().find("median_px"), std::string::npos);
}

}  // namespace
}  // namespace hybridmap
