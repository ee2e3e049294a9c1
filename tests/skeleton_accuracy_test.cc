// 3D skeleton accuracy of `run` on a short synthetic populated sequence, scored with the
// eval-skeletons metrics (the paper's Table II protocol): the ground-truth replay detector must
// score perfectly, and MoveNet + BlazePose placed with the sensor depth must reach the issue's
// goal (MPJPE <= 0.20 m, 3DPCK@15cm >= 55 %). The model test skips, naming what is missing,
// without the converted models (scripts/setup).

#include <gtest/gtest.h>
#include <unistd.h>

#include <cstdio>
#include <filesystem>

#include "hybridmap/eval/skeleton_evaluation.h"
#include "hybridmap/people/skeleton_detector.h"
#include "hybridmap/server/offline_run.h"
#include "hybridmap/sim/simulator.h"

namespace hybridmap {
namespace {

namespace fs = std::filesystem;

class SkeletonAccuracyTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    root_ = fs::temp_directory_path() / ("hybridmap_skeleton_accuracy_" + std::to_string(getpid()));
    fs::remove_all(root_);
    sim::SimOptions sim;
    sim.seed = 11;
    sim.frames = 24;
    sim.fps = 10;
    sim.people = 2;
    sim.trajectory = "handheld";
    sim.body_model_dir = std::string(HYBRIDMAP_SOURCE_DIR) + "/data/body-model";
    sim.mocap_dir = std::string(HYBRIDMAP_SOURCE_DIR) + "/data/cmu-mocap";
    written_ = sim::WriteSimSequence(sim, root_ / "seq");
  }
  static void TearDownTestSuite() { fs::remove_all(root_); }

  // Runs `detector` on the sequence and scores its skeletons.
  static StatusOr<SkeletonSequenceEvaluation> RunAndScore(const std::string& detector,
                                                          bool use_depth, const std::string& name) {
    HM_RETURN_IF_ERROR(written_);
    HM_ASSIGN_OR_RETURN(auto source, OpenSequence(root_ / "seq"));
    RunConfig run;
    run.maps.use_octree = false;
    run.picture.width_px = 64;
    run.picture.height_px = 48;
    run.people.detector = detector;
    run.people.floor_known = true;
    run.people.detection.use_depth = use_depth;
    run.people.detection.ground_truth_file = (root_ / "seq" / "skeletons.json").string();
    HM_RETURN_IF_ERROR(RunOffline(*source, run, root_ / name).status());
    return EvaluateSkeletonFiles(root_ / name / "skeletons.jsonl", root_ / "seq" / "skeletons.json",
                                 {});
  }

  static void Print(const char* what, const SkeletonSummary& s) {
    std::printf(
        "%s: MPJPE %.3f m, 3DPCK@15cm %.1f %% (all ground truth %.1f %%), recall %.2f, "
        "precision %.2f over %d people\n",
        what, s.mpjpe_m, 100 * s.pck_matched, 100 * s.pck_all, s.recall, s.precision,
        s.truth_people);
  }

  static inline fs::path root_;
  static inline Status written_;
};

TEST_F(SkeletonAccuracyTest, GroundTruthReplayScoresPerfectly) {
  auto e = RunAndScore("ground_truth", true, "truth");
  ASSERT_TRUE(e.ok()) << e.status().ToString();
  Print("ground_truth replay", e->summary);
  EXPECT_GE(e->summary.truth_people, 8);
  EXPECT_NEAR(e->summary.mpjpe_m, 0.0, 1e-5);
  EXPECT_DOUBLE_EQ(e->summary.pck_all, 1.0);
  EXPECT_DOUBLE_EQ(e->summary.recall, 1.0);
  EXPECT_DOUBLE_EQ(e->summary.precision, 1.0);
}

TEST_F(SkeletonAccuracyTest, MoveNetBlazePoseWithDepthReachesTheGoal) {
  people::SkeletonDetectorOptions probe_options;
  probe_options.type = "movenet_blazepose";
  if (auto probe = people::MakeSkeletonDetector(probe_options); !probe.ok()) {
    GTEST_SKIP() << "no skeleton detector: " << probe.status().ToString();
  }
  auto depth = RunAndScore("movenet_blazepose", true, "depth");
  ASSERT_TRUE(depth.ok()) << depth.status().ToString();
  Print("movenet_blazepose, sensor depth", depth->summary);
  EXPECT_LE(depth->summary.mpjpe_m, 0.20);
  EXPECT_GE(depth->summary.pck_matched, 0.55);
  EXPECT_GE(depth->summary.recall, 0.8);
  EXPECT_GE(depth->summary.precision, 0.8);

  auto floor = RunAndScore("movenet_blazepose", false, "floor");
  ASSERT_TRUE(floor.ok()) << floor.status().ToString();
  Print("movenet_blazepose, floor only", floor->summary);
  EXPECT_LE(floor->summary.mpjpe_m, 0.45);
  EXPECT_GE(floor->summary.recall, 0.8);
}

}  // namespace
}  // namespace hybridmap
