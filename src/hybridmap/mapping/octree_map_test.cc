#include "hybridmap/mapping/octree_map.h"

#include <gtest/gtest.h>

#include "hybridmap/mapping/analytic_scene_testing.h"

namespace hybridmap {
namespace {

TEST(OctreeMapTest, WallsOccupiedSpaceBetweenFree) {
  testing::AnalyticScene scene;
  scene.has_room = true;
  // Walls in the middle of 5 cm cells so that each wall point falls in one known cell.
  scene.room = {Eigen::Vector3d(-1.975, -1.475, 0.025), Eigen::Vector3d(2.025, 1.525, 2.475)};
  const PinholeCamera cam{80, 60, 70.0, 70.0, 39.5, 29.5};
  OctreeOptions options;
  OctreeMap map(options);
  const Eigen::Vector3d eye(0.0, 0.0, 1.2);
  for (int i = 0; i < 8; ++i) {
    const double yaw = 2 * M_PI * i / 8;
    const Rigid3d pose =
        testing::LookAt(eye, eye + Eigen::Vector3d(std::cos(yaw), std::sin(yaw), 0));
    const DepthImage depth = scene.Render(cam, pose);
    MapInput in;
    in.depth = &depth;
    in.depth_camera = cam;
    in.world_from_camera = pose;
    ASSERT_TRUE(map.Integrate(in).ok());
  }
  EXPECT_EQ(map.Occupancy({2.025, 0.0, 1.2}), 1);
  EXPECT_EQ(map.Occupancy({-1.975, 0.3, 1.1}), 1);
  EXPECT_EQ(map.Occupancy({1.0, 0.0, 1.2}), 0);
  EXPECT_EQ(map.Occupancy({-1.0, 0.2, 1.3}), 0);
  EXPECT_EQ(map.Occupancy({3.0, 0.0, 1.2}), -1);
  const auto stats = map.Stats();
  EXPECT_GT(stats.at("occupied_leaves"), 100);
  EXPECT_GT(stats.at("free_leaves"), stats.at("occupied_leaves"));
}

TEST(OctreeMapTest, DepthBeyondMaxIsIgnored) {
  OctreeOptions options;
  options.max_depth_m = 1.0;
  OctreeMap map(options);
  const PinholeCamera cam{4, 4, 4.0, 4.0, 1.5, 1.5};
  DepthImage depth(4, 4, 2.0f);
  MapInput in;
  in.depth = &depth;
  in.depth_camera = cam;
  ASSERT_TRUE(map.Integrate(in).ok());
  EXPECT_EQ(map.Stats().at("points_inserted"), 0);
  options.pixel_stride = 0;
  EXPECT_NE(options.Validate().message().find("pixel_stride"), std::string::npos);
}

}  // namespace
}  // namespace hybridmap
