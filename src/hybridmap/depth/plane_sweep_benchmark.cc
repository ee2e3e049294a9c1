// Plane-sweep stereo and the SGBM backend on one HoloLens frame of the embedded subset, at the
// default working size (270x180); arguments: threads, planes, cost (0 ZNCC, 1 census), sources,
// SGM paths.

#include <benchmark/benchmark.h>

#include "hybridmap/depth/depth_estimator.h"
#include "hybridmap/depth/plane_sweep.h"
#include "hybridmap/depth/postprocess.h"
#include "hybridmap/depth/sgbm_stereo.h"
#include "hybridmap/depth/textured_scene_testing.h"
#include "hybridmap/io/sequence.h"

namespace hybridmap {
namespace {

/// Frame 30 of the subset and its best keyframes (as the estimator would choose them).
struct Fixture {
  std::vector<GreyImage> greys;
  std::vector<StereoView> views;  // 0: reference, 1..: sources
  Fixture(int width, int height, int num_sources) {
    auto source = OpenSequence(std::string(HYBRIDMAP_SOURCE_DIR) + "/data/hololens-000-subset");
    HM_CHECK(source.ok()) << source.status().ToString();
    KeyframeStore store{KeyframeOptions()};
    const int reference = 30;
    std::vector<Frame> frames;
    for (int p = 0; p <= reference; ++p) frames.push_back(*(*source)->Read(p));
    for (int p = 0; p < reference; ++p)
      store.MaybeAdd(p, frames[p].world_from_camera, {}, GreyImage(1, 1));
    std::vector<int> positions = {reference};
    for (int i : store.SelectBest(frames[reference].world_from_camera, num_sources))
      positions.push_back(store.keyframes()[i].frame_index);
    HM_CHECK(static_cast<int>(positions.size()) == num_sources + 1);
    greys.reserve(positions.size());
    for (int p : positions) {
      const Frame& f = frames[p];
      greys.push_back(ToGrey(f.color, width, height));
      views.push_back({&greys.back(), f.color_camera.Scaled(width, height), f.world_from_camera});
    }
  }
};

void BM_PlaneSweep(benchmark::State& state) {
  static Fixture fixture2(270, 180, 2), fixture4(270, 180, 4);
  const Fixture& fixture = state.range(3) == 2 ? fixture2 : fixture4;
  PlaneSweepOptions o;
  o.num_planes = static_cast<int>(state.range(1));
  o.cost = state.range(2) == 0 ? "zncc" : "census";
  o.sgm_paths = static_cast<int>(state.range(4));
  ThreadPool pool(static_cast<int>(state.range(0)));
  PlaneSweepStereo sweep(o, &pool);
  DepthImage depth;
  Image<float> confidence;
  const std::vector<StereoView> sources(fixture.views.begin() + 1, fixture.views.end());
  for (auto _ : state) {
    HM_CHECK(sweep.Compute(fixture.views[0], sources, &depth, &confidence).ok());
    benchmark::DoNotOptimize(depth.data());
  }
  state.counters["valid"] = static_cast<double>(CountValid(depth)) / depth.size();
}
// The whole estimator (keyframes, both sweeps, the geometric check) per frame: frames 0-29 of
// the subset warm it (keyframes, the floor found), then each iteration estimates the next of
// frames 30-39 in turn. Arguments: threads; 0 = the defaults, 1 = the fronto-parallel sweep
// alone (no floor planes, no geometric check).
void BM_DepthEstimator(benchmark::State& state) {
  static const std::vector<Frame> frames = [] {
    auto source = OpenSequence(std::string(HYBRIDMAP_SOURCE_DIR) + "/data/hololens-000-subset");
    HM_CHECK(source.ok()) << source.status().ToString();
    std::vector<Frame> out;
    for (int p = 0; p < 40; ++p) out.push_back(*(*source)->Read(p));
    return out;
  }();
  DepthEstimatorOptions o;
  if (state.range(1) == 1) {
    o.floor_planes = 0;
    o.geometric_views = 0;
  }
  ThreadPool pool(static_cast<int>(state.range(0)));
  auto estimator = MakeDepthEstimator(o, &pool);
  HM_CHECK(estimator.ok()) << estimator.status().ToString();
  for (int p = 0; p < 30; ++p) HM_CHECK((*estimator)->Estimate(frames[p]).ok());
  int next = 30, estimated = 0;
  for (auto _ : state) {
    auto e = (*estimator)->Estimate(frames[next]);
    HM_CHECK(e.ok());
    estimated += e->has_value();
    next = next == 39 ? 30 : next + 1;
  }
  state.counters["estimated"] = static_cast<double>(estimated) / state.iterations();
}
BENCHMARK(BM_DepthEstimator)
    ->Args({2, 0})
    ->Args({2, 1})
    ->Args({1, 0})
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime()
    ->MeasureProcessCPUTime();

BENCHMARK(BM_PlaneSweep)
    ->Args({1, 64, 0, 4, 4})
    ->Args({2, 64, 0, 4, 4})
    ->Args({2, 64, 0, 4, 8})
    ->Args({1, 64, 0, 2, 4})
    ->Args({2, 64, 0, 2, 4})
    ->Args({2, 128, 0, 2, 4})
    ->Args({1, 64, 1, 4, 4})
    ->Args({2, 64, 1, 4, 4})
    ->MeasureProcessCPUTime()         // "CPU" = all threads together: the wall time on free cores
    ->Unit(benchmark::kMillisecond);  // is at least CPU / threads

/// SGBM needs a sideways pair (the HoloLens pairs are mostly forward motion: not ready), so it
/// runs on a synthetic one at the same size: 20 cm to the side in the textured room.
void BM_Sgbm(benchmark::State& state) {
  const testing::TexturedScene scene = testing::DefaultTexturedScene();
  const PinholeCamera cam = testing::TestCamera(270, 180);
  const Eigen::Vector3d target(0, 1, 0.8);
  const Frame a =
      testing::RenderTexturedFrame(scene, cam, testing::LookAt({0, -1.8, 1.3}, target), 0);
  const Frame b =
      testing::RenderTexturedFrame(scene, cam, testing::LookAt({0.2, -1.8, 1.3}, target), 1);
  const GreyImage ga = ToGrey(a.color, 270, 180), gb = ToGrey(b.color, 270, 180);
  const StereoView va{&ga, cam, a.world_from_camera}, vb{&gb, cam, b.world_from_camera};
  SgbmStereo sgbm{SgbmOptions()};
  for (auto _ : state) {
    auto d = sgbm.Compute(va, vb);
    HM_CHECK(d.ok() && d->has_value());
    benchmark::DoNotOptimize(d);
  }
}
BENCHMARK(BM_Sgbm)->Unit(benchmark::kMillisecond);

void BM_PostProcess(benchmark::State& state) {
  static Fixture fixture(270, 180, 4);
  PlaneSweepStereo sweep(PlaneSweepOptions(), nullptr);
  DepthImage depth;
  Image<float> confidence;
  const std::vector<StereoView> sources(fixture.views.begin() + 1, fixture.views.end());
  HM_CHECK(sweep.Compute(fixture.views[0], sources, &depth, &confidence).ok());
  DepthPostProcessor post{PostProcessOptions()};
  for (auto _ : state) {
    DepthImage d = depth;
    HM_CHECK(post.Process(fixture.views[0].world_from_camera, fixture.views[0].camera, &d).ok());
    benchmark::DoNotOptimize(d.data());
  }
}
BENCHMARK(BM_PostProcess)->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace hybridmap
