#include "hybridmap/tracking/bundle_adjustment.h"

#include <gtest/gtest.h>

#include <random>

namespace hybridmap::tracking {
namespace {

const PinholeCamera kCamera{640, 480, 500, 500, 319.5, 239.5};

// Cameras on an arc looking at a cloud of points, every point seen by every camera.
BaProblem Scene(int cameras, int points) {
  BaProblem p;
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  for (int i = 0; i < points; ++i) p.points.emplace_back(u(rng), u(rng), 4.0 + u(rng));
  for (int c = 0; c < cameras; ++c) {
    const double a = 0.1 * (c - cameras / 2.0);
    const Eigen::Vector3d centre(4.0 * std::sin(a), 0.2 * c, 4.0 - 4.0 * std::cos(a));
    // Looking at (0, 0, 4): the camera's z towards it.
    const Eigen::Vector3d z = (Eigen::Vector3d(0, 0, 4) - centre).normalized();
    const Eigen::Vector3d x = Eigen::Vector3d::UnitY().cross(z).normalized();
    Eigen::Matrix3d r;
    r << x, z.cross(x), z;
    p.world_from_camera.emplace_back(r, centre);
    p.camera_fixed.push_back(c < 2);  // the gauge: two cameras fixed
  }
  for (int c = 0; c < cameras; ++c) {
    for (int i = 0; i < points; ++i) {
      const Eigen::Vector3d x = p.world_from_camera[c].Inverse() * p.points[i];
      p.observations.push_back({c, i, kCamera.Project(x)});
    }
  }
  return p;
}

TEST(BundleAdjustment, RecoversExactPosesAndPointsFromPerturbedOnes) {
  const BaProblem truth = Scene(6, 80);
  BaProblem p = truth;
  std::mt19937 rng(5);
  std::normal_distribution<double> n(0.0, 1.0);
  for (size_t c = 2; c < p.world_from_camera.size(); ++c) {
    const Eigen::Quaterniond dq(
        Eigen::AngleAxisd(0.01, Eigen::Vector3d(n(rng), n(rng), n(rng)).normalized()));
    p.world_from_camera[c] = Rigid3d(
        dq * p.world_from_camera[c].rotation(),
        p.world_from_camera[c].translation() + 0.03 * Eigen::Vector3d(n(rng), n(rng), n(rng)));
  }
  for (Eigen::Vector3d& x : p.points) x += 0.03 * Eigen::Vector3d(n(rng), n(rng), n(rng));
  BaOptions options;
  options.max_iterations = 50;
  StatusOr<BaSummary> s = BundleAdjust(kCamera, options, &p);
  ASSERT_TRUE(s.ok()) << s.status().ToString();
  EXPECT_GT(s->initial_rms_px, 5.0);
  EXPECT_LT(s->final_rms_px, 1e-6);
  for (size_t c = 0; c < p.world_from_camera.size(); ++c) {
    EXPECT_LT(
        (p.world_from_camera[c].translation() - truth.world_from_camera[c].translation()).norm(),
        1e-6)
        << c;
  }
  for (size_t i = 0; i < p.points.size(); ++i)
    EXPECT_LT((p.points[i] - truth.points[i]).norm(), 1e-6);
  EXPECT_EQ(p.world_from_camera[0].translation(), truth.world_from_camera[0].translation())
      << "a fixed camera does not move";
}

TEST(BundleAdjustment, AnOutlierIsHeldByTheRobustLoss) {
  const BaProblem truth = Scene(5, 60);
  BaProblem p = truth;
  p.observations[7].pixel += Eigen::Vector2d(40, -30);  // a wrong match
  StatusOr<BaSummary> s = BundleAdjust(kCamera, BaOptions(), &p);
  ASSERT_TRUE(s.ok());
  const std::vector<double> e = ReprojectionErrors(kCamera, p);
  EXPECT_GT(e[7], 20.0) << "the outlier stays an outlier";
  double others = 0;
  for (size_t i = 0; i < e.size(); ++i) {
    if (i != 7) others = std::max(others, e[i]);
  }
  EXPECT_LT(others, 1.0) << "and does not drag the rest";
}

TEST(BundleAdjustment, ObservationsOfMissingCamerasOrPointsAreErrors) {
  BaProblem p = Scene(3, 10);
  p.observations.push_back({7, 0, Eigen::Vector2d(1, 1)});
  EXPECT_FALSE(BundleAdjust(kCamera, BaOptions(), &p).ok());
  p = Scene(3, 10);
  p.camera_fixed.pop_back();
  EXPECT_FALSE(BundleAdjust(kCamera, BaOptions(), &p).ok());
}

}  // namespace
}  // namespace hybridmap::tracking
