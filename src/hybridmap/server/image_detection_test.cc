// hybridmap detect's library: a fake detector for the files and the camera, the real models on
// a simulator frame for the skeletons and the masks.
#include "hybridmap/server/image_detection.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <cstdio>
#include <fstream>
#include <nlohmann/json.hpp>

#include "hybridmap/io/image_io.h"
#include "hybridmap/people/model_testing.h"
#include "hybridmap/people/onnx_model.h"

namespace hybridmap {
namespace {

namespace fs = std::filesystem;

// One upright COCO-17 person, 200 px tall, centred at (cx, 240), unplaced (no world).
class FakeDetector final : public people::SkeletonDetector {
 public:
  StatusOr<std::vector<people::DetectedPerson>> Detect(
      const people::DetectorFrame& frame) const override {
    last_camera = frame.camera;
    std::vector<people::DetectedPerson> out;
    for (double cx : {200.0, 450.0}) {
      people::DetectedPerson d;
      d.image.keypoint_set = people::KeypointSetId::kCoco17;
      const double ys[17] = {150, 145, 145, 148, 148, 180, 180, 220, 220,
                             255, 255, 260, 260, 300, 300, 345, 345};
      const double xs[17] = {0,   -5, 5,   -10, 10,  -25, 25,  -30, 30,
                             -30, 30, -15, 15,  -15, 15,  -15, 15};
      for (int k = 0; k < 17; ++k) {
        d.image.points_px.emplace_back(cx + xs[k], ys[k]);
        d.image.scores.push_back(0.9f);
      }
      d.image.box_px = {cx - 40, 140, cx + 40, 350};
      d.image.score = 0.8f;
      out.push_back(d);
    }
    people::DetectedPerson faint = out[0];
    faint.mask_only = true;
    out.push_back(faint);
    return out;
  }
  people::KeypointSetId keypoint_set() const override { return people::KeypointSetId::kCoco17; }
  mutable PinholeCamera last_camera;
};

TEST(ImageDetectionTest, AssumesTheFieldOfViewWithoutACalibration) {
  const PinholeCamera c = AssumedCamera(640, 480, 60.0);
  EXPECT_NEAR(c.fx, 320.0 / std::tan(M_PI / 6.0), 1e-9);
  EXPECT_DOUBLE_EQ(c.fx, c.fy);
  EXPECT_DOUBLE_EQ(c.cx, 319.5);
  EXPECT_DOUBLE_EQ(c.cy, 239.5);
  ImageDetectionOptions bad;
  bad.hfov_deg = 180.0;
  EXPECT_NE(bad.Validate().message().find("hfov_deg"), std::string::npos);
  bad = {};
  bad.masker = "paint";
  EXPECT_NE(bad.Validate().message().find("paint"), std::string::npos);
}

TEST(ImageDetectionTest, WritesSkeletonsMasksAndTheOverlay) {
  const ColorImage image(640, 480, Rgb8{90, 90, 90});
  FakeDetector detector;
  ImageDetectionOptions options;
  StatusOr<std::unique_ptr<people::PeopleMasker>> masker =
      people::MakePeopleMasker("bounding_volumes", people::BoundingVolumeOptions{});
  ASSERT_TRUE(masker.ok()) << masker.status().ToString();
  StatusOr<DetectedImage> r = DetectImage(image, std::nullopt, options, detector, masker->get());
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  EXPECT_NEAR(detector.last_camera.fx, AssumedCamera(640, 480, 60).fx, 1e-9);
  ASSERT_EQ(r->people.size(), 2u);  // the mask-only person is left out
  ASSERT_EQ(r->masks.size(), 2u);
  // Each person's mask covers its own keypoints and not the other person's.
  for (size_t i = 0; i < 2; ++i) {
    const Eigen::Vector2d hip = r->people[i].image.points_px[11];
    const Eigen::Vector2d other = r->people[1 - i].image.points_px[11];
    EXPECT_EQ(r->masks[i](static_cast<int>(hip.x()), static_cast<int>(hip.y())), 255);
    EXPECT_EQ(r->masks[i](static_cast<int>(other.x()), static_cast<int>(other.y())), 0);
  }
  const fs::path dir = fs::path(::testing::TempDir()) / ("detect_" + std::to_string(getpid()));
  ASSERT_TRUE(WriteImageDetection(dir, "photo.jpg", *r).ok());
  std::ifstream in(dir / "skeletons.json");
  const nlohmann::json j = nlohmann::json::parse(in);
  EXPECT_EQ(j["width"], 640);
  EXPECT_NE(j["camera"]["source"].get<std::string>().find("assumed: 60"), std::string::npos);
  ASSERT_EQ(j["people"].size(), 2u);
  EXPECT_EQ(j["people"][0]["placed"], false);
  EXPECT_FALSE(j["people"][0].contains("keypoints"));  // 3D only where placed
  EXPECT_EQ(j["people"][0]["image"]["keypoints"].size(), 17u);
  EXPECT_EQ(j["people"][1]["mask"], "masks/person-01.png");
  EXPECT_GT(j["people"][1]["mask_pixels"].get<int>(), 1000);
  StatusOr<Mask> all = ReadMaskPng(dir / "mask.png");
  ASSERT_TRUE(all.ok());
  EXPECT_EQ((*all)(200, 260), 255);
  EXPECT_EQ((*all)(10, 10), 0);
  StatusOr<ColorImage> overlay = ReadColorImage(dir / "overlay.png");
  ASSERT_TRUE(overlay.ok());
  EXPECT_FALSE((*overlay)(200, 260) == (Rgb8{90, 90, 90}));  // tinted
  EXPECT_TRUE((*overlay)(10, 10) == (Rgb8{90, 90, 90}));

  // A calibration of another size is an error naming it.
  CameraCalibration calib;
  calib.camera = {960, 720, 900, 900, 480, 360};
  calib.source = "tello.yaml";
  StatusOr<DetectedImage> wrong = DetectImage(image, calib, options, detector, nullptr);
  ASSERT_FALSE(wrong.ok());
  EXPECT_NE(wrong.status().message().find("tello.yaml"), std::string::npos)
      << wrong.status().ToString();
}

TEST(ImageDetectionTest, TheRealModelsPlaceAndMaskTheSimulatorsPeople) {
  // data/people-sim-frames frame 12: people of the simulator with their true keypoints; the
  // camera given as a calibration. Each person found gets a mask holding its visible true
  // keypoints, and a 3D skeleton in the camera's frame at about the true distance.
  const fs::path data = fs::path(HYBRIDMAP_SOURCE_DIR) / "data/people-sim-frames";
  const std::string skip =
      people::testing::MissingModel(people::DefaultModelDir() / "blazepose-full.onnx");
  if (!skip.empty()) GTEST_SKIP() << skip;
  std::ifstream in(data / "people.json");
  const nlohmann::json truth = nlohmann::json::parse(in);
  CameraCalibration calib;
  const auto& c = truth["camera"];
  calib.camera = {c["width"], c["height"], c["fx"], c["fy"], c["cx"], c["cy"]};
  calib.source = "people.json";
  ImageDetectionOptions options;
  StatusOr<std::unique_ptr<people::SkeletonDetector>> detector =
      people::MakeSkeletonDetector(options.detector);
  ASSERT_TRUE(detector.ok()) << detector.status().ToString();
  StatusOr<std::unique_ptr<people::PeopleMasker>> masker =
      people::MakePeopleMasker(options.masker, people::BoundingVolumeOptions{});
  ASSERT_TRUE(masker.ok()) << masker.status().ToString();
  int people_checked = 0, keypoints = 0, on_mask = 0;
  std::vector<double> ratios;  // placed distance over the true one
  for (const auto& f : truth["frames"]) {
    StatusOr<ColorImage> image = ReadColorImage(data / f["image"].get<std::string>());
    ASSERT_TRUE(image.ok());
    StatusOr<DetectedImage> r = DetectImage(*image, calib, options, **detector, masker->get());
    ASSERT_TRUE(r.ok()) << r.status().ToString();
    Eigen::Matrix4d m;
    for (int a = 0; a < 4; ++a) {
      for (int b = 0; b < 4; ++b) m(a, b) = f["world_from_camera"][a][b];
    }
    const Rigid3d camera_from_world = Rigid3d::FromMatrix(m)->Inverse();
    for (const auto& p : f["people"]) {
      int visible = 0;
      for (const auto& v : p["coco17_visible"]) visible += v.get<bool>() ? 1 : 0;
      if (visible < 12) continue;
      // The detection whose mid-hip is nearest the true one's pixel.
      const Eigen::Vector2d hip_px(
          0.5 * (p["coco17_px"][11][0].get<double>() + p["coco17_px"][12][0].get<double>()),
          0.5 * (p["coco17_px"][11][1].get<double>() + p["coco17_px"][12][1].get<double>()));
      int best = -1;
      double best_d = 40.0;
      for (size_t i = 0; i < r->people.size(); ++i) {
        const auto& q = r->people[i].image.points_px;
        const double d = (0.5 * (q[11] + q[12]) - hip_px).norm();
        if (d < best_d) best_d = d, best = static_cast<int>(i);
      }
      if (best < 0) continue;
      ++people_checked;
      for (int k = 0; k < 17; ++k) {
        if (!p["coco17_visible"][k].get<bool>()) continue;
        ++keypoints;
        const int x = static_cast<int>(std::lround(p["coco17_px"][k][0].get<double>()));
        const int y = static_cast<int>(std::lround(p["coco17_px"][k][1].get<double>()));
        on_mask += r->masks[static_cast<size_t>(best)].Contains(x, y) &&
                           r->masks[static_cast<size_t>(best)](x, y) == 255
                       ? 1
                       : 0;
      }
      const people::DetectedPerson& d = r->people[static_cast<size_t>(best)];
      ASSERT_TRUE(d.world.has_value());
      const auto& w = d.world->points_world;
      const Eigen::Vector3d hip = d.world->keypoint_set == people::KeypointSetId::kBlazePose33
                                      ? Eigen::Vector3d(0.5 * (w[23] + w[24]))
                                      : Eigen::Vector3d(0.5 * (w[11] + w[12]));
      const Eigen::Vector3d true_hip =
          camera_from_world *
          Eigen::Vector3d(
              0.5 * (p["coco17"][11][0].get<double>() + p["coco17"][12][0].get<double>()),
              0.5 * (p["coco17"][11][1].get<double>() + p["coco17"][12][1].get<double>()),
              0.5 * (p["coco17"][11][2].get<double>() + p["coco17"][12][2].get<double>()));
      ratios.push_back(hip.norm() / true_hip.norm());
    }
  }
  EXPECT_GE(people_checked, 8);
  // BlazePose's body size alone: the median person within 20 % of the true distance (these
  // rendered people come out 17 % too far: BlazePose takes them for larger than they are),
  // most within 35 % (its sigma is about 0.18).
  std::sort(ratios.begin(), ratios.end());
  ASSERT_FALSE(ratios.empty());
  EXPECT_NEAR(ratios[ratios.size() / 2], 1.0, 0.2);
  const auto near = std::count_if(ratios.begin(), ratios.end(),
                                  [](double x) { return std::abs(x - 1.0) < 0.35; });
  EXPECT_GE(static_cast<double>(near) / ratios.size(), 0.8);
  for (double x : ratios) std::printf("%.3f ", x);
  std::printf("(%d people, %d of %d keypoints on their masks)\n", people_checked, on_mask,
              keypoints);
  EXPECT_GT(static_cast<double>(on_mask) / keypoints, 0.8) << on_mask << " of " << keypoints;
}

}  // namespace
}  // namespace hybridmap
