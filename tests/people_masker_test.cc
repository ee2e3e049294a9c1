// The bounding-volume people masker on a synthetic populated sequence, with the ground-truth
// COCO-17 skeletons: coverage ratio and IoU against the ground-truth people masks (the paper's
// Table III protocol: per frame, averaged).

#include "hybridmap/people/people_masker.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>

#include "hybridmap/eval/mask_metrics.h"
#include "hybridmap/io/sequence.h"
#include "hybridmap/sim/simulator.h"

namespace hybridmap {
namespace {

namespace fs = std::filesystem;

TEST(PeopleMaskerTest, BoundingVolumesOfTrueSkeletonsCoverThePeople) {
  const fs::path root =
      fs::temp_directory_path() / ("hybridmap_people_masker_test_" + std::to_string(getpid()));
  fs::remove_all(root);
  sim::SimOptions sim;
  sim.frames = 30;
  sim.people = 3;
  sim.width = 240;
  sim.height = 180;
  sim.body_model_dir = std::string(HYBRIDMAP_SOURCE_DIR) + "/data/body-model";
  sim.mocap_dir = std::string(HYBRIDMAP_SOURCE_DIR) + "/data/cmu-mocap";
  ASSERT_TRUE(sim::WriteSimSequence(sim, root).ok());
  auto source = OpenSequence(root);
  ASSERT_TRUE(source.ok()) << source.status().ToString();
  std::ifstream file(root / "skeletons.json");
  const nlohmann::json truth = nlohmann::json::parse(file);

  people::BoundingVolumeMasker masker{people::BoundingVolumeOptions()};
  MaskMetricsAccumulator all;
  size_t frames_with_people = 0;
  for (int i = 0; i < (*source)->size(); ++i) {
    auto frame = (*source)->Read(i);
    ASSERT_TRUE(frame.ok());
    ASSERT_TRUE(frame->people_mask.has_value());
    std::vector<people::Skeleton> skeletons;
    for (const auto& p : truth["frames"][i]["people"]) {
      people::Skeleton s;
      s.keypoint_set = people::KeypointSetId::kCoco17;
      for (const auto& q : p["coco17"])
        s.points_world.emplace_back(q[0].get<double>(), q[1].get<double>(), q[2].get<double>());
      s.scores.assign(s.points_world.size(), 1.0f);
      skeletons.push_back(std::move(s));
    }
    auto mask = masker.MakeMask(*frame, skeletons);
    ASSERT_TRUE(mask.ok()) << mask.status().ToString();
    auto m = CompareMasks(*mask, *frame->people_mask);
    ASSERT_TRUE(m.ok());
    if (m->truth_pixels < 50) continue;  // nobody (or only a sliver) in view
    ++frames_with_people;
    all.Add(*m);
  }
  ASSERT_GT(frames_with_people, 10u);
  const MaskMetrics mean = all.Mean();
  std::printf("bounding volumes of true skeletons, %zu frames: coverage %.3f, IoU %.3f, F1 %.3f\n",
              frames_with_people, mean.coverage, mean.iou, mean.f1);
  RecordProperty("coverage", std::to_string(mean.coverage));
  RecordProperty("iou", std::to_string(mean.iou));
  EXPECT_GT(mean.coverage, 0.95);
  EXPECT_GT(mean.iou, 0.35);
  fs::remove_all(root);
}

}  // namespace
}  // namespace hybridmap
