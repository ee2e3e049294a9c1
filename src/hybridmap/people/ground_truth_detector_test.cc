#include "hybridmap/people/ground_truth_detector.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <fstream>
#include <nlohmann/json.hpp>

namespace hybridmap::people {
namespace {

namespace fs = std::filesystem;

PinholeCamera Camera() { return {640, 480, 500.0, 500.0, 319.5, 239.5}; }

// Camera 1.5 m above the floor looking along world +y (world z up).
Rigid3d LevelCamera() {
  Eigen::Matrix3d r;
  r.col(0) = Eigen::Vector3d(1, 0, 0);
  r.col(1) = Eigen::Vector3d(0, 0, -1);
  r.col(2) = Eigen::Vector3d(0, 1, 0);
  return Rigid3d(r, Eigen::Vector3d(0, 0, 1.5));
}

// Frame 7: person 0 at y = 3 m, all visible; person 1 with only 2 visible keypoints.
fs::path WriteTruth() {
  nlohmann::json people = nlohmann::json::array();
  for (int id = 0; id < 2; ++id) {
    nlohmann::json points = nlohmann::json::array(), visible = nlohmann::json::array();
    for (int k = 0; k < coco17::kCount; ++k) {
      points.push_back({0.1 * k - 0.8 + 3.0 * id, 3.0, 0.1 * k});
      visible.push_back(id == 0 || k < 2);
    }
    people.push_back({{"id", id}, {"coco17", points}, {"coco17_visible", visible}});
  }
  const nlohmann::json j = {{"frames", {{{"index", 7}, {"timestamp_s", 0.7}, {"people", people}}}}};
  // One file per process: CTest runs this binary's tests in parallel processes.
  const fs::path path =
      fs::path(::testing::TempDir()) / ("gt_skeletons_" + std::to_string(getpid()) + ".json");
  std::ofstream(path) << j.dump();
  return path;
}

DetectorFrame Frame(const ColorImage& color, int index) {
  DetectorFrame f;
  f.color = &color;
  f.camera = Camera();
  f.world_from_camera = LevelCamera();
  f.frame_index = index;
  return f;
}

TEST(GroundTruthDetector, ReplaysTheFramesPeopleProjected) {
  SkeletonDetectorOptions options;
  options.type = "ground_truth";
  options.ground_truth_file = WriteTruth().string();
  auto detector = MakeSkeletonDetector(options);
  ASSERT_TRUE(detector.ok()) << detector.status().ToString();
  const ColorImage color(640, 480);
  StatusOr<std::vector<DetectedPerson>> found = (*detector)->Detect(Frame(color, 7));
  ASSERT_TRUE(found.ok()) << found.status().ToString();
  ASSERT_EQ(found->size(), 1u);  // person 1 has too few visible keypoints
  const DetectedPerson& p = (*found)[0];
  ASSERT_TRUE(p.world.has_value());
  EXPECT_EQ(p.world->keypoint_set, KeypointSetId::kCoco17);
  ASSERT_EQ(p.world->points_world.size(), 17u);
  EXPECT_TRUE(p.world->points_world[3].isApprox(Eigen::Vector3d(-0.5, 3.0, 0.3)));
  // Keypoint 3 at camera (-0.5, 1.2, 3.0): pixel (319.5 - 83.33, 239.5 + 200).
  EXPECT_NEAR(p.image.points_px[3].x(), 319.5 - 500.0 * 0.5 / 3.0, 1e-9);
  EXPECT_NEAR(p.image.points_px[3].y(), 239.5 + 500.0 * 1.2 / 3.0, 1e-9);
  EXPECT_FLOAT_EQ(p.image.scores[3], 1.0f);
  EXPECT_EQ((*detector)->keypoint_set(), KeypointSetId::kCoco17);
}

TEST(GroundTruthDetector, SeededNoiseRepeatsAndHasItsSpread) {
  GroundTruthDetectorOptions options;
  options.file = WriteTruth();
  options.noise_m = 0.05;
  options.seed = 3;
  auto a = MakeGroundTruthDetector(options);
  auto b = MakeGroundTruthDetector(options);
  ASSERT_TRUE(a.ok() && b.ok());
  const ColorImage color(640, 480);
  auto pa = (*a)->Detect(Frame(color, 7));
  auto pb = (*b)->Detect(Frame(color, 7));
  ASSERT_TRUE(pa.ok() && pb.ok());
  double sq = 0.0;
  for (int k = 0; k < 17; ++k) {
    const Eigen::Vector3d qa = (*pa)[0].world->points_world[k];
    EXPECT_EQ(qa, (*pb)[0].world->points_world[k]);
    const Eigen::Vector3d truth(0.1 * k - 0.8, 3.0, 0.1 * k);
    sq += (qa - truth).squaredNorm();
  }
  const double rms = std::sqrt(sq / (17 * 3));
  EXPECT_GT(rms, 0.025);
  EXPECT_LT(rms, 0.08);
  options.seed = 4;
  auto c = MakeGroundTruthDetector(options);
  ASSERT_TRUE(c.ok());
  EXPECT_NE((*(*c)->Detect(Frame(color, 7)))[0].world->points_world[0],
            (*pa)[0].world->points_world[0]);
}

TEST(GroundTruthDetector, ClearErrors) {
  SkeletonDetectorOptions options;
  options.type = "ground_truth";
  EXPECT_NE(options.Validate().message().find("ground_truth_file"), std::string::npos);
  options.ground_truth_file = (fs::path(::testing::TempDir()) / "absent.json").string();
  EXPECT_FALSE(MakeSkeletonDetector(options).ok());

  const fs::path bad =
      fs::path(::testing::TempDir()) / ("gt_bad_" + std::to_string(getpid()) + ".json");
  std::ofstream(bad) << R"({"frames": [{"index": 0, "people": [{"id": 0, "coco17": [[0, 0]]}]}]})";
  options.ground_truth_file = bad.string();
  const Status s = MakeSkeletonDetector(options).status();
  EXPECT_NE(s.message().find("frames[0].people[0]"), std::string::npos) << s.ToString();
  EXPECT_NE(s.message().find("coco17"), std::string::npos) << s.ToString();

  options.ground_truth_file = WriteTruth().string();
  auto detector = MakeSkeletonDetector(options);
  ASSERT_TRUE(detector.ok());
  const ColorImage color(640, 480);
  EXPECT_EQ((*detector)->Detect(Frame(color, -1)).status().code(), StatusCode::kInvalidArgument);
  EXPECT_EQ((*detector)->Detect(Frame(color, 8)).status().code(), StatusCode::kNotFound);
}

}  // namespace
}  // namespace hybridmap::people
