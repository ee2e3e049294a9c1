#include "hybridmap/depth/depth_metrics.h"

#include <gtest/gtest.h>

#include <cmath>

namespace hybridmap {
namespace {

TEST(DepthMetricsTest, KnownValues) {
  DepthImage gt(2, 2, 2.0f), est(2, 2, 0.0f);
  est(0, 0) = 2.0f;  // exact
  est(1, 0) = 3.0f;  // +1 m: ratio 1.5
  gt(1, 1) = 0.0f;   // no ground truth: not counted
  est(1, 1) = 5.0f;
  const DepthMetrics m = ComputeDepthMetrics(est, gt);
  EXPECT_EQ(m.gt_pixels, 3u);
  EXPECT_EQ(m.pixels, 2u);
  EXPECT_NEAR(m.valid_fraction, 2.0 / 3.0, 1e-12);
  EXPECT_NEAR(m.abs_rel, 0.25, 1e-9);
  EXPECT_NEAR(m.abs_m, 0.5, 1e-9);
  EXPECT_NEAR(m.sq_rel, 0.25, 1e-9);
  EXPECT_NEAR(m.rmse_m, std::sqrt(0.5), 1e-9);
  EXPECT_NEAR(m.delta1, 0.5, 1e-12);
  EXPECT_NEAR(m.delta2, 1.0, 1e-12);
  EXPECT_NE(ToJson(m).find("\"abs_rel\""), std::string::npos);
}

TEST(DepthMetricsTest, PoolsPixelsAndResamplesGroundTruth) {
  DepthMetricsAccumulator acc;
  DepthImage gt(4, 4, 1.0f);
  acc.Add(DepthImage(2, 2, 1.1f), gt);  // ground truth resampled to 2x2
  acc.AddMissing(gt, 2, 2);
  const DepthMetrics total = acc.Total();
  EXPECT_EQ(acc.frames(), 2u);
  EXPECT_EQ(total.gt_pixels, 8u);
  EXPECT_NEAR(total.valid_fraction, 0.5, 1e-12);
  EXPECT_NEAR(total.abs_rel, 0.1, 1e-6);
}

}  // namespace
}  // namespace hybridmap
