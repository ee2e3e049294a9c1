#include "hybridmap/eval/skeleton_evaluation.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <Eigen/Geometry>
#include <fstream>

namespace hybridmap {
namespace {

namespace fs = std::filesystem;

// Ground truth: frame 0 with person 0 (all 17 keypoints visible, at x = 0) and person 1 (only
// 2 visible, at x = 5); COCO-17 keypoint k at height 0.1 k.
fs::path WriteTruth() {
  nlohmann::json people = nlohmann::json::array();
  for (int id = 0; id < 2; ++id) {
    nlohmann::json points = nlohmann::json::array(), visible = nlohmann::json::array();
    for (int k = 0; k < 17; ++k) {
      points.push_back({5.0 * id, 2.0, 0.1 * k});
      visible.push_back(id == 0 || k < 2);
    }
    people.push_back({{"id", id}, {"coco17", points}, {"coco17_visible", visible}});
  }
  const nlohmann::json j = {{"frames", {{{"index", 0}, {"people", people}}}}};
  const fs::path path =
      fs::path(::testing::TempDir()) / ("eval_truth_" + std::to_string(getpid()) + ".json");
  std::ofstream(path) << j.dump();
  return path;
}

// A BlazePose-33 detection of person 0 (the COCO keypoints 0.1 m off along y, the others far
// away: they must not count) and one of person 1.
fs::path WriteDetections() {
  const int coco_in_blazepose[17] = {0, 2, 5, 7, 8, 11, 12, 13, 14, 15, 16, 23, 24, 25, 26, 27, 28};
  nlohmann::json bp = nlohmann::json::array();
  for (int k = 0; k < 33; ++k) bp.push_back({100.0, 100.0, 100.0, 0.9});
  for (int c = 0; c < 17; ++c) bp[coco_in_blazepose[c]] = {0.0, 2.1, 0.1 * c, 0.9};
  nlohmann::json coco = nlohmann::json::array();
  for (int k = 0; k < 17; ++k) coco.push_back({5.0, 2.0, 0.1 * k, 0.9});
  const nlohmann::json line = {
      {"frame", 0},
      {"timestamp_s", 0.0},
      {"people",
       {{{"track_id", 0}, {"keypoint_set", "blazepose33"}, {"keypoints", bp}},
        {{"track_id", 1}, {"keypoint_set", "coco17"}, {"keypoints", coco}}}}};
  const fs::path path =
      fs::path(::testing::TempDir()) / ("eval_detections_" + std::to_string(getpid()) + ".jsonl");
  std::ofstream(path) << line.dump() << "\n";
  return path;
}

TEST(EvaluateSkeletonFiles, MapsKeypointSetsByNameAndScoresPeopleInView) {
  auto e = EvaluateSkeletonFiles(WriteDetections(), WriteTruth(), {});
  ASSERT_TRUE(e.ok()) << e.status().ToString();
  ASSERT_EQ(e->frames.size(), 1u);
  const FrameSkeletonMetrics& f = e->frames[0];
  EXPECT_EQ(f.truth_people, 1);     // person 1 has 2 visible keypoints (< 5): not scored...
  EXPECT_EQ(f.false_positives, 0);  // ...but its detection is no false positive
  EXPECT_EQ(f.matched, 1);
  EXPECT_EQ(f.matched_joints, 17);
  EXPECT_NEAR(f.mpjpe_m, 0.1, 1e-9);
  EXPECT_NEAR(f.pck_matched, 1.0, 1e-12);
  EXPECT_NEAR(e->summary.recall, 1.0, 1e-12);

  SkeletonEvaluationOptions tight;
  tight.metrics.pck_threshold_m = 0.05;
  tight.keypoint_set = "body12";
  auto t = EvaluateSkeletonFiles(WriteDetections(), WriteTruth(), tight);
  ASSERT_TRUE(t.ok()) << t.status().ToString();
  EXPECT_EQ(t->frames[0].matched_joints, 12);
  EXPECT_NEAR(t->frames[0].pck_matched, 0.0, 1e-12);

  SkeletonEvaluationOptions all_people;
  all_people.min_visible = 1;  // now person 1 is scored too, and detected exactly
  auto a = EvaluateSkeletonFiles(WriteDetections(), WriteTruth(), all_people);
  ASSERT_TRUE(a.ok());
  EXPECT_EQ(a->frames[0].matched, 2);
  EXPECT_NEAR(a->frames[0].mpjpe_m, 0.05, 1e-9);
}

TEST(EvaluateSkeletonFiles, AlignMovesTheDetectionsIntoTheTruthsFrame) {
  // The detections of the test above made in a frame turned a quarter about z and shifted:
  // the similarity that takes them back scores them as in the truth's frame.
  Similarity3 back;
  back.rotation =
      Eigen::AngleAxisd(1.5707963267948966, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  back.translation = Eigen::Vector3d(1.0, -2.0, 0.5);
  const fs::path json =
      fs::path(::testing::TempDir()) / ("eval_align_" + std::to_string(getpid()) + ".json");
  nlohmann::json a = {
      {"rotation", nlohmann::json::array()}, {"translation", {1.0, -2.0, 0.5}}, {"scale", 1.0}};
  for (int i = 0; i < 3; ++i)
    a["rotation"].push_back({back.rotation(i, 0), back.rotation(i, 1), back.rotation(i, 2)});
  std::ofstream(json) << nlohmann::json({{"se3_alignment", a}}).dump();
  auto read = ReadSimilarityFile(json);
  ASSERT_TRUE(read.ok()) << read.status().ToString();
  // Detections in the turned frame: inverse of `back` applied to the truth-frame ones.
  const fs::path det =
      fs::path(::testing::TempDir()) / ("eval_turned_" + std::to_string(getpid()) + ".jsonl");
  {
    nlohmann::json coco = nlohmann::json::array();
    for (int k = 0; k < 17; ++k) {
      const Eigen::Vector3d p =
          back.rotation.transpose() * (Eigen::Vector3d(0.0, 2.0, 0.1 * k) - back.translation);
      coco.push_back({p.x(), p.y(), p.z(), 0.9});
    }
    std::ofstream(det)
        << nlohmann::json(
               {{"frame", 0},
                {"people", {{{"track_id", 0}, {"keypoint_set", "coco17"}, {"keypoints", coco}}}}})
               .dump()
        << "\n";
  }
  SkeletonEvaluationOptions o;
  auto without = EvaluateSkeletonFiles(det, WriteTruth(), o);
  ASSERT_TRUE(without.ok());
  EXPECT_EQ(without->frames[0].matched, 0);  // far away in the truth's frame
  o.align = *read;
  auto with = EvaluateSkeletonFiles(det, WriteTruth(), o);
  ASSERT_TRUE(with.ok());
  EXPECT_EQ(with->frames[0].matched, 1);
  EXPECT_NEAR(with->frames[0].mpjpe_m, 0.0, 1e-9);
  // Not a rotation: a clear error.
  std::ofstream(json)
      << R"({"rotation": [[2, 0, 0], [0, 1, 0], [0, 0, 1]], "translation": [0, 0, 0]})";
  EXPECT_FALSE(ReadSimilarityFile(json).ok());
}

TEST(EvaluateSkeletonFiles, JsonAndErrors) {
  auto j = EvaluateSkeletonFilesJson({WriteDetections(), WriteDetections()},
                                     {WriteTruth(), WriteTruth()}, {});
  ASSERT_TRUE(j.ok()) << j.status().ToString();
  EXPECT_EQ((*j)["sequences"].size(), 2u);
  EXPECT_EQ((*j)["overall"]["sequences"], 2);
  EXPECT_NEAR((*j)["overall"]["mpjpe_m"].get<double>(), 0.1, 1e-9);
  // Identity: person 0 matched to track 0 once per sequence (person 1 is not scored).
  const nlohmann::json& id = (*j)["sequences"][0]["identity"];
  EXPECT_EQ(id["matches"], 1);
  EXPECT_EQ(id["id_switches"], 0);
  EXPECT_NEAR(id["main_track_share"].get<double>(), 1.0, 1e-12);
  EXPECT_NEAR(id["idf1"].get<double>(), 1.0, 1e-12);
  EXPECT_EQ((*j)["overall"]["identity"]["matches"], 2);
  EXPECT_FALSE(EvaluateSkeletonFilesJson({WriteDetections()}, {}, {}).ok());

  SkeletonEvaluationOptions bad;
  bad.keypoint_set = "lcrnet15";
  EXPECT_EQ(EvaluateSkeletonFiles(WriteDetections(), WriteTruth(), bad).status().code(),
            StatusCode::kInvalidArgument);
  const fs::path other =
      fs::path(::testing::TempDir()) / ("eval_other_frame_" + std::to_string(getpid()) + ".jsonl");
  std::ofstream(other) << "{\"frame\": 7, \"people\": []}\n";
  const Status missing = EvaluateSkeletonFiles(other, WriteTruth(), {}).status();
  EXPECT_NE(missing.message().find(other.filename().string() + ":1 (frame 7)"), std::string::npos)
      << missing.ToString();
}

TEST(EvaluateSkeletonFiles, FiguresByActivity) {
  // Person 0 "sitting" and detected 0.1 m off; person 2 "bending", all visible, not detected
  // (far from every detection); person 1 (2 keypoints visible) is not scored, so not counted.
  nlohmann::json people = nlohmann::json::array();
  for (int id = 0; id < 3; ++id) {
    nlohmann::json points = nlohmann::json::array(), visible = nlohmann::json::array();
    for (int k = 0; k < 17; ++k) {
      points.push_back({5.0 * id, 2.0, 0.1 * k});
      visible.push_back(id != 1 || k < 2);
    }
    people.push_back({{"id", id},
                      {"coco17", points},
                      {"coco17_visible", visible},
                      {"activity", id == 0   ? "sitting"
                                   : id == 1 ? "standing"
                                             : "bending"}});
  }
  const fs::path truth = fs::path(::testing::TempDir()) /
                         ("eval_truth_activity_" + std::to_string(getpid()) + ".json");
  std::ofstream(truth) << nlohmann::json{{"frames", {{{"index", 0}, {"people", people}}}}}.dump();
  auto e = EvaluateSkeletonFiles(WriteDetections(), truth, {});
  ASSERT_TRUE(e.ok()) << e.status().ToString();
  ASSERT_EQ(e->by_activity.size(), 2u);
  const CaseFigures& sitting = e->by_activity.at("sitting");
  EXPECT_EQ(sitting.person_frames, 1);
  EXPECT_EQ(sitting.matched, 1);
  EXPECT_NEAR(sitting.sum_mpjpe_m, 0.1, 1e-9);
  EXPECT_NEAR(sitting.sum_pck_matched, 1.0, 1e-12);
  EXPECT_EQ(e->by_activity.at("bending").matched, 0);
  auto j = EvaluateSkeletonFilesJson({WriteDetections(), WriteDetections()}, {truth, truth}, {});
  ASSERT_TRUE(j.ok());
  const nlohmann::json& overall = (*j)["overall"]["by_activity"];
  EXPECT_EQ(overall["sitting"]["person_frames"], 2);
  EXPECT_NEAR(overall["sitting"]["pck_all"].get<double>(), 1.0, 1e-12);
  EXPECT_NEAR(overall["bending"]["recall"].get<double>(), 0.0, 1e-12);
  EXPECT_NEAR(overall["bending"]["pck_all"].get<double>(), 0.0, 1e-12);
  // Without activities there is no split.
  auto plain = EvaluateSkeletonFilesJson({WriteDetections()}, {WriteTruth()}, {});
  ASSERT_TRUE(plain.ok());
  EXPECT_FALSE((*plain)["overall"].contains("by_activity"));
}

}  // namespace
}  // namespace hybridmap
