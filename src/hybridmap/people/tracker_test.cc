#include "hybridmap/people/tracker.h"

#include <gtest/gtest.h>

#include <cmath>
#include <map>
#include <random>

namespace hybridmap::people {
namespace {

// A standing COCO-17 body of `height_m` whose mid-hip is at `root` (z up, facing +y), every
// keypoint scored; with `noise_m`, the whole body is offset by a Gaussian of that sigma per
// horizontal axis (the placement error of a monocular detection) and each keypoint by a third
// of it per axis.
Skeleton Body(const Eigen::Vector3d& root, double height_m, double noise_m = 0.0,
              std::mt19937* rng = nullptr) {
  // Offsets from the mid-hip in heights: (lateral x, up z).
  static constexpr double kOffsets[coco17::kCount][2] = {
      {0, 0.40},      {0.02, 0.41},    {-0.02, 0.41},  {0.05, 0.40},   {-0.05, 0.40},  // head
      {0.12, 0.29},   {-0.12, 0.29},                                                   // shoulders
      {0.14, 0.13},   {-0.14, 0.13},   {0.15, -0.02},  {-0.15, -0.02},                 // arms
      {0.055, 0},     {-0.055, 0},                                                     // hips
      {0.055, -0.25}, {-0.055, -0.25}, {0.055, -0.49}, {-0.055, -0.49}};               // legs
  std::normal_distribution<double> gauss(0.0, 1.0);
  Eigen::Vector3d offset = Eigen::Vector3d::Zero();
  if (noise_m > 0.0) offset = {noise_m * gauss(*rng), noise_m * gauss(*rng), 0.0};
  Skeleton s;
  s.keypoint_set = KeypointSetId::kCoco17;
  for (const auto& o : kOffsets) {
    Eigen::Vector3d p = root + offset + height_m * Eigen::Vector3d(o[0], 0.0, o[1]);
    if (noise_m > 0.0) {
      p += noise_m / 3.0 * Eigen::Vector3d(gauss(*rng), gauss(*rng), gauss(*rng));
    }
    s.points_world.push_back(p);
    s.scores.push_back(0.9f);
  }
  return s;
}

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

// One frame of a scenario: its time and the people seen, by person index.
struct ScenarioFrame {
  double t = 0.0;
  std::vector<std::pair<int, Skeleton>> seen;
};

struct IdErrors {
  int switches = 0;  // a person's track id differs from its id when last seen
  int swaps = 0;     // ... and is an id first given to another person
};

// Tracks a scenario (each frame's skeletons shuffled by `rng`) and counts identity errors.
IdErrors CountIdErrors(const SkeletonTrackerOptions& options, std::vector<ScenarioFrame> frames,
                       std::mt19937* rng) {
  SkeletonTracker tracker(options);
  std::map<int, int> last_id, owner;
  IdErrors errors;
  for (ScenarioFrame& f : frames) {
    std::shuffle(f.seen.begin(), f.seen.end(), *rng);
    std::vector<Skeleton> skeletons;
    for (const auto& [person, skeleton] : f.seen) skeletons.push_back(skeleton);
    tracker.Update(f.t, &skeletons);
    for (size_t k = 0; k < skeletons.size(); ++k) {
      const int person = f.seen[k].first, id = skeletons[k].track_id;
      EXPECT_GE(id, 0);
      const int first_owner = owner.emplace(id, person).first->second;
      auto [it, fresh] = last_id.emplace(person, id);
      if (!fresh && it->second != id) {
        ++errors.switches;
        errors.swaps += first_owner != person ? 1 : 0;
      }
      it->second = id;
    }
  }
  return errors;
}

int CountSwitches(const SkeletonTrackerOptions& options, std::vector<ScenarioFrame> frames,
                  std::mt19937* rng) {
  return CountIdErrors(options, std::move(frames), rng).switches;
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

TEST(SkeletonTrackerTest, UnseenPeopleAreWhereTheirTrackExpectsThem) {
  SkeletonTrackerOptions options;
  options.velocity_smoothing = 1.0;  // the last step's velocity
  options.position_smoothing = 1.0;  // the measured root
  options.max_prediction_s = 0.5;
  SkeletonTracker tracker(options);
  // A walker at 1 m/s along x and a person standing at (3, 3).
  std::vector<Skeleton> two = {Body({0, 0, 0.9}, 1.75), Body({3, 3, 0.9}, 1.6)};
  tracker.Update(0.0, &two);
  two = {Body({0.1, 0, 0.9}, 1.75), Body({3, 3, 0.9}, 1.6)};
  tracker.Update(0.1, &two);
  EXPECT_TRUE(tracker.Unseen(0.1, 1.0).empty());  // both seen now
  // Only the standing one is seen at 0.3 s: the walker is expected 0.2 m further, whole.
  std::vector<Skeleton> one = {Body({3, 3, 0.9}, 1.6)};
  tracker.Update(0.3, &one);
  std::vector<Skeleton> unseen = tracker.Unseen(0.3, 1.0);
  ASSERT_EQ(unseen.size(), 1u);
  EXPECT_EQ(unseen[0].track_id, two[0].track_id);
  const Skeleton expected = Body({0.3, 0, 0.9}, 1.75);
  ASSERT_EQ(unseen[0].points_world.size(), expected.points_world.size());
  for (size_t k = 0; k < expected.points_world.size(); ++k) {
    EXPECT_LT((unseen[0].points_world[k] - expected.points_world[k]).norm(), 1e-9) << k;
  }
  EXPECT_EQ(unseen[0].scores, expected.scores);
  EXPECT_NEAR(unseen[0].unseen_s, 0.2, 1e-9);  // last seen at 0.1 s
  EXPECT_EQ(one[0].unseen_s, 0.0);
  // The prediction stops after max_prediction_s; past max_unseen_s the person is not masked.
  tracker.Update(1.0, &one);
  unseen = tracker.Unseen(1.0, 1.0);
  ASSERT_EQ(unseen.size(), 1u);
  EXPECT_NEAR(SkeletonRoot(unseen[0])->x(), 0.1 + 0.5, 1e-9);
  tracker.Update(1.2, &one);
  EXPECT_TRUE(tracker.Unseen(1.2, 1.0).empty());
  EXPECT_EQ(tracker.Unseen(1.2, 1.5).size(), 1u);
}

// A detected person of height 1.7 m placed at `root`.
DetectedPerson Found(const Eigen::Vector3d& root, bool mask_only) {
  DetectedPerson p;
  p.world = Body(root, 1.7);
  p.mask_only = mask_only;
  return p;
}

// Each published person keeps the 2D detection it was placed from; a prediction has none.
TEST(SkeletonTrackerTest, PublishedPeopleKeepTheirImageKeypoints) {
  SkeletonTracker tracker;
  std::vector<DetectedPerson> found = {Found({0, 0, 0.9}, false), Found({2, 0, 0.9}, false)};
  for (size_t i = 0; i < found.size(); ++i) {
    found[i].image.points_px.assign(17, Eigen::Vector2d(100.0 * (i + 1), 50.0));
    found[i].image.scores.assign(17, 0.8f);
    found[i].image.score = 0.7f;
  }
  std::vector<Skeleton> to_mask;
  std::vector<Skeleton> published =
      TrackPeople(found, 0.0, Eigen::Vector3d(0, -3, 1.5), 1.0, &tracker, &to_mask);
  ASSERT_EQ(published.size(), 2u);
  for (size_t i = 0; i < 2; ++i) {
    ASSERT_TRUE(published[i].image.has_value());
    EXPECT_EQ(published[i].image->points_px[0].x(), 100.0 * (i + 1));
    EXPECT_EQ(published[i].image->score, 0.7f);
  }
  found.pop_back();  // the second person is not seen next
  TrackPeople(found, 0.1, Eigen::Vector3d(0, -3, 1.5), 1.0, &tracker, &to_mask);
  ASSERT_EQ(to_mask.size(), 2u);
  EXPECT_TRUE(to_mask[0].image.has_value());
  EXPECT_GT(to_mask[1].unseen_s, 0.0);
  EXPECT_FALSE(to_mask[1].image.has_value());
}

TEST(SkeletonTrackerTest, TrackPeopleMasksMoreThanItPublishes) {
  SkeletonTracker tracker;
  std::vector<DetectedPerson> found = {Found({0, 0, 0.9}, false), Found({2, 0, 0.9}, false)};
  found.push_back(DetectedPerson{});  // not placed in the world: neither published nor masked
  std::vector<Skeleton> to_mask;
  std::vector<Skeleton> published =
      TrackPeople(std::move(found), 0.0, Eigen::Vector3d(0, -3, 1.5), 1.0, &tracker, &to_mask);
  EXPECT_EQ(published.size(), 2u);
  EXPECT_EQ(to_mask.size(), 2u);
  // Next frame: the first person seen, the second lost, a third only at a mask-only score.
  found = {Found({0.05, 0, 0.9}, false), Found({-2, 1, 0.9}, true)};
  published =
      TrackPeople(std::move(found), 0.1, Eigen::Vector3d(0, -3, 1.5), 1.0, &tracker, &to_mask);
  ASSERT_EQ(published.size(), 1u);
  EXPECT_EQ(published[0].track_id, 0);
  EXPECT_EQ(tracker.active_tracks(), 2);  // the mask-only person starts no track
  ASSERT_EQ(to_mask.size(), 3u);          // the seen, the mask-only and the lost one
  EXPECT_EQ(to_mask[0].track_id, 0);
  EXPECT_EQ(to_mask[1].track_id, -1);
  EXPECT_EQ(to_mask[2].track_id, 1);
  EXPECT_NEAR(SkeletonRoot(to_mask[2])->x(), 2.0, 1e-9);
  // Without mask_unseen_s the lost one is not masked; without to_mask only publishing.
  found = {Found({0.1, 0, 0.9}, false)};
  TrackPeople(std::move(found), 0.2, Eigen::Vector3d(0, -3, 1.5), 0.0, &tracker, &to_mask);
  EXPECT_EQ(to_mask.size(), 1u);
  found = {Found({0.15, 0, 0.9}, false), Found({-2, 1, 0.9}, true)};
  published =
      TrackPeople(std::move(found), 0.3, Eigen::Vector3d(0, -3, 1.5), 1.0, &tracker, nullptr);
  EXPECT_EQ(published.size(), 1u);
}

// Walking at 1 m/s along +x, detected from t = 0.5 s on (4 Hz frames): before, the people found
// later are where the backward prediction puts them, for ahead_s.
TEST(SkeletonTrackerTest, PeopleFoundLaterAreExpectedBeforeThey) {
  std::vector<DetectedFrame> frames;
  for (int i = 0; i < 6; ++i) {
    DetectedFrame f;
    f.timestamp_s = 0.25 * i;
    f.camera_centre = Eigen::Vector3d(0, -3, 1.5);
    if (i >= 2) f.people.push_back(Found({0.25 * i, 0, 0.9}, false));
    if (i == 0) f.people.push_back(Found({-2, 1, 0.9}, false));  // someone else, then gone
    frames.push_back(std::move(f));
  }
  const std::vector<std::vector<Skeleton>> later = PeopleFoundLater(frames, {}, 0.25);
  ASSERT_EQ(later.size(), frames.size());
  ASSERT_EQ(later[1].size(), 1u) << "0.25 s before the first detection";
  EXPECT_NEAR(SkeletonRoot(later[1][0])->x(), 0.25, 0.05) << "moved back along the walk";
  EXPECT_NEAR(later[1][0].unseen_s, 0.25, 1e-9);
  EXPECT_TRUE(later[0].empty()) << "farther ahead than ahead_s; the other person is seen there";
  for (int i = 2; i < 6; ++i) EXPECT_TRUE(later[i].empty()) << "seen in frame " << i;
  const auto longer = PeopleFoundLater(frames, {}, 1.0);
  ASSERT_EQ(longer[0].size(), 1u) << "within 1 s";
  EXPECT_TRUE(PeopleFoundLater(frames, {}, 0.0)[1].empty());
}

TEST(SkeletonTrackerTest, ALostTrackFoundAgainNearbyIsMaskedOnce) {
  SkeletonTracker tracker;
  std::vector<Skeleton> to_mask;
  std::vector<DetectedPerson> found = {Found({0, 0, 0.9}, false), Found({3, 0, 0.9}, false)};
  TrackPeople(std::move(found), 0.0, Eigen::Vector3d(0, -3, 1.5), 2.0, &tracker, &to_mask);
  // Both lost: the first comes back 0.4 m away at a mask-only score (inside the 0.6 m gate),
  // so its track is not masked as well; the second is nowhere near anyone and is.
  found = {Found({0.4, 0, 0.9}, true)};
  TrackPeople(std::move(found), 0.1, Eigen::Vector3d(0, -3, 1.5), 2.0, &tracker, &to_mask);
  ASSERT_EQ(to_mask.size(), 2u);
  EXPECT_EQ(to_mask[0].track_id, -1);
  EXPECT_EQ(to_mask[1].track_id, 1);
  // Farther than the gate: a different person, both masked.
  found = {Found({0.8, 0, 0.9}, true)};
  TrackPeople(std::move(found), 0.2, Eigen::Vector3d(0, -3, 1.5), 2.0, &tracker, &to_mask);
  EXPECT_EQ(to_mask.size(), 3u);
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

TEST(SkeletonTrackerTest, OptimalAssociationWhereGreedyFails) {
  // Two people standing at x = 0 (track 0) and x = 1 (track 1); then both step left: to -0.5
  // and 0.45. Greedy takes the nearest pair first, track 0 with 0.45 (0.45 m), and leaves
  // -0.5 1.5 m from track 1 (outside the 0.6 m gate: a new id). The optimal assignment keeps
  // both: track 0 with -0.5 (0.5 m), track 1 with 0.45 (0.55 m).
  SkeletonTracker tracker;
  for (int i = 0; i < 3; ++i) {
    std::vector<Skeleton> frame = {At({0, 0, 0.9}), At({1, 0, 0.9})};
    tracker.Update(0.1 * i, &frame);
    ASSERT_EQ(frame[0].track_id, 0);
    ASSERT_EQ(frame[1].track_id, 1);
  }
  std::vector<Skeleton> frame = {At({0.45, 0, 0.9}), At({-0.5, 0, 0.9})};
  tracker.Update(0.3, &frame);
  EXPECT_EQ(frame[0].track_id, 1);
  EXPECT_EQ(frame[1].track_id, 0);
  EXPECT_EQ(tracker.active_tracks(), 2);
}

TEST(SkeletonTrackerTest, PairsOutsideTheGateAreForbiddenNotJustExpensive) {
  // Tracks at x = 0 and x = 1; one skeleton at 0.45 (0.45 m from track 0, 0.55 m from track
  // 1) and one at -0.7 (outside both gates). Were out-of-gate pairs only expensive (their
  // distance, rejected after the assignment), the cheapest full assignment (0.7 + 0.55 < 0.45
  // + 1.7) would give 0.45 to track 1 and leave track 0 without a skeleton; forbidden, they
  // leave the best allowed pair: 0.45 continues track 0, and -0.7 is a new person.
  SkeletonTracker tracker;
  for (int i = 0; i < 3; ++i) {
    std::vector<Skeleton> frame = {At({0, 0, 0.9}), At({1, 0, 0.9})};
    tracker.Update(0.1 * i, &frame);
  }
  std::vector<Skeleton> frame = {At({0.45, 0, 0.9}), At({-0.7, 0, 0.9})};
  tracker.Update(0.3, &frame);
  EXPECT_EQ(frame[0].track_id, 0);
  EXPECT_EQ(frame[1].track_id, 2);
}

TEST(SkeletonTrackerTest, SignatureMeasuresBonesOfScoredKeypoints) {
  const Skeleton body = Body({0, 0, 0.9}, 1.8);
  const BodySignature sig = MeasureBodySignature(body, 0.3);
  EXPECT_NEAR(sig[0], 0.24 * 1.8, 1e-9);  // shoulder width
  EXPECT_NEAR(sig[1], 0.11 * 1.8, 1e-9);  // hip width
  EXPECT_NEAR(sig[6], 0.24 * 1.8, 1e-9);  // shin
  Skeleton low = body;
  low.scores[coco17::kLeftKnee] = low.scores[coco17::kRightKnee] = 0.2f;
  const BodySignature partial = MeasureBodySignature(low, 0.3);
  EXPECT_TRUE(std::isnan(partial[5]) && std::isnan(partial[6]));  // thigh and shin unmeasured
  EXPECT_NEAR(partial[0], sig[0], 1e-12);
  // A bigger body differs by the mean bone difference; unmeasured bones do not count.
  const BodySignature big = MeasureBodySignature(Body({3, 0, 0.9}, 2.0), 0.3);
  EXPECT_GT(SignatureDifference(sig, big), 0.02);
  EXPECT_NEAR(SignatureDifference(partial, sig), 0.0, 1e-12);
  // Fewer than two bones in common: no evidence.
  EXPECT_EQ(SignatureDifference(MeasureBodySignature(At({0, 0, 0.9}), 0.3), big), 0.0);
}

// Two people crossing on an X (their paths intersect at the origin at t = 2 s), heights 1.6 m
// and 1.9 m, with placement noise; person 1 is unseen for 0.3 s as they pass.
std::vector<ScenarioFrame> Crossing(std::mt19937* rng, double noise_m) {
  std::vector<ScenarioFrame> frames;
  for (int i = 0; i <= 40; ++i) {
    const double t = 0.1 * i;
    ScenarioFrame f;
    f.t = t;
    const double a = t - 2.0;
    f.seen.push_back({0, Body({0.9 * a, 0.45 * a, 0.9}, 1.6, noise_m, rng)});
    if (i < 19 || i > 21) f.seen.push_back({1, Body({0.9 * a, -0.45 * a, 1.0}, 1.9, noise_m, rng)});
    frames.push_back(std::move(f));
  }
  return frames;
}

TEST(SkeletonTrackerTest, CrossingPeopleKeepTheirIds) {
  std::mt19937 rng(3);
  int switches = 0, switches_position_only = 0;
  SkeletonTrackerOptions position_only;
  position_only.signature_weight = 0.0;
  for (int trial = 0; trial < 20; ++trial) {
    switches += CountSwitches({}, Crossing(&rng, 0.05), &rng);
    switches_position_only += CountSwitches(position_only, Crossing(&rng, 0.05), &rng);
  }
  EXPECT_EQ(switches, 0);
  // The scenario is hard: on position alone the ids do get swapped.
  EXPECT_GT(switches_position_only, 0);
}

TEST(SkeletonTrackerTest, APersonLeavingTheViewForASecondKeepsTheId) {
  // Person 0 walks along +x at 1 m/s beside person 1 (1 m away, same pace), leaves the view for
  // 1 s and comes back 0.4 m off the prediction; neither id changes, and no track is added.
  std::mt19937 rng(5);
  for (int trial = 0; trial < 10; ++trial) {
    std::vector<ScenarioFrame> frames;
    for (int i = 0; i <= 40; ++i) {
      ScenarioFrame f;
      f.t = 0.1 * i;
      const double drift = i > 25 ? 0.4 : 0.0;
      if (i < 15 || i > 25) f.seen.push_back({0, Body({f.t, drift, 0.9}, 1.7, 0.05, &rng)});
      f.seen.push_back({1, Body({f.t, 1.0, 0.9}, 1.75, 0.05, &rng)});
      frames.push_back(std::move(f));
    }
    EXPECT_EQ(CountSwitches({}, frames, &rng), 0) << "trial " << trial;
  }
}

TEST(SkeletonTrackerTest, PeopleOfDifferentSizesSideBySideAreNotSwapped) {
  // A child-sized and a tall person walking side by side along +x at 1.2 m/s, 0.35 m apart,
  // with placement noise: the signature keeps them apart where position alone swaps them.
  std::mt19937 rng(9);
  const auto side_by_side = [&] {
    std::vector<ScenarioFrame> frames;
    for (int i = 0; i <= 60; ++i) {
      ScenarioFrame f;
      f.t = 0.1 * i;
      f.seen.push_back({0, Body({1.2 * f.t, 0.0, 0.7}, 1.3, 0.1, &rng)});
      f.seen.push_back({1, Body({1.2 * f.t, 0.35, 1.0}, 1.9, 0.1, &rng)});
      frames.push_back(std::move(f));
    }
    return frames;
  };
  SkeletonTrackerOptions position_only;
  position_only.signature_weight = 0.0;
  int swaps = 0, swaps_position_only = 0;
  for (int trial = 0; trial < 20; ++trial) {
    swaps += CountIdErrors({}, side_by_side(), &rng).swaps;
    swaps_position_only += CountIdErrors(position_only, side_by_side(), &rng).swaps;
  }
  EXPECT_EQ(swaps, 0);
  EXPECT_GT(swaps_position_only, 0);
}

TEST(SkeletonTrackerTest, AGuessedPlacementTakesTheSizeMeasuredEarlier) {
  // A person walks towards the camera: placed with the depth while far, then placed by the
  // usual heights 30 % too far (the same pixels, scaled about the camera centre). The tracker
  // fuses those with the size it measured: a guess (kGuessedSigma 0.2) against the track's
  // size (size_sigma_floor 0.08) keeps exp(w log(1.3)) with w = 0.2^-2 / (0.2^-2 + 0.08^-2).
  const Eigen::Vector3d camera(0.0, -4.0, 1.2);
  const auto walker = [](double t) { return Eigen::Vector3d(0.0, -1.0 - 0.5 * t, 0.95); };
  const auto scaled = [&](Skeleton s, double factor) {
    for (Eigen::Vector3d& p : s.points_world) p = camera + factor * (p - camera);
    return s;
  };
  for (const bool rescale : {true, false}) {
    SkeletonTrackerOptions options;
    options.rescale_guessed = rescale;
    SkeletonTracker tracker(options);
    for (int i = 0; i < 5; ++i) {
      std::vector<Skeleton> far = {Body(walker(0.1 * i), 1.75)};
      far[0].placement = Placement::kDepth;
      tracker.Update(0.1 * i, &far, camera);
      // Measured placements are never moved.
      EXPECT_LT((far[0].points_world[0] - Body(walker(0.1 * i), 1.75).points_world[0]).norm(),
                1e-12);
    }
    const double t = 0.5;
    const Skeleton truth = Body(walker(t), 1.75);
    std::vector<Skeleton> close = {scaled(truth, 1.3)};
    close[0].placement = Placement::kBodyHeights;
    std::vector<Skeleton> no_centre = close;
    SkeletonTracker copy = tracker;
    tracker.Update(t, &close, camera);
    copy.Update(t, &no_centre);  // without the camera centre nothing can be scaled
    // Associated at the distance its measured size gives it (0.9 m off as placed).
    if (rescale) {
      EXPECT_EQ(close[0].track_id, 0);
    }
    const double w = (1 / 0.04) / (1 / 0.04 + 1 / 0.0064);
    const Skeleton expected = scaled(truth, std::exp(w * std::log(1.3)));
    double error = 0.0, error_no_centre = 0.0;
    for (int k = 0; k < coco17::kCount; ++k) {
      error = std::max(error, (close[0].points_world[k] - expected.points_world[k]).norm());
      error_no_centre =
          std::max(error_no_centre, (no_centre[0].points_world[k] - truth.points_world[k]).norm());
    }
    EXPECT_GT(error_no_centre, 0.5);
    if (rescale) {
      EXPECT_LT(error, 1e-6);
      EXPECT_EQ(close[0].placement, Placement::kTrackSize);
      ASSERT_EQ(close[0].evidence.size(), 1u);
      EXPECT_EQ(close[0].evidence[0].source, Placement::kTrackSize);
      EXPECT_NEAR(close[0].distance_sigma, 1 / std::sqrt(1 / 0.04 + 1 / 0.0064), 1e-9);
    } else {
      EXPECT_GT((close[0].points_world[0] - truth.points_world[0]).norm(), 0.5);
    }
  }
}

TEST(SkeletonTrackerTest, AnUncertainPlacementMovesMoreThanACertainOne) {
  // The same 20 % error, placed with two uncertainties: the fusion with the track's size moves
  // the less certain skeleton further towards it, and a skeleton placed too uncertainly
  // teaches the track nothing.
  const Eigen::Vector3d camera(0.0, -4.0, 1.2);
  const auto walker = [](double t) { return Eigen::Vector3d(0.0, -1.0 - 0.5 * t, 0.95); };
  auto run = [&](double sigma) {
    SkeletonTracker tracker;
    for (int i = 0; i < 5; ++i) {
      std::vector<Skeleton> far = {Body(walker(0.1 * i), 1.75)};
      far[0].placement = Placement::kDepth;
      tracker.Update(0.1 * i, &far, camera);
    }
    Skeleton s = Body(walker(0.5), 1.75);
    for (Eigen::Vector3d& p : s.points_world) p = camera + 1.2 * (p - camera);
    s.placement = Placement::kFeet;
    s.distance_sigma = sigma;
    std::vector<Skeleton> frame = {s};
    tracker.Update(0.5, &frame, camera);
    return (frame[0].points_world[coco17::kLeftHip] - camera).norm() /
           (Body(walker(0.5), 1.75).points_world[coco17::kLeftHip] - camera).norm();
  };
  const double certain = run(0.04), uncertain = run(0.3);
  EXPECT_GT(certain, 1.12);    // w = 0.2: 1.2^0.8 = 1.157
  EXPECT_LT(uncertain, 1.03);  // w = 0.93: 1.2^0.07 = 1.013
  EXPECT_NEAR(certain, std::pow(1.2, 1.0 - (1 / 0.0064) / (1 / 0.0064 + 1 / 0.0016)), 1e-6);

  // A track taught only by uncertain placements has no size to fuse.
  SkeletonTracker tracker;
  for (int i = 0; i < 6; ++i) {
    std::vector<Skeleton> frame = {Body(walker(0.1 * i), 1.75)};
    frame[0].placement = Placement::kModelSize;
    frame[0].distance_sigma = 0.2;  // above learn_max_sigma
    const Skeleton before = frame[0];
    tracker.Update(0.1 * i, &frame, camera);
    EXPECT_LT((frame[0].points_world[0] - before.points_world[0]).norm(), 1e-12);
    EXPECT_TRUE(frame[0].evidence.empty());
  }
}

TEST(SkeletonTrackerTest, PeopleInOtherClothesSideBySideAreNotSwapped) {
  // Two people of the same size side by side, 0.35 m apart, with placement noise: their
  // clothes keep them apart where position and size alone swap them.
  std::mt19937 rng(9);
  const auto dressed = [](Skeleton s, int colour) {
    ColourHistogram h{};
    h[static_cast<size_t>(colour)] = 0.8f;
    h[static_cast<size_t>(colour + 1)] = 0.2f;
    s.appearance = Appearance{h, h};
    s.distance_sigma = 0.15;  // placed without depth: the clothes count
    return s;
  };
  const auto side_by_side = [&] {
    std::vector<ScenarioFrame> frames;
    for (int i = 0; i <= 60; ++i) {
      ScenarioFrame f;
      f.t = 0.1 * i;
      f.seen.push_back({0, dressed(Body({1.2 * f.t, 0.0, 0.9}, 1.75, 0.1, &rng), 0)});
      f.seen.push_back({1, dressed(Body({1.2 * f.t, 0.35, 0.9}, 1.75, 0.1, &rng), 9)});
      frames.push_back(std::move(f));
    }
    return frames;
  };
  SkeletonTrackerOptions no_appearance;
  no_appearance.appearance_weight = 0.0;
  int swaps = 0, swaps_without = 0;
  for (int trial = 0; trial < 20; ++trial) {
    swaps += CountIdErrors({}, side_by_side(), &rng).swaps;
    swaps_without += CountIdErrors(no_appearance, side_by_side(), &rng).swaps;
  }
  EXPECT_EQ(swaps, 0);
  EXPECT_GT(swaps_without, 0);
}

TEST(SkeletonTrackerTest, WithDepthTheClothesDoNotCount) {
  // A person placed by depth keeps the track the position gives, whatever the colours say.
  ColourHistogram red{}, green{};
  red[0] = 1.0f;
  green[9] = 1.0f;
  SkeletonTracker tracker;
  std::vector<Skeleton> first{Body({0, 0, 0.9}, 1.75), Body({0.3, 0, 0.9}, 1.75)};
  first[0].appearance = Appearance{red, red};
  first[1].appearance = Appearance{green, green};
  tracker.Update(0.0, &first);
  // Each now wears the other's colours, each nearer their own place: the colours alone would
  // swap them.
  std::vector<Skeleton> next{Body({0.1, 0, 0.9}, 1.75), Body({0.2, 0, 0.9}, 1.75)};
  next[0].appearance = Appearance{green, green};
  next[1].appearance = Appearance{red, red};
  std::vector<Skeleton> uncertain = next;
  tracker.Update(0.1, &next);
  EXPECT_EQ(next[0].track_id, first[0].track_id);
  EXPECT_EQ(next[1].track_id, first[1].track_id);
  // The same placed without depth: the clothes count, and say the other way.
  SkeletonTracker other;
  for (Skeleton& p : first) p.distance_sigma = 0.15;
  for (Skeleton& p : uncertain) p.distance_sigma = 0.15;
  other.Update(0.0, &first);
  other.Update(0.1, &uncertain);
  EXPECT_EQ(uncertain[0].track_id, first[1].track_id);
  EXPECT_EQ(uncertain[1].track_id, first[0].track_id);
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
  options = {};
  options.position_smoothing = 0.0;
  EXPECT_NE(options.Validate().message().find("position_smoothing"), std::string::npos);
  options = {};
  options.size_sigma_floor = 0.0;
  EXPECT_NE(options.Validate().message().find("size_sigma_floor"), std::string::npos);
  options = {};
  options.rescale_min_frames = 0;
  EXPECT_NE(options.Validate().message().find("rescale_min_frames"), std::string::npos);
  options = {};
  options.signature_weight = -1.0;
  EXPECT_NE(options.Validate().message().find("signature_weight"), std::string::npos);
  options = {};
  options.signature_smoothing = 0.0;
  EXPECT_NE(options.Validate().message().find("signature_smoothing"), std::string::npos);
  options = {};
  options.signature_min_score = 1.5;
  EXPECT_NE(options.Validate().message().find("signature_min_score"), std::string::npos);
  options = {};
  options.appearance_weight = -1.0;
  EXPECT_NE(options.Validate().message().find("appearance_weight"), std::string::npos);
  options = {};
  options.appearance_smoothing = 0.0;
  EXPECT_NE(options.Validate().message().find("appearance_smoothing"), std::string::npos);
}

}  // namespace
}  // namespace hybridmap::people
