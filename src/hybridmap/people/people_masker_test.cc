#include "hybridmap/people/people_masker.h"

#include <gtest/gtest.h>

namespace hybridmap::people {
namespace {

// A person standing 3 m in front of a camera at the origin looking along +z (camera frame =
// world frame), y down: head at y = -0.7, feet at y = +0.9.
Skeleton Standing(double x) {
  Skeleton s;
  s.keypoint_set = KeypointSetId::kCoco17;
  s.points_world.assign(17, Eigen::Vector3d(x, 0, 3));
  auto set = [&](int i, double dx, double y) { s.points_world[i] = Eigen::Vector3d(x + dx, y, 3); };
  set(coco17::kNose, 0, -0.7);
  for (int i : {coco17::kLeftEye, coco17::kRightEye, coco17::kLeftEar, coco17::kRightEar})
    set(i, 0, -0.72);
  set(coco17::kLeftShoulder, 0.2, -0.5);
  set(coco17::kRightShoulder, -0.2, -0.5);
  set(coco17::kLeftElbow, 0.25, -0.2);
  set(coco17::kRightElbow, -0.25, -0.2);
  set(coco17::kLeftWrist, 0.25, 0.05);
  set(coco17::kRightWrist, -0.25, 0.05);
  set(coco17::kLeftHip, 0.12, 0.0);
  set(coco17::kRightHip, -0.12, 0.0);
  set(coco17::kLeftKnee, 0.12, 0.45);
  set(coco17::kRightKnee, -0.12, 0.45);
  set(coco17::kLeftAnkle, 0.12, 0.85);
  set(coco17::kRightAnkle, -0.12, 0.85);
  s.scores.assign(17, 1.0f);
  return s;
}

Frame TestFrame() {
  Frame f;
  f.color_camera = {120, 90, 60.0, 60.0, 59.5, 44.5};
  return f;
}

TEST(BoundingVolumeMaskerTest, CoversTheBodyAndNothingBehindTheCamera) {
  BoundingVolumeMasker masker{BoundingVolumeOptions()};
  const Frame f = TestFrame();
  auto mask = masker.MakeMask(f, {Standing(0.0)});
  ASSERT_TRUE(mask.ok()) << mask.status().ToString();
  // The centre line from head to feet is covered; far left and right are not.
  for (double y : {-0.7, -0.3, 0.0, 0.4, 0.85}) {
    const Eigen::Vector2d uv = f.color_camera.Project(Eigen::Vector3d(0, y, 3));
    EXPECT_EQ((*mask)(static_cast<int>(std::lround(uv.x())), static_cast<int>(std::lround(uv.y()))),
              kMaskOn)
        << y;
  }
  EXPECT_EQ((*mask)(2, 45), 0);
  EXPECT_EQ((*mask)(117, 45), 0);
  // A person behind the camera leaves the mask empty.
  Skeleton behind = Standing(0.0);
  for (auto& p : behind.points_world) p.z() = -3;
  auto empty = masker.MakeMask(f, {behind});
  ASSERT_TRUE(empty.ok());
  for (size_t i = 0; i < empty->size(); ++i) ASSERT_EQ(empty->data()[i], 0);
}

TEST(BoundingVolumeMaskerTest, DilationGrowsTheMaskAndBadInputIsAnError) {
  BoundingVolumeOptions options;
  BoundingVolumeMasker plain(options);
  options.dilation_px = 3;
  BoundingVolumeMasker dilated(options);
  const Frame f = TestFrame();
  auto a = plain.MakeMask(f, {Standing(0.5)});
  auto b = dilated.MakeMask(f, {Standing(0.5)});
  ASSERT_TRUE(a.ok() && b.ok());
  size_t na = 0, nb = 0;
  for (size_t i = 0; i < a->size(); ++i) {
    na += a->data()[i] != 0;
    nb += b->data()[i] != 0;
    if (a->data()[i]) {
      ASSERT_TRUE(b->data()[i]);
    }
  }
  EXPECT_GT(nb, na);
  Skeleton broken = Standing(0);
  broken.points_world.pop_back();
  EXPECT_FALSE(plain.MakeMask(f, {broken}).ok());
  options.slices = 2;
  EXPECT_NE(options.Validate().message().find("slices"), std::string::npos);
  EXPECT_FALSE(MakePeopleMasker("mask_rcnn", BoundingVolumeOptions()).ok());
  EXPECT_TRUE(MakePeopleMasker("bounding_volumes", BoundingVolumeOptions()).ok());
}

}  // namespace
}  // namespace hybridmap::people
