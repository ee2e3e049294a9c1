#include "hybridmap/tracking/scale_estimator.h"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

namespace hybridmap::tracking {
namespace {

// A flight in the world (metres, z up, floor z = 0): `climb` metres straight up from 0.3 m,
// then a horizontal loop of radius 1.5 m with a gentle altitude wave of `wave` metres.
std::vector<Eigen::Vector3d> Flight(double climb, double wave, int n = 300) {
  std::vector<Eigen::Vector3d> w;
  for (int i = 0; i < n; ++i) {
    const double s = static_cast<double>(i) / (n - 1);
    if (s < 0.3) {
      w.emplace_back(0.0, 0.0, 0.3 + climb * s / 0.3);
    } else {
      const double a = 2 * M_PI * (s - 0.3) / 0.7;
      w.emplace_back(1.5 * std::sin(a), 1.5 - 1.5 * std::cos(a),
                     0.3 + climb + wave * std::sin(3 * a));
    }
  }
  return w;
}

struct Observed {
  std::vector<Eigen::Vector3d> tracker;
  std::vector<double> altitude;
  Eigen::Vector3d up_in_tracker;
};

// What a monocular tracker and a time-of-flight sensor see: positions in the tracker's frame
// (rotated, shifted, 1 / scale units), and the height in whole centimetres with noise.
Observed Observe(const std::vector<Eigen::Vector3d>& world, double scale, unsigned seed) {
  const Eigen::Matrix3d tracker_from_world =
      Eigen::AngleAxisd(0.7, Eigen::Vector3d(0.3, -0.5, 0.8).normalized()).toRotationMatrix();
  const Eigen::Vector3d origin(0.2, -0.4, 0.3);
  std::mt19937 rng(seed);
  std::normal_distribution<double> noise(0.0, 0.005);
  Observed o;
  for (const Eigen::Vector3d& w : world) {
    o.tracker.push_back(tracker_from_world * (w - origin) / scale);
    o.altitude.push_back(std::round(100 * (w.z() + noise(rng))) / 100);
  }
  o.up_in_tracker = tracker_from_world * Eigen::Vector3d::UnitZ();
  return o;
}

double AngleDeg(const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  return std::acos(std::clamp(a.normalized().dot(b.normalized()), -1.0, 1.0)) * 180 / M_PI;
}

TEST(ScaleEstimator, TheAltitudeFitFindsScaleUpAndFloorTogether) {
  const std::vector<Eigen::Vector3d> world = Flight(1.0, 0.3);
  const Observed o = Observe(world, 2.5, 1);
  StatusOr<AltitudeFit> fit = FitAltitude(o.tracker, o.altitude);
  ASSERT_TRUE(fit.ok()) << fit.status().ToString();
  EXPECT_TRUE(fit->determined) << fit->why;
  EXPECT_NEAR(fit->scale, 2.5, 2.5 * 0.005);
  EXPECT_LT(AngleDeg(fit->up, o.up_in_tracker), 0.5);
  EXPECT_LT(fit->scale_sigma, 0.01);
  EXPECT_LT(fit->up_sigma_deg, 1.0);
  // The tracker's positions in the world: z is the height above the floor.
  for (size_t i = 0; i < world.size(); i += 10)
    EXPECT_NEAR(fit->ToWorld(o.tracker[i]).z(), world[i].z(), 0.02) << i;
}

TEST(ScaleEstimator, AFlightWithoutVerticalMotionDeterminesNothing) {
  std::vector<Eigen::Vector3d> world = Flight(0.0, 0.0);
  for (Eigen::Vector3d& w : world) w.z() = 1.2;  // level the climb too: all at one height
  world[0].z() = 1.2;
  const Observed o = Observe(world, 2.5, 2);
  StatusOr<AltitudeFit> fit = FitAltitude(o.tracker, o.altitude);
  ASSERT_TRUE(fit.ok()) << fit.status().ToString();
  EXPECT_FALSE(fit->determined);
  EXPECT_NE(fit->why.find("vertical"), std::string::npos) << fit->why;
  EXPECT_FALSE(PaperScale(o.tracker, o.altitude).ok()) << "the paper's needs altitude steps";
}

TEST(ScaleEstimator, GlitchesOfTheSensorAreHeldByTheRobustFit) {
  const std::vector<Eigen::Vector3d> world = Flight(1.0, 0.3);
  Observed o = Observe(world, 0.8, 3);
  for (size_t i = 7; i < o.altitude.size(); i += 20) o.altitude[i] += 0.6;  // 5 % glitches
  AltitudeFitOptions plain;
  plain.huber_m = 1e6;
  StatusOr<AltitudeFit> robust = FitAltitude(o.tracker, o.altitude);
  StatusOr<AltitudeFit> least_squares = FitAltitude(o.tracker, o.altitude, plain);
  ASSERT_TRUE(robust.ok() && least_squares.ok());
  EXPECT_NEAR(robust->scale, 0.8, 0.8 * 0.01);
  EXPECT_LT(AngleDeg(robust->up, o.up_in_tracker), 1.0);
  EXPECT_GT(std::abs(least_squares->floor_offset_m - robust->floor_offset_m), 0.01)
      << "plain least squares is pulled by the glitches";
}

TEST(ScaleEstimator, ThePapersEstimatorNeedsAPurelyVerticalPhase) {
  // A pure climb: the paper's estimate is close.
  std::vector<Eigen::Vector3d> climb;
  for (int i = 0; i < 100; ++i) climb.emplace_back(0, 0, 0.3 + 0.015 * i);
  const Observed c = Observe(climb, 2.0, 4);
  StatusOr<double> paper = PaperScale(c.tracker, c.altitude);
  ASSERT_TRUE(paper.ok()) << paper.status().ToString();
  EXPECT_NEAR(*paper, 2.0, 2.0 * 0.03);
  // Over the whole flight it takes horizontal motion for vertical and is far off; the fit is not.
  const Observed f = Observe(Flight(1.0, 0.3), 2.0, 5);
  StatusOr<double> mixed = PaperScale(f.tracker, f.altitude);
  ASSERT_TRUE(mixed.ok());
  EXPECT_GT(std::abs(*mixed / 2.0 - 1.0), 0.1);
  EXPECT_NEAR(FitAltitude(f.tracker, f.altitude)->scale, 2.0, 2.0 * 0.005);
}

TEST(ScaleEstimator, APureClimbGivesTheScaleAndTakesTheClimbAsUp) {
  // Only the training climb so far: the scale is determined, the up axis is not (the motion
  // lies on one line), and the fit takes the line, as the paper does, and says so.
  std::vector<Eigen::Vector3d> climb;
  for (int i = 0; i < 80; ++i) climb.emplace_back(0, 0, 1.0 + 0.3 * std::sin(i * 0.15));
  const Observed c = Observe(climb, 1.7, 6);
  StatusOr<AltitudeFit> fit = FitAltitude(c.tracker, c.altitude);
  ASSERT_TRUE(fit.ok()) << fit.status().ToString();
  EXPECT_TRUE(fit->determined) << fit->why;
  EXPECT_TRUE(fit->up_assumed);
  EXPECT_NE(fit->why.find("one line"), std::string::npos) << fit->why;
  EXPECT_NEAR(fit->scale, 1.7, 1.7 * 0.01);
  EXPECT_LT(AngleDeg(fit->up, c.up_in_tracker), 2.0);
}

TEST(ScaleEstimator, BadInputIsAClearError) {
  const std::vector<Eigen::Vector3d> p(10, Eigen::Vector3d::Zero());
  EXPECT_FALSE(FitAltitude(p, std::vector<double>(9, 1.0)).ok());
  EXPECT_FALSE(FitAltitude({p[0], p[1]}, {1.0, 1.0}).ok());
  std::vector<double> h(10, 1.0);
  h[3] = NAN;
  EXPECT_FALSE(FitAltitude(p, h).ok());
  StatusOr<AltitudeFit> still = FitAltitude(p, std::vector<double>(10, 1.0));
  ASSERT_TRUE(still.ok());
  EXPECT_FALSE(still->determined);
  EXPECT_FALSE(still->why.empty());
  EXPECT_FALSE(PaperScale(p, std::vector<double>(9, 1.0)).ok());
}

}  // namespace
}  // namespace hybridmap::tracking
