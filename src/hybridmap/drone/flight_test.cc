#include "hybridmap/drone/flight.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <random>

#include "hybridmap/drone/gamepad.h"
#include "hybridmap/drone/keyboard.h"

namespace hybridmap::drone {
namespace {

// A tracker frame: the world turned and shifted, in units of 0.2 m.
struct TrackerFrame {
  Eigen::Matrix3d rotation =
      Eigen::AngleAxisd(0.7, Eigen::Vector3d(0.3, -1.0, 0.4).normalized()).toRotationMatrix();
  Eigen::Vector3d origin{1.5, 2.0, 0.9};
  double metres_per_unit = 0.2;
  Eigen::Vector3d ToTracker(const Eigen::Vector3d& world) const {
    return rotation * (world - origin) / metres_per_unit;
  }
};

// Altitudes with the Tello's noise; a climb from 0.8 to 1.6 m and back, drifting a little
// (the training's motion is the up axis the fit assumes while it cannot tell).
void Climb(const TrackerFrame& f, MetricTrainer* trainer, int samples = 80) {
  std::mt19937 rng(5);
  std::normal_distribution<double> noise(0.0, 0.01);
  for (int i = 0; i < samples; ++i) {
    const double s = static_cast<double>(i) / (samples - 1);
    const Eigen::Vector3d world(1.5 + 0.02 * s, 2.0 + 0.01 * std::sin(6 * s),
                                0.8 + 0.8 * std::sin(3.14159 * s));
    trainer->Observe(f.ToTracker(world), world.z() + noise(rng));
  }
}

TEST(MetricTrainer, NothingIsMetricBeforeTheTrainingDeterminesTheScale) {
  MetricTrainer trainer;
  EXPECT_EQ(trainer.phase(), FlightPhase::kInitial);
  EXPECT_FALSE(trainer.FinishTraining().ok());  // not training
  trainer.StartTraining();
  EXPECT_EQ(trainer.phase(), FlightPhase::kTraining);
  const TrackerFrame f;
  // Hovering: samples, but no climb.
  for (int i = 0; i < 40; ++i) trainer.Observe(f.ToTracker({1.5 + 0.01 * i, 2.0, 0.8}), 0.8);
  const Status s = trainer.FinishTraining();
  EXPECT_FALSE(s.ok());
  EXPECT_NE(s.message().find("climb"), std::string::npos) << s.message();
  EXPECT_EQ(trainer.phase(), FlightPhase::kTraining);
  EXPECT_FALSE(trainer.ToWorld(Rigid3d()));
}

TEST(MetricTrainer, TheTrainingEndsByItselfWithTheScaleTheFloorAndTheUpAxis) {
  MetricTrainer trainer;
  trainer.StartTraining();
  const TrackerFrame f;
  Climb(f, &trainer);
  ASSERT_EQ(trainer.phase(), FlightPhase::kMetric) << trainer.Missing();
  ASSERT_TRUE(trainer.fit());
  EXPECT_NEAR(trainer.fit()->scale, 0.2, 0.2 * 0.02);
  // Heights come out above the floor, distances in metres, and the world's up is up.
  const Eigen::Vector3d a(2.0, 3.0, 1.2), b(2.5, 2.0, 0.4);
  const auto wa = trainer.ToWorld(Rigid3d(Eigen::Matrix3d::Identity(), f.ToTracker(a)));
  const auto wb = trainer.ToWorld(Rigid3d(Eigen::Matrix3d::Identity(), f.ToTracker(b)));
  ASSERT_TRUE(wa && wb);
  EXPECT_NEAR(wa->translation().z(), 1.2, 0.03);
  EXPECT_NEAR(wb->translation().z(), 0.4, 0.03);
  EXPECT_NEAR((wa->translation() - wb->translation()).norm(), (a - b).norm(), 0.03);
  // A camera looking straight down (in the world) looks straight down after ToWorld.
  const Eigen::Matrix3d world_camera =
      Eigen::AngleAxisd(3.14159265, Eigen::Vector3d::UnitX()).toRotationMatrix();
  const auto w = trainer.ToWorld(Rigid3d(f.rotation * world_camera, f.ToTracker(a)));
  ASSERT_TRUE(w);
  const Eigen::Vector3d optical_axis = w->RotationMatrix().col(2);
  EXPECT_NEAR(optical_axis.z(), -1.0, 1e-3);  // within 2.6 degrees
  // Frozen once metric: later samples change nothing.
  const double scale = trainer.fit()->scale;
  trainer.Observe(f.ToTracker(a), 5.0);
  EXPECT_EQ(trainer.fit()->scale, scale);
}

TEST(MetricTrainer, WithoutAutoMetricTheUserEndsTheTraining) {
  MetricTrainerOptions o;
  o.auto_metric = false;
  MetricTrainer trainer(o);
  trainer.StartTraining();
  Climb(TrackerFrame(), &trainer);
  EXPECT_EQ(trainer.phase(), FlightPhase::kTraining);
  EXPECT_EQ(trainer.Missing(), "");
  EXPECT_TRUE(trainer.FinishTraining().ok());
  EXPECT_EQ(trainer.phase(), FlightPhase::kMetric);
}

TEST(FlightScript, ParsesTimedActionsAndNamesTheBadLine) {
  auto steps = ParseFlightScript(
      "# take off and climb\n0 takeoff\n2.5 training\n2.5 rc 0 0 50 0  # up\n\n6 metric\n8 end\n");
  ASSERT_TRUE(steps.ok()) << steps.status().message();
  ASSERT_EQ(steps->size(), 5u);
  EXPECT_EQ((*steps)[2].action, "rc 0 0 50 0");
  EXPECT_DOUBLE_EQ((*steps)[2].time_s, 2.5);
  EXPECT_EQ((*steps)[2].line, 4);
  const auto error = [](const char* text) {
    auto s = ParseFlightScript(text, "f.txt");
    EXPECT_FALSE(s.ok()) << text;
    return s.ok() ? std::string() : s.status().message();
  };
  EXPECT_NE(error("0 takeoff\nsoon land\n").find("f.txt line 2"), std::string::npos);
  EXPECT_NE(error("3 takeoff\n1 land\n").find("comes before"), std::string::npos);
  EXPECT_NE(error("0 forward 5\n").find("out of range"), std::string::npos);
  EXPECT_NE(error("0 hover\n").find("unknown command"), std::string::npos);
  EXPECT_NE(error("0 command\n").find("sent by the client"), std::string::npos);
  EXPECT_NE(error("1\n").find("no action"), std::string::npos);
  EXPECT_NE(error("# nothing\n").find("no action"), std::string::npos);
}

TEST(Keyboard, KeysAreTheClientsActions) {
  EXPECT_EQ(KeyAction('t'), "takeoff");
  EXPECT_EQ(KeyAction(' '), "emergency");
  EXPECT_EQ(KeyAction('w', 60), "rc 0 60 0 0");
  EXPECT_EQ(KeyAction('a'), "rc -50 0 0 0");
  EXPECT_EQ(KeyAction('f'), "rc 0 0 -50 0");
  EXPECT_EQ(KeyAction('e'), "rc 0 0 0 50");
  EXPECT_FALSE(KeyAction('z'));
}

TEST(Gamepad, SticksAreModeTwoWithADeadZone) {
  EXPECT_EQ(GamepadRc({0, 0, 0, 0}), "rc 0 0 0 0");
  // Right stick up (SDL's y is negative upwards): forward; right: rightwards.
  EXPECT_EQ(GamepadRc({0, 0, 0.5, -1.0}), "rc 50 100 0 0");
  // Left stick up: climb; left: turn left (counter-clockwise).
  EXPECT_EQ(GamepadRc({-0.3, -0.6, 0, 0}), "rc 0 0 60 -30");
  EXPECT_EQ(GamepadRc({0.04, -0.04, 0.049, 0.02}), "rc 0 0 0 0");  // the dead zone
  EXPECT_EQ(GamepadRc({2.0, 0, 0, 0}), "rc 0 0 0 100");            // clamped
}

}  // namespace
}  // namespace hybridmap::drone
