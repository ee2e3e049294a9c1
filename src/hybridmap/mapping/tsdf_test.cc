#include "hybridmap/mapping/tsdf.h"

#include <gtest/gtest.h>

#include <map>

#include "hybridmap/mapping/analytic_scene_testing.h"

namespace hybridmap {
namespace {

using testing::AnalyticScene;
using testing::LookAt;

const PinholeCamera kCam{160, 120, 140.0, 140.0, 79.5, 59.5};

MapInput Input(const DepthImage& depth, const Rigid3d& pose, const ColorImage* color = nullptr) {
  MapInput in;
  in.depth = &depth;
  in.depth_camera = kCam;
  in.color = color;
  in.color_camera = kCam;
  in.world_from_camera = pose;
  return in;
}

std::vector<Rigid3d> ViewsAround(const Eigen::Vector3d& centre, double distance, int n) {
  std::vector<Rigid3d> poses;
  for (int i = 0; i < n; ++i) {
    // Points spread over a sphere (golden-angle spiral), avoiding the poles' degenerate "up".
    const double z = 0.9 * (1.0 - 2.0 * (i + 0.5) / n);
    const double a = i * 2.399963;
    const Eigen::Vector3d dir(std::sqrt(1 - z * z) * std::cos(a),
                              std::sqrt(1 - z * z) * std::sin(a), z);
    poses.push_back(LookAt(centre + distance * dir, centre));
  }
  return poses;
}

TEST(TsdfTest, SphereMeshIsAccurateClosedAndFacesOut) {
  AnalyticScene scene;
  scene.spheres.push_back({Eigen::Vector3d(0.1, -0.05, 0.2), 0.3});
  TsdfOptions options;
  options.voxel_size_m = 0.01;
  ThreadPool pool(2);
  TsdfVolume tsdf(options, &pool);
  std::vector<ColorImage> colors;
  for (const Rigid3d& pose : ViewsAround(scene.spheres[0].centre, 1.0, 24)) {
    const DepthImage depth = scene.Render(kCam, pose);
    const ColorImage color(kCam.width, kCam.height, Rgb8{200, 100, 50});
    ASSERT_TRUE(tsdf.Integrate(Input(depth, pose, &color)).ok());
  }
  const TriangleMesh& mesh = tsdf.ExtractMesh();
  ASSERT_GT(mesh.vertices.size(), 1000u);
  double sum = 0;
  int outward = 0;
  for (size_t i = 0; i < mesh.vertices.size(); ++i) {
    const Eigen::Vector3d v = mesh.vertices[i].cast<double>();
    sum += scene.SurfaceDistance(v);
    outward += mesh.normals[i].cast<double>().dot(v - scene.spheres[0].centre) > 0;
  }
  const double mean = sum / mesh.vertices.size();
  EXPECT_LT(mean, 0.5 * options.voxel_size_m) << "mean vertex distance to the true sphere";
  EXPECT_GT(outward, 0.99 * mesh.vertices.size());
  EXPECT_EQ(mesh.colors[0], (Rgb8{200, 100, 50}));
  // Closed surface: every edge is shared by exactly two triangles.
  std::map<std::pair<int, int>, int> edges;
  for (const auto& t : mesh.triangles) {
    for (int k = 0; k < 3; ++k) {
      const int a = t[k], b = t[(k + 1) % 3];
      edges[{std::min(a, b), std::max(a, b)}]++;
    }
  }
  size_t manifold = 0;
  for (const auto& [e, n] : edges) manifold += n == 2;
  EXPECT_EQ(manifold, edges.size());
  const auto stats = tsdf.Stats();
  EXPECT_EQ(stats.at("blocks"), static_cast<double>(tsdf.num_blocks()));
  EXPECT_GT(stats.at("memory_bytes"), tsdf.num_blocks() * sizeof(TsdfVolume::Block) * 0.99);
}

AnalyticScene Room() {
  AnalyticScene scene;
  scene.has_room = true;
  scene.room = {Eigen::Vector3d(-2.0, -1.5, 0.0), Eigen::Vector3d(2.0, 1.5, 2.5)};
  return scene;
}

std::vector<Rigid3d> RoomViews(const Eigen::Vector3d& eye, int n) {
  std::vector<Rigid3d> poses;
  for (int i = 0; i < n; ++i) {
    const double yaw = 2 * M_PI * i / n;
    for (double pitch : {-0.5, 0.0, 0.5}) {
      const Eigen::Vector3d dir(std::cos(yaw) * std::cos(pitch), std::sin(yaw) * std::cos(pitch),
                                std::sin(pitch));
      poses.push_back(LookAt(eye, eye + dir));
    }
  }
  return poses;
}

TEST(TsdfTest, BoxRoomVerticesLieOnTheWalls) {
  const AnalyticScene scene = Room();
  TsdfOptions options;
  options.voxel_size_m = 0.02;
  TsdfVolume tsdf(options, nullptr);
  for (const Rigid3d& pose : RoomViews({0.1, 0.2, 1.2}, 12)) {
    ASSERT_TRUE(tsdf.Integrate(Input(scene.Render(kCam, pose), pose)).ok());
  }
  const TriangleMesh& mesh = tsdf.ExtractMesh();
  ASSERT_GT(mesh.vertices.size(), 10000u);
  double sum = 0;
  for (const auto& v : mesh.vertices) sum += scene.SurfaceDistance(v.cast<double>());
  EXPECT_LT(sum / mesh.vertices.size(), 0.5 * options.voxel_size_m);
}

TEST(TsdfTest, OnlyChangedBlocksAreRemeshedAndTheResultIsTheSame) {
  const AnalyticScene scene = Room();
  TsdfOptions options;
  options.voxel_size_m = 0.04;
  TsdfVolume incremental(options, nullptr), once(options, nullptr);
  const auto poses = RoomViews({0.0, 0.0, 1.2}, 8);
  for (const Rigid3d& pose : poses) {
    const DepthImage depth = scene.Render(kCam, pose);
    ASSERT_TRUE(incremental.Integrate(Input(depth, pose)).ok());
    ASSERT_TRUE(once.Integrate(Input(depth, pose)).ok());
    incremental.ExtractMesh();
  }
  incremental.ExtractMesh();
  EXPECT_EQ(incremental.last_remeshed_blocks(), 0u);
  // One more view of one wall touches only the blocks in its frustum.
  const DepthImage depth = scene.Render(kCam, poses[0]);
  ASSERT_TRUE(incremental.Integrate(Input(depth, poses[0])).ok());
  ASSERT_TRUE(once.Integrate(Input(depth, poses[0])).ok());
  incremental.ExtractMesh();
  EXPECT_GT(incremental.last_remeshed_blocks(), 0u);
  EXPECT_LT(incremental.last_remeshed_blocks(), incremental.num_blocks() / 2);
  const TriangleMesh& a = incremental.ExtractMesh();
  const TriangleMesh& b = once.ExtractMesh();
  ASSERT_EQ(a.vertices.size(), b.vertices.size());
  ASSERT_EQ(a.triangles.size(), b.triangles.size());
  for (size_t i = 0; i < a.vertices.size(); ++i) ASSERT_EQ(a.vertices[i], b.vertices[i]);
}

// Surface vertices within the volume the moved object occupied, away from the floor.
size_t VerticesInside(const TriangleMesh& mesh, const testing::Box& box, double margin) {
  size_t n = 0;
  for (const auto& v : mesh.vertices) {
    const Eigen::Vector3d p = v.cast<double>();
    if ((p.array() > box.min.array() - margin).all() &&
        (p.array() < box.max.array() + margin).all() && p.z() > 0.08) {
      ++n;
    }
  }
  return n;
}

size_t GhostVerticesAfterObjectMoves(bool carve) {
  AnalyticScene with = Room();
  const testing::Box object{Eigen::Vector3d(0.8, -0.2, 0.0), Eigen::Vector3d(1.2, 0.2, 0.5)};
  with.boxes.push_back(object);
  const AnalyticScene without = Room();
  TsdfOptions options;
  options.voxel_size_m = 0.02;
  options.carve_free_space = carve;
  TsdfVolume tsdf(options, nullptr);
  for (int i = 0; i < 40; ++i) {
    const Eigen::Vector3d eye(-1.0 + 0.01 * (i % 5), 0.05 * std::sin(i), 1.2 + 0.02 * (i % 3));
    const Rigid3d pose = LookAt(eye, Eigen::Vector3d(1.0, 0.0, 0.3));
    const AnalyticScene& scene = i < 10 ? with : without;
    EXPECT_TRUE(tsdf.Integrate(Input(scene.Render(kCam, pose), pose)).ok());
    if (i == 9) {
      EXPECT_GT(VerticesInside(tsdf.ExtractMesh(), object, 0.02), 200u);
    }
  }
  return VerticesInside(tsdf.ExtractMesh(), object, 0.02);
}

TEST(TsdfTest, FreeSpaceCarvingRemovesAMovedObject) {
  EXPECT_EQ(GhostVerticesAfterObjectMoves(/*carve=*/true), 0u);
  // Without carving a ghost of the object stays in the map.
  EXPECT_GT(GhostVerticesAfterObjectMoves(/*carve=*/false), 100u);
}

TEST(TsdfTest, RejectsBadInputAndOptions) {
  TsdfOptions options;
  TsdfVolume tsdf(options, nullptr);
  DepthImage wrong(10, 10, 1.0f);
  EXPECT_FALSE(tsdf.Integrate(Input(wrong, Rigid3d())).ok());
  options.voxel_size_m = -1;
  EXPECT_NE(options.Validate().message().find("voxel_size_m"), std::string::npos);
  options = TsdfOptions();
  options.max_depth_m = 0.05;
  EXPECT_FALSE(options.Validate().ok());
}

}  // namespace
}  // namespace hybridmap
