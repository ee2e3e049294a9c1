#include "hybridmap/tracking/scale_drift.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <random>

namespace hybridmap::tracking {
namespace {

// The tracker's frame: the world (metres, z up, floor z = 0) rotated, shifted and in units of
// `scale` metres.
struct TrackerFrame {
  Eigen::Matrix3d from_world =
      Eigen::AngleAxisd(0.6, Eigen::Vector3d(0.2, 0.9, -0.4).normalized()).toRotationMatrix();
  Eigen::Vector3d origin{0.5, -0.3, 0.4};
  double scale = 0.2;
  Eigen::Vector3d ToTracker(const Eigen::Vector3d& world) const {
    return from_world * (world - origin) / scale;
  }
  Eigen::Vector3d Up() const { return from_world * Eigen::Vector3d::UnitZ(); }
};

// What a keyframe sees from a camera at (0, 0, height) looking along +x: the floor 1.5-5 m
// ahead, a wall at x = 5 m from the floor to 2.5 m, and a table top at 0.75 m; each point with
// noise, in the tracker's frame.
std::vector<Eigen::Vector3d> Scene(const TrackerFrame& frame, int floor_points, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  std::normal_distribution<double> noise(0.0, 0.01);
  std::vector<Eigen::Vector3d> points;
  const auto add = [&](const Eigen::Vector3d& w) {
    points.push_back(frame.ToTracker(w + Eigen::Vector3d(noise(rng), noise(rng), noise(rng))));
  };
  for (int i = 0; i < floor_points; ++i) add({1.5 + 3.5 * u(rng), -2 + 4 * u(rng), 0.0});
  for (int i = 0; i < 300; ++i) add({5.0, -2.5 + 5 * u(rng), 2.5 * u(rng)});
  for (int i = 0; i < 40; ++i) add({2.0 + 0.8 * u(rng), 0.5 + 1.2 * u(rng), 0.75});
  return points;
}

TEST(ScaleDrift, TheFloorUnderAKeyframeGivesTheScale) {
  const TrackerFrame frame;
  const double height = 1.2;
  const Eigen::Vector3d camera = frame.ToTracker({0, 0, height});
  const std::vector<Eigen::Vector3d> points = Scene(frame, 150, 1);
  // Looked for from a scale 15 % off, with the up axis 3 degrees off: the floor's own normal
  // comes from its points.
  const Eigen::Vector3d up =
      Eigen::AngleAxisd(3 * M_PI / 180, Eigen::Vector3d(1, 1, 0).normalized()) * frame.Up();
  const std::optional<FloorObservation> o =
      ObserveFloor(0.0, camera, points, up, height, frame.scale * 1.15, {});
  ASSERT_TRUE(o.has_value());
  EXPECT_NEAR(std::exp(o->log_scale), frame.scale, 0.01 * frame.scale);
  EXPECT_GE(o->points, 120);
  EXPECT_GT(o->sigma, 0);
  EXPECT_LT(o->sigma, 0.02);
}

TEST(ScaleDrift, NoFloorNoObservation) {
  const TrackerFrame frame;
  const double height = 1.2;
  const Eigen::Vector3d camera = frame.ToTracker({0, 0, height});
  // Only the wall and the table: the table is 0.45 m below the camera, 2.7x off the scale, so
  // outside the search; the wall's points spread over heights and make no plane.
  const std::vector<Eigen::Vector3d> points = Scene(frame, 0, 2);
  EXPECT_FALSE(ObserveFloor(0.0, camera, points, frame.Up(), height, frame.scale, {}).has_value());
  // A camera on the ground sees the floor at grazing angles only.
  EXPECT_FALSE(ObserveFloor(0.0, frame.ToTracker({0, 0, 0.1}), Scene(frame, 150, 3), frame.Up(),
                            0.1, frame.scale, {})
                   .has_value());
}

TEST(ScaleDrift, FollowsADriftingUnitAndDropsAWrongFloor) {
  // The tracker's unit drifts from 0.2 m to 0.17 m over 10 s of level flight after the fit
  // found 0.2 m at t = 0; one keyframe's "floor" is a low box's top, 0.2 m above the floor.
  ScaleDriftOptions options;
  TrackerFrame frame;
  ScaleDrift drift(0.0, frame.scale, 0.005, frame.Up(), options);
  const double height = 1.0;
  for (int k = 1; k <= 50; ++k) {
    const double t = 0.2 * k;
    TrackerFrame now = frame;
    now.scale = 0.2 * (1 - 0.15 * t / 10);
    const Eigen::Vector3d camera_world(0.1 * k, 0, height);
    std::vector<Eigen::Vector3d> points;
    const double floor_z = k == 25 ? 0.2 : 0.0;
    std::mt19937 rng(k);
    std::uniform_real_distribution<double> u(0.0, 1.0);
    for (int i = 0; i < 120; ++i) {
      points.push_back(now.ToTracker(camera_world +
                                     Eigen::Vector3d(1.5 + 3 * u(rng), -2 + 4 * u(rng), -height) +
                                     Eigen::Vector3d(0, 0, floor_z)));
    }
    drift.AddKeyframe(t, now.ToTracker(camera_world), points, height);
  }
  EXPECT_EQ(drift.observations().size(), 49u);
  EXPECT_EQ(drift.rejected(), 1);
  EXPECT_NEAR(drift.Current(), 0.17, 0.17 * 0.02);
  const std::vector<double> smoothed = drift.Smoothed({0.0, 5.0, 10.0});
  EXPECT_NEAR(smoothed[0], 0.2, 0.2 * 0.02);
  EXPECT_NEAR(smoothed[1], 0.185, 0.185 * 0.02);
  EXPECT_NEAR(smoothed[2], 0.17, 0.17 * 0.02);
}

}  // namespace
}  // namespace hybridmap::tracking
