// End to end: keyframe multi-view stereo and post-processing on the embedded real HoloLens
// subset and on a synthetic textured room, scored against ground truth depth, and the TSDF
// fused from the estimates against the one fused from the true depth.

#include "hybridmap/depth/depth_estimator.h"

#include <gtest/gtest.h>

#include "hybridmap/depth/depth_metrics.h"
#include "hybridmap/depth/postprocess.h"
#include "hybridmap/depth/textured_scene_testing.h"
#include "hybridmap/eval/reconstruction.h"
#include "hybridmap/io/sequence.h"
#include "hybridmap/mapping/tsdf.h"

namespace hybridmap {
namespace {

struct Scores {
  DepthMetrics raw, post;
  int estimates = 0;
};

/// `count` frames of the default textured room seen from eye(i) looking at target(i).
template <typename Eye, typename Target>
std::vector<Frame> RoomFrames(int count, Eye eye, Target target) {
  const testing::TexturedScene scene = testing::DefaultTexturedScene();
  const PinholeCamera cam = testing::TestCamera();
  std::vector<Frame> frames;
  for (int i = 0; i < count; ++i) {
    frames.push_back(
        testing::RenderTexturedFrame(scene, cam, testing::LookAt(eye(i), target(i)), i));
  }
  return frames;
}

/// The path of the synthetic tests: sideways along the room, turning slowly.
std::vector<Frame> SidewaysRoomFrames(int count) {
  return RoomFrames(
      count, [](int i) { return Eigen::Vector3d(-0.5 + 0.07 * i, -1.8 + 0.02 * i, 1.3); },
      [](int i) { return Eigen::Vector3d(std::sin(0.05 * i - 0.4), 1.0, 0.8); });
}

/// Runs the estimator over `frames`, post-processes, scores both against the frames' depth and
/// fuses estimated and true depth into `estimated` and `truth` (either may be null).
Scores RunPipeline(const std::vector<Frame>& frames, const DepthEstimatorOptions& options,
                   const PostProcessOptions& post, TsdfVolume* estimated, TsdfVolume* truth) {
  ThreadPool pool(2);
  auto estimator = MakeDepthEstimator(options, &pool);
  EXPECT_TRUE(estimator.ok()) << estimator.status().ToString();
  DepthPostProcessor processor(post);
  DepthMetricsAccumulator raw, processed;
  Scores s;
  for (const Frame& f : frames) {
    auto e = (*estimator)->Estimate(f);
    EXPECT_TRUE(e.ok()) << e.status().ToString();
    if (truth != nullptr) {
      MapInput in{&*f.depth, f.depth_camera, nullptr, {}, f.world_from_camera};
      EXPECT_TRUE(truth->Integrate(in).ok());
    }
    if (!e->has_value()) continue;
    ++s.estimates;
    DepthEstimate& est = **e;
    raw.Add(est.depth, *f.depth);
    auto kept = processor.Process(f.world_from_camera, est.camera, &est.depth);
    EXPECT_TRUE(kept.ok());
    processed.Add(est.depth, *f.depth);
    if (estimated != nullptr && *kept) {
      MapInput in{&est.depth, est.camera, nullptr, {}, f.world_from_camera};
      EXPECT_TRUE(estimated->Integrate(in).ok());
    }
  }
  s.raw = raw.Total();
  s.post = processed.Total();
  return s;
}

TEST(DepthEstimatorTest, HololensSubsetDepthQuality) {
  auto source = OpenSequence(std::string(HYBRIDMAP_SOURCE_DIR) + "/data/hololens-000-subset");
  ASSERT_TRUE(source.ok()) << source.status().ToString();
  std::vector<Frame> frames;
  for (int i = 0; i < (*source)->size(); ++i) frames.push_back(*(*source)->Read(i));
  const Scores s =
      RunPipeline(frames, DepthEstimatorOptions(), PostProcessOptions(), nullptr, nullptr);
  EXPECT_GE(s.estimates, 35);
  RecordProperty("raw_abs_rel", std::to_string(s.raw.abs_rel));
  RecordProperty("post_abs_rel", std::to_string(s.post.abs_rel));
  std::printf("hololens subset: raw abs-rel %.3f valid %.2f; post abs-rel %.3f valid %.2f\n",
              s.raw.abs_rel, s.raw.valid_fraction, s.post.abs_rel, s.post.valid_fraction);
  EXPECT_LT(s.raw.abs_rel, 0.09);
  EXPECT_GT(s.raw.valid_fraction, 0.5);
  EXPECT_LT(s.post.abs_rel, 0.06);
  EXPECT_GT(s.post.valid_fraction, 0.25);
}

TEST(DepthEstimatorTest, SyntheticRoomDepthAndReconstruction) {
  const std::vector<Frame> frames = SidewaysRoomFrames(16);
  TsdfOptions tsdf;
  tsdf.voxel_size_m = 0.025;
  tsdf.truncation_voxels = 4;
  TsdfVolume estimated(tsdf, nullptr), truth(tsdf, nullptr);
  const Scores s =
      RunPipeline(frames, DepthEstimatorOptions(), PostProcessOptions(), &estimated, &truth);
  std::printf("synthetic: raw abs-rel %.3f valid %.2f; post abs-rel %.3f valid %.2f\n",
              s.raw.abs_rel, s.raw.valid_fraction, s.post.abs_rel, s.post.valid_fraction);
  EXPECT_GE(s.estimates, 14);
  EXPECT_LT(s.post.abs_rel, 0.05);
  EXPECT_GE(s.post.valid_fraction, 0.5);
  PointCloud est_cloud, true_cloud;
  est_cloud.points = estimated.ExtractMesh().vertices;
  true_cloud.points = truth.ExtractMesh().vertices;
  auto eval = EvaluateReconstruction(true_cloud, est_cloud);
  ASSERT_TRUE(eval.ok()) << eval.status().ToString();
  std::printf("synthetic reconstruction: accuracy %.4f m (median %.4f), completeness %.4f m\n",
              eval->accuracy.mean_m, eval->accuracy.median_m, eval->completeness.mean_m);
  EXPECT_LT(eval->accuracy.mean_m, 0.08);
  EXPECT_LT(eval->accuracy.median_m, 0.03);
  EXPECT_LT(eval->completeness.mean_m, 0.08);
}

TEST(DepthEstimatorTest, GeometricConsistencyWithKeyframeDepths) {
  const std::vector<Frame> frames = SidewaysRoomFrames(12);
  DepthEstimatorOptions plain;  // the check alone: no floor planes
  plain.geometric_views = 0;
  plain.floor_planes = 0;
  DepthEstimatorOptions checked = plain;
  checked.geometric_views = 4;
  checked.geometric_max_relative_difference = 0.03;
  const PostProcessOptions none = PostProcessOptions::None();
  const Scores a = RunPipeline(frames, plain, none, nullptr, nullptr);
  const Scores b = RunPipeline(frames, checked, none, nullptr, nullptr);
  std::printf("geometric check: abs-rel %.4f -> %.4f, valid %.3f -> %.3f\n", a.raw.abs_rel,
              b.raw.abs_rel, a.raw.valid_fraction, b.raw.valid_fraction);
  EXPECT_EQ(a.estimates, b.estimates);
  EXPECT_LT(b.raw.valid_fraction, a.raw.valid_fraction) << "the check removes some pixels";
  EXPECT_GT(b.raw.valid_fraction, 0.8 * a.raw.valid_fraction) << "but keeps most";
  EXPECT_LE(b.raw.abs_rel, a.raw.abs_rel);
  checked.geometric_min_consistent = 0;
  EXPECT_FALSE(checked.Validate().ok());
}

TEST(DepthEstimatorTest, FloorPlanesHelpTheFloorSeenAtAGrazingAngle) {
  // A camera low over the textured room's floor (z = 0, z up), looking across it.
  const std::vector<Frame> frames = RoomFrames(
      12, [](int i) { return Eigen::Vector3d(-0.4 + 0.06 * i, -1.9, 0.45); },
      [](int i) { return Eigen::Vector3d(0.2 * std::sin(0.1 * i), 1.0, 0.2); });
  DepthEstimatorOptions plain;  // the floor planes alone: no geometric check
  plain.geometric_views = 0;
  plain.floor_planes = 0;
  DepthEstimatorOptions floor = plain;
  floor.floor_planes = 32;
  floor.floor_up = "z";
  floor.floor_height = "given";
  floor.floor_min_height_m = -0.1;
  floor.floor_max_height_m = 0.9;
  const PostProcessOptions none = PostProcessOptions::None();
  const Scores a = RunPipeline(frames, plain, none, nullptr, nullptr);
  const Scores b = RunPipeline(frames, floor, none, nullptr, nullptr);
  std::printf("floor planes: abs-rel %.4f -> %.4f, valid %.3f -> %.3f\n", a.raw.abs_rel,
              b.raw.abs_rel, a.raw.valid_fraction, b.raw.valid_fraction);
  EXPECT_EQ(a.estimates, b.estimates);
  EXPECT_GT(b.raw.valid_fraction, a.raw.valid_fraction + 0.01) << "more of the floor matched";
  EXPECT_LE(b.raw.abs_rel, a.raw.abs_rel + 0.002);
  // The up axis from the poses and the floor from the sweep's own depth: as good as given.
  DepthEstimatorOptions automatic = floor;
  automatic.floor_up = "auto";
  automatic.floor_height = "auto";
  automatic.floor_min_height_m = -0.1;  // from the floor found
  const Scores c = RunPipeline(frames, automatic, none, nullptr, nullptr);
  std::printf("floor planes found: abs-rel %.4f, valid %.3f\n", c.raw.abs_rel,
              c.raw.valid_fraction);
  EXPECT_GT(c.raw.valid_fraction, a.raw.valid_fraction + 0.01);
  EXPECT_LE(c.raw.abs_rel, a.raw.abs_rel + 0.002);
  automatic.floor_height = "measured";
  EXPECT_NE(automatic.Validate().message().find("floor_height"), std::string::npos);
  floor.floor_up = "up";
  EXPECT_NE(floor.Validate().message().find("floor_up"), std::string::npos);
  floor.floor_up = "-y";
  EXPECT_TRUE(floor.Validate().ok());
  floor.floor_max_height_m = -0.5;
  EXPECT_NE(floor.Validate().message().find("floor_min_height_m"), std::string::npos);
  floor = plain;
  floor.floor_planes = 2;
  EXPECT_NE(floor.Validate().message().find("floor_planes"), std::string::npos);
}

TEST(DepthEstimatorTest, SnapToAxisAndFloorFinder) {
  EXPECT_EQ(SnapToAxis({0.37, 0.92, -0.1}, 30), Eigen::Vector3d(0, 1, 0));  // 23 degrees off y
  EXPECT_EQ(SnapToAxis({0, 0, -2}, 30), Eigen::Vector3d(0, 0, -1));
  const Eigen::Vector3d tilted = SnapToAxis({1, 1, 0}, 30);  // 45 degrees from both: kept
  EXPECT_NEAR(tilted.x(), std::sqrt(0.5), 1e-12);
  EXPECT_NEAR(tilted.norm(), 1.0, 1e-12);

  // A camera 1.5 m above a floor at z = 0.3 (z up), looking 40 degrees down at it, with a wall
  // and a lower noise layer; the floor is the lowest strong peak.
  const PinholeCamera cam{160, 120, 100, 100, 79.5, 59.5};
  const double pitch = 40 * M_PI / 180;
  Eigen::Matrix3d r;  // camera x right, y down, z forward; world z up
  r.col(0) = Eigen::Vector3d(1, 0, 0);
  r.col(2) = Eigen::Vector3d(0, std::cos(pitch), -std::sin(pitch));
  r.col(1) = r.col(2).cross(r.col(0));
  const Rigid3d pose(Eigen::Quaterniond(r), Eigen::Vector3d(0, 0, 1.8));
  DepthImage depth(160, 120);
  Image<float> confidence(160, 120, 0.9f);
  for (int y = 0; y < 120; ++y) {
    for (int x = 0; x < 160; ++x) {
      const Eigen::Vector3d ray = r * Eigen::Vector3d((x - 79.5) / 100, (y - 59.5) / 100, 1);
      // The floor plane z = 0.3, or a wall at world y = 2.5 where it is nearer.
      const double t_floor = ray.z() < 0 ? (0.3 - 1.8) / ray.z() : 1e9;
      const double t_wall = ray.y() > 0 ? 2.5 / ray.y() : 1e9;
      const double t = std::min(t_floor, t_wall);
      depth(x, y) = t < 20 ? static_cast<float>(t) : 0.0f;  // depth = t (the ray has z = 1)
    }
  }
  FloorFinder finder;
  EXPECT_FALSE(finder.Floor().has_value());
  finder.Add(depth, confidence, cam, pose, Eigen::Vector3d::UnitZ());
  EXPECT_FALSE(finder.Floor().has_value()) << "1200 points are too few";
  finder.Add(depth, confidence, cam, pose, Eigen::Vector3d::UnitZ());
  ASSERT_TRUE(finder.Floor().has_value());
  EXPECT_NEAR(*finder.Floor(), 0.3, 0.03);
  // A few stray points far below do not move it.
  DepthImage stray(160, 120);
  for (int x = 0; x < 160; x += 4) stray(x, 60) = 6.0f;
  finder.Add(stray, confidence, cam, pose, Eigen::Vector3d::UnitZ());
  EXPECT_NEAR(*finder.Floor(), 0.3, 0.03);
  // Unconfident points are not counted; another up axis starts afresh.
  finder.Add(depth, Image<float>(160, 120, 0.1f), cam, pose, Eigen::Vector3d::UnitY());
  EXPECT_FALSE(finder.Floor().has_value());
}

TEST(DepthEstimatorTest, FactoryAndNotReady) {
  DepthEstimatorOptions o;
  o.type = "learned";
  EXPECT_NE(MakeDepthEstimator(o, nullptr).status().message().find("mvs.type"), std::string::npos);
  o.type = "plane_sweep";
  auto e = MakeDepthEstimator(o, nullptr);
  ASSERT_TRUE(e.ok());
  const PinholeCamera cam = testing::TestCamera(90, 60);
  const Frame f = testing::RenderTexturedFrame(testing::DefaultTexturedScene(), cam,
                                               testing::LookAt({0, -1.8, 1.3}, {0, 1, 1}), 0);
  auto r = (*e)->Estimate(f);
  ASSERT_TRUE(r.ok());
  EXPECT_FALSE(r->has_value()) << "the first frame has no keyframe to match";
  r = (*e)->Estimate(f);
  ASSERT_TRUE(r.ok());
  EXPECT_FALSE(r->has_value()) << "no baseline to the only keyframe";
  o.type = "sensor";
  auto sensor = MakeDepthEstimator(o, nullptr);
  ASSERT_TRUE(sensor.ok());
  r = (*sensor)->Estimate(f);
  ASSERT_TRUE(r.ok() && r->has_value());
  EXPECT_EQ((*r)->depth, *f.depth);
}

}  // namespace
}  // namespace hybridmap
