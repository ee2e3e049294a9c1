// The monocular tracker on real frames (the HoloLens office) and on a synthetic drone flight,
// scored against their true poses with the trajectory evaluation; and its bad input.

#include "hybridmap/tracking/monocular_tracker.h"

#include <gtest/gtest.h>

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <sstream>
#include <string>

#include "hybridmap/eval/trajectory.h"
#include "hybridmap/io/sequence.h"
#include "hybridmap/tracking/tracking_testing.h"

namespace hybridmap::tracking {
namespace {

namespace fs = std::filesystem;

struct Tracked {
  Trajectory estimate, truth;
  int first_pose = -1;  // the frame that initialised
  int lost = 0;         // frames without a pose after it
  int keyframes = 0;
};

Tracked TrackAll(const FrameSource& source, TrackerOptions options = {}) {
  // HM_TRACK_SET="key=value key=value": options to try by hand.
  if (const char* set = std::getenv("HM_TRACK_SET")) {
    std::istringstream in(set);
    for (std::string a; in >> a;) EXPECT_TRUE(config::ApplyOverride(a, &options).ok()) << a;
  }
  const Frame first = *source.Read(0);
  MonocularTracker tracker(first.color_camera, options);
  Tracked t;
  const bool verbose = std::getenv("HM_TRACK_DEBUG") != nullptr;
  for (int i = 0; i < source.size(); ++i) {
    StatusOr<Frame> frame = source.Read(i);
    EXPECT_TRUE(frame.ok()) << frame.status().ToString();
    if (!frame.ok()) break;
    StatusOr<TrackResult> r = tracker.Track(frame->color);
    EXPECT_TRUE(r.ok()) << r.status().ToString();
    if (!r.ok()) break;
    t.truth.push_back({frame->timestamp_s, frame->world_from_camera});
    if (r->has_pose) {
      if (t.first_pose < 0) t.first_pose = i;
      t.estimate.push_back({frame->timestamp_s, r->world_from_camera});
    } else if (t.first_pose >= 0) {
      ++t.lost;
    }
    t.keyframes = r->keyframes;
    if (verbose) {
      std::fprintf(stderr, "frame %d %s tracks %d inliers %d points %d kf %d%s\n", i,
                   std::string(TrackingStateName(r->state)).c_str(), r->tracks, r->inliers,
                   r->map_points, r->keyframes, r->keyframe ? " K" : "");
    }
  }
  return t;
}

TEST(MonocularTracker, TracksTheRealHoloLensOffice) {
  auto source = OpenSequence(std::getenv("HM_SEQ")
                                 ? fs::path(std::getenv("HM_SEQ"))
                                 : fs::path(HYBRIDMAP_SOURCE_DIR) / "data" / "hololens-000-run");
  ASSERT_TRUE(source.ok());
  const Tracked t = TrackAll(**source);
  ASSERT_GE(t.first_pose, 0) << "never initialised";
  StatusOr<TrajectoryEval> e = EvaluateTrajectory(t.estimate, t.truth);
  ASSERT_TRUE(e.ok()) << e.status().ToString();
  std::printf(
      "hololens: %zu poses from frame %d, %d lost, %d keyframes, ATE Sim(3) %.4f m of a "
      "%.2f m path (%.2f %%)\n",
      e->matched, t.first_pose, t.lost, t.keyframes, e->ate_sim3_m.rmse, e->path_length_m,
      e->ate_sim3_percent_of_path);
  EXPECT_LE(t.first_pose, 8);
  EXPECT_EQ(t.lost, 0);
  EXPECT_LT(e->ate_sim3_percent_of_path, 1.5);
}

TEST(MonocularTracker, TracksASyntheticDroneFlight) {
  const testing::SimFlight& flight = testing::TestFlight();
  ASSERT_FALSE(flight.dir.empty()) << "the flight did not render";
  auto source = OpenSequence(flight.dir);
  ASSERT_TRUE(source.ok());
  const Tracked t = TrackAll(**source);
  ASSERT_GE(t.first_pose, 0) << "never initialised";
  StatusOr<TrajectoryEval> e = EvaluateTrajectory(t.estimate, t.truth);
  ASSERT_TRUE(e.ok()) << e.status().ToString();
  std::printf(
      "sim drone: %zu poses from frame %d, %d lost, %d keyframes, ATE Sim(3) %.4f m of a "
      "%.2f m path (%.2f %%)\n",
      e->matched, t.first_pose, t.lost, t.keyframes, e->ate_sim3_m.rmse, e->path_length_m,
      e->ate_sim3_percent_of_path);
  EXPECT_LE(t.first_pose, 10);
  EXPECT_EQ(t.lost, 0);
  EXPECT_LT(e->ate_sim3_percent_of_path, 1.0);
}

// The bundle adjustment on its own thread comes in at the next keyframe whatever the timing:
// two runs give the same poses, and as good as with the adjustment inline.
TEST(MonocularTracker, TheBundleAdjustmentsThreadKeepsARunRepeatable) {
  const testing::SimFlight& flight = testing::TestFlight();
  ASSERT_FALSE(flight.dir.empty()) << "the flight did not render";
  auto source = OpenSequence(flight.dir);
  ASSERT_TRUE(source.ok());
  TrackerOptions threaded, inline_ba;
  threaded.ba_thread = true;
  inline_ba.ba_thread = false;
  const Tracked a = TrackAll(**source, threaded), b = TrackAll(**source, threaded);
  const Tracked c = TrackAll(**source, inline_ba);
  ASSERT_EQ(a.estimate.size(), b.estimate.size());
  ASSERT_GT(a.estimate.size(), 100u);
  for (size_t i = 0; i < a.estimate.size(); ++i) {
    EXPECT_EQ(a.estimate[i].pose.translation(), b.estimate[i].pose.translation()) << i;
    EXPECT_EQ(a.estimate[i].pose.rotation().coeffs(), b.estimate[i].pose.rotation().coeffs()) << i;
  }
  StatusOr<TrajectoryEval> ea = EvaluateTrajectory(a.estimate, a.truth);
  StatusOr<TrajectoryEval> ec = EvaluateTrajectory(c.estimate, c.truth);
  ASSERT_TRUE(ea.ok() && ec.ok());
  std::printf("sim drone: ATE Sim(3) %.2f %% with the thread, %.2f %% inline\n",
              ea->ate_sim3_percent_of_path, ec->ate_sim3_percent_of_path);
  EXPECT_LT(ea->ate_sim3_percent_of_path, 1.0);
  EXPECT_LT(ec->ate_sim3_percent_of_path, 1.0);
}

// Blank frames lose the camera; the next real frames are relocalised against the keyframes
// and their poses agree with the rest of the trajectory.
TEST(MonocularTracker, RelocalisesAfterTheCameraIsLost) {
  auto source = OpenSequence(fs::path(HYBRIDMAP_SOURCE_DIR) / "data" / "hololens-000-run");
  ASSERT_TRUE(source.ok());
  const Frame first = *(*source)->Read(0);
  MonocularTracker tracker(first.color_camera);
  Trajectory estimate, truth;
  bool lost = false, relocalised = false;
  const ColorImage blank(first.color.width(), first.color.height(), Rgb8{90, 90, 90});
  for (int i = 0; i < 50; ++i) {
    if (i == 30) {
      for (int k = 0; k < 6; ++k) {
        StatusOr<TrackResult> r = tracker.Track(blank);
        ASSERT_TRUE(r.ok());
        lost = lost || r->state == TrackingState::kLost;
      }
    }
    const Frame frame = *(*source)->Read(i);
    StatusOr<TrackResult> r = tracker.Track(frame.color);
    ASSERT_TRUE(r.ok()) << r.status().ToString();
    if (i >= 30 && r->state == TrackingState::kRelocalised) relocalised = true;
    if (!r->has_pose) continue;
    estimate.push_back({frame.timestamp_s, r->world_from_camera});
    truth.push_back({frame.timestamp_s, frame.world_from_camera});
  }
  EXPECT_TRUE(lost);
  EXPECT_TRUE(relocalised);
  StatusOr<TrajectoryEval> e = EvaluateTrajectory(estimate, truth);
  ASSERT_TRUE(e.ok()) << e.status().ToString();
  std::printf("relocalised: %zu poses, ATE Sim(3) %.2f %% of the path\n", e->matched,
              e->ate_sim3_percent_of_path);
  EXPECT_GE(e->matched, 40u);
  EXPECT_LT(e->ate_sim3_percent_of_path, 2.0);
}

TEST(MonocularTracker, NoFeatureIsTakenWhereTheExclusionMaskIs) {
  auto source = OpenSequence(fs::path(HYBRIDMAP_SOURCE_DIR) / "data" / "hololens-000-run");
  ASSERT_TRUE(source.ok());
  const Frame frame = *(*source)->Read(0);
  MonocularTracker free_tracker(frame.color_camera), masked_tracker(frame.color_camera);
  StatusOr<TrackResult> free = free_tracker.Track(frame.color);
  ASSERT_TRUE(free.ok());
  EXPECT_GT(free->tracks, 300);
  // Everything but the left quarter excluded: the corners are only there.
  Mask mask(frame.color.width(), frame.color.height(), kMaskOn);
  for (int y = 0; y < mask.height(); ++y)
    for (int x = 0; x < mask.width() / 4; ++x) mask.Row(y)[x] = 0;
  StatusOr<TrackResult> masked = masked_tracker.Track(frame.color, &mask);
  ASSERT_TRUE(masked.ok());
  EXPECT_GT(masked->tracks, 0);
  EXPECT_LT(masked->tracks, free->tracks / 2);
  // All excluded: nothing to track.
  MonocularTracker blind(frame.color_camera);
  const Mask all(frame.color.width(), frame.color.height(), kMaskOn);
  for (int i = 0; i < 3; ++i) {
    StatusOr<TrackResult> r = blind.Track((*source)->Read(i)->color, &all);
    ASSERT_TRUE(r.ok());
    EXPECT_EQ(r->tracks, 0);
    EXPECT_EQ(r->state, TrackingState::kInitialising);
  }
}

TEST(MonocularTracker, BadInputIsAnErrorOrAStateNeverACrash) {
  const PinholeCamera camera{320, 240, 300, 300, 159.5, 119.5};
  MonocularTracker tracker(camera);
  EXPECT_FALSE(tracker.Track(ColorImage(100, 100)).ok());
  Mask wrong(10, 10);
  EXPECT_FALSE(tracker.Track(ColorImage(320, 240), &wrong).ok());
  // Blank frames: nothing to track, it waits to initialise.
  for (int i = 0; i < 5; ++i) {
    StatusOr<TrackResult> r = tracker.Track(ColorImage(320, 240, Rgb8{90, 90, 90}));
    ASSERT_TRUE(r.ok());
    EXPECT_EQ(r->state, TrackingState::kInitialising);
    EXPECT_FALSE(r->has_pose);
  }
}

}  // namespace
}  // namespace hybridmap::tracking
