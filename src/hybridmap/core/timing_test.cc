#include "hybridmap/core/timing.h"

#include <gtest/gtest.h>

namespace hybridmap {
namespace {

TEST(StageStatsTest, Summaries) {
  StageStats stats;
  for (int i = 1; i <= 100; ++i) stats.Add("fuse", i * 1e-3);
  { ScopedTimer t(&stats, "other"); }
  const auto s = stats.Summaries();
  ASSERT_EQ(s.count("fuse"), 1u);
  EXPECT_EQ(s.at("fuse").count, 100u);
  EXPECT_NEAR(s.at("fuse").mean_ms, 50.5, 1e-9);
  EXPECT_NEAR(s.at("fuse").min_ms, 1.0, 1e-9);
  EXPECT_NEAR(s.at("fuse").max_ms, 100.0, 1e-9);
  EXPECT_NEAR(s.at("fuse").p95_ms, 96.0, 1e-9);
  EXPECT_EQ(s.at("other").count, 1u);
}

}  // namespace
}  // namespace hybridmap
