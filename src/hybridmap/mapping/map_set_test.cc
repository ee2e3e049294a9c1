#include "hybridmap/mapping/map_set.h"

#include <gtest/gtest.h>

#include <filesystem>

#include "hybridmap/io/octree_io.h"
#include "hybridmap/io/ply.h"
#include "hybridmap/mapping/analytic_scene_testing.h"

namespace hybridmap {
namespace {

TEST(MapSetTest, FansOneDepthImageOutToEveryMapAndSavesThem) {
  testing::AnalyticScene scene;
  scene.spheres.push_back({Eigen::Vector3d(0, 0, 0), 0.4});
  const PinholeCamera cam{80, 60, 70.0, 70.0, 39.5, 29.5};
  MapSetOptions options;
  ThreadPool pool(2);
  auto set = MapSet::Make(options, &pool);
  ASSERT_TRUE(set.ok()) << set.status().ToString();
  ASSERT_EQ((*set)->maps().size(), 2u);
  StageStats stats;
  const Rigid3d pose = testing::LookAt({1.5, 0.2, 0.3}, {0, 0, 0});
  const DepthImage depth = scene.Render(cam, pose);
  MapInput in;
  in.depth = &depth;
  in.depth_camera = cam;
  in.world_from_camera = pose;
  ASSERT_TRUE((*set)->Integrate(in, &stats).ok());
  EXPECT_GT((*set)->tsdf()->num_blocks(), 0u);
  EXPECT_GT((*set)->octree()->Stats().at("occupied_leaves"), 0);
  EXPECT_EQ(stats.Summaries().count("fuse_tsdf"), 1u);
  EXPECT_EQ(stats.Summaries().count("fuse_octree"), 1u);

  const auto dir = std::filesystem::temp_directory_path() /
                   ("hybridmap_map_set_test_" + std::to_string(getpid()));
  ASSERT_TRUE((*set)->Save(dir).ok());
  auto mesh = ReadPlyMesh((dir / "mesh.ply").string());
  ASSERT_TRUE(mesh.ok()) << mesh.status().ToString();
  EXPECT_GT(mesh->triangles.size(), 100u);
  for (const char* f : {"mesh.glb", "octree.bt", "octree.ot"})
    EXPECT_TRUE(std::filesystem::exists(dir / f)) << f;
  std::filesystem::remove_all(dir);
}

TEST(MapSetTest, OptionsAreValidated) {
  MapSetOptions options;
  options.use_tsdf = options.use_octree = false;
  EXPECT_FALSE(MapSet::Make(options, nullptr).ok());
  options.use_octree = true;
  options.octree.resolution_m = 0;
  const auto bad = MapSet::Make(options, nullptr);
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(bad.status().message().find("octree.resolution_m"), std::string::npos);
  options = MapSetOptions();
  options.use_octree = false;
  auto only_tsdf = MapSet::Make(options, nullptr);
  ASSERT_TRUE(only_tsdf.ok());
  EXPECT_EQ((*only_tsdf)->octree(), nullptr);
}

}  // namespace
}  // namespace hybridmap
