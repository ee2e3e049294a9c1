// The body plausibility check (people/body_plausibility.h) on the simulator's true skeletons:
// every walking pose of many randomly shaped walkers passes, as COCO-17 and as SMPL-24, with
// and without the up axis; and `run` with the ground-truth detector counts the skeletons it
// gives no body (metrics.json "bodies_rejected"), none of the true ones for their geometry,
// most of the same skeletons with 15 cm of noise, while every skeleton is still published.

#include "hybridmap/people/body_plausibility.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <random>

#include "hybridmap/io/body_model.h"
#include "hybridmap/server/offline_run.h"
#include "hybridmap/sim/body.h"
#include "hybridmap/sim/bvh.h"
#include "hybridmap/sim/simulator.h"
#include "skeleton_testing.h"

namespace hybridmap {
namespace {

namespace fs = std::filesystem;
const fs::path kData = fs::path(HYBRIDMAP_SOURCE_DIR) / "data";

using testing::ToSkeleton;

TEST(BodyPlausibilitySimTest, TrueWalkersArePlausible) {
  auto model = LoadMpfb2BodyModel(kData / "body-model");
  ASSERT_TRUE(model.ok()) << model.status().ToString();
  std::mt19937_64 rng(7);
  const people::BodyPlausibilityOptions options;
  const Eigen::Vector3d up = Eigen::Vector3d::UnitZ();
  int checked = 0, failed = 0;
  for (const char* clip_name : {"scaled_131_01.bvh", "scaled_131_02.bvh"}) {
    auto clip = sim::ReadBvh(kData / "cmu-mocap" / clip_name);
    ASSERT_TRUE(clip.ok()) << clip.status().ToString();
    auto walk = sim::FindWalkCycle(*clip);
    ASSERT_TRUE(walk.ok());
    for (int person = 0; person < 10; ++person) {
      const sim::Person walker(*model, sim::RandomShape(rng), sim::Appearance{}, *walk);
      for (double t = 0.0; t < 3.0; t += 1.0 / 30.0) {
        sim::PosedBody truth;
        walker.Pose(t, Eigen::Vector2d(1.0 + person, 2.0), 0.7 * person + t, &truth);
        for (const people::Skeleton& s :
             {ToSkeleton(people::KeypointSetId::kCoco17, truth.coco17),
              ToSkeleton(people::KeypointSetId::kSmpl24, truth.smpl24)}) {
          for (const std::optional<Eigen::Vector3d>& axis :
               {std::optional<Eigen::Vector3d>(up), std::optional<Eigen::Vector3d>()}) {
            const people::PlausibilityResult r =
                people::CheckBodyPlausibility(s, options, 0.0, axis);
            ++checked;
            if (!r.plausible()) {
              ++failed;
              ADD_FAILURE() << clip_name << " person " << person << " t " << t << " "
                            << people::GetKeypointSet(s.keypoint_set).name << ": "
                            << people::ImplausibilityName(r.reason) << ": " << r.detail;
            }
          }
        }
      }
    }
  }
  std::printf("body plausibility: %d of %d true walker skeletons pass\n", checked - failed,
              checked);
  EXPECT_GT(checked, 4000);
  EXPECT_EQ(failed, 0);
}

TEST(BodyPlausibilitySimTest, RunCountsTheSkeletonsWithoutABody) {
  const fs::path root =
      fs::temp_directory_path() / ("hybridmap_body_plausibility_test_" + std::to_string(getpid()));
  fs::remove_all(root);
  sim::SimOptions sim;
  sim.frames = 24;
  sim.people = 2;
  sim.width = 240;
  sim.height = 180;
  sim.trajectory = "orbit";
  sim.body_model_dir = (kData / "body-model").string();
  sim.mocap_dir = (kData / "cmu-mocap").string();
  ASSERT_TRUE(sim::WriteSimSequence(sim, root / "seq").ok());
  auto source = OpenSequence(root / "seq");
  ASSERT_TRUE(source.ok()) << source.status().ToString();

  struct Counts {
    size_t skeletons = 0, bodies = 0, published = 0, with_body = 0;
    nlohmann::json rejected;
  };
  auto run = [&](double noise_m, const std::string& name) {
    RunConfig config;
    config.maps.use_octree = false;
    config.picture.width_px = 80;
    config.picture.height_px = 60;
    config.people.detector = "ground_truth";
    config.people.detection.ground_truth_file = (root / "seq" / "skeletons.json").string();
    config.people.detection.ground_truth_noise_m = noise_m;
    config.people.detection.ground_truth_min_visible = 8;
    config.people.floor_known = true;
    Counts c;
    auto result = RunOffline(**source, config, root / name);
    EXPECT_TRUE(result.ok()) << result.status().ToString();
    if (!result.ok()) return c;
    c.skeletons = result->skeletons;
    c.bodies = result->bodies;
    std::ifstream metrics(root / name / "metrics.json");
    const nlohmann::json m = nlohmann::json::parse(metrics);
    EXPECT_EQ(m["bodies"].get<size_t>(), result->bodies);
    c.rejected = m["bodies_rejected"];
    std::ifstream lines(root / name / "skeletons.jsonl");
    std::string line;
    while (std::getline(lines, line)) {
      const nlohmann::json frame = nlohmann::json::parse(line);
      for (const auto& p : frame["people"]) {
        ++c.published;
        c.with_body += p.contains("body");
      }
    }
    return c;
  };

  const Counts truth = run(0.0, "truth");
  ASSERT_GT(truth.skeletons, 10u);
  EXPECT_EQ(truth.published, truth.skeletons);
  EXPECT_EQ(truth.with_body, truth.bodies);
  // The true skeletons' geometry passes; only a person seen too little (scores: visible or
  // not) may lack the confident torso and limb keypoints.
  const size_t unseen = truth.rejected["keypoints"].get<size_t>();
  EXPECT_EQ(truth.rejected["total"].get<size_t>(), unseen) << truth.rejected.dump();
  EXPECT_LE(unseen, truth.skeletons / 10) << truth.rejected.dump();
  EXPECT_EQ(truth.bodies + unseen, truth.skeletons);

  const Counts noisy = run(0.15, "noisy");
  std::printf(
      "body plausibility in run: %zu true skeletons, %zu bodies; with 15 cm noise %zu "
      "bodies, rejected %s\n",
      truth.skeletons, truth.bodies, noisy.bodies, noisy.rejected.dump().c_str());
  // The same skeletons are published (and tracked), fewer with a body.
  EXPECT_EQ(noisy.skeletons, truth.skeletons);
  EXPECT_EQ(noisy.published, noisy.skeletons);
  EXPECT_EQ(noisy.with_body, noisy.bodies);
  const size_t rejected = noisy.rejected["total"].get<size_t>();
  EXPECT_GT(rejected, noisy.skeletons / 3) << noisy.rejected.dump();
  EXPECT_EQ(noisy.bodies + rejected, noisy.skeletons);
  size_t by_reason = 0;
  for (const char* reason :
       {"keypoints", "not_upright", "bone_length", "proportions", "joint_angle"})
    by_reason += noisy.rejected[reason].get<size_t>();
  EXPECT_EQ(by_reason, rejected);
  EXPECT_EQ(noisy.rejected["keypoints"].get<size_t>(), unseen) << "noise leaves the scores";
  fs::remove_all(root);
}

}  // namespace
}  // namespace hybridmap
