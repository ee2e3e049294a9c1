// Body fitting and the body-silhouette masker on the simulator's walking people: fitting the
// MPFB2 body to the ground-truth SMPL-24 / COCO-17 keypoints of sim::Person walking poses
// (joint-position error), and people masks of simulated frames from the ground-truth skeletons
// against the ground-truth masks (coverage ratio, IoU), beside the bounding-volume masker.

#include "hybridmap/people/body_fitting.h"

#include <gtest/gtest.h>

#include <random>

#include "hybridmap/eval/mask_metrics.h"
#include "hybridmap/people/body_silhouette_masker.h"
#include "hybridmap/people/people_masker.h"
#include "hybridmap/sim/body.h"
#include "hybridmap/sim/bvh.h"
#include "hybridmap/sim/simulator.h"
#include "skeleton_testing.h"

namespace hybridmap {
namespace {

const std::filesystem::path kData = std::filesystem::path(HYBRIDMAP_SOURCE_DIR) / "data";

using testing::ToSkeleton;

TEST(BodyFittingWalkTest, FitsTheSimulatedWalkers) {
  auto model = LoadMpfb2BodyModel(kData / "body-model");
  ASSERT_TRUE(model.ok()) << model.status().ToString();
  auto shared = std::make_shared<const BodyModel>(std::move(*model));
  auto fitter = people::BodyFitter::Create(shared, people::BodyFittingOptions());
  ASSERT_TRUE(fitter.ok()) << fitter.status().ToString();
  std::mt19937_64 rng(21);
  double smpl_mean = 0, coco_mean = 0, smpl_worst = 0, coco_worst = 0, coco_limbs = 0;
  int poses = 0;
  for (const char* clip_name : {"scaled_131_01.bvh", "scaled_131_02.bvh"}) {
    auto clip = sim::ReadBvh(kData / "cmu-mocap" / clip_name);
    ASSERT_TRUE(clip.ok()) << clip.status().ToString();
    auto walk = sim::FindWalkCycle(*clip);
    ASSERT_TRUE(walk.ok());
    for (int person = 0; person < 3; ++person) {
      const sim::Person walker(*shared, sim::RandomShape(rng), sim::Appearance{}, *walk);
      for (double t = 0.0; t < 3.0; t += 0.25) {
        sim::PosedBody truth;
        walker.Pose(t, Eigen::Vector2d(1.0 + person, 2.0), 0.7 * person + t, &truth);
        auto smpl = fitter->Fit(ToSkeleton(people::KeypointSetId::kSmpl24, truth.smpl24));
        auto coco = fitter->Fit(ToSkeleton(people::KeypointSetId::kCoco17, truth.coco17));
        ASSERT_TRUE(smpl.ok() && coco.ok());
        double e_smpl = 0, e_coco = 0;
        for (size_t k = 0; k < truth.smpl24.size(); ++k) {
          e_smpl += (smpl->smpl24_world[k] - truth.smpl24[k]).norm() / 24.0;
          e_coco += (coco->smpl24_world[k] - truth.smpl24[k]).norm() / 24.0;
        }
        // The joints COCO-17 observes: hips, knees, ankles, shoulders, elbows, wrists.
        for (size_t k : {1, 2, 4, 5, 7, 8, 16, 17, 18, 19, 20, 21})
          coco_limbs += (coco->smpl24_world[k] - truth.smpl24[k]).norm() / 12.0;
        smpl_mean += e_smpl;
        coco_mean += e_coco;
        smpl_worst = std::max(smpl_worst, e_smpl);
        coco_worst = std::max(coco_worst, e_coco);
        ++poses;
      }
    }
  }
  smpl_mean /= poses;
  coco_mean /= poses;
  coco_limbs /= poses;
  std::printf(
      "fitting %d walking poses of 6 simulated people (SMPL-24 joint error, mean / worst "
      "pose): from SMPL-24 %.1f / %.1f mm, from COCO-17 %.1f / %.1f mm (its observed "
      "joints %.1f mm)\n",
      poses, 1e3 * smpl_mean, 1e3 * smpl_worst, 1e3 * coco_mean, 1e3 * coco_worst,
      1e3 * coco_limbs);
  RecordProperty("smpl24_mean_mm", std::to_string(1e3 * smpl_mean));
  RecordProperty("coco17_mean_mm", std::to_string(1e3 * coco_mean));
  // SMPL-24 names every joint the simulator moves (its shape targets for gender and weight,
  // which the fit does not model, change the joints by millimetres): measured 0.3 mm.
  EXPECT_LT(smpl_mean, 0.01);
  // COCO-17 has no spine, neck or head keypoints, and cannot tell a longer torso from raised
  // collars (the simulator's CMU collars sit higher than the rig's): the spine, neck and head
  // miss by 5-10 cm, the observed joints by about 1 cm; measured 38 mm mean, 10 mm observed.
  EXPECT_LT(coco_mean, 0.05);
  EXPECT_LT(coco_limbs, 0.02);
}

TEST(BodySilhouetteSimTest, SilhouettesOfTrueSkeletonsAgainstTheTrueMasks) {
  sim::SimOptions o;
  o.seed = 1;
  o.frames = 40;
  o.people = 3;
  o.width = 240;
  o.height = 180;
  o.body_model_dir = (kData / "body-model").string();
  o.mocap_dir = (kData / "cmu-mocap").string();
  auto simulator = sim::Simulator::Create(o);
  ASSERT_TRUE(simulator.ok()) << simulator.status().ToString();
  auto fitter = people::BodyFitter::Create(people::BodyFittingOptions());
  ASSERT_TRUE(fitter.ok()) << fitter.status().ToString();
  people::BodySilhouetteOptions dilated_options;
  dilated_options.dilation_px = 2;
  const people::BodySilhouetteMasker silhouettes(*fitter, people::BodySilhouetteOptions());
  const people::BodySilhouetteMasker dilated(*fitter, dilated_options);
  const people::BoundingVolumeMasker volumes{people::BoundingVolumeOptions()};
  struct Run {
    const char* name;
    const people::PeopleMasker* masker;
    people::KeypointSetId set;
    MaskMetricsAccumulator metrics;
  };
  Run runs[] = {{"body silhouettes, COCO-17", &silhouettes, people::KeypointSetId::kCoco17, {}},
                {"body silhouettes, SMPL-24", &silhouettes, people::KeypointSetId::kSmpl24, {}},
                {"body silhouettes + 2 px, COCO-17", &dilated, people::KeypointSetId::kCoco17, {}},
                {"bounding volumes, COCO-17", &volumes, people::KeypointSetId::kCoco17, {}}};
  for (int i = 0; i < (*simulator)->frame_count(); ++i) {
    sim::SimFrame f;
    ASSERT_TRUE((*simulator)->Render(i, &f).ok());
    Frame frame;
    frame.color_camera = (*simulator)->camera();
    frame.world_from_camera = f.world_from_camera;
    size_t truth_pixels = 0;
    for (size_t p = 0; p < f.people_mask.size(); ++p) truth_pixels += f.people_mask.data()[p] != 0;
    if (truth_pixels < 50) continue;  // nobody (or only a sliver) in view
    for (Run& run : runs) {
      std::vector<people::Skeleton> skeletons;
      for (const sim::PersonTruth& p : f.people) {
        skeletons.push_back(run.set == people::KeypointSetId::kCoco17
                                ? ToSkeleton(run.set, p.coco17)
                                : ToSkeleton(run.set, p.smpl24));
      }
      auto mask = run.masker->MakeMask(frame, skeletons);
      ASSERT_TRUE(mask.ok()) << mask.status().ToString();
      auto m = CompareMasks(*mask, f.people_mask);
      ASSERT_TRUE(m.ok());
      run.metrics.Add(*m);
    }
  }
  ASSERT_GT(runs[0].metrics.frames(), 10u);
  for (const Run& run : runs) {
    const MaskMetrics m = run.metrics.Mean();
    std::printf("%-34s %zu frames: coverage %.3f, IoU %.3f, F1 %.3f, precision %.3f\n", run.name,
                run.metrics.frames(), m.coverage, m.iou, m.f1, m.precision);
  }
  const MaskMetrics coco = runs[0].metrics.Mean(), smpl = runs[1].metrics.Mean(),
                    grown = runs[2].metrics.Mean(), bv = runs[3].metrics.Mean();
  RecordProperty("silhouette_coco17_iou", std::to_string(coco.iou));
  RecordProperty("bounding_volume_iou", std::to_string(bv.iou));
  // Measured: SMPL-24 IoU 0.929, coverage 0.940; COCO-17 0.900, 0.930; dilated 2 px coverage
  // 0.998 (the rasterised outline misses the silhouette's edge pixels).
  EXPECT_GT(smpl.iou, 0.88);
  EXPECT_GT(smpl.coverage, 0.9);
  EXPECT_GT(coco.iou, 0.85);
  EXPECT_GT(coco.coverage, 0.88);
  EXPECT_GT(grown.coverage, 0.98);
  // Far tighter than the bounding volumes, which cover more but by a wide margin.
  EXPECT_GT(coco.iou, bv.iou + 0.2);
  EXPECT_GT(bv.coverage, coco.coverage);
}

}  // namespace
}  // namespace hybridmap
