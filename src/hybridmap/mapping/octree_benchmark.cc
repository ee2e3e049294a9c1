// Octree insertion of a 320x240 depth image at 5 cm, with and without discretisation.

#include <benchmark/benchmark.h>

#include "hybridmap/mapping/analytic_scene_testing.h"
#include "hybridmap/mapping/octree_map.h"

namespace hybridmap {
namespace {

void BM_OctreeInsert(benchmark::State& state) {
  const PinholeCamera cam{320, 240, 262.5, 262.5, 159.5, 119.5};
  testing::AnalyticScene scene;
  scene.has_room = true;
  scene.room = {Eigen::Vector3d(-2.5, -2.0, 0.0), Eigen::Vector3d(2.5, 2.0, 2.6)};
  scene.spheres.push_back({Eigen::Vector3d(1.0, 0.5, 0.8), 0.4});
  std::vector<DepthImage> depth;
  std::vector<Rigid3d> poses;
  for (int i = 0; i < 8; ++i) {
    const double yaw = 2 * M_PI * i / 8;
    const Eigen::Vector3d eye(0, 0, 1.3);
    poses.push_back(
        testing::LookAt(eye, eye + Eigen::Vector3d(std::cos(yaw), std::sin(yaw), -0.3)));
    depth.push_back(scene.Render(cam, poses.back()));
  }
  OctreeOptions options;
  options.discretize = state.range(0) != 0;
  OctreeMap map(options);
  size_t i = 0;
  for (auto _ : state) {
    MapInput in;
    in.depth = &depth[i];
    in.depth_camera = cam;
    in.world_from_camera = poses[i];
    (void)map.Integrate(in);
    i = (i + 1) % depth.size();
  }
  state.SetLabel(options.discretize ? "320x240, 5 cm, discretized" : "320x240, 5 cm, every point");
}
BENCHMARK(BM_OctreeInsert)->ArgName("discretize")->Arg(1)->Arg(0)->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace hybridmap
