// TSDF integration and meshing on exact 640x480 depth of a box room with a sphere and a box.

#include <benchmark/benchmark.h>

#include "hybridmap/mapping/analytic_scene_testing.h"
#include "hybridmap/mapping/tsdf.h"

namespace hybridmap {
namespace {

const PinholeCamera kVga{640, 480, 525.0, 525.0, 319.5, 239.5};

struct RoomFrames {
  std::vector<DepthImage> depth;
  std::vector<Rigid3d> poses;
};

const RoomFrames& Frames() {
  static const RoomFrames kFrames = [] {
    testing::AnalyticScene scene;
    scene.has_room = true;
    scene.room = {Eigen::Vector3d(-2.5, -2.0, 0.0), Eigen::Vector3d(2.5, 2.0, 2.6)};
    scene.spheres.push_back({Eigen::Vector3d(1.0, 0.5, 0.8), 0.4});
    scene.boxes.push_back({Eigen::Vector3d(-1.2, -1.0, 0.0), Eigen::Vector3d(-0.4, -0.2, 0.8)});
    RoomFrames f;
    for (int i = 0; i < 16; ++i) {
      const double yaw = 2 * M_PI * i / 16;
      const Eigen::Vector3d eye(0.3 * std::cos(yaw), 0.3 * std::sin(yaw), 1.3);
      f.poses.push_back(
          testing::LookAt(eye, eye + Eigen::Vector3d(std::cos(yaw), std::sin(yaw), -0.3)));
      f.depth.push_back(scene.Render(kVga, f.poses.back()));
    }
    return f;
  }();
  return kFrames;
}

void BM_TsdfIntegrate(benchmark::State& state) {
  const RoomFrames& frames = Frames();
  TsdfOptions options;
  options.voxel_size_m = state.range(0) / 1000.0;
  options.carve_free_space = state.range(2) != 0;
  ThreadPool pool(static_cast<int>(state.range(1)));
  TsdfVolume tsdf(options, &pool);
  // Warm the map with one turn so that later frames also meet allocated blocks.
  auto input = [&](size_t i) {
    MapInput in;
    in.depth = &frames.depth[i];
    in.depth_camera = kVga;
    in.world_from_camera = frames.poses[i];
    return in;
  };
  for (size_t i = 0; i < frames.depth.size(); ++i) (void)tsdf.Integrate(input(i));
  size_t i = 0;
  for (auto _ : state) {
    (void)tsdf.Integrate(input(i));
    i = (i + 1) % frames.depth.size();
  }
  state.counters["blocks"] = static_cast<double>(tsdf.num_blocks());
  state.SetLabel("640x480, voxel " + std::to_string(state.range(0)) + " mm");
}
BENCHMARK(BM_TsdfIntegrate)
    ->ArgNames({"voxel_mm", "threads", "carve"})
    ->Args({10, 2, 1})
    ->Args({20, 1, 1})
    ->Args({20, 2, 1})
    ->Args({20, 2, 0})
    ->Args({50, 2, 1})
    ->Unit(benchmark::kMillisecond);

void BM_TsdfExtractMeshFull(benchmark::State& state) {
  const RoomFrames& frames = Frames();
  TsdfOptions options;
  options.voxel_size_m = state.range(0) / 1000.0;
  ThreadPool pool(2);
  for (auto _ : state) {
    state.PauseTiming();
    TsdfVolume tsdf(options, &pool);
    for (size_t i = 0; i < frames.depth.size(); ++i) {
      MapInput in;
      in.depth = &frames.depth[i];
      in.depth_camera = kVga;
      in.world_from_camera = frames.poses[i];
      (void)tsdf.Integrate(in);
    }
    state.ResumeTiming();
    benchmark::DoNotOptimize(tsdf.ExtractMesh().triangles.size());
  }
}
BENCHMARK(BM_TsdfExtractMeshFull)->ArgName("voxel_mm")->Arg(20)->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace hybridmap
