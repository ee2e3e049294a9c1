#include "hybridmap/eval/observed_points.h"

#include <gtest/gtest.h>

namespace hybridmap {
namespace {

// One camera at the origin looking along +z at a wall 2 m away (the whole image), or none.
class WallSource final : public FrameSource {
 public:
  explicit WallSource(bool with_depth) : with_depth_(with_depth) {}
  int size() const override { return 1; }
  StatusOr<Frame> Read(int) const override {
    Frame f;
    f.color_camera = {64, 48, 50, 50, 31.5, 23.5};
    f.color = ColorImage(64, 48);
    if (with_depth_) {
      f.depth_camera = f.color_camera;
      f.depth = DepthImage(64, 48, 2.0f);
    }
    return f;
  }
  std::string name() const override { return "test:wall"; }
  bool has_depth() const override { return with_depth_; }

 private:
  bool with_depth_;
};

TEST(ObservedPointsTest, KeepsThePointsTheDepthSaw) {
  PointCloud cloud;
  cloud.points = {{0.0f, 0.0f, 2.0f},    // on the wall, in view: seen
                  {0.5f, 0.3f, 2.03f},   // within 5 cm of the wall's depth: seen
                  {0.0f, 0.0f, 3.0f},    // behind the wall: hidden
                  {0.0f, 0.0f, 1.0f},    // in front of the wall, where the depth is 2 m: not there
                  {5.0f, 0.0f, 2.0f},    // outside the image
                  {0.0f, 0.0f, -2.0f}};  // behind the camera
  auto seen = ObservedPoints(cloud, WallSource(true));
  ASSERT_TRUE(seen.ok()) << seen.status().ToString();
  ASSERT_EQ(seen->size(), 2u);
  EXPECT_FLOAT_EQ(seen->points[0].z(), 2.0f);
  EXPECT_FLOAT_EQ(seen->points[1].z(), 2.03f);
  ObservedPointsOptions tight;
  tight.tolerance_m = 0.01;
  EXPECT_EQ(ObservedPoints(cloud, WallSource(true), tight)->size(), 1u);
  ObservedPointsOptions near;
  near.max_depth_m = 1.5;
  EXPECT_EQ(ObservedPoints(cloud, WallSource(true), near)->size(), 0u) << "the wall is too far";
}

TEST(ObservedPointsTest, ASequenceWithoutDepthIsNamed) {
  const auto r = ObservedPoints(PointCloud(), WallSource(false));
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.status().message().find("test:wall"), std::string::npos);
}

}  // namespace
}  // namespace hybridmap
