#include "hybridmap/eval/skeleton_metrics.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <numeric>
#include <random>

namespace hybridmap {
namespace {

double TotalCost(const std::vector<std::vector<double>>& cost, const std::vector<int>& a) {
  double sum = 0.0;
  for (size_t i = 0; i < a.size(); ++i) {
    if (a[i] >= 0) sum += cost[i][static_cast<size_t>(a[i])];
  }
  return sum;
}

// The cheapest full assignment by trying every permutation (rows <= cols).
double BruteForce(const std::vector<std::vector<double>>& cost) {
  const size_t rows = cost.size(), cols = cost[0].size();
  std::vector<int> perm(cols);
  std::iota(perm.begin(), perm.end(), 0);
  double best = 1e300;
  do {
    double sum = 0.0;
    for (size_t i = 0; i < rows; ++i) sum += cost[i][static_cast<size_t>(perm[i])];
    best = std::min(best, sum);
  } while (std::next_permutation(perm.begin(), perm.end()));
  return best;
}

SkeletonPose Pose(std::vector<Eigen::Vector3d> points) {
  SkeletonPose p;
  p.valid.assign(points.size(), true);
  p.points = std::move(points);
  return p;
}

TEST(HungarianAssignment, BeatsGreedyWhereGreedyFails) {
  // Greedy takes the cheapest pair (0, 0) = 1 and is left with (1, 1) = 100: total 101.
  // The optimum crosses: 2 + 2 = 4.
  const std::vector<std::vector<double>> cost = {{1, 2}, {2, 100}};
  const std::vector<int> a = HungarianAssignment(cost);
  EXPECT_EQ(a, (std::vector<int>{1, 0}));
  EXPECT_DOUBLE_EQ(TotalCost(cost, a), 4.0);
}

TEST(HungarianAssignment, ThreeByThreeByHand) {
  // Rows: 4 1 3 / 2 0 5 / 3 2 2. Optimum: r0->c1 (1), r1->c0 (2), r2->c2 (2) = 5.
  const std::vector<std::vector<double>> cost = {{4, 1, 3}, {2, 0, 5}, {3, 2, 2}};
  EXPECT_EQ(HungarianAssignment(cost), (std::vector<int>{1, 0, 2}));
}

TEST(HungarianAssignment, RectangularBothWays) {
  // More columns: row 0 takes column 2, row 1 column 0.
  EXPECT_EQ(HungarianAssignment({{5, 4, 1}, {1, 3, 2}}), (std::vector<int>{2, 0}));
  // More rows: one row stays unassigned (the one whose best is worst to give).
  EXPECT_EQ(HungarianAssignment({{1}, {0.5}, {3}}), (std::vector<int>{-1, 0, -1}));
  EXPECT_EQ(HungarianAssignment({{1, 9}, {2, 8}, {9, 1}}), (std::vector<int>{0, -1, 1}));
  EXPECT_TRUE(HungarianAssignment({}).empty());
  EXPECT_EQ(HungarianAssignment({{}, {}}), (std::vector<int>{-1, -1}));
}

TEST(HungarianAssignment, MatchesBruteForceOnRandomMatrices) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(0.0, 10.0);
  std::uniform_int_distribution<int> size(1, 6);
  for (int trial = 0; trial < 300; ++trial) {
    const int rows = size(rng);
    const int cols = std::max(rows, size(rng));
    std::vector<std::vector<double>> cost(rows, std::vector<double>(cols));
    for (auto& r : cost) {
      for (double& c : r) c = trial % 3 == 0 ? std::round(u(rng)) : u(rng);  // ties too
    }
    const std::vector<int> a = HungarianAssignment(cost);
    ASSERT_EQ(static_cast<int>(a.size()), rows);
    std::vector<int> sorted = a;
    std::sort(sorted.begin(), sorted.end());
    EXPECT_TRUE(std::adjacent_find(sorted.begin(), sorted.end()) == sorted.end());
    EXPECT_NEAR(TotalCost(cost, a), BruteForce(cost), 1e-9) << "trial " << trial;
  }
}

TEST(MeanJointDistance, OverJointsValidInBoth) {
  SkeletonPose a = Pose({{0, 0, 0}, {1, 0, 0}, {5, 0, 0}});
  SkeletonPose b = Pose({{0, 0, 0.3}, {1, 0.1, 0}, {0, 0, 0}});
  b.valid[2] = false;
  EXPECT_NEAR(MeanJointDistance(a, b), 0.2, 1e-12);
  a.valid = {false, false, true};
  EXPECT_TRUE(std::isinf(MeanJointDistance(a, b)));
}

TEST(EvaluateSkeletonFrame, HandComputedFigures) {
  const std::vector<SkeletonPose> truth = {Pose({{0, 0, 0}, {0, 0, 1}, {0, 0, 2}}),
                                           Pose({{3, 0, 0}, {3, 0, 1}, {3, 0, 2}})};
  // Detection 0: truth 0 with errors 0.1, 0.2, 0; detection 1: 2 m from anything (gate 1 m).
  const std::vector<SkeletonPose> detections = {Pose({{0.1, 0, 0}, {0, 0.2, 1}, {0, 0, 2}}),
                                                Pose({{0, 2, 0}, {0, 2, 1}, {0, 2, 2}})};
  const FrameSkeletonMetrics m = EvaluateSkeletonFrame(detections, truth, {});
  EXPECT_EQ(m.truth_people, 2);
  EXPECT_EQ(m.detections, 2);
  EXPECT_EQ(m.matched, 1);
  EXPECT_EQ(m.false_positives, 1);
  EXPECT_EQ(m.matched_joints, 3);
  EXPECT_EQ(m.truth_joints, 6);
  EXPECT_NEAR(m.mpjpe_m, 0.1, 1e-12);
  EXPECT_NEAR(m.pck_matched, 2.0 / 3.0, 1e-12);
  EXPECT_NEAR(m.pck_all, 2.0 / 6.0, 1e-12);
  EXPECT_EQ(m.detection_of_truth, (std::vector<int>{0, -1}));

  SkeletonMetricsOptions tight;
  tight.pck_threshold_m = 0.05;
  EXPECT_NEAR(EvaluateSkeletonFrame(detections, truth, tight).pck_matched, 1.0 / 3.0, 1e-12);
  SkeletonMetricsOptions wide;
  // Detection 1 is assigned to truth 1 (3.6 m; the crossing would cost 2.97 + 2 > 0.1 + 3.6):
  // a wide enough gate lets it count.
  wide.match_gate_m = 4.0;
  const FrameSkeletonMetrics w = EvaluateSkeletonFrame(detections, truth, wide);
  EXPECT_EQ(w.matched, 2);
  EXPECT_EQ(w.false_positives, 0);
}

TEST(EvaluateSkeletonFrame, OptimalAssociationNotGreedy) {
  // One joint each, along x. Truth at 0 and 1; detections at 0.4 and -0.5. Greedy by distance
  // pairs truth 0 with 0.4 (0.4) and leaves truth 1 with -0.5 (1.5 > gate 1: a miss). The
  // optimum pairs truth 0 with -0.5 (0.5) and truth 1 with 0.4 (0.6): both matched.
  const std::vector<SkeletonPose> truth = {Pose({{0, 0, 0}}), Pose({{1, 0, 0}})};
  const std::vector<SkeletonPose> detections = {Pose({{0.4, 0, 0}}), Pose({{-0.5, 0, 0}})};
  const FrameSkeletonMetrics m = EvaluateSkeletonFrame(detections, truth, {});
  EXPECT_EQ(m.matched, 2);
  EXPECT_EQ(m.detection_of_truth, (std::vector<int>{1, 0}));
  EXPECT_NEAR(m.mpjpe_m, 0.55, 1e-12);
  EXPECT_NEAR(m.pck_matched, 0.0, 1e-12);
}

TEST(EvaluateSkeletonFrame, UnscoredTruthAbsorbsItsDetection) {
  std::vector<SkeletonPose> truth = {Pose({{0, 0, 0}}), Pose({{5, 0, 0}})};
  truth[1].evaluate = false;  // barely in view
  const std::vector<SkeletonPose> detections = {Pose({{0.05, 0, 0}}), Pose({{5.1, 0, 0}})};
  const FrameSkeletonMetrics m = EvaluateSkeletonFrame(detections, truth, {});
  EXPECT_EQ(m.truth_people, 1);
  EXPECT_EQ(m.matched, 1);
  EXPECT_EQ(m.false_positives, 0);  // detection 1 found the unscored person: not a false one
  EXPECT_EQ(m.truth_joints, 1);
  EXPECT_NEAR(m.pck_all, 1.0, 1e-12);
}

TEST(EvaluateSkeletonFrame, MissingDetectedJointsCountAsIncorrectInPckAll) {
  const std::vector<SkeletonPose> truth = {Pose({{0, 0, 0}, {0, 0, 1}})};
  SkeletonPose d = Pose({{0, 0, 0}, {9, 9, 9}});
  d.valid[1] = false;
  const FrameSkeletonMetrics m = EvaluateSkeletonFrame({d}, truth, {});
  EXPECT_EQ(m.matched_joints, 1);
  EXPECT_NEAR(m.mpjpe_m, 0.0, 1e-12);
  EXPECT_NEAR(m.pck_matched, 1.0, 1e-12);
  EXPECT_NEAR(m.pck_all, 0.5, 1e-12);
}

TEST(EvaluateSkeletonFrame, EmptySides) {
  const FrameSkeletonMetrics none = EvaluateSkeletonFrame({}, {}, {});
  EXPECT_EQ(none.matched, 0);
  const FrameSkeletonMetrics fp = EvaluateSkeletonFrame({Pose({{0, 0, 0}})}, {}, {});
  EXPECT_EQ(fp.false_positives, 1);
  const FrameSkeletonMetrics miss = EvaluateSkeletonFrame({}, {Pose({{0, 0, 0}})}, {});
  EXPECT_EQ(miss.truth_people, 1);
  EXPECT_EQ(miss.matched, 0);
  EXPECT_NEAR(miss.pck_all, 0.0, 1e-12);
}

TEST(Summaries, FramesThenSequencesEachCountOnce) {
  FrameSkeletonMetrics a, b, c;
  a.truth_people = 2, a.matched = 2, a.detections = 2, a.matched_joints = 10, a.truth_joints = 10;
  a.mpjpe_m = 0.1, a.pck_matched = 0.8, a.pck_all = 0.8;
  b.truth_people = 1, b.matched = 1, b.detections = 2, b.false_positives = 1;
  b.matched_joints = 5, b.truth_joints = 5, b.mpjpe_m = 0.3, b.pck_matched = 0.2, b.pck_all = 0.2;
  c.truth_people = 1, c.truth_joints = 5;  // a miss: no MPJPE, 0 % PCK
  const SkeletonSummary s = SummariseFrames({a, b, c});
  EXPECT_EQ(s.frames, 3);
  EXPECT_EQ(s.scored_frames, 2);
  EXPECT_NEAR(s.mpjpe_m, 0.2, 1e-12);
  EXPECT_NEAR(s.pck_matched, 0.5, 1e-12);
  EXPECT_NEAR(s.pck_all, 1.0 / 3.0, 1e-12);
  EXPECT_NEAR(s.recall, 3.0 / 4.0, 1e-12);
  EXPECT_NEAR(s.precision, 3.0 / 4.0, 1e-12);

  SkeletonSummary t;
  t.scored_frames = 1, t.truth_people = 1, t.matched = 1, t.mpjpe_m = 0.4, t.pck_matched = 0.1;
  t.pck_all = 0.1, t.recall = 1.0, t.precision = 1.0;
  const SkeletonSummary all = SummariseSequences({s, t});
  EXPECT_EQ(all.frames, 2);
  EXPECT_NEAR(all.mpjpe_m, 0.3, 1e-12);
  EXPECT_NEAR(all.pck_matched, 0.3, 1e-12);
  EXPECT_NEAR(all.recall, 0.875, 1e-12);
  EXPECT_NEAR(all.precision, 0.875, 1e-12);
}

}  // namespace
}  // namespace hybridmap
