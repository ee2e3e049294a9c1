#include "hybridmap/mapping/octree_map.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>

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
  EXPECT_EQ(map.Occupancy({0.0, 0.0, 0.5}), -1) << "nothing seen";
  options.pixel_stride = 0;
  EXPECT_NE(options.Validate().message().find("pixel_stride"), std::string::npos);
  options.pixel_stride = 1;
  options.far_free_stride_px = -1;
  EXPECT_NE(options.Validate().message().find("far_free_stride_px"), std::string::npos);
}

TEST(OctreeMapTest, FarDepthCarvesFreeSpaceUpToMaxDepth) {
  OctreeOptions options;
  options.max_depth_m = 1.0;
  options.far_free_stride_px = 1;
  OctreeMap map(options);
  const PinholeCamera cam{4, 4, 4.0, 4.0, 1.5, 1.5};
  DepthImage depth(4, 4, 2.0f);  // a wall 2 m away, beyond max_depth_m
  depth(0, 0) = 0.6f;            // and one near point
  MapInput in;
  in.depth = &depth;
  in.depth_camera = cam;
  ASSERT_TRUE(map.Integrate(in).ok());
  EXPECT_EQ(map.Occupancy({0.0625, 0.0625, 0.5}), 0) << "in front of the far wall: free";
  EXPECT_EQ(map.Occupancy({0.1875, 0.1875, 1.5}), -1) << "beyond max_depth_m: unknown";
  EXPECT_EQ(map.Stats().at("occupied_leaves"), 1) << "only the near point";
  EXPECT_EQ(map.Stats().at("points_inserted"), 1);
}

TEST(OctreeMapTest, ReadsBackItsFiles) {
  OctreeOptions options;
  options.resolution_m = 0.1;
  OctreeMap map(options);
  const PinholeCamera cam{8, 8, 8.0, 8.0, 3.5, 3.5};
  DepthImage depth(8, 8, 1.0f);
  MapInput in;
  in.depth = &depth;
  in.depth_camera = cam;
  for (int i = 0; i < 3; ++i) ASSERT_TRUE(map.Integrate(in).ok());
  const std::filesystem::path dir = std::filesystem::temp_directory_path() /
                                    ("hybridmap_octree_read_test_" + std::to_string(getpid()));
  std::filesystem::create_directories(dir);
  ASSERT_TRUE(map.Save(dir).ok());
  auto ot = OctreeMap::Read(dir / "octree.ot");
  ASSERT_TRUE(ot.ok()) << ot.status().ToString();
  EXPECT_DOUBLE_EQ((*ot)->resolution_m(), 0.1) << "the file's resolution";
  const Eigen::Vector3d wall(0.05, 0.05, 1.0), before(0.05, 0.05, 0.5);
  ASSERT_TRUE(map.LogOdds(wall).has_value());
  EXPECT_FLOAT_EQ(*(*ot)->LogOdds(wall), *map.LogOdds(wall)) << ".ot keeps the log-odds";
  EXPECT_FLOAT_EQ(*(*ot)->LogOdds(before), *map.LogOdds(before));
  EXPECT_FALSE((*ot)->LogOdds({0.05, 0.05, 3.0}).has_value()) << "unseen stays unseen";
  auto bt = OctreeMap::Read(dir / "octree.bt");
  ASSERT_TRUE(bt.ok()) << bt.status().ToString();
  EXPECT_EQ((*bt)->Occupancy(wall), 1);
  EXPECT_EQ((*bt)->Occupancy(before), 0);
  auto missing = OctreeMap::Read(dir / "none.ot");
  ASSERT_FALSE(missing.ok());
  EXPECT_NE(missing.status().message().find("none.ot"), std::string::npos);
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace hybridmap
