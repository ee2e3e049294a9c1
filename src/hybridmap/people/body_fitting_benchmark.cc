// Time per skeleton of body fitting (the paper's three steps and the skinning of the MPFB2
// body, 14k vertices) and of the body-silhouette mask (fitting + rasterising its 28k
// triangles), beside the bounding-volume mask, for one person 3 m in front of a 640x480 camera.
//   build/bench/body_fitting_benchmark --benchmark_min_time=1
#include <benchmark/benchmark.h>

#include "hybridmap/people/body_fitting.h"
#include "hybridmap/people/body_silhouette_masker.h"
#include "hybridmap/people/people_masker.h"

namespace hybridmap::people {
namespace {

struct Scene {
  BodyFitter fitter;
  Skeleton coco17, smpl24;
  Frame frame;
};

const Scene& GetScene() {
  static const Scene scene = [] {
    auto fitter = BodyFitter::Create(BodyFittingOptions());
    HM_CHECK(fitter.ok()) << fitter.status().ToString();
    BodyPose pose = fitter->RestPose();
    // Facing the camera (camera frame = world frame), arms and a leg moved.
    pose.local_rotations[0] = Eigen::Quaterniond(Eigen::AngleAxisd(M_PI, Eigen::Vector3d::UnitX()));
    pose.root_world = Eigen::Vector3d(0.0, 0.0, 3.0);
    const BodyModel& m = fitter->model();
    pose.local_rotations[static_cast<size_t>(m.smpl24[16].joint)] =
        Eigen::Quaterniond(Eigen::AngleAxisd(0.6, Eigen::Vector3d::UnitX()));
    pose.local_rotations[static_cast<size_t>(m.smpl24[4].joint)] =
        Eigen::Quaterniond(Eigen::AngleAxisd(0.5, Eigen::Vector3d::UnitX()));
    const FittedBody body = fitter->Pose(pose);
    Frame frame;
    frame.color_camera = {640, 480, 500.0, 500.0, 319.5, 239.5};
    return Scene{*fitter, *fitter->Keypoints(body, KeypointSetId::kCoco17),
                 *fitter->Keypoints(body, KeypointSetId::kSmpl24), frame};
  }();
  return scene;
}

void BM_FitBody(benchmark::State& state, KeypointSetId set) {
  const Scene& s = GetScene();
  const Skeleton& skeleton = set == KeypointSetId::kCoco17 ? s.coco17 : s.smpl24;
  for (auto _ : state) {
    auto body = s.fitter.Fit(skeleton);
    benchmark::DoNotOptimize(body->vertices_world.data());
  }
}
BENCHMARK_CAPTURE(BM_FitBody, coco17, KeypointSetId::kCoco17)->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_FitBody, smpl24, KeypointSetId::kSmpl24)->Unit(benchmark::kMillisecond);

void BM_BodySilhouetteMask(benchmark::State& state) {
  const Scene& s = GetScene();
  const BodySilhouetteMasker masker(s.fitter, BodySilhouetteOptions());
  for (auto _ : state) {
    auto mask = masker.MakeMask(s.frame, {s.coco17});
    benchmark::DoNotOptimize(mask->data());
  }
}
BENCHMARK(BM_BodySilhouetteMask)->Unit(benchmark::kMillisecond);

void BM_BoundingVolumeMask(benchmark::State& state) {
  const Scene& s = GetScene();
  const BoundingVolumeMasker masker{BoundingVolumeOptions()};
  for (auto _ : state) {
    auto mask = masker.MakeMask(s.frame, {s.coco17});
    benchmark::DoNotOptimize(mask->data());
  }
}
BENCHMARK(BM_BoundingVolumeMask)->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace hybridmap::people
