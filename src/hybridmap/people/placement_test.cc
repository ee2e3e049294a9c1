// Placement without depth: the posture from 3D keypoints, the fusion of distance evidence, and
// PlaceMetricSkeleton on synthetic BlazePose results of people standing, sitting and bending.
#include "hybridmap/people/placement.h"

#include <gtest/gtest.h>

#include <cmath>
#include <map>
#include <string>

#include "hybridmap/people/blazepose.h"
#include "hybridmap/people/posture.h"

namespace hybridmap::people {
namespace {

// A BlazePose-33 body in the world (z up, metres) from its main joints; the face, hands and
// feet follow the head, wrists and ankles. The person faces -y.
struct Joints {
  Eigen::Vector3d head, shoulder[2], elbow[2], wrist[2], hip[2], knee[2], ankle[2];
};

std::vector<Eigen::Vector3d> Body33(const Joints& j) {
  std::vector<Eigen::Vector3d> p(33, j.head);
  const Eigen::Vector3d front(0.0, -0.08, 0.0), side(0.03, 0.0, 0.0);
  p[0] = j.head + front;
  for (int k = 1; k <= 3; ++k) p[k] = j.head + front + side * k + Eigen::Vector3d(0, 0, 0.03);
  for (int k = 4; k <= 6; ++k) p[k] = j.head + front - side * (k - 3) + Eigen::Vector3d(0, 0, 0.03);
  p[7] = j.head + 3.0 * side, p[8] = j.head - 3.0 * side;
  p[9] = j.head + front + side - Eigen::Vector3d(0, 0, 0.04);
  p[10] = j.head + front - side - Eigen::Vector3d(0, 0, 0.04);
  for (int s = 0; s < 2; ++s) {
    p[11 + s] = j.shoulder[s], p[13 + s] = j.elbow[s], p[15 + s] = j.wrist[s];
    for (int k : {17, 19, 21}) p[k + s] = j.wrist[s] - Eigen::Vector3d(0, 0, 0.06);
    p[23 + s] = j.hip[s], p[25 + s] = j.knee[s], p[27 + s] = j.ankle[s];
    const double floor_z = j.ankle[s].z() - 0.06;
    p[29 + s] = Eigen::Vector3d(j.ankle[s].x(), j.ankle[s].y() + 0.05, floor_z);
    p[31 + s] = Eigen::Vector3d(j.ankle[s].x(), j.ankle[s].y() - 0.15, floor_z);
  }
  return p;
}

Joints Standing(double y) {
  Joints j;
  j.head = {0, y, 1.62};
  for (int s = 0; s < 2; ++s) {
    const double x = s == 0 ? 0.1 : -0.1;
    j.shoulder[s] = {2 * x, y, 1.40}, j.elbow[s] = {2.5 * x, y, 1.15};
    j.wrist[s] = {2.5 * x, y, 0.90}, j.hip[s] = {x, y, 0.95}, j.knee[s] = {x, y, 0.50};
    j.ankle[s] = {x, y, 0.08};
  }
  return j;
}

// Sitting on a seat 0.5 m high: feet on the floor (chair) or crossed on the seat.
Joints Sitting(double y, bool feet_up) {
  Joints j = Standing(y);
  for (int s = 0; s < 2; ++s) {
    const double x = s == 0 ? 0.1 : -0.1;
    j.hip[s] = {x, y, 0.50}, j.shoulder[s] = {2 * x, y, 0.95};
    j.elbow[s] = {2.5 * x, y - 0.1, 0.72}, j.wrist[s] = {2 * x, y - 0.3, 0.6};
    if (feet_up) {
      j.knee[s] = {3.5 * x, y - 0.25, 0.50}, j.ankle[s] = {-x, y - 0.25, 0.47};
    } else {
      j.knee[s] = {x, y - 0.45, 0.50}, j.ankle[s] = {x, y - 0.45, 0.08};
    }
  }
  j.head = {0, y, 1.17};
  return j;
}

Joints Bending(double y) {
  Joints j = Standing(y);
  for (int s = 0; s < 2; ++s) {
    const double x = s == 0 ? 0.1 : -0.1;
    j.shoulder[s] = {2 * x, y - 0.40, 1.20}, j.elbow[s] = {2.5 * x, y - 0.45, 0.95};
    j.wrist[s] = {2.5 * x, y - 0.5, 0.70};
  }
  j.head = {0, y - 0.6, 1.25};
  return j;
}

Joints Crouching(double y) {
  Joints j = Standing(y);
  for (int s = 0; s < 2; ++s) {
    const double x = s == 0 ? 0.1 : -0.1;
    j.hip[s] = {x, y, 0.45}, j.knee[s] = {x, y - 0.35, 0.50}, j.ankle[s] = {x, y - 0.05, 0.08};
    j.shoulder[s] = {2 * x, y - 0.15, 0.90}, j.elbow[s] = {2.5 * x, y - 0.3, 0.70};
    j.wrist[s] = {2.5 * x, y - 0.4, 0.50};
  }
  j.head = {0, y - 0.2, 1.10};
  return j;
}

TEST(PostureTest, NamesTheFourPostures) {
  const Eigen::Vector3d up = Eigen::Vector3d::UnitZ();
  PostureGeometry g;
  EXPECT_EQ(PostureOf(KeypointSetId::kBlazePose33, Body33(Standing(4)), up, &g),
            Posture::kStanding);
  EXPECT_TRUE(FeetCarryBody(g));
  EXPECT_EQ(PostureOf(KeypointSetId::kBlazePose33, Body33(Sitting(4, false)), up, &g),
            Posture::kSitting);
  EXPECT_TRUE(FeetCarryBody(g));  // on a chair, the feet on the floor
  EXPECT_EQ(PostureOf(KeypointSetId::kBlazePose33, Body33(Sitting(4, true)), up, &g),
            Posture::kSitting);
  EXPECT_FALSE(FeetCarryBody(g));  // cross-legged: no foot on the floor
  EXPECT_EQ(PostureOf(KeypointSetId::kBlazePose33, Body33(Bending(4)), up, &g), Posture::kBending);
  EXPECT_GT(g.torso_tilt_deg, 40.0);
  EXPECT_EQ(PostureOf(KeypointSetId::kBlazePose33, Body33(Crouching(4)), up, &g),
            Posture::kCrouching);
  EXPECT_LT(g.knee_angle_deg, 75.0);
  // Upside down nobody stands; a set without legs has no posture.
  EXPECT_NE(PostureOf(KeypointSetId::kBlazePose33, Body33(Standing(4)), -up), Posture::kStanding);
  EXPECT_EQ(PostureOf(KeypointSetId::kLcrNet15, std::vector<Eigen::Vector3d>(15), up),
            Posture::kUnknown);
  EXPECT_EQ(PostureOf(KeypointSetId::kCoco17, Body33(Standing(4)), up), Posture::kUnknown);
  EXPECT_STREQ(PostureName(Posture::kCrouching), "crouching");
}

TEST(DistanceFusionTest, FusesLogScalesByTheirWeights) {
  const FusedScale none = FuseScales({});
  EXPECT_EQ(none.source, Placement::kUnknown);
  EXPECT_DOUBLE_EQ(none.scale, 1.0);
  // 1.2 with sigma 0.05 and 0.9 with sigma 0.1: weights 400 and 100.
  const std::vector<ScaleEvidence> e = {{Placement::kModelSize, 0.9, 0.1},
                                        {Placement::kFeet, 1.2, 0.05}};
  const FusedScale f = FuseScales(e);
  EXPECT_NEAR(f.scale, std::exp((400 * std::log(1.2) + 100 * std::log(0.9)) / 500), 1e-12);
  EXPECT_NEAR(f.sigma, 1 / std::sqrt(500.0), 1e-12);
  EXPECT_EQ(f.source, Placement::kFeet);
  const FusedScale first = FuseScales(e, /*fuse=*/false);
  EXPECT_DOUBLE_EQ(first.scale, 0.9);
  EXPECT_EQ(first.source, Placement::kModelSize);
  PlacementOptions options;
  EXPECT_TRUE(options.Validate().ok());
  options.model_sigma = 0;
  EXPECT_NE(options.Validate().message().find("model_sigma"), std::string::npos);
}

// A BlazePose result for the world body `world` seen by `camera` at `world_from_camera`: the
// image keypoints its projections, the metric landmarks the body shrunk by `model_size` about
// its mid-hip, in the camera's axes (the crop is upright and the person near the image centre,
// so PlaceMetricSkeleton's rotations are almost none).
struct Seen {
  BlazePoseResult pose;
  PersonRoi roi;
};
Seen See(const std::vector<Eigen::Vector3d>& world, const PinholeCamera& camera,
         const Rigid3d& world_from_camera, double model_size) {
  const Rigid3d camera_from_world = world_from_camera.Inverse();
  Seen s;
  s.pose.image.keypoint_set = KeypointSetId::kBlazePose33;
  Eigen::Vector3d hip = Eigen::Vector3d::Zero();
  std::vector<Eigen::Vector3d> c;
  for (const Eigen::Vector3d& p : world) c.push_back(camera_from_world * p);
  hip = 0.5 * (c[23] + c[24]);
  double min_y = 1e9, max_y = -1e9;
  for (const Eigen::Vector3d& q : c) {
    const Eigen::Vector2d px = camera.Project(q);
    s.pose.image.points_px.push_back(px);
    s.pose.image.scores.push_back(0.9f);
    min_y = std::min(min_y, px.y()), max_y = std::max(max_y, px.y());
  }
  const Eigen::Vector2d hip_px = camera.Project(hip);
  s.roi.centre_px = hip_px;
  s.roi.side_px = 1.25 * (max_y - min_y);
  // The landmarks as the model sees a person on its optical axis: turned by the inverse of the
  // rotation PlaceMetricSkeleton applies for the ray through the crop centre.
  const Eigen::Vector3d ray = camera.Unproject(hip_px.x(), hip_px.y(), 1.0);
  const Eigen::Matrix3d r_ray =
      Eigen::Quaterniond::FromTwoVectors(Eigen::Vector3d::UnitZ(), ray).toRotationMatrix();
  for (const Eigen::Vector3d& q : c)
    s.pose.metric.push_back(r_ray.transpose() * (model_size * (q - hip)));
  s.pose.presence = 1.0f;
  return s;
}

class PlaceMetricSkeletonTest : public ::testing::Test {
 protected:
  // A camera 1.5 m up, looking along +y and 15 deg down.
  void SetUp() override {
    camera_ = {640, 480, 500, 500, 320, 240};
    const double a = 15.0 * M_PI / 180.0;
    Eigen::Matrix3d r;  // columns: the camera's x, y, z in the world
    r.col(0) = Eigen::Vector3d(1, 0, 0);
    r.col(2) = Eigen::Vector3d(0, std::cos(a), -std::sin(a));
    r.col(1) = r.col(2).cross(r.col(0));
    world_from_camera_ = Rigid3d(r, Eigen::Vector3d(0, 0, 1.5));
  }
  std::optional<Skeleton> Place(const Joints& j, double model_size, bool floor_known = true) {
    const Seen s = See(Body33(j), camera_, world_from_camera_, model_size);
    return PlaceMetricSkeleton(s.pose, s.roi, camera_, world_from_camera_, floor_known, nullptr,
                               0.3);
  }
  static double HipHeight(const Skeleton& s) {
    return 0.5 * (s.points_world[23].z() + s.points_world[24].z());
  }
  static bool Has(const Skeleton& s, Placement p) {
    for (const DistanceEvidence& e : s.evidence) {
      if (e.source == p) return true;
    }
    return false;
  }
  PinholeCamera camera_;
  Rigid3d world_from_camera_;
};

TEST_F(PlaceMetricSkeletonTest, AStandingPersonStandsOnTheFloor) {
  // The model's body 15 % too small: the feet put it back, the model's size alone would not.
  const std::optional<Skeleton> s = Place(Standing(4.0), 0.85);
  ASSERT_TRUE(s.has_value());
  EXPECT_EQ(s->posture, Posture::kStanding);
  EXPECT_EQ(s->placement, Placement::kFeet);
  EXPECT_TRUE(Has(*s, Placement::kFeet));
  EXPECT_TRUE(Has(*s, Placement::kBodyHeights));
  EXPECT_TRUE(Has(*s, Placement::kModelSize));
  EXPECT_GT(s->distance_sigma, 0.0);
  EXPECT_LT(s->distance_sigma, 0.06);
  // Within 10 cm of the true hips (the model's prior, 1.0, pulls a little).
  EXPECT_NEAR(HipHeight(*s), 0.95, 0.10);
  EXPECT_NEAR(0.5 * (s->points_world[23].y() + s->points_world[24].y()), 4.0, 0.30);
  for (const DistanceEvidence& e : s->evidence) {
    if (e.source == Placement::kFeet) {
      EXPECT_NEAR(e.distance_m, (Eigen::Vector3d(0, 4.0, 0.95) - Eigen::Vector3d(0, 0, 1.5)).norm(),
                  0.15);
    }
  }
}

TEST_F(PlaceMetricSkeletonTest, APersonSittingWithTheFeetUpIsNotStoodOnTheFloor) {
  // Cross-legged on a seat: the lowest foot on the floor would put the body 0.45 m too low
  // and far away; the posture rules the feet and the standing heights out.
  const std::optional<Skeleton> s = Place(Sitting(3.0, true), 1.0);
  ASSERT_TRUE(s.has_value());
  EXPECT_EQ(s->posture, Posture::kSitting);
  EXPECT_FALSE(Has(*s, Placement::kFeet));
  EXPECT_FALSE(Has(*s, Placement::kBodyHeights));
  EXPECT_EQ(s->placement, Placement::kModelSize);
  EXPECT_NEAR(HipHeight(*s), 0.50, 0.05);  // the model's size is right here
  // On a chair the feet do stand on the floor.
  const std::optional<Skeleton> chair = Place(Sitting(3.0, false), 0.85);
  ASSERT_TRUE(chair.has_value());
  EXPECT_EQ(chair->posture, Posture::kSitting);
  EXPECT_TRUE(Has(*chair, Placement::kFeet));
  EXPECT_FALSE(Has(*chair, Placement::kBodyHeights));
  EXPECT_NEAR(HipHeight(*chair), 0.50, 0.08);
}

TEST_F(PlaceMetricSkeletonTest, BendingAndCrouchingPeopleKeepTheirFeetOnTheFloor) {
  for (const auto& [joints, posture] : {std::pair{Bending(3.5), Posture::kBending},
                                        std::pair{Crouching(3.5), Posture::kCrouching}}) {
    const std::optional<Skeleton> s = Place(joints, 0.85);
    ASSERT_TRUE(s.has_value());
    EXPECT_EQ(s->posture, posture);
    EXPECT_TRUE(Has(*s, Placement::kFeet));
    EXPECT_FALSE(Has(*s, Placement::kBodyHeights));  // not at a standing adult's heights
    EXPECT_NEAR(HipHeight(*s), joints.hip[0].z(), 0.08) << PostureName(posture);
  }
}

TEST_F(PlaceMetricSkeletonTest, WithoutTheFloorOnlyTheModelsSizePlaces) {
  const std::optional<Skeleton> s = Place(Standing(4.0), 0.85, /*floor_known=*/false);
  ASSERT_TRUE(s.has_value());
  EXPECT_EQ(s->posture, Posture::kUnknown);
  ASSERT_EQ(s->evidence.size(), 1u);
  EXPECT_EQ(s->placement, Placement::kModelSize);
  // The model's 15 % too small body lands 15 % too near.
  const Eigen::Vector3d c = world_from_camera_.translation();
  const Eigen::Vector3d hip = 0.5 * (s->points_world[23] + s->points_world[24]);
  EXPECT_NEAR((hip - c).norm() / (Eigen::Vector3d(0, 4.0, 0.95) - c).norm(), 0.85, 0.02);
}

}  // namespace
}  // namespace hybridmap::people
