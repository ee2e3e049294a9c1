// `run` with skeleton detection on a synthetic populated sequence: skeletons.jsonl has a line
// per frame with tracked world-space skeletons, and people_masks=skeletons depopulates the depth
// with the detected skeletons' bounding volumes. Needs the converted models (scripts/setup);
// skips, naming what is missing, without them.

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <functional>
#include <nlohmann/json.hpp>

#include "hybridmap/eval/mask_files.h"
#include "hybridmap/eval/skeleton_evaluation.h"
#include "hybridmap/people/skeleton_detector.h"
#include "hybridmap/server/offline_run.h"
#include "hybridmap/sim/simulator.h"

namespace hybridmap {
namespace {

namespace fs = std::filesystem;

// An orbit around 2 people (seed 1), with the project's body model and motions.
sim::SimOptions OrbitSim(int frames, int width, int height) {
  sim::SimOptions sim;
  sim.frames = frames;
  sim.people = 2;
  sim.width = width;
  sim.height = height;
  sim.trajectory = "orbit";
  sim.body_model_dir = std::string(HYBRIDMAP_SOURCE_DIR) + "/data/body-model";
  sim.mocap_dir = std::string(HYBRIDMAP_SOURCE_DIR) + "/data/cmu-mocap";
  return sim;
}

// Writes `sim` as root/seq (root emptied first).
void WriteSim(const sim::SimOptions& sim, const fs::path& root) {
  fs::remove_all(root);
  const Status written = sim::WriteSimSequence(sim, root / "seq");
  ASSERT_TRUE(written.ok()) << written.ToString();
}

TEST(RunPeopleTest, SkeletonsAreDetectedTrackedAndMaskedOut) {
  people::SkeletonDetectorOptions detection;
  auto probe = people::MakeSkeletonDetector(detection);
  if (!probe.ok()) GTEST_SKIP() << "no skeleton detector: " << probe.status().ToString();

  const fs::path root =
      fs::temp_directory_path() / ("hybridmap_run_people_test_" + std::to_string(getpid()));
  sim::SimOptions sim = OrbitSim(24, 480, 360);
  ASSERT_NO_FATAL_FAILURE(WriteSim(sim, root));
  auto source = OpenSequence(root / "seq");
  ASSERT_TRUE(source.ok());

  RunConfig run;
  run.maps.use_octree = false;
  run.picture.width_px = 160;
  run.picture.height_px = 120;
  run.people.detector = "movenet";
  run.people.floor_known = true;
  run.people.write_masks = true;
  run.people_masks = "skeletons";
  auto result = RunOffline(**source, run, root / "out");
  ASSERT_TRUE(result.ok()) << result.status().ToString();
  EXPECT_GT(result->skeletons, 5u);
  EXPECT_GE(result->tracks, 1);
  EXPECT_GT(result->depopulated_pixels, 1000u);

  std::ifstream file(root / "out" / "skeletons.jsonl");
  std::string line;
  int lines = 0, people_seen = 0, bodies = 0;
  while (std::getline(file, line)) {
    const nlohmann::json j = nlohmann::json::parse(line);
    ASSERT_TRUE(j.contains("frame") && j.contains("timestamp_s") && j.contains("people"));
    for (const auto& p : j["people"]) {
      ++people_seen;
      EXPECT_GE(p["track_id"].get<int>(), 0);
      EXPECT_EQ(p["keypoint_set"], "coco17");
      ASSERT_EQ(p["keypoints"].size(), 17u);
      EXPECT_EQ(p["keypoints"][0].size(), 4u) << "x, y, z, score";
      // The sequence has depth: people are placed with it (or, where it misses them, the floor).
      const std::string placement = p.value("placement", "");
      EXPECT_TRUE(placement == "depth" || placement == "feet" || placement == "body_heights")
          << placement;
      if (p.contains("body")) {
        ++bodies;
        // The MPFB2 model's 31 joints, unit quaternions; the root near the skeleton's hips.
        ASSERT_EQ(p["body"]["rotations"].size(), 31u);
        const auto& q = p["body"]["rotations"][0];
        double norm = 0;
        for (const auto& c : q) norm += c.get<double>() * c.get<double>();
        EXPECT_NEAR(norm, 1.0, 1e-6);
        const auto& root = p["body"]["root"];
        const auto& hip = p["keypoints"][11];
        EXPECT_LT(std::hypot(root[0].get<double>() - hip[0].get<double>(),
                             root[1].get<double>() - hip[1].get<double>()),
                  0.5);
      }
    }
    ++lines;
  }
  EXPECT_EQ(lines, 24);
  EXPECT_EQ(static_cast<size_t>(people_seen), result->skeletons);
  EXPECT_EQ(static_cast<size_t>(bodies), result->bodies);
  EXPECT_GT(bodies, people_seen / 2) << "most skeletons get a body";

  auto masks = EvaluateMaskFolders((root / "seq").string(), (root / "out" / "masks").string());
  ASSERT_TRUE(masks.ok()) << masks.status().ToString();
  auto skeletons =
      EvaluateSkeletonFiles(root / "out" / "skeletons.jsonl", root / "seq" / "skeletons.json", {});
  ASSERT_TRUE(skeletons.ok()) << skeletons.status().ToString();
  const SkeletonSummary& k = skeletons->summary;
  std::printf(
      "bounding volumes of MoveNet skeletons placed on the floor: coverage %.3f, IoU %.3f; "
      "skeletons MPJPE %.3f m, 3DPCK %.3f, recall %.3f\n",
      masks->mean.coverage, masks->mean.iou, k.mpjpe_m, k.pck_all, k.recall);
  // Measured on this sequence (seed 1): coverage 0.994, IoU 0.296, MPJPE 0.170 m, 3DPCK 0.559,
  // recall 1.0. It is one fixed sequence, so the figures move only with the models' arithmetic
  // on another CPU (their kernels): the bounds leave about a tenth of each. (Other seeds of the
  // same setting are not comparable: on seeds 2-5 the orbit loses the people for many frames,
  // coverage 0.28-0.999.)
  EXPECT_GT(masks->mean.coverage, 0.95);
  EXPECT_GT(masks->mean.iou, 0.26);
  EXPECT_LT(k.mpjpe_m, 0.19);
  EXPECT_GT(k.pck_all, 0.5);
  EXPECT_GE(k.recall, 0.95);
  fs::remove_all(root);
}

// The people the tracker lost in a frame are masked where it expects them
// (people.mask_unseen_s), but not published. Needs no model: the ground-truth detector drops the
// people with fewer than 12 of their 17 keypoints in view, as a detector loses people partly hidden
// or cut by the border.
TEST(RunPeopleTest, LostTracksAreMaskedWhereExpected) {
  const fs::path root =
      fs::temp_directory_path() / ("hybridmap_run_people_lost_test_" + std::to_string(getpid()));
  sim::SimOptions sim = OrbitSim(16, 320, 240);
  sim.fps = 4;
  ASSERT_NO_FATAL_FAILURE(WriteSim(sim, root));
  auto source = OpenSequence(root / "seq");
  ASSERT_TRUE(source.ok());

  auto run_with =
      [&](double unseen_s, const std::string& name, const std::string& masker = "bounding_volumes",
          double growth_mps = 0.0, bool free_space = false, bool two_pass = false,
          const std::string& free_space_map = "", int own_hits = 0, bool map_with_live = false,
          const std::function<void(RunConfig*)>& tweak = nullptr) {
        RunConfig run;
        run.people.free_space.own_hits = own_hits;
        run.people.free_space.enabled = free_space;
        run.people.free_space_two_pass = two_pass;
        run.people.free_space_map = free_space_map;
        run.people.free_space_map_with_live = map_with_live;
        run.people.masker.type = masker;
        run.people.masker.depth_volumes.margin_growth_mps = growth_mps;
        run.maps.use_octree = free_space;
        run.picture.width_px = 160;
        run.picture.height_px = 120;
        run.people.detector = "ground_truth";
        run.people.detection.ground_truth_file = (root / "seq" / "skeletons.json").string();
        run.people.detection.ground_truth_min_visible = 12;
        run.people.floor_known = true;
        run.people.fit_bodies = false;
        run.people.write_masks = true;
        run.people.mask_unseen_s = unseen_s;
        run.people_masks = "skeletons";
        if (tweak) tweak(&run);
        auto result = RunOffline(**source, run, root / name);
        EXPECT_TRUE(result.ok()) << result.status().ToString();
        auto masks = EvaluateMaskFolders((root / "seq").string(), (root / name / "masks").string());
        EXPECT_TRUE(masks.ok()) << masks.status().ToString();
        std::printf(
            "%s, mask_unseen_s %.1f: %zu skeletons published, %zu depth pixels removed, "
            "coverage %.3f, IoU %.3f\n",
            name.c_str(), unseen_s, result.ok() ? result->skeletons : 0,
            result.ok() ? result->depopulated_pixels : 0, masks.ok() ? masks->mean.coverage : 0.0,
            masks.ok() ? masks->mean.iou : 0.0);
        return std::make_pair(*result, masks->mean);
      };
  RunConfig bad;
  bad.people.mask_unseen_s = -1;
  EXPECT_NE(bad.Validate().message().find("people.mask_unseen_s"), std::string::npos);
  const auto [frame_only, frame_only_masks] = run_with(0.0, "frame-only");
  const auto [with_lost, with_lost_masks] = run_with(2.0, "with-lost");
  EXPECT_EQ(with_lost.skeletons, frame_only.skeletons) << "lost tracks are not published";
  EXPECT_GT(with_lost.depopulated_pixels, frame_only.depopulated_pixels);
  EXPECT_GT(with_lost_masks.coverage, frame_only_masks.coverage + 0.1);  // 0.61 -> 0.86
  // The depth inside the same people's volumes: `run` lends the masker the depth it fuses and
  // the floor, so the masks hold the people and not the wall behind them or the floor (IoU
  // 0.33 -> 0.76). A lost track's prediction goes stale (it stops after 0.5 s, the track is
  // masked for 2 s), so its person drifts out of the volumes (coverage 0.86 -> 0.77) unless the
  // margin grows while the person is unseen (0.5 m/s: coverage 0.93 at IoU 0.91).
  const auto [depth, depth_masks] = run_with(2.0, "depth-volumes", "depth_volumes");
  const auto [growing, growing_masks] = run_with(2.0, "depth-growing", "depth_volumes", 0.5);
  EXPECT_EQ(depth.skeletons, frame_only.skeletons);
  EXPECT_GT(depth_masks.iou, with_lost_masks.iou + 0.3);
  EXPECT_GT(depth_masks.coverage, frame_only_masks.coverage + 0.1);
  EXPECT_LT(depth.depopulated_pixels, with_lost.depopulated_pixels / 2);
  EXPECT_GT(growing_masks.coverage, with_lost_masks.coverage + 0.03);
  EXPECT_GT(growing_masks.coverage, depth_masks.coverage + 0.1);
  EXPECT_GT(growing_masks.iou, depth_masks.iou + 0.05);
  // The octree's free space finds the people in space seen empty before, with no skeleton:
  // without the lost tracks, coverage 0.61 -> 0.92 at IoU 0.61 -> 0.92.
  const auto [free, free_masks] = run_with(0.0, "depth-free-space", "depth_volumes", 0.0, true);
  const auto [no_free, no_free_masks] = run_with(0.0, "depth-frame-only", "depth_volumes");
  EXPECT_GT(free.free_space_pixels, 1000u);
  EXPECT_GT(free_masks.coverage, no_free_masks.coverage + 0.2);
  EXPECT_GT(free_masks.iou, no_free_masks.iou + 0.2);
  // The veto (on by default): the rendered volumes' pixels on the room seen occupied leave the
  // mask, those inside the depth volumes stay (coverage 0.61 -> 0.92 at IoU 0.23 -> 0.55).
  const auto [veto, veto_masks] = run_with(0.0, "volumes-veto", "bounding_volumes", 0.0, true);
  EXPECT_GT(veto.occupied_veto_pixels, 10000u);
  EXPECT_GT(veto_masks.iou, frame_only_masks.iou + 0.2);
  EXPECT_GT(veto_masks.coverage, frame_only_masks.coverage);
  // Two passes: the second reads the octree of the first, which has seen free, later on, the
  // space where people stood before (coverage 0.92 -> 0.99 at IoU 0.92 -> 0.99).
  const auto [two, two_masks] =
      run_with(0.0, "depth-two-pass", "depth_volumes", 0.0, true, /*two_pass=*/true);
  EXPECT_GT(two_masks.coverage, free_masks.coverage + 0.04);
  EXPECT_GT(two_masks.iou, free_masks.iou + 0.04);
  EXPECT_EQ(two.frames, free.frames) << "the second pass's frames";
  EXPECT_TRUE(fs::exists(root / "depth-two-pass" / "first_pass" / "octree.ot"));
  EXPECT_FALSE(fs::exists(root / "depth-two-pass" / "first_pass" / "masks"));
  EXPECT_FALSE(fs::exists(root / "depth-two-pass" / "first_pass" / "mesh.ply")) << "octree only";
  std::ifstream metrics_file(root / "depth-two-pass" / "metrics.json");
  const nlohmann::json metrics = nlohmann::json::parse(metrics_file, nullptr, false);
  ASSERT_TRUE(metrics.contains("first_pass")) << metrics.dump();
  EXPECT_GT(metrics["first_pass"]["wall_time_s"].get<double>(), 0.0);
  EXPECT_GE(two.wall_time_s, metrics["first_pass"]["wall_time_s"].get<double>());
  // The people the first pass found later, masked where a tracker running backwards expects
  // them before (people.second_pass_mask_ahead_s): the people entering the view, whom the
  // ground-truth detector here drops until 12 keypoints are in view.
  const auto [no_ahead, no_ahead_masks] =
      run_with(0.0, "depth-two-pass-no-ahead", "depth_volumes", 0.0, true, true, "", 0, false,
               [](RunConfig* c) { c->people.second_pass_mask_ahead_s = 0.0; });
  const auto [ahead, ahead_masks] =
      run_with(0.0, "depth-two-pass-ahead-1s", "depth_volumes", 0.0, true, true, "", 0, false,
               [](RunConfig* c) { c->people.second_pass_mask_ahead_s = 1.0; });
  EXPECT_EQ(ahead.skeletons, no_ahead.skeletons) << "masked, not published";
  EXPECT_GT(ahead.depopulated_pixels, no_ahead.depopulated_pixels);
  EXPECT_GT(ahead_masks.coverage, no_ahead_masks.coverage);
  EXPECT_GT(ahead_masks.iou, no_ahead_masks.iou - 0.01) << "the veto cleans the predictions";
  // The first pass's octree given as a map file, alone and with its own hits discounted as
  // the second pass does (people.second_pass_own_hits): the masks of two passes without the
  // people predicted from later frames.
  const std::string first_octree = (root / "depth-two-pass" / "first_pass" / "octree.ot").string();
  const auto [prior, prior_masks] =
      run_with(0.0, "depth-prior-map", "depth_volumes", 0.0, true, false, first_octree, 1);
  EXPECT_EQ(prior.free_space_pixels, no_ahead.free_space_pixels);
  EXPECT_EQ(prior.occupied_veto_pixels, no_ahead.occupied_veto_pixels);
  EXPECT_DOUBLE_EQ(prior_masks.iou, no_ahead_masks.iou);

  // A map of the room made before, with nobody in it (the same room flown empty along the same
  // orbit), beside the live octree: the space is known free from the first frame on (coverage
  // 0.92 -> 0.995 at IoU 0.92 -> 0.994; the map alone 0.996 at 0.981). (Flown on the drone
  // trajectory, whose 16 frames see less of the room, it gives 0.93 with the live octree.)
  sim::SimOptions empty = sim;
  empty.people = 0;
  empty.trajectory = "orbit";
  ASSERT_TRUE(sim::WriteSimSequence(empty, root / "empty").ok());
  auto empty_source = OpenSequence(root / "empty");
  ASSERT_TRUE(empty_source.ok());
  RunConfig mapping;
  mapping.maps.use_tsdf = false;
  mapping.maps.octree.far_free_stride_px = 4;
  ASSERT_TRUE(RunOffline(**empty_source, mapping, root / "empty-map").ok());
  const std::string room_octree = (root / "empty-map" / "octree.ot").string();
  EXPECT_TRUE(RunConfig().people.free_space_map_with_live) << "the default: both maps";
  const MaskMetrics room_and_live =
      run_with(0.0, "room-and-live", "depth_volumes", 0.0, true, false, room_octree, 0, true)
          .second;
  EXPECT_GT(room_and_live.coverage, free_masks.coverage + 0.04);
  EXPECT_GT(room_and_live.iou, free_masks.iou + 0.04);
  const MaskMetrics room_alone =
      run_with(0.0, "room-alone", "depth_volumes", 0.0, true, false, room_octree).second;
  EXPECT_GT(room_alone.coverage, free_masks.coverage);

  RunConfig no_octree;
  no_octree.people.free_space.enabled = true;
  no_octree.maps.use_octree = false;
  EXPECT_NE(no_octree.Validate().message().find("maps.use_octree"), std::string::npos);
  RunConfig c;
  c.people.detector = "ground_truth";
  c.people_masks = "skeletons";
  c.people.free_space_two_pass = true;
  EXPECT_NE(c.Validate().message().find("people.free_space.enabled"), std::string::npos);
  c.people.free_space.enabled = true;
  EXPECT_TRUE(c.Validate().ok()) << c.Validate().ToString();
  c.people.free_space_map = "room.ot";
  EXPECT_NE(c.Validate().message().find("exclude each other"), std::string::npos);
  c.people.free_space_two_pass = false;
  EXPECT_TRUE(c.Validate().ok());
  c.people.first_pass_far_free_stride_px = -1;
  EXPECT_NE(c.Validate().message().find("first_pass_far_free_stride_px"), std::string::npos);
  c.people.first_pass_far_free_stride_px = 4;
  c.people_masks = "none";
  c.people.detector = "none";
  EXPECT_NE(c.Validate().message().find("people_masks = skeletons"), std::string::npos);
  // A map that is not there: the error names the file, and nothing is run.
  c.people_masks = "skeletons";
  c.people.detector = "ground_truth";
  c.people.detection.ground_truth_file = (root / "seq" / "skeletons.json").string();
  c.people.free_space_map = (root / "no-such.ot").string();
  auto missing = RunOffline(**source, c, root / "missing-map");
  ASSERT_FALSE(missing.ok());
  EXPECT_NE(missing.status().message().find("no-such.ot"), std::string::npos)
      << missing.status().ToString();
  fs::remove_all(root);
}

}  // namespace
}  // namespace hybridmap
