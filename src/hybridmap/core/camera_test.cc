#include "hybridmap/core/camera.h"

#include <gtest/gtest.h>

#include "hybridmap/core/image.h"

namespace hybridmap {
namespace {

PinholeCamera Cam() { return {640, 480, 525.0, 520.0, 319.5, 239.5}; }

TEST(PinholeCameraTest, ProjectUnprojectRoundTrip) {
  const PinholeCamera c = Cam();
  ASSERT_TRUE(c.Validate().ok());
  const Eigen::Vector3d p = c.Unproject(100.25, 37.5, 2.5);
  EXPECT_NEAR(p.z(), 2.5, 1e-12);
  const Eigen::Vector2d uv = c.Project(p);
  EXPECT_NEAR(uv.x(), 100.25, 1e-9);
  EXPECT_NEAR(uv.y(), 37.5, 1e-9);
}

TEST(PinholeCameraTest, ScaledKeepsRaysThroughPixelCentres) {
  const PinholeCamera c = Cam();
  const PinholeCamera half = c.Scaled(320, 240);
  EXPECT_DOUBLE_EQ(half.fx, 262.5);
  EXPECT_DOUBLE_EQ(half.cx, 159.5);
  // The ray through the corner of the image is the same in both.
  const Eigen::Vector3d a = c.Unproject(-0.5, -0.5, 1.0);
  const Eigen::Vector3d b = half.Unproject(-0.5, -0.5, 1.0);
  EXPECT_LT((a - b).norm(), 1e-12);
}

TEST(PinholeCameraTest, ValidateNamesTheProblem) {
  PinholeCamera c = Cam();
  c.fx = -1;
  EXPECT_NE(c.Validate().message().find("fx=-1"), std::string::npos);
  c = Cam();
  c.cx = 900;
  EXPECT_FALSE(c.Validate().ok());
  c = Cam();
  c.width = 0;
  EXPECT_FALSE(c.Validate().ok());
}

// Resampling between the same view at two sizes (a depth image half the colour image's size).
TEST(NearestIndexTest, PixelCentresMapToThePixelHoldingThem) {
  EXPECT_EQ(NearestIndex(0, 640, 320), 0);
  EXPECT_EQ(NearestIndex(1, 640, 320), 0);
  EXPECT_EQ(NearestIndex(2, 640, 320), 1);
  EXPECT_EQ(NearestIndex(639, 640, 320), 319);
  EXPECT_EQ(NearestIndex(0, 320, 640), 1);  // centre 0.5 of 320 -> 1.0 of 640
  EXPECT_EQ(NearestIndex(319, 320, 640), 639);
  EXPECT_EQ(NearestIndex(5, 10, 10), 5);
}

}  // namespace
}  // namespace hybridmap
