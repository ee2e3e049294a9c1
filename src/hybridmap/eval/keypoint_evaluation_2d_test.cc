#include "hybridmap/eval/keypoint_evaluation_2d.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <fstream>

namespace hybridmap {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

fs::path Write(const std::string& name, const std::string& text) {
  const fs::path path =
      fs::path(::testing::TempDir()) / (std::to_string(getpid()) + "_eval2d_" + name);
  std::ofstream(path) << text;
  return path;
}

// Keypoint k of a person at x offset dx: (100 + dx + 2 k, 100 + 10 k); box 100x200.
double X(int k, double dx) { return 100.0 + dx + 2 * k; }
double Y(int k) { return 100.0 + 10 * k; }

json Annotation(int id, int image_id, double dx) {
  json k = json::array();
  for (int q = 0; q < 17; ++q) k.insert(k.end(), {X(q, dx), Y(q), 2});
  return {{"id", id},        {"image_id", image_id}, {"category_id", 1},
          {"keypoints", k},  {"num_keypoints", 17},  {"bbox", {90 + dx, 90, 100, 200}},
          {"area", 10000.0}, {"iscrowd", 0}};
}

// b.jpg (id 20) with people at dx 0 and 400; a.jpg (id 10) with one at dx 0: frame 0 is a.jpg.
fs::path WriteCoco() {
  const json coco = {
      {"images", {{{"id", 20}, {"file_name", "b.jpg"}}, {{"id", 10}, {"file_name", "a.jpg"}}}},
      {"annotations", {Annotation(1, 20, 0.0), Annotation(2, 20, 400.0), Annotation(3, 10, 0.0)}},
      {"categories", {{{"id", 1}, {"name", "person"}}}}};
  return Write("coco.json", coco.dump());
}

// A detection at dx, the keypoints 0 px off (COCO-17, under "unplaced") or, for BlazePose-33
// (under a person's "image"), placed by name, the others far away (they must not count).
json ImageDetection(const std::string& set, double dx, double score) {
  const int coco_in_blazepose[17] = {0, 2, 5, 7, 8, 11, 12, 13, 14, 15, 16, 23, 24, 25, 26, 27, 28};
  json k = json::array();
  if (set == "coco17") {
    for (int q = 0; q < 17; ++q) k.push_back({X(q, dx), Y(q), 0.9});
  } else {
    for (int q = 0; q < 33; ++q) k.push_back({5000.0, 5000.0, 0.9});
    for (int q = 0; q < 17; ++q) k[coco_in_blazepose[q]] = {X(q, dx), Y(q), 0.9};
  }
  return {{"keypoint_set", set}, {"keypoints", k}, {"box", {0, 0, 1, 1}}, {"score", score}};
}

// Frame 0 (a.jpg): its person found (BlazePose, placed) and a false positive ranked first;
// frame 1 (b.jpg): the person at dx 0 found (COCO-17, unplaced), the one at 400 missed.
fs::path WriteDetections() {
  const json f0 = {{"frame", 0},
                   {"people",
                    {{{"track_id", 0},
                      {"keypoint_set", "blazepose33"},
                      {"image", ImageDetection("blazepose33", 0.0, 0.8)}}}},
                   {"unplaced", {ImageDetection("coco17", 2000.0, 0.95)}}};
  const json f1 = {
      {"frame", 1}, {"people", json::array()}, {"unplaced", {ImageDetection("coco17", 0.0, 0.9)}}};
  return Write("dets.jsonl", f0.dump() + "\n" + f1.dump() + "\n");
}

TEST(EvaluateKeypoints2dFiles, CocoGroundTruthFiguresAndJson) {
  StatusOr<Keypoint2dSequenceEvaluation> e =
      EvaluateKeypoints2dFiles(WriteDetections(), WriteCoco(), {}, {});
  ASSERT_TRUE(e.ok()) << e.status().ToString();
  ASSERT_EQ(e->images.size(), 2u);
  EXPECT_EQ(e->image_names[0], "a.jpg");
  EXPECT_EQ(e->images[0].matched, 1);
  EXPECT_EQ(e->images[0].false_positives, 1);
  EXPECT_EQ(e->images[1].truth_people, 2);
  EXPECT_EQ(e->images[1].matched, 1);

  StatusOr<json> j = EvaluateKeypoints2dFilesJson({WriteDetections()}, {WriteCoco()}, {}, {});
  ASSERT_TRUE(j.ok()) << j.status().ToString();
  EXPECT_EQ((*j)["mode"], "2d");
  const json& s = (*j)["sequences"][0];
  EXPECT_EQ(s["truth_people"], 3);
  EXPECT_EQ(s["matched"], 2);
  EXPECT_EQ(s["false_positives"], 1);
  EXPECT_NEAR(s["recall"].get<double>(), 2.0 / 3.0, 1e-12);
  EXPECT_NEAR(s["precision"].get<double>(), 2.0 / 3.0, 1e-12);
  EXPECT_NEAR(s["pck_matched"].get<double>(), 1.0, 1e-12);
  EXPECT_NEAR(s["pck_all"].get<double>(), 2.0 / 3.0, 1e-12);
  EXPECT_NEAR(s["oks_mean"].get<double>(), 1.0, 1e-12);
  // Ranked: the false positive (0.95), the two hits (0.9, 0.8): precision 0, 1/2, 2/3 at recall
  // 0, 1/3, 2/3; made monotone, 2/3 up to recall 2/3 (67 of the 101 points), 0 after.
  EXPECT_NEAR(s["ap"].get<double>(), 67.0 / 101.0 * 2.0 / 3.0, 1e-9);
  EXPECT_NEAR(s["ar"].get<double>(), 2.0 / 3.0, 1e-12);
  EXPECT_EQ((*j)["overall"]["sequences"], 1);
  EXPECT_EQ((*j)["overall"]["ap"], s["ap"]);

  // Two sequences pool their people and images (COCO's AP over all of them together).
  Keypoint2dEvaluationOptions per_frame;
  per_frame.per_frame = true;
  StatusOr<json> two = EvaluateKeypoints2dFilesJson({WriteDetections(), WriteDetections()},
                                                    {WriteCoco(), WriteCoco()}, {}, per_frame);
  ASSERT_TRUE(two.ok());
  EXPECT_EQ((*two)["overall"]["truth_people"], 6);
  EXPECT_NEAR((*two)["overall"]["ap"].get<double>(), s["ap"].get<double>(), 1e-9);
  EXPECT_EQ((*two)["sequences"][0]["per_frame"][1]["image"], "b.jpg");
  EXPECT_NEAR((*two)["sequences"][0]["per_frame"][1]["recall"].get<double>(), 0.5, 1e-12);
}

TEST(EvaluateKeypoints2dFiles, ImageListsMapFramesToImages) {
  // One-photo runs: each run's frame 0 is the image its list names.
  const json f0 = {{"frame", 0},
                   {"people", json::array()},
                   {"unplaced", {ImageDetection("coco17", 400.0, 0.9)}}};
  const fs::path run_b = Write("run_b.jsonl", f0.dump() + "\n");
  StatusOr<json> j = EvaluateKeypoints2dFilesJson({run_b}, {WriteCoco()}, {{"b.jpg"}},
                                                  Keypoint2dEvaluationOptions{});
  ASSERT_TRUE(j.ok()) << j.status().ToString();
  EXPECT_EQ((*j)["sequences"][0]["truth_people"], 2);
  EXPECT_EQ((*j)["sequences"][0]["matched"], 1);
  // By the default rule frame 0 is a.jpg, where the detection is a false positive.
  StatusOr<json> d = EvaluateKeypoints2dFilesJson({run_b}, {WriteCoco()}, {}, {});
  ASSERT_TRUE(d.ok());
  EXPECT_EQ((*d)["sequences"][0]["matched"], 0);
  EXPECT_EQ((*d)["sequences"][0]["false_positives"], 1);

  const Status unknown =
      EvaluateKeypoints2dFilesJson({run_b}, {WriteCoco()}, {{"c.jpg"}}, {}).status();
  EXPECT_NE(unknown.message().find("no image with file_name 'c.jpg'"), std::string::npos)
      << unknown.ToString();
  // Frame 1 has no image in a one-name list.
  const Status missing =
      EvaluateKeypoints2dFilesJson({WriteDetections()}, {WriteCoco()}, {{"a.jpg"}}, {}).status();
  EXPECT_NE(missing.message().find("dets.jsonl:2 (frame 1): the frame has no image"),
            std::string::npos)
      << missing.ToString();
  EXPECT_FALSE(
      EvaluateKeypoints2dFilesJson({run_b}, {WriteCoco()}, {{"a.jpg"}, {"b.jpg"}}, {}).ok());
  Keypoint2dEvaluationOptions bad;
  bad.metrics.pck_alpha = 0.0;
  EXPECT_EQ(EvaluateKeypoints2dFiles(run_b, WriteCoco(), {}, bad).status().code(),
            StatusCode::kInvalidArgument);
}

TEST(EvaluateKeypoints2dFiles, SimGroundTruth) {
  // A sim frame 5 with one person, its keypoints those of dx 0, visible from the shoulders on.
  json px = json::array(), visible = json::array();
  for (int k = 0; k < 17; ++k) {
    px.push_back({X(k, 0.0), Y(k)});
    visible.push_back(k >= 5);
  }
  const json sim = {
      {"frames",
       {{{"index", 5},
         {"people",
          {{{"id", 0}, {"mask_pixels", 5000}, {"coco17_px", px}, {"coco17_visible", visible}}}}}}}};
  const fs::path truth = Write("sim.json", sim.dump());
  // Detected with the wrists 30 px off: box of the visible keypoints 22 x 110, PCK@0.2 radius
  // 22 px, so 10 of the 12 visible keypoints are correct.
  json det = ImageDetection("coco17", 0.0, 0.9);
  det["keypoints"][9][0] = X(9, 0.0) + 30.0;
  det["keypoints"][10][0] = X(10, 0.0) + 30.0;
  const fs::path run =
      Write("sim_run.jsonl",
            json{{"frame", 5}, {"people", json::array()}, {"unplaced", {det}}}.dump() + "\n");
  StatusOr<json> j = EvaluateKeypoints2dFilesJson({run}, {truth}, {}, {});
  ASSERT_TRUE(j.ok()) << j.status().ToString();
  const json& s = (*j)["sequences"][0];
  EXPECT_EQ(s["matched"], 1);
  EXPECT_NEAR(s["pck_matched"].get<double>(), 10.0 / 12.0, 1e-12);
  // OKS over the 12 visible keypoints, s^2 the mask's 5000 pixels.
  const double kappa = 2 * kCocoKeypointSigmas[9];
  const double term = std::exp(-900.0 / (2.0 * 5000.0 * kappa * kappa));
  EXPECT_NEAR(s["oks_mean"].get<double>(), (10.0 + 2.0 * term) / 12.0, 1e-9);
  // An image list needs COCO's file names.
  EXPECT_FALSE(EvaluateKeypoints2dFilesJson({run}, {truth}, {{"a.jpg"}}, {}).ok());
}

}  // namespace
}  // namespace hybridmap
