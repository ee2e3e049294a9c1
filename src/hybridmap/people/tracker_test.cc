#include "hybridmap/people/tracker.h"

#include <gtest/gtest.h>

#include <map>

namespace hybridmap::people {
namespace {

// A COCO-17 skeleton whose hips are centred at `root` (other keypoints unscored).
Skeleton At(const Eigen::Vector3d& root) {
  Skeleton s;
  s.keypoint_set = KeypointSetId::kCoco17;
  s.points_world.assign(coco17::kCount, root);
  s.scores.assign(coco17::kCount, 0.0f);
  s.points_world[coco17::kLeftHip] = root + Eigen::Vector3d(0.1, 0, 0);
  s.points_world[coco17::kRightHip] = root - Eigen::Vector3d(0.1, 0, 0);
  s.scores[coco17::kLeftHip] = s.scores[coco17::kRightHip] = 0.9f;
  return s;
}

TEST(SkeletonTrackerTest, RootIsTheMidHipOrTheMean) {
  EXPECT_TRUE(SkeletonRoot(At({1, 2, 0.9}))->isApprox(Eigen::Vector3d(1, 2, 0.9)));
  Skeleton s = At({0, 0, 0});
  s.scores.assign(coco17::kCount, 0.0f);
  EXPECT_FALSE(SkeletonRoot(s).has_value());
  s.scores[0] = 1.0f;
  s.points_world[0] = {0, 0, 1.6};
  EXPECT_TRUE(SkeletonRoot(s)->isApprox(Eigen::Vector3d(0, 0, 1.6)));
}

TEST(SkeletonTrackerTest, KeepsIdsOfCrossingWalkers) {
  // Two people walking towards each other along x at 1.2 m/s, 0.4 m apart in y, at 15 Hz;
  // they pass each other at t = 1 s. Detections arrive in shuffled order.
  SkeletonTracker tracker;
  std::map<int, int> id_of_person;
  for (int i = 0; i <= 30; ++i) {
    const double t = i / 15.0;
    std::vector<Skeleton> frame = {At({-1.2 + 1.2 * t, 0.2, 0.9}), At({1.2 - 1.2 * t, -0.2, 0.9})};
    const bool swap = i % 2 == 1;
    if (swap) std::swap(frame[0], frame[1]);
    tracker.Update(t, &frame);
    for (int k = 0; k < 2; ++k) {
      const int person = swap ? 1 - k : k;
      ASSERT_GE(frame[k].track_id, 0);
      auto [it, fresh] = id_of_person.emplace(person, frame[k].track_id);
      EXPECT_EQ(it->second, frame[k].track_id) << "person " << person << " at t " << t;
    }
  }
  EXPECT_NE(id_of_person[0], id_of_person[1]);
  EXPECT_EQ(tracker.active_tracks(), 2);
}

TEST(SkeletonTrackerTest, NewTracksAndDroppedTracks) {
  SkeletonTrackerOptions options;
  options.max_missed_s = 0.5;
  SkeletonTracker tracker(options);
  std::vector<Skeleton> one = {At({0, 0, 0.9})};
  tracker.Update(0.0, &one);
  EXPECT_EQ(one[0].track_id, 0);
  // Missed for 0.3 s (kept), then seen again: the same id.
  std::vector<Skeleton> none;
  tracker.Update(0.1, &none);
  one = {At({0.05, 0, 0.9})};
  tracker.Update(0.3, &one);
  EXPECT_EQ(one[0].track_id, 0);
  // A far-away person is a new track; ids are never reused.
  std::vector<Skeleton> two = {At({0.05, 0, 0.9}), At({3, 3, 0.9})};
  tracker.Update(0.4, &two);
  EXPECT_EQ(two[0].track_id, 0);
  EXPECT_EQ(two[1].track_id, 1);
  // Unseen for longer than max_missed_s: dropped; the next person there gets a new id.
  tracker.Update(1.5, &none);
  EXPECT_EQ(tracker.active_tracks(), 0);
  one = {At({0.05, 0, 0.9})};
  tracker.Update(1.6, &one);
  EXPECT_EQ(one[0].track_id, 2);
}

TEST(SkeletonTrackerTest, APersonBackInViewElsewhereKeepsTheTrack) {
  // Walking at 1 m/s along +x at 10 Hz, then out of view for 1.2 s in which they turn: they come
  // back 1.2 m from where the constant-velocity prediction would have put them after 0.5 s.
  SkeletonTracker tracker;
  std::vector<Skeleton> frame;
  for (int i = 0; i <= 10; ++i) {
    frame = {At({0.1 * i, 0, 0.9})};
    tracker.Update(0.1 * i, &frame);
    ASSERT_EQ(frame[0].track_id, 0);
  }
  std::vector<Skeleton> none;
  for (int i = 11; i < 23; ++i) tracker.Update(0.1 * i, &none);
  frame = {At({1.3, 1.1, 0.9})};
  tracker.Update(2.3, &frame);
  EXPECT_EQ(frame[0].track_id, 0);
  // Without the growing gate (the earlier tracker) that was a new person.
  SkeletonTrackerOptions fixed;
  fixed.gate_growth_mps = 0.0;
  SkeletonTracker strict(fixed);
  for (int i = 0; i <= 10; ++i) {
    frame = {At({0.1 * i, 0, 0.9})};
    strict.Update(0.1 * i, &frame);
  }
  frame = {At({1.3, 1.1, 0.9})};
  strict.Update(2.3, &frame);
  EXPECT_EQ(frame[0].track_id, 1);
}

TEST(SkeletonTrackerTest, OptionsAreValidated) {
  SkeletonTrackerOptions options;
  EXPECT_TRUE(options.Validate().ok());
  options.max_match_distance_m = 0.0;
  EXPECT_FALSE(options.Validate().ok());
  options = {};
  options.velocity_smoothing = 1.5;
  EXPECT_FALSE(options.Validate().ok());
  options = {};
  options.gate_growth_mps = -1.0;
  EXPECT_NE(options.Validate().message().find("gate_growth_mps"), std::string::npos);
  options = {};
  options.max_prediction_s = -0.1;
  EXPECT_NE(options.Validate().message().find("max_prediction_s"), std::string::npos);
}

}  // namespace
}  // namespace hybridmap::people
