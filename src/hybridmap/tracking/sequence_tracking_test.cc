// A synthetic drone flight from colour and the simulated Tello altitude to a metric, gravity-
// aligned posed sequence: the scale, the up axis and the floor against the truth; the written
// sequence read back; no altitude and bad options.

#include "hybridmap/tracking/sequence_tracking.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <fstream>
#include <nlohmann/json.hpp>

#include "hybridmap/eval/trajectory.h"
#include "hybridmap/tracking/tracking_testing.h"

namespace hybridmap::tracking {
namespace {

namespace fs = std::filesystem;

struct Truth {
  Trajectory poses;
};

Truth ReadTruth(const FrameSource& source) {
  Truth t;
  for (int i = 0; i < source.size(); ++i) {
    StatusOr<TimedPose> p = source.ReadPose(i);
    EXPECT_TRUE(p.ok());
    if (p.ok()) t.poses.push_back(*p);
  }
  return t;
}

TEST(SequenceTracking, AFlightWithAltitudeBecomesMetricAndGravityAligned) {
  const testing::SimFlight& flight = testing::TestFlight();
  ASSERT_FALSE(flight.dir.empty()) << "the flight did not render";
  auto source = OpenSequence(flight.dir);
  ASSERT_TRUE(source.ok());
  StatusOr<std::vector<AltitudeSample>> altitude = ReadAltitudeFile(flight.dir / "altitude.csv");
  ASSERT_TRUE(altitude.ok()) << altitude.status().ToString();
  StatusOr<SequenceTracking> tracking = TrackSequence(**source, &*altitude, {});
  ASSERT_TRUE(tracking.ok()) << tracking.status().ToString();
  ASSERT_TRUE(tracking->fit.has_value()) << tracking->scale_note;
  ASSERT_TRUE(tracking->metric) << tracking->scale_note << " (" << tracking->altitude_samples
                                << " samples, residual " << tracking->fit->residual_rms_m
                                << " m, scale " << tracking->fit->scale << ")";
  const Truth truth = ReadTruth(**source);

  // Metric: the Sim(3) that best aligns it to the truth scales by 1 within 3 %.
  StatusOr<TrajectoryEval> e = EvaluateTrajectory(tracking->poses, truth.poses);
  ASSERT_TRUE(e.ok()) << e.status().ToString();
  // Gravity: each camera's up direction near the truth's; the floor: the camera heights within
  // 5 cm. This flight is short (take-off, the training climb, then one leg): its motion hardly
  // determines the up axis across the climb, and the fit says so (up_assumed); the longer
  // flights of docs/evaluation/tracking.md measure the 2 degree goal.
  double worst_up_deg = 0, worst_height_m = 0;
  for (size_t k = 0; k < tracking->poses.size(); ++k) {
    const Rigid3d& ours = tracking->poses[k].pose;
    const Rigid3d& real = truth.poses[static_cast<size_t>(tracking->posed[k])].pose;
    const Eigen::Vector3d up_ours = ours.rotation().conjugate() * Eigen::Vector3d::UnitZ();
    const Eigen::Vector3d up_real = real.rotation().conjugate() * Eigen::Vector3d::UnitZ();
    worst_up_deg = std::max(worst_up_deg,
                            std::acos(std::clamp(up_ours.dot(up_real), -1.0, 1.0)) * 180.0 / M_PI);
    worst_height_m =
        std::max(worst_height_m, std::abs(ours.translation().z() - real.translation().z()));
  }
  std::printf(
      "flight: %d of %zu frames tracked, scale error %.2f %% (fit sigma %.2f %%), up within "
      "%.2f deg, heights within %.3f m, ATE after SE(3) %.3f m, %d altitude samples\n",
      tracking->tracked, tracking->frames.size(), 100 * e->scale_error,
      100 * tracking->fit->scale_sigma, worst_up_deg, worst_height_m, e->ate_se3_m.rmse,
      tracking->altitude_samples);
  EXPECT_LT(std::abs(e->scale_error), 0.03);
  EXPECT_LT(worst_up_deg, 4.0);
  EXPECT_LT(worst_height_m, 0.05);
  // The unit's drift was followed by the floor: a scale per pose, and the up axis from the
  // floors' normals (this flight sees the floor from every keyframe after the take-off).
  std::printf("floors seen %d, dropped %d, up from the %s\n", tracking->floor_observations,
              tracking->floor_rejected, tracking->up_source.c_str());
  EXPECT_EQ(tracking->pose_scale.size(), tracking->poses.size());
  EXPECT_GE(tracking->floor_observations, 20);
  EXPECT_EQ(tracking->up_source, "floor");

  // Written as a sequence `run` maps: posed frames, the trajectory, the states, the summary.
  const fs::path out =
      fs::temp_directory_path() / ("hybridmap_tracked_" + std::to_string(getpid()));
  fs::remove_all(out);
  ASSERT_TRUE(WriteTrackedSequence(**source, *tracking, out).ok());
  auto written = OpenSequence(out);
  ASSERT_TRUE(written.ok()) << written.status().ToString();
  EXPECT_EQ((*written)->size(), tracking->tracked);
  EXPECT_TRUE((*written)->has_poses());
  StatusOr<Frame> f = (*written)->Read(3);
  ASSERT_TRUE(f.ok());
  EXPECT_LT((f->world_from_camera.translation() - tracking->poses[3].pose.translation()).norm(),
            1e-9);
  EXPECT_TRUE(ReadTumTrajectory(out / "trajectory.tum").ok());
  nlohmann::json summary = nlohmann::json::parse(std::ifstream(out / "tracking.json"));
  EXPECT_TRUE(summary["metric"].get<bool>());
  EXPECT_EQ(summary["scale"]["method"], "fit");
  EXPECT_EQ(summary["scale"]["drift"]["up_from"], "floor");
  EXPECT_GE(summary["scale"]["drift"]["floors"].get<int>(), 20);
  int lines = 0;
  std::ifstream jsonl(out / "tracking.jsonl");
  for (std::string line; std::getline(jsonl, line);) ++lines;
  EXPECT_EQ(lines, (*source)->size());
  fs::remove_all(out);
}

TEST(SequenceTracking, ThePapersEstimatorScalesTheSameFlight) {
  const testing::SimFlight& flight = testing::TestFlight();
  ASSERT_FALSE(flight.dir.empty());
  auto source = OpenSequence(flight.dir);
  ASSERT_TRUE(source.ok());
  StatusOr<std::vector<AltitudeSample>> altitude = ReadAltitudeFile(flight.dir / "altitude.csv");
  ASSERT_TRUE(altitude.ok());
  SequenceTrackingOptions options;
  options.scale = "paper";
  StatusOr<SequenceTracking> tracking = TrackSequence(**source, &*altitude, options);
  ASSERT_TRUE(tracking.ok());
  ASSERT_TRUE(tracking->metric) << tracking->scale_note;
  StatusOr<TrajectoryEval> e = EvaluateTrajectory(tracking->poses, ReadTruth(**source).poses);
  ASSERT_TRUE(e.ok());
  std::printf("paper's estimator: scale error %.1f %%\n", 100 * e->scale_error);
  // It takes every position change for a vertical one: it overestimates the path, so it
  // underestimates the scale; the paper reports within 13 %.
  EXPECT_LT(std::abs(e->scale_error), 0.5);
}

TEST(SequenceTracking, WithoutAltitudeItSaysThePosesAreNotMetric) {
  const testing::SimFlight& flight = testing::TestFlight();
  ASSERT_FALSE(flight.dir.empty());
  auto source = OpenSequence(flight.dir);
  ASSERT_TRUE(source.ok());
  StatusOr<SequenceTracking> tracking = TrackSequence(**source, nullptr, {});
  ASSERT_TRUE(tracking.ok());
  EXPECT_FALSE(tracking->metric);
  EXPECT_NE(tracking->scale_note.find("no altitude"), std::string::npos) << tracking->scale_note;
  EXPECT_GT(tracking->tracked, 0);

  // An altitude that never moves cannot give the scale: not metric, and it says why.
  std::vector<AltitudeSample> flat;
  for (int i = 0; i < 200; ++i) flat.push_back({i * 0.1, 1.2});
  tracking = TrackSequence(**source, &flat, {});
  ASSERT_TRUE(tracking.ok());
  EXPECT_FALSE(tracking->metric);
  EXPECT_FALSE(tracking->scale_note.empty());
  std::printf("flat altitude: %s\n", tracking->scale_note.c_str());
}

TEST(SequenceTracking, BadOptionsAreErrorsNamingTheKey) {
  SequenceTrackingOptions options;
  options.scale = "guess";
  const Status s = options.Validate();
  EXPECT_FALSE(s.ok());
  EXPECT_NE(s.message().find("scale"), std::string::npos) << s.ToString();
  options.scale = "fit";
  options.drift = "guess";
  EXPECT_NE(options.Validate().message().find("drift"), std::string::npos);
  options.drift = "floor";
  options.floor.band = 0;
  EXPECT_NE(options.Validate().message().find("band"), std::string::npos);
  options.floor.band = 0.03;
  options.tracker.max_features = 1;
  EXPECT_FALSE(options.Validate().ok());
}

}  // namespace
}  // namespace hybridmap::tracking
