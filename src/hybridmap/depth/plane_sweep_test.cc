#include "hybridmap/depth/plane_sweep.h"

#include <gtest/gtest.h>

#include "hybridmap/depth/depth_metrics.h"
#include "hybridmap/depth/sgbm_stereo.h"
#include "hybridmap/depth/textured_scene_testing.h"

namespace hybridmap {
namespace {

struct Views {
  std::vector<Frame> frames;
  std::vector<GreyImage> greys;
  StereoView View(int i) const {
    return {&greys[i], frames[i].color_camera, frames[i].world_from_camera};
  }
};

Views Render(const std::vector<Eigen::Vector3d>& eyes, const Eigen::Vector3d& target) {
  const testing::TexturedScene scene = testing::DefaultTexturedScene();
  const PinholeCamera cam = testing::TestCamera();
  Views v;
  for (size_t i = 0; i < eyes.size(); ++i) {
    v.frames.push_back(testing::RenderTexturedFrame(scene, cam, testing::LookAt(eyes[i], target),
                                                    static_cast<int>(i)));
    v.greys.push_back(ToGrey(v.frames.back().color, cam.width, cam.height));
  }
  return v;
}

TEST(PlaneSweepTest, RecoversAnalyticDepth) {
  const Views v = Render({{0, -1.8, 1.3}, {-0.15, -1.8, 1.35}, {0.15, -1.75, 1.25}}, {0, 1, 0.8});
  ThreadPool pool(2);
  PlaneSweepStereo sweep(PlaneSweepOptions(), &pool);
  DepthImage depth;
  Image<float> confidence;
  const std::vector<StereoView> sources = {v.View(1), v.View(2)};
  ASSERT_TRUE(sweep.Compute(v.View(0), sources, &depth, &confidence).ok());
  const DepthMetrics m = ComputeDepthMetrics(depth, *v.frames[0].depth);
  EXPECT_LT(m.abs_rel, 0.03);
  EXPECT_GT(m.delta1, 0.97);
  EXPECT_GT(m.valid_fraction, 0.6);
  // Dense (every filter off) is still mostly right.
  PlaneSweepOptions dense;
  dense.max_matching_cost = 2;
  dense.min_margin = 0;
  dense.min_consistent_views = 0;
  dense.min_texture_std = 0;
  PlaneSweepStereo dense_sweep(dense, nullptr);
  ASSERT_TRUE(dense_sweep.Compute(v.View(0), sources, &depth, &confidence).ok());
  const DepthMetrics md = ComputeDepthMetrics(depth, *v.frames[0].depth);
  EXPECT_GT(md.valid_fraction, 0.9);
  EXPECT_LT(md.abs_rel, 0.08);
}

TEST(PlaneSweepTest, RejectsBadInput) {
  const Views v = Render({{0, -1.8, 1.3}}, {0, 1, 0.8});
  PlaneSweepStereo sweep(PlaneSweepOptions(), nullptr);
  DepthImage depth;
  Image<float> confidence;
  EXPECT_FALSE(sweep.Compute(v.View(0), {}, &depth, &confidence).ok());
  GreyImage small(20, 20);
  const StereoView bad{&small, v.frames[0].color_camera, Rigid3d::Identity()};
  const std::vector<StereoView> sources = {bad};
  EXPECT_FALSE(sweep.Compute(v.View(0), sources, &depth, &confidence).ok());
  PlaneSweepOptions o;
  o.sgm_paths = 3;
  EXPECT_NE(o.Validate().message().find("sgm_paths"), std::string::npos);
}

TEST(PlaneSweepTest, CensusCostRecoversAnalyticDepth) {
  const Views v = Render({{0, -1.8, 1.3}, {-0.15, -1.8, 1.35}, {0.15, -1.75, 1.25}}, {0, 1, 0.8});
  const std::vector<StereoView> sources = {v.View(1), v.View(2)};
  for (int radius : {3, 4}) {
    PlaneSweepOptions o;
    o.cost = "census";
    o.window_radius_px = radius;  // 4: the sparse (every other pixel) pattern
    PlaneSweepStereo sweep(o, nullptr);
    DepthImage depth;
    Image<float> confidence;
    ASSERT_TRUE(sweep.Compute(v.View(0), sources, &depth, &confidence).ok());
    const DepthMetrics m = ComputeDepthMetrics(depth, *v.frames[0].depth);
    EXPECT_LT(m.abs_rel, 0.03) << "radius " << radius;
    EXPECT_GT(m.delta1, 0.97) << "radius " << radius;
    EXPECT_GT(m.valid_fraction, 0.5) << "radius " << radius;
  }
}

TEST(PlaneSweepTest, EightPathsRecoverAnalyticDepthWithAnyThreads) {
  const Views v = Render({{0, -1.8, 1.3}, {-0.15, -1.8, 1.35}, {0.15, -1.75, 1.25}}, {0, 1, 0.8});
  const std::vector<StereoView> sources = {v.View(1), v.View(2)};
  PlaneSweepOptions o;
  o.sgm_paths = 8;
  ThreadPool pool(2);
  PlaneSweepStereo serial(o, nullptr), parallel(o, &pool);
  DepthImage a, b;
  Image<float> ca, cb;
  ASSERT_TRUE(serial.Compute(v.View(0), sources, &a, &ca).ok());
  ASSERT_TRUE(parallel.Compute(v.View(0), sources, &b, &cb).ok());
  EXPECT_EQ(a, b);
  const DepthMetrics m = ComputeDepthMetrics(a, *v.frames[0].depth);
  EXPECT_LT(m.abs_rel, 0.03);
  EXPECT_GT(m.delta1, 0.97);
  EXPECT_GT(m.valid_fraction, 0.6);
  // Dense, the diagonals change the winner somewhere (they are aggregated) but stay as right.
  o.max_matching_cost = 2;
  o.min_margin = 0;
  o.min_texture_std = 0;
  PlaneSweepOptions four = o;
  four.sgm_paths = 4;
  PlaneSweepStereo dense8(o, &pool), dense4(four, &pool);
  ASSERT_TRUE(dense8.Compute(v.View(0), sources, &a, &ca).ok());
  ASSERT_TRUE(dense4.Compute(v.View(0), sources, &b, &cb).ok());
  EXPECT_NE(a, b);
  EXPECT_LT(ComputeDepthMetrics(a, *v.frames[0].depth).abs_rel, 0.08);
}

TEST(PlaneSweepTest, PortableLoopsGiveTheSameDepthAsTheAvx2Ones) {
  const Views v = Render({{0, -1.8, 1.3}, {-0.15, -1.8, 1.35}, {0.15, -1.75, 1.25}}, {0, 1, 0.8});
  const std::vector<StereoView> sources = {v.View(1), v.View(2)};
  PlaneSweepStereo sweep(PlaneSweepOptions(), nullptr);
  DepthImage fast, portable;
  Image<float> cf, cp;
  ASSERT_TRUE(sweep.Compute(v.View(0), sources, &fast, &cf).ok());
  const bool has_avx2 = UsePortablePlaneSweepLoopsForTesting(true);
  const Status status = sweep.Compute(v.View(0), sources, &portable, &cp);
  UsePortablePlaneSweepLoopsForTesting(false);
  ASSERT_TRUE(status.ok());
  if (!has_avx2) GTEST_SKIP() << "no AVX2 here: both runs took the portable loops";
  // The AVX2 ZNCC takes 1/sqrt from rsqrt and a Newton step: a fixed-point cost may round the
  // other way now and then, nothing more.
  size_t same = 0, both = 0;
  for (size_t i = 0; i < fast.size(); ++i) {
    same += std::abs(fast.data()[i] - portable.data()[i]) < 1e-4f;
    both += fast.data()[i] > 0 && portable.data()[i] > 0;
  }
  EXPECT_GT(static_cast<double>(same) / fast.size(), 0.99);
  EXPECT_GT(both, fast.size() / 2);
  const DepthMetrics a = ComputeDepthMetrics(fast, *v.frames[0].depth);
  const DepthMetrics b = ComputeDepthMetrics(portable, *v.frames[0].depth);
  EXPECT_NEAR(a.abs_rel, b.abs_rel, 1e-3);
  EXPECT_NEAR(a.valid_fraction, b.valid_fraction, 0.01);
}

TEST(PlaneSweepTest, ThreadsAndReuseGiveTheSameDepth) {
  const Views v = Render({{0, -1.8, 1.3}, {-0.15, -1.8, 1.35}, {0.15, -1.75, 1.25}}, {0, 1, 0.8});
  const std::vector<StereoView> sources = {v.View(1), v.View(2)};
  const std::vector<StereoView> one_source = {v.View(1)};
  for (const char* cost : {"zncc", "census"}) {
    PlaneSweepOptions o;
    o.cost = cost;
    o.num_planes = 100;  // not a multiple of the 8-plane groups
    ThreadPool pool(2);
    PlaneSweepStereo serial(o, nullptr), parallel(o, &pool);
    DepthImage a, b, c;
    Image<float> ca, cb, cc;
    ASSERT_TRUE(serial.Compute(v.View(0), sources, &a, &ca).ok());
    ASSERT_TRUE(parallel.Compute(v.View(0), sources, &b, &cb).ok());
    EXPECT_EQ(a, b) << cost;
    EXPECT_GT(CountValid(a), a.size() / 2) << cost;
    // Another source count in between resizes the buffers; the result is the same again.
    ASSERT_TRUE(parallel.Compute(v.View(0), one_source, &c, &cc).ok());
    ASSERT_TRUE(parallel.Compute(v.View(0), sources, &c, &cc).ok());
    EXPECT_EQ(a, c) << cost;
  }
}

TEST(PlaneSweepTest, OptionsValidate) {
  EXPECT_TRUE(PlaneSweepOptions().Validate().ok());
  PlaneSweepOptions o;
  o.cost = "sad";
  EXPECT_NE(o.Validate().message().find("cost"), std::string::npos);
  o = PlaneSweepOptions();
  o.cost = "census";
  o.window_radius_px = 8;
  EXPECT_NE(o.Validate().message().find("census"), std::string::npos);
  o = PlaneSweepOptions();
  o.margin_exclusion = 40;
  EXPECT_NE(o.Validate().message().find("margin_exclusion"), std::string::npos);
  o = PlaneSweepOptions();
  o.sgm_p2 = 60;
  EXPECT_NE(o.Validate().message().find("sgm_p2"), std::string::npos);
}

TEST(SgbmStereoTest, SidewaysPairWorksForwardMotionIsNotReady) {
  const Views v = Render({{0, -1.8, 1.3}, {0.2, -1.8, 1.3}, {0, -1.5, 1.3}}, {0, 1, 0.8});
  SgbmStereo sgbm{SgbmOptions()};
  auto d = sgbm.Compute(v.View(0), v.View(1));
  ASSERT_TRUE(d.ok()) << d.status().ToString();
  ASSERT_TRUE(d->has_value());
  const DepthMetrics m = ComputeDepthMetrics(**d, *v.frames[0].depth);
  EXPECT_LT(m.abs_rel, 0.08);
  EXPECT_GT(m.valid_fraction, 0.2);
  auto forward = sgbm.Compute(v.View(0), v.View(2));
  ASSERT_TRUE(forward.ok());
  EXPECT_FALSE(forward->has_value());
}

}  // namespace
}  // namespace hybridmap
