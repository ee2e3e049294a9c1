// Conformance tests that every SkeletonDetector type passes (DESIGN section 4). Label: model.
#include <gtest/gtest.h>

#include <fstream>
#include <nlohmann/json.hpp>
#include <thread>

#include "hybridmap/io/image_io.h"
#include "hybridmap/people/model_testing.h"
#include "hybridmap/people/skeleton_detector.h"

namespace hybridmap::people {
namespace {

class SkeletonDetectorConformanceTest : public ::testing::TestWithParam<const char*> {
 protected:
  void SetUp() override {
    const std::filesystem::path dir = DefaultModelDir();
    for (const char* name : {"movenet-multipose-256x256.onnx", "movenet-multipose-192x256.onnx",
                             "blazepose-full-landmarks.onnx"}) {
      if (const std::string why = testing::MissingModel(dir / name); !why.empty()) {
        GTEST_SKIP() << why;
      }
    }
    SkeletonDetectorOptions options;
    options.type = GetParam();
    options.threads = 2;
    auto detector = MakeSkeletonDetector(options);
    ASSERT_TRUE(detector.ok()) << detector.status().ToString();
    detector_ = std::move(detector).value();
    auto image = ReadColorImage(std::filesystem::path(HYBRIDMAP_SOURCE_DIR) /
                                "data/people-sim-frames/frame-000035.jpg");
    ASSERT_TRUE(image.ok()) << image.status().ToString();
    image_ = std::move(image).value();
    frame_.color = &image_;
    // The frame's camera and pose (world z up, z = 0 the floor), from people.json.
    std::ifstream in(std::filesystem::path(HYBRIDMAP_SOURCE_DIR) /
                     "data/people-sim-frames/people.json");
    const nlohmann::json j = nlohmann::json::parse(in);
    const auto& c = j["camera"];
    frame_.camera = {c["width"], c["height"], c["fx"], c["fy"], c["cx"], c["cy"]};
    for (const auto& f : j["frames"]) {
      if (f["index"] != 35) continue;
      Eigen::Matrix4d m;
      for (int row = 0; row < 4; ++row) {
        for (int col = 0; col < 4; ++col) m(row, col) = f["world_from_camera"][row][col];
      }
      frame_.world_from_camera = *Rigid3d::FromMatrix(m);
    }
    frame_.floor_known = true;
  }

  std::unique_ptr<SkeletonDetector> detector_;
  ColorImage image_;
  DetectorFrame frame_;
};

void ExpectSame(const std::vector<DetectedPerson>& a, const std::vector<DetectedPerson>& b) {
  ASSERT_EQ(a.size(), b.size());
  for (size_t i = 0; i < a.size(); ++i) {
    EXPECT_EQ(a[i].image.points_px, b[i].image.points_px);
    EXPECT_EQ(a[i].image.scores, b[i].image.scores);
    ASSERT_EQ(a[i].world.has_value(), b[i].world.has_value());
    if (a[i].world) {
      EXPECT_EQ(a[i].world->points_world, b[i].world->points_world);
    }
  }
}

TEST_P(SkeletonDetectorConformanceTest, OutputsAreWellFormed) {
  auto people = detector_->Detect(frame_);
  ASSERT_TRUE(people.ok()) << people.status().ToString();
  EXPECT_GE(people->size(), 1u);
  EXPECT_LE(people->size(), 6u);
  int placed = 0;
  for (size_t i = 0; i < people->size(); ++i) {
    const DetectedPerson& p = (*people)[i];
    const int n = GetKeypointSet(p.image.keypoint_set).size();
    ASSERT_EQ(static_cast<int>(p.image.points_px.size()), n);
    ASSERT_EQ(static_cast<int>(p.image.scores.size()), n);
    EXPECT_GE(p.image.score, 0.0f);
    EXPECT_LE(p.image.score, 1.0f);
    if (i > 0) {
      EXPECT_LE(p.image.score, (*people)[i - 1].image.score) << "not best first";
    }
    for (int k = 0; k < n; ++k) {
      EXPECT_GE(p.image.scores[k], 0.0f);
      EXPECT_LE(p.image.scores[k], 1.0f);
      EXPECT_TRUE(p.image.points_px[k].allFinite());
    }
    EXPECT_GE(p.image.box_px.min_x, 0.0);
    EXPECT_LE(p.image.box_px.max_x, image_.width());
    EXPECT_GT(p.image.box_px.Area(), 0.0);
    if (!p.world) continue;  // e.g. no ankle in view for "movenet"
    ++placed;
    const int m = GetKeypointSet(p.world->keypoint_set).size();
    ASSERT_EQ(static_cast<int>(p.world->points_world.size()), m);
    ASSERT_EQ(static_cast<int>(p.world->scores.size()), m);
    EXPECT_EQ(p.world->track_id, -1);
    for (const Eigen::Vector3d& q : p.world->points_world) {
      EXPECT_TRUE(q.allFinite());
      EXPECT_GT(q.z(), -0.3) << "below the floor";
      EXPECT_LT(q.z(), 2.5) << "above any head";
    }
  }
  EXPECT_GE(placed, 1);
}

TEST_P(SkeletonDetectorConformanceTest, DeterministicAndThreadSafe) {
  auto first = detector_->Detect(frame_);
  ASSERT_TRUE(first.ok()) << first.status().ToString();
  std::vector<std::vector<DetectedPerson>> results(2);
  std::vector<Status> status(2);
  std::vector<std::thread> threads;
  for (int t = 0; t < 2; ++t) {
    threads.emplace_back([&, t] {
      for (int i = 0; i < 3; ++i) {
        auto r = detector_->Detect(frame_);
        status[t] = r.status();
        if (r.ok()) results[t] = std::move(r).value();
      }
    });
  }
  for (std::thread& t : threads) t.join();
  for (int t = 0; t < 2; ++t) {
    ASSERT_TRUE(status[t].ok()) << status[t].ToString();
    ExpectSame(*first, results[t]);
  }
}

TEST_P(SkeletonDetectorConformanceTest, NothingInAnEmptyFrameAndClearErrors) {
  ColorImage grey(640, 480, Rgb8{120, 120, 120});
  DetectorFrame empty = frame_;
  empty.color = &grey;
  auto none = detector_->Detect(empty);
  ASSERT_TRUE(none.ok()) << none.status().ToString();
  EXPECT_TRUE(none->empty());

  DetectorFrame no_colour = frame_;
  no_colour.color = nullptr;
  EXPECT_EQ(detector_->Detect(no_colour).status().code(), StatusCode::kInvalidArgument);
  DepthImage small(320, 240, 1.0f);
  DetectorFrame bad_depth = frame_;
  bad_depth.depth = &small;
  EXPECT_EQ(detector_->Detect(bad_depth).status().code(), StatusCode::kInvalidArgument);
}

INSTANTIATE_TEST_SUITE_P(People, SkeletonDetectorConformanceTest,
                         ::testing::Values("movenet", "movenet_blazepose"),
                         [](const auto& info) { return std::string(info.param); });

}  // namespace
}  // namespace hybridmap::people
