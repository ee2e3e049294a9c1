#pragma once
/// 3D skeleton accuracy as the paper measures it (section IV, Tables II and IV): per frame, the
/// detections are associated one to one with the ground-truth people (Hungarian algorithm on
/// the mean joint distance), then MPJPE (mean per-joint position error, m) and 3DPCK (share of
/// joints within a threshold, 15 cm) are averaged over all joints and all matched people of the
/// frame; frames are averaged into a sequence, sequences into an overall figure.
///
/// Skeletons are plain arrays of world points (metres) with a validity per joint, all in one
/// keypoint order (the caller maps keypoint sets; eval knows none).
///
/// Counting (one convention, two views of it):
/// - A match whose mean joint distance exceeds `match_gate_m` does not count: the ground-truth
///   person is missed and the detection is a false positive.
/// - "matched" figures average over matched people only (the paper's, which associates each
///   ground-truth skeleton with its detection if any).
/// - "all" figures also count every joint of each missed ground-truth person as incorrect (0 %
///   3DPCK); MPJPE has no value for a missed person, so it exists only as "matched".
/// - Recall = matched / ground-truth people evaluated; precision = matched / detections, where
///   a detection matched (within the gate) to a ground-truth person that is not evaluated (not
///   in view enough: `SkeletonPose::evaluate` false) is neither a hit nor a false positive.

#include <Eigen/Core>
#include <vector>

namespace hybridmap {

/// One person's joints in one frame.
struct SkeletonPose {
  std::vector<Eigen::Vector3d> points;  // world, metres
  std::vector<bool> valid;              // per joint: the point exists and is scored
  /// Ground truth only: whether the person is scored (in view). Unscored people still take
  /// part in the association, so that detecting them is not a false positive.
  bool evaluate = true;
};

/// Optimal assignment minimising the summed cost (Hungarian algorithm, O(n^3) in the larger
/// side). `cost` is rows x cols (rectangular allowed; every row the same length; finite).
/// Returns for each row the assigned column or -1 (when rows > cols).
std::vector<int> HungarianAssignment(const std::vector<std::vector<double>>& cost);

/// Mean distance over the joints valid in both (the association cost), or +inf without one.
double MeanJointDistance(const SkeletonPose& a, const SkeletonPose& b);

struct SkeletonMetricsOptions {
  double pck_threshold_m = 0.15;
  /// Matches with a larger mean joint distance do not count (m).
  double match_gate_m = 1.0;
};

/// The figures of one frame (means over the joints of all matched / evaluated people).
struct FrameSkeletonMetrics {
  int frame = -1;
  int truth_people = 0;      // evaluated ground-truth people
  int detections = 0;        // detected people
  int matched = 0;           // evaluated ground-truth people with a detection within the gate
  int false_positives = 0;   // detections matched to no ground-truth person within the gate
  int matched_joints = 0;    // joints scored over the matched people
  int truth_joints = 0;      // joints of all evaluated ground-truth people (matched or not)
  double mpjpe_m = 0.0;      // over matched joints (valid when matched_joints > 0)
  double pck_matched = 0.0;  // 3DPCK over matched joints, in [0, 1]
  double pck_all = 0.0;      // 3DPCK over truth_joints, missed people's joints incorrect
  /// Per ground-truth person (same order as given): the detection matched within the gate, or
  /// -1.
  std::vector<int> detection_of_truth;
};

/// Scores one frame.
FrameSkeletonMetrics EvaluateSkeletonFrame(const std::vector<SkeletonPose>& detections,
                                           const std::vector<SkeletonPose>& truth,
                                           const SkeletonMetricsOptions& options);

/// Means over frames (of one sequence) or over sequences.
struct SkeletonSummary {
  int frames = 0;         // units averaged (frames of a sequence, or sequences)
  int scored_frames = 0;  // with at least one matched joint (MPJPE, pck_matched averaged)
  int truth_people = 0;   // totals
  int detections = 0;
  int matched = 0;
  int false_positives = 0;
  double mpjpe_m = 0.0;  // mean over scored frames (or sequences)
  double pck_matched = 0.0;
  double pck_all = 0.0;    // mean over frames with evaluated ground truth
  double recall = 0.0;     // matched / truth_people (pooled)
  double precision = 0.0;  // matched / (matched + false positives) (pooled)
};

/// Averages the frames of one sequence: each frame counts once (paper, as for masks).
SkeletonSummary SummariseFrames(const std::vector<FrameSkeletonMetrics>& frames);
/// Averages sequences: each sequence counts once; recall and precision are averaged too.
SkeletonSummary SummariseSequences(const std::vector<SkeletonSummary>& sequences);

}  // namespace hybridmap
