#include "hybridmap/mapping/depopulate.h"

#include <gtest/gtest.h>

namespace hybridmap {
namespace {

TEST(DepopulateTest, SameAndOtherSizeMasks) {
  DepthImage depth(4, 2, 1.5f);
  depth(3, 1) = 0.0f;
  Mask mask(4, 2, 0);
  mask(1, 0) = kMaskOn;
  mask(3, 1) = kMaskOn;  // already invalid: not counted
  auto removed = DepopulateDepth(mask, &depth);
  ASSERT_TRUE(removed.ok());
  EXPECT_EQ(*removed, 1u);
  EXPECT_EQ(depth(1, 0), 0.0f);
  EXPECT_EQ(depth(0, 0), 1.5f);

  DepthImage small(2, 1, 2.0f);
  Mask big(4, 2, 0);
  big(2, 0) = big(3, 0) = big(2, 1) = big(3, 1) = kMaskOn;  // right half
  ASSERT_TRUE(DepopulateDepth(big, &small).ok());
  EXPECT_EQ(small(0, 0), 2.0f);
  EXPECT_EQ(small(1, 0), 0.0f);
  EXPECT_FALSE(DepopulateDepth(Mask(), &small).ok());
}

}  // namespace
}  // namespace hybridmap
