// The free-space test of a 640x480 depth image against an octree of the room it was fused from,
// with a person-sized sphere in the room's free space; beside it, the octree's insertion of the
// same image (the work the test adds to, per frame), and the test against two octrees.

#include <benchmark/benchmark.h>

#include "hybridmap/mapping/analytic_scene_testing.h"
#include "hybridmap/mapping/free_space.h"

namespace hybridmap {
namespace {

struct FreeSpaceScene {
  PinholeCamera camera{640, 480, 525.0, 525.0, 319.5, 239.5};
  std::unique_ptr<OctreeMap> map = std::make_unique<OctreeMap>(OctreeOptions{});
  Rigid3d pose;
  DepthImage depth;

  FreeSpaceScene() {
    testing::AnalyticScene scene;
    scene.has_room = true;
    scene.room = {Eigen::Vector3d(-2.5, -2.0, 0.0), Eigen::Vector3d(2.5, 2.0, 2.6)};
    const Eigen::Vector3d eye(0, 0, 1.3);
    for (int i = 0; i < 8; ++i) {
      const double yaw = 2 * M_PI * i / 8;
      const Rigid3d p =
          testing::LookAt(eye, eye + Eigen::Vector3d(std::cos(yaw), std::sin(yaw), -0.3));
      const DepthImage d = scene.Render(camera, p);
      MapInput in;
      in.depth = &d;
      in.depth_camera = camera;
      in.world_from_camera = p;
      (void)map->Integrate(in);
    }
    scene.spheres.push_back({Eigen::Vector3d(1.2, 0.3, 1.0), 0.35});
    pose = testing::LookAt(Eigen::Vector3d(-0.5, -0.3, 1.3), Eigen::Vector3d(1.2, 0.3, 1.0));
    depth = scene.Render(camera, pose);
  }
};

void BM_FreeSpaceMask(benchmark::State& state) {
  const FreeSpaceScene s;
  FreeSpaceOptions options;
  options.grow_m = state.range(0) / 10.0;
  size_t on = 0;
  for (auto _ : state) {
    const Mask mask = FreeSpaceMask(*s.map, s.depth, s.camera, s.pose, options, 640, 480);
    on = 0;
    for (size_t i = 0; i < mask.size(); ++i) on += mask.data()[i] != 0;
    benchmark::DoNotOptimize(on);
  }
  state.counters["mask_px"] = static_cast<double>(on);
  state.SetLabel(options.grow_m > 0 ? "640x480, stride 4, growth 1 m" : "640x480, stride 4");
}
BENCHMARK(BM_FreeSpaceMask)->ArgName("grow_dm")->Arg(10)->Arg(0)->Unit(benchmark::kMillisecond);

// The same against two octrees whose log-odds add (a map made before beside the live one):
// every leaf looked up in both.
void BM_FreeSpaceMaskTwoMaps(benchmark::State& state) {
  const FreeSpaceScene s, before;
  const FreeSpaceOptions options;
  size_t on = 0;
  for (auto _ : state) {
    const Mask mask =
        FreeSpaceMask(*s.map, s.depth, s.camera, s.pose, options, 640, 480, before.map.get());
    on = 0;
    for (size_t i = 0; i < mask.size(); ++i) on += mask.data()[i] != 0;
    benchmark::DoNotOptimize(on);
  }
  state.counters["mask_px"] = static_cast<double>(on);
  state.SetLabel("640x480, stride 4, growth 1 m, two maps");
}
BENCHMARK(BM_FreeSpaceMaskTwoMaps)->Unit(benchmark::kMillisecond);

void BM_FreeSpaceOctreeInsert(benchmark::State& state) {
  FreeSpaceScene s;
  for (auto _ : state) {
    MapInput in;
    in.depth = &s.depth;
    in.depth_camera = s.camera;
    in.world_from_camera = s.pose;
    (void)s.map->Integrate(in);
  }
  state.SetLabel("640x480, 5 cm, discretized");
}
BENCHMARK(BM_FreeSpaceOctreeInsert)->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace hybridmap
