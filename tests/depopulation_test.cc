// Depopulation on a synthetic populated sequence: fusing depth with the people in it leaves
// their ghosts in the static map; depopulating it with the ground-truth people masks first
// (a perfect masker) gives a map that agrees with the room's true mesh.

#include <gtest/gtest.h>

#include <filesystem>
#include <nlohmann/json.hpp>

#include "hybridmap/eval/reconstruction_files.h"
#include "hybridmap/server/offline_run.h"
#include "hybridmap/sim/simulator.h"

namespace hybridmap {
namespace {

namespace fs = std::filesystem;

double AccuracyAgainstStaticMesh(const fs::path& sim_dir, const fs::path& map_dir) {
  ReconstructionFilesOptions o;
  o.reference_path = (sim_dir / "static_mesh.ply").string();
  o.estimate_path = (map_dir / "mesh.ply").string();
  o.sample_spacing_m = 0.02;
  auto json = EvaluateReconstructionFiles(o);
  EXPECT_TRUE(json.ok()) << json.status().ToString();
  return json.ok() ? nlohmann::json::parse(*json)["accuracy_m"].get<double>() : 1e9;
}

TEST(DepopulationTest, GroundTruthMasksRemoveThePeopleFromTheStaticMap) {
  const fs::path root =
      fs::temp_directory_path() / ("hybridmap_depopulation_test_" + std::to_string(getpid()));
  fs::remove_all(root);
  sim::SimOptions sim;
  sim.frames = 40;
  sim.people = 3;
  sim.width = 160;
  sim.height = 120;
  sim.trajectory = "orbit";
  sim.body_model_dir = std::string(HYBRIDMAP_SOURCE_DIR) + "/data/body-model";
  sim.mocap_dir = std::string(HYBRIDMAP_SOURCE_DIR) + "/data/cmu-mocap";
  ASSERT_TRUE(sim::WriteSimSequence(sim, root / "seq").ok());
  auto source = OpenSequence(root / "seq");
  ASSERT_TRUE(source.ok()) << source.status().ToString();

  RunConfig run;
  run.maps.use_octree = false;
  run.picture.width_px = 160;
  run.picture.height_px = 120;
  auto plain = RunOffline(**source, run, root / "plain");
  ASSERT_TRUE(plain.ok()) << plain.status().ToString();
  run.people_masks = "sequence";
  auto masked = RunOffline(**source, run, root / "masked");
  ASSERT_TRUE(masked.ok()) << masked.status().ToString();
  EXPECT_GT(masked->depopulated_pixels, 1000u);

  const double with_people = AccuracyAgainstStaticMesh(root / "seq", root / "plain");
  const double depopulated = AccuracyAgainstStaticMesh(root / "seq", root / "masked");
  std::printf(
      "accuracy against the static mesh: %.4f m with the people fused, %.4f m depopulated\n",
      with_people, depopulated);
  RecordProperty("accuracy_with_people_m", std::to_string(with_people));
  RecordProperty("accuracy_depopulated_m", std::to_string(depopulated));
  EXPECT_LT(depopulated, 0.02);
  EXPECT_LT(depopulated, 0.5 * with_people);

  run.people_masks = "nonsense";
  EXPECT_FALSE(RunOffline(**source, run, root / "bad").ok());
  fs::remove_all(root);
}

}  // namespace
}  // namespace hybridmap
