#include "hybridmap/eval/mask_metrics.h"

#include <gtest/gtest.h>

namespace hybridmap {
namespace {

TEST(MaskMetricsTest, HandComputedCases) {
  Mask truth(4, 1, 0), estimate(4, 1, 0);
  truth(0, 0) = truth(1, 0) = kMaskOn;                         // T = {0, 1}
  estimate(1, 0) = estimate(2, 0) = estimate(3, 0) = kMaskOn;  // E = {1, 2, 3}
  auto m = CompareMasks(estimate, truth);
  ASSERT_TRUE(m.ok());
  EXPECT_DOUBLE_EQ(m->iou, 1.0 / 4.0);
  EXPECT_DOUBLE_EQ(m->f1, 2.0 / 5.0);
  EXPECT_DOUBLE_EQ(m->coverage, 1.0 / 2.0);
  EXPECT_DOUBLE_EQ(m->precision, 1.0 / 3.0);
  auto empty = CompareMasks(Mask(4, 1, 0), Mask(4, 1, 0));
  ASSERT_TRUE(empty.ok());
  EXPECT_DOUBLE_EQ(empty->iou, 1.0);
  EXPECT_DOUBLE_EQ(empty->coverage, 1.0);
  EXPECT_FALSE(CompareMasks(Mask(3, 1), truth).ok());
  MaskMetricsAccumulator acc;
  acc.Add(*m);
  acc.Add(*empty);
  EXPECT_EQ(acc.frames(), 2u);
  EXPECT_DOUBLE_EQ(acc.Mean().iou, (0.25 + 1.0) / 2);
  EXPECT_DOUBLE_EQ(acc.Mean().coverage, 0.75);
}

}  // namespace
}  // namespace hybridmap
