#include "hybridmap/eval/keypoint_metrics_2d.h"

#include <gtest/gtest.h>

#include <cmath>

namespace hybridmap {
namespace {

// A standing person: keypoint k at (100 + 2 k, 100 + 10 k), all labelled; box 100x200 at
// (90, 90), area 10000.
Keypoints2dTruth Person(double dx = 0.0) {
  Keypoints2dTruth t;
  for (int k = 0; k < 17; ++k) {
    t.points_px.emplace_back(100.0 + 2 * k + dx, 100.0 + 10 * k);
    t.labelled.push_back(true);
  }
  t.box_px = Eigen::Vector4d(90 + dx, 90, 100, 200);
  t.area_px2 = 10000.0;
  return t;
}

Keypoints2dDetection Detect(const Keypoints2dTruth& t, double score,
                            const Eigen::Vector2d& offset = Eigen::Vector2d::Zero()) {
  Keypoints2dDetection d;
  for (const Eigen::Vector2d& p : t.points_px) d.points_px.push_back(p + offset);
  d.valid.assign(t.points_px.size(), true);
  d.score = score;
  return d;
}

TEST(ObjectKeypointSimilarity, HandComputed) {
  Keypoints2dTruth g = Person();
  EXPECT_NEAR(ObjectKeypointSimilarity(Detect(g, 1.0), g), 1.0, 1e-12);
  // Only the nose (sigma 0.026) and the left hip (0.107) labelled; the detection 5 px off in x.
  g.labelled.assign(17, false);
  g.labelled[0] = g.labelled[11] = true;
  const Keypoints2dDetection d = Detect(g, 1.0, {5.0, 0.0});
  auto term = [](double sigma) {
    const double kappa = 2 * sigma;
    return std::exp(-25.0 / (2.0 * 10000.0 * kappa * kappa));
  };
  EXPECT_NEAR(ObjectKeypointSimilarity(d, g), (term(0.026) + term(0.107)) / 2, 1e-12);
  // A keypoint the detection lacks adds 0.
  Keypoints2dDetection lacking = d;
  lacking.valid[11] = false;
  EXPECT_NEAR(ObjectKeypointSimilarity(lacking, g), term(0.026) / 2, 1e-12);
  // Without labelled keypoints (a crowd region): the distance outside the box grown by its size,
  // over all 17: inside [-10, 290] x [-110, 490] every term is 1.
  g.labelled.assign(17, false);
  EXPECT_NEAR(ObjectKeypointSimilarity(Detect(Person(), 1.0, {150.0, 0.0}), g), 1.0, 1e-12);
  const Keypoints2dDetection far = Detect(Person(), 1.0, {300.0, 0.0});
  double sum = 0.0;
  for (int k = 0; k < 17; ++k) {
    const double dx = 100.0 + 2 * k + 300.0 - 290.0, kappa = 2 * kCocoKeypointSigmas[k];
    sum += std::exp(-dx * dx / (2.0 * 10000.0 * kappa * kappa));
  }
  EXPECT_NEAR(ObjectKeypointSimilarity(far, g), sum / 17, 1e-12);
}

TEST(PckOfPerson, ShareWithinAlphaOfTheBoxSize) {
  const Keypoints2dTruth g = Person();  // size max(100, 200) = 200: alpha 0.2 gives 40 px
  Keypoints2dDetection d = Detect(g, 1.0);
  for (int k = 0; k < 5; ++k) d.points_px[k].x() += 39.0;    // in
  for (int k = 5; k < 9; ++k) d.points_px[k].y() += 41.0;    // out
  d.valid[16] = false;                                       // lacking: incorrect
  EXPECT_NEAR(*PckOfPerson(d, g, 0.2), 12.0 / 17.0, 1e-12);  // 17 - 4 - 1
  EXPECT_NEAR(*PckOfPerson(d, g, 0.25), 16.0 / 17.0, 1e-12);
  Keypoints2dTruth half = g;
  for (int k = 0; k < 9; ++k) half.labelled[k] = false;  // only the 8 from the shoulders on
  EXPECT_NEAR(*PckOfPerson(d, half, 0.2), 7.0 / 8.0, 1e-12);
  half.labelled.assign(17, false);
  EXPECT_FALSE(PckOfPerson(d, half, 0.2).has_value());
}

TEST(EvaluateImage2d, MatchesOneToOneByOks) {
  const std::vector<Keypoints2dTruth> truth = {Person(), Person(400.0)};
  // Detection 0 exactly on person 1, detection 1 3 px off person 0, detection 2 far from both.
  const std::vector<Keypoints2dDetection> dets = {
      Detect(truth[1], 0.9), Detect(truth[0], 0.8, {3.0, 0.0}), Detect(Person(1000.0), 0.7)};
  const Image2dMetrics m = EvaluateImage2d(dets, truth, {});
  EXPECT_EQ(m.truth_people, 2);
  EXPECT_EQ(m.matched, 2);
  EXPECT_EQ(m.false_positives, 1);
  EXPECT_EQ(m.detection_of_truth, (std::vector<int>{1, 0}));
  EXPECT_NEAR(m.sum_pck, 2.0, 1e-12);
  EXPECT_NEAR(m.sum_oks, 1.0 + ObjectKeypointSimilarity(dets[1], truth[0]), 1e-12);
  // A crowd region absorbs a detection: neither a hit nor a false positive.
  std::vector<Keypoints2dTruth> crowd = truth;
  crowd[1].crowd = true;
  crowd[1].labelled.assign(17, false);
  const Image2dMetrics c = EvaluateImage2d(dets, crowd, {});
  EXPECT_EQ(c.truth_people, 1);
  EXPECT_EQ(c.ignored_people, 1);
  EXPECT_EQ(c.matched, 1);
  EXPECT_EQ(c.false_positives, 1);  // detection 2 (far from the crowd's grown box too)
  // Below the minimum OKS a match does not count.
  Keypoints2dOptions strict;
  strict.min_oks = 0.999;
  const Image2dMetrics s = EvaluateImage2d(dets, truth, strict);
  EXPECT_EQ(s.matched, 1);
  EXPECT_EQ(s.false_positives, 2);
}

TEST(CocoKeypointAp, PerfectDetectionsGiveOne) {
  const std::vector<Keypoints2dTruth> truth = {Person(), Person(400.0)};
  const std::vector<Keypoints2dDetection> dets = {Detect(truth[0], 0.9), Detect(truth[1], 0.8)};
  const CocoKeypointAp ap = CocoAccumulate({CocoEvaluateImage(dets, truth, 20)});
  ASSERT_TRUE(ap.ap.has_value());
  EXPECT_NEAR(*ap.ap, 1.0, 1e-12);
  EXPECT_NEAR(*ap.ap50, 1.0, 1e-12);
  EXPECT_NEAR(*ap.ap75, 1.0, 1e-12);
  EXPECT_NEAR(*ap.ar, 1.0, 1e-12);
  EXPECT_EQ(ap.truth_people, 2);
}

TEST(CocoKeypointAp, FalsePositiveRankedFirst) {
  // Two people found exactly, and a false positive scored above both: at every threshold the
  // precision is 0 at the first detection, 1/2 at recall 0.5, 2/3 at recall 1; made monotone,
  // 2/3 at each of the 101 recall points: AP = 2/3. Ranked last it costs nothing.
  const std::vector<Keypoints2dTruth> truth = {Person(), Person(400.0)};
  const std::vector<Keypoints2dDetection> first = {Detect(Person(1000.0), 0.95),
                                                   Detect(truth[0], 0.9), Detect(truth[1], 0.8)};
  const CocoKeypointAp a = CocoAccumulate({CocoEvaluateImage(first, truth, 20)});
  EXPECT_NEAR(*a.ap, 2.0 / 3.0, 1e-9);
  EXPECT_NEAR(*a.ar, 1.0, 1e-12);
  std::vector<Keypoints2dDetection> last = first;
  last[0].score = 0.1;
  EXPECT_NEAR(*CocoAccumulate({CocoEvaluateImage(last, truth, 20)}).ap, 1.0, 1e-9);
  // Between them: precision 1 up to recall 0.5 (51 points), 2/3 after (50 points).
  std::vector<Keypoints2dDetection> middle = first;
  middle[0].score = 0.85;
  EXPECT_NEAR(*CocoAccumulate({CocoEvaluateImage(middle, truth, 20)}).ap,
              (51.0 + 50.0 * 2.0 / 3.0) / 101.0, 1e-9);
  // Only the first max_detections count: with 1 per image, the false positive alone.
  const CocoKeypointAp one = CocoAccumulate({CocoEvaluateImage(first, truth, 1)});
  EXPECT_EQ(one.detections, 1);
  EXPECT_NEAR(*one.ap, 0.0, 1e-12);
}

TEST(CocoKeypointAp, MissedPersonLowersRecall) {
  // Four people over two images, three found exactly: AR = 0.75, AP = 76 / 101 (precision 1 up
  // to recall 0.75, none above).
  const std::vector<Keypoints2dTruth> a = {Person(), Person(400.0)}, b = {Person(), Person(400)};
  const CocoKeypointAp ap =
      CocoAccumulate({CocoEvaluateImage({Detect(a[0], 0.9), Detect(a[1], 0.6)}, a, 20),
                      CocoEvaluateImage({Detect(b[1], 0.7)}, b, 20)});
  EXPECT_NEAR(*ap.ar, 0.75, 1e-12);
  EXPECT_NEAR(*ap.ap, 76.0 / 101.0, 1e-9);
  EXPECT_EQ(ap.truth_people, 4);
}

TEST(CocoKeypointAp, ThresholdsAndIgnoredPeople) {
  // One person, detected with an OKS between 0.70 and 0.75: a hit at 0.50-0.70 (5 of the 10
  // thresholds), a miss and a false positive above: AP = AR = 0.5.
  const Keypoints2dTruth g = Person();
  double shift = 0.0;
  for (double s = 0.0; s < 100.0; s += 0.01) {
    const double oks = ObjectKeypointSimilarity(Detect(g, 1.0, {s, 0.0}), g);
    if (oks < 0.725) {
      shift = s;
      break;
    }
  }
  const double oks = ObjectKeypointSimilarity(Detect(g, 1.0, {shift, 0.0}), g);
  ASSERT_GT(oks, 0.70);
  ASSERT_LT(oks, 0.75);
  const CocoKeypointAp ap =
      CocoAccumulate({CocoEvaluateImage({Detect(g, 1.0, {shift, 0})}, {g}, 20)});
  EXPECT_NEAR(*ap.ap, 0.5, 1e-12);
  EXPECT_NEAR(*ap.ar, 0.5, 1e-12);
  EXPECT_NEAR(*ap.ap50, 1.0, 1e-12);
  EXPECT_NEAR(*ap.ap75, 0.0, 1e-12);
  // A detection of a person without labelled keypoints is ignored (no false positive); an
  // image with no scored person at all gives no AP.
  Keypoints2dTruth unlabelled = Person(400.0);
  unlabelled.labelled.assign(17, false);
  const CocoKeypointAp with_ignored = CocoAccumulate(
      {CocoEvaluateImage({Detect(g, 0.5), Detect(Person(400.0), 0.9)}, {g, unlabelled}, 20)});
  EXPECT_NEAR(*with_ignored.ap, 1.0, 1e-12);
  EXPECT_FALSE(CocoAccumulate({CocoEvaluateImage({Detect(g, 0.5)}, {unlabelled}, 20)}).ap);
  // Detections on an image without people are false positives.
  const CocoKeypointAp empty_image = CocoAccumulate(
      {CocoEvaluateImage({Detect(g, 0.5)}, {g}, 20), CocoEvaluateImage({Detect(g, 0.9)}, {}, 20)});
  EXPECT_NEAR(*empty_image.ap, 0.5, 1e-9);  // precision 1/2 at recall 1
}

TEST(CocoOksThreshold, AsNumpyLinspace) {
  EXPECT_EQ(CocoOksThreshold(0), 0.5);
  EXPECT_NEAR(CocoOksThreshold(5), 0.75, 1e-15);
  EXPECT_EQ(CocoOksThreshold(9), 0.95);
}

}  // namespace
}  // namespace hybridmap
