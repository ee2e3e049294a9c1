#include "hybridmap/people/skeleton_detector.h"

#include <gtest/gtest.h>

#include "hybridmap/core/config.h"

namespace hybridmap::people {
namespace {

PinholeCamera Camera() { return {640, 480, 500.0, 500.0, 319.5, 239.5}; }

// Camera 1.5 m above the floor looking horizontally along world +y (world z up).
Rigid3d LevelCamera() {
  Eigen::Matrix3d r;
  r.col(0) = Eigen::Vector3d(1, 0, 0);   // camera x (right)
  r.col(1) = Eigen::Vector3d(0, 0, -1);  // camera y (down)
  r.col(2) = Eigen::Vector3d(0, 1, 0);   // camera z (forward)
  return Rigid3d(r, Eigen::Vector3d(0, 0, 1.5));
}

// A COCO-17 person standing at (x0, depth) on the floor, in the vertical plane facing the
// camera at the world origin (ankles 8 cm above the floor).
std::vector<Eigen::Vector3d> StandingPerson(double x0, double depth) {
  std::vector<Eigen::Vector3d> p(coco17::kCount);
  const double h[17] = {1.62, 1.66, 1.66, 1.64, 1.64, 1.42, 1.42, 1.12, 1.12,
                        0.85, 0.85, 0.92, 0.92, 0.50, 0.50, 0.08, 0.08};
  const Eigen::Vector3d across = Eigen::Vector3d(depth, -x0, 0.0).normalized();
  for (int k = 0; k < coco17::kCount; ++k) {
    const double side = k == 0 ? 0.0 : (k % 2 == 1 ? 0.15 : -0.15);  // odd = left
    p[k] = Eigen::Vector3d(x0, depth, h[k]) + side * across;
  }
  return p;
}

Skeleton2d Project(const std::vector<Eigen::Vector3d>& world, const Rigid3d& world_from_camera) {
  Skeleton2d s;
  for (const Eigen::Vector3d& p : world) {
    s.points_px.push_back(Camera().Project(world_from_camera.Inverse() * p));
    s.scores.push_back(0.9f);
  }
  s.score = 0.9f;
  return s;
}

TEST(SkeletonDetectorOptionsTest, ValidatesAndRoundTripsThroughYaml) {
  SkeletonDetectorOptions options;
  EXPECT_TRUE(options.Validate().ok());
  options.threads = 0;
  EXPECT_EQ(options.Validate().code(), StatusCode::kInvalidArgument);
  options = {};
  options.type = "lcrnet";
  const Status bad = options.Validate();
  EXPECT_EQ(bad.code(), StatusCode::kInvalidArgument);
  EXPECT_NE(bad.message().find("movenet"), std::string::npos) << bad.ToString();
  options = {};
  options.movenet.input_long_side_px = 250;
  EXPECT_FALSE(options.Validate().ok());
  options = {};
  options.mask_min_person_score = 1.5;
  EXPECT_NE(options.Validate().message().find("mask_min_person_score"), std::string::npos);

  SkeletonDetectorOptions read;
  options = {};
  options.threads = 2;
  options.movenet.min_person_score = 0.4;
  ASSERT_TRUE(config::FromYaml(config::ToYaml(options), &read, "test").ok());
  EXPECT_EQ(read.threads, 2);
  EXPECT_DOUBLE_EQ(read.movenet.min_person_score, 0.4);
}

TEST(SkeletonDetectorTest, MissingModelIsAClearError) {
  SkeletonDetectorOptions options;
  options.model_dir = "/nonexistent/models";
  auto detector = MakeSkeletonDetector(options);
  ASSERT_FALSE(detector.ok());
  const Status& s = detector.status();
  if (HaveOnnxRuntime()) {
    EXPECT_EQ(s.code(), StatusCode::kNotFound) << s.ToString();
    EXPECT_NE(s.message().find("/nonexistent/models/movenet-multipose-256x256.onnx"),
              std::string::npos)
        << s.ToString();
    EXPECT_NE(s.message().find("setup_models.sh"), std::string::npos) << s.ToString();
  } else {
    EXPECT_EQ(s.code(), StatusCode::kFailedPrecondition) << s.ToString();
  }
  EXPECT_FALSE(OnnxModel::Load("/nonexistent/x.onnx").ok());
  OnnxModelOptions runtime;
  runtime.intra_op_threads = 0;
  EXPECT_EQ(OnnxModel::Load("/nonexistent/x.onnx", runtime).status().code(),
            StatusCode::kInvalidArgument);
}

TEST(LetterboxTest, LongSideAndMultiplesOf32) {
  Letterbox lb = Letterbox::For(640, 480, 256);
  EXPECT_EQ(lb.input_width, 256);
  EXPECT_EQ(lb.input_height, 192);
  EXPECT_EQ(lb.offset_x, 0);
  EXPECT_EQ(lb.offset_y, 0);
  lb = Letterbox::For(480, 640, 256);
  EXPECT_EQ(lb.input_width, 192);
  EXPECT_EQ(lb.input_height, 256);
  lb = Letterbox::For(1280, 720, 256);
  EXPECT_EQ(lb.input_width, 256);
  EXPECT_EQ(lb.input_height, 160);
  EXPECT_EQ(lb.resized_height, 144);
  EXPECT_EQ(lb.offset_y, 8);
  // The input pixel (continuous) covering image pixel centre (x, y) maps back to it.
  const Eigen::Vector2d back =
      lb.ToImage({(100 + 0.5) * 256.0 / 1280, 8 + (50 + 0.5) * 0.2}, 1280, 720);
  EXPECT_NEAR(back.x(), 100.0, 1e-9);
  EXPECT_NEAR(back.y(), 50.0, 1e-9);
}

TEST(LetterboxTest, AnImageFillingPartOfTheInput) {
  // movenet.input_fill = 0.5: the same input, the image half its size in the middle.
  const Letterbox lb = Letterbox::For(640, 480, 256, 0.5);
  EXPECT_EQ(lb.input_width, 256);
  EXPECT_EQ(lb.input_height, 192);
  EXPECT_EQ(lb.resized_width, 128);
  EXPECT_EQ(lb.resized_height, 96);
  EXPECT_EQ(lb.offset_x, 64);
  EXPECT_EQ(lb.offset_y, 48);
  const Eigen::Vector2d back =
      lb.ToImage({64 + (100 + 0.5) * 0.2, 48 + (50 + 0.5) * 0.2}, 640, 480);
  EXPECT_NEAR(back.x(), 100.0, 1e-9);
  EXPECT_NEAR(back.y(), 50.0, 1e-9);
  MoveNetOptions options;
  options.input_fill = 0.2;
  EXPECT_NE(options.Validate().message().find("input_fill"), std::string::npos);
}

TEST(LetterboxTest, CopiesPixelsAndBlackBorders) {
  ColorImage image(64, 32, Rgb8{10, 20, 30});
  const Letterbox lb = Letterbox::For(64, 32, 64);
  ASSERT_EQ(lb.input_height, 32);
  std::vector<std::int32_t> input = LetterboxRgbInt32(image, lb);
  ASSERT_EQ(input.size(), 64u * 32u * 3u);
  EXPECT_EQ(input[0], 10);
  EXPECT_EQ(input[1], 20);
  EXPECT_EQ(input[2], 30);
  // A wide image is centred vertically between black rows.
  const ColorImage wide(64, 16, Rgb8{5, 6, 7});
  const Letterbox lb_wide = Letterbox::For(64, 16, 64);
  ASSERT_EQ(lb_wide.input_height, 32);
  ASSERT_EQ(lb_wide.offset_y, 8);
  input = LetterboxRgbInt32(wide, lb_wide);
  EXPECT_EQ(input[0], 0);
  EXPECT_EQ(input[(8 * 64) * 3], 5);
  EXPECT_EQ(input[(24 * 64) * 3], 0);
}

TEST(PlacementTest, OnTheFloorRecoversAStandingPerson) {
  const Rigid3d world_from_camera = LevelCamera();
  for (double x0 : {-1.0, 0.0, 0.8}) {
    for (double depth : {2.0, 3.5, 6.0}) {
      const auto truth = StandingPerson(x0, depth);
      const Skeleton2d seen = Project(truth, world_from_camera);
      auto placed = PlaceOnFloor(seen, Camera(), world_from_camera, 0.3);
      ASSERT_TRUE(placed.has_value());
      ASSERT_EQ(placed->points_world.size(), truth.size());
      // At 2 m the ankles fall below the image: the person is placed by the usual heights of
      // the hips and shoulders (this one's differ by 6 and 2 cm), not exactly.
      const bool ankles_in_view = seen.points_px[coco17::kLeftAnkle].y() < 479.0;
      for (size_t k = 0; k < truth.size(); ++k) {
        // Exact but for the mid-ankle taken in the image rather than in 3D (under 1 mm).
        EXPECT_NEAR((placed->points_world[k] - truth[k]).norm(), 0.0, ankles_in_view ? 1e-3 : 0.3)
            << "x0 " << x0 << " depth " << depth << " k " << k;
      }
    }
  }
}

TEST(PlacementTest, OnTheFloorWithoutFeetUsesHipAndShoulderHeights) {
  // A camera 2.2 m high looking 20 degrees down at a person 3 m ahead, the legs hidden.
  const double tilt = 20.0 * M_PI / 180.0;
  Eigen::Matrix3d r;
  r.col(0) = Eigen::Vector3d(1, 0, 0);
  r.col(1) = Eigen::Vector3d(0, std::sin(tilt), -std::cos(tilt));
  r.col(2) = Eigen::Vector3d(0, std::cos(tilt), -std::sin(tilt));
  const Rigid3d world_from_camera(r, Eigen::Vector3d(0, 0, 2.2));
  auto truth = StandingPerson(0.0, 3.0);
  for (int k : {coco17::kLeftHip, coco17::kRightHip}) truth[k].z() = 0.98;
  for (int k : {coco17::kLeftShoulder, coco17::kRightShoulder}) truth[k].z() = 1.40;
  Skeleton2d seen = Project(truth, world_from_camera);
  for (int k = coco17::kLeftKnee; k < coco17::kCount; ++k) seen.scores[k] = 0.05f;
  auto placed = PlaceOnFloor(seen, Camera(), world_from_camera, 0.3);
  ASSERT_TRUE(placed.has_value());
  for (int k = 0; k < coco17::kLeftKnee; ++k) {
    EXPECT_NEAR((placed->points_world[k] - truth[k]).norm(), 0.0, 1e-3) << "k " << k;
  }
  // Nothing of known height in view: no placement.
  for (int k = coco17::kLeftShoulder; k < coco17::kCount; ++k) seen.scores[k] = 0.05f;
  EXPECT_FALSE(PlaceOnFloor(seen, Camera(), world_from_camera, 0.3).has_value());
}

TEST(PlacementTest, NoFloorAheadNoPlacement) {
  const Rigid3d world_from_camera = LevelCamera();
  Skeleton2d seen = Project(StandingPerson(0.0, 3.0), world_from_camera);
  for (auto& p : seen.points_px) p.y() = 100.0;  // above the horizon
  EXPECT_FALSE(PlaceOnFloor(seen, Camera(), world_from_camera, 0.3).has_value());
  for (auto& s : seen.scores) s = 0.1f;
  EXPECT_FALSE(PlaceOnFloor(seen, Camera(), world_from_camera, 0.3).has_value());
}

TEST(PlacementTest, AtDepthUsesTheTorsoDepthAndEachKeypointsOwn) {
  const Rigid3d world_from_camera = LevelCamera();
  auto truth = StandingPerson(0.0, 3.0);  // all keypoints 3 m from the camera...
  truth[coco17::kLeftWrist].y() = 2.7;    // ...but the left hand, 0.3 m nearer
  const Skeleton2d seen = Project(truth, world_from_camera);
  // The torso's surface is seen kTorsoSurfaceM in front of its joints, the head's and the
  // limbs' their own depths in front; the right wrist's pixel shows the wall behind.
  DepthImage depth(640, 480, static_cast<float>(3.0 - kTorsoSurfaceM));
  auto paint = [&](int k, double z) {
    const Eigen::Vector2d& p = seen.points_px[k];
    depth(static_cast<int>(std::lround(p.x())), static_cast<int>(std::lround(p.y()))) =
        static_cast<float>(z);
  };
  for (int k = 0; k < coco17::kCount; ++k) {
    const bool torso = k >= coco17::kLeftShoulder && k <= coco17::kRightShoulder;
    const bool hip = k == coco17::kLeftHip || k == coco17::kRightHip;
    if (k <= coco17::kRightEar) paint(k, 3.0 - kHeadSurfaceM);
    if (!torso && !hip && k > coco17::kRightEar) paint(k, truth[k].y() - kLimbSurfaceM);
  }
  paint(coco17::kRightWrist, 6.0);
  auto placed = PlaceAtDepth(seen, Camera(), world_from_camera, depth, 0.3);
  ASSERT_TRUE(placed.has_value());
  for (size_t k = 0; k < truth.size(); ++k) {
    EXPECT_NEAR((placed->points_world[k] - truth[k]).norm(), 0.0, 1e-4) << k;
  }
  DepthImage empty(640, 480, 0.0f);
  EXPECT_FALSE(PlaceAtDepth(seen, Camera(), world_from_camera, empty, 0.3).has_value());
}

TEST(PlacementTest, CompleteUprightHangsUnseenLimbsBelowSeenJoints) {
  const Rigid3d world_from_camera = LevelCamera();
  const auto truth = StandingPerson(0.5, 3.5);  // all in view, the ankles too
  Skeleton2d seen = Project(truth, world_from_camera);
  Skeleton placed;
  placed.keypoint_set = KeypointSetId::kCoco17;
  placed.points_world = truth;
  placed.scores = seen.scores;
  // The left leg below the knee and the whole right arm unseen, their points wrong.
  seen.scores[coco17::kLeftAnkle] = 0.1f;
  for (int k : {coco17::kRightElbow, coco17::kRightWrist}) seen.scores[k] = 0.1f;
  for (int k : {coco17::kLeftAnkle, coco17::kRightElbow, coco17::kRightWrist}) {
    placed.points_world[k] = Eigen::Vector3d(9, 9, 9);
  }
  const Skeleton before = placed;
  ASSERT_TRUE(CompleteUpright(seen, Camera(), 0.3, &placed));
  // Straight below the nearest seen joint above, at the usual heights scaled by the root's
  // (hips 0.92 m against the usual 0.98 m; shoulders 1.42 m against 1.40 m).
  const Eigen::Vector3d knee = truth[coco17::kLeftKnee];
  EXPECT_NEAR((placed.points_world[coco17::kLeftAnkle] -
               Eigen::Vector3d(knee.x(), knee.y(), 0.08 * 0.92 / 0.98))
                  .norm(),
              0.0, 1e-9);
  const Eigen::Vector3d shoulder = truth[coco17::kRightShoulder];
  EXPECT_NEAR((placed.points_world[coco17::kRightElbow] -
               Eigen::Vector3d(shoulder.x(), shoulder.y(), 1.10 * 1.42 / 1.40))
                  .norm(),
              0.0, 1e-9);
  EXPECT_NEAR(placed.points_world[coco17::kRightWrist].z(), 0.85 * 1.42 / 1.40, 1e-9);
  // Seen joints stay.
  for (int k : {coco17::kLeftKnee, coco17::kRightAnkle, coco17::kLeftWrist, coco17::kNose}) {
    EXPECT_EQ(placed.points_world[k], before.points_world[k]) << k;
  }
  // A person lying down (hips at the floor) is not upright: nothing changes.
  Skeleton lying = before;
  for (auto& p : lying.points_world) p.z() = 0.1;
  EXPECT_FALSE(CompleteUpright(seen, Camera(), 0.3, &lying));
}

TEST(BoxTest, IoU) {
  EXPECT_DOUBLE_EQ(IoU({0, 0, 2, 2}, {0, 0, 2, 2}), 1.0);
  EXPECT_DOUBLE_EQ(IoU({0, 0, 2, 2}, {1, 0, 3, 2}), 1.0 / 3.0);
  EXPECT_DOUBLE_EQ(IoU({0, 0, 1, 1}, {2, 2, 3, 3}), 0.0);
}

}  // namespace
}  // namespace hybridmap::people
