#pragma once
/// `hybridmap eval-skeletons`: the skeletons of `hybridmap run` (skeletons.jsonl) against a
/// simulator sequence's ground truth (skeletons.json), with the metrics of
/// eval/skeleton_metrics.h, in one common keypoint set.
///
/// - Keypoint sets: every detection is mapped into the evaluation set by keypoint name
///   (BlazePose-33 holds all of COCO-17; SMPL-24 its 12 body joints, not the face), so
///   detectors of different sets compare on the same joints. "coco17" scores the 17 COCO
///   keypoints, "body12" the 12 without the face (shoulders to ankles). A joint the detection's
///   set lacks is not valid (it lowers pck_all only).
/// - Ground truth: a person is evaluated (in view) when at least `min_visible` of its COCO-17
///   keypoints are visible; then all its joints count, seen or hidden, as the paper scores
///   every joint of a person in view (`visible_joints_only` scores the visible ones only).
///   People with fewer visible keypoints, but at least one, take part in the association
///   (detecting them is no false positive) and are not scored; people with none are ignored.
/// - Frames: those of the detections file (a run may skip frames); each must be in the ground
///   truth.
/// - Identity: each sequence's (and the overall) "identity" holds the tracking figures of
///   eval/skeleton_metrics.h (identity switches, tracks per person, main track share, IDF1),
///   from the detections' `track_id` and the ground truth's person `id`.

#include <filesystem>
#include <map>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "hybridmap/core/status.h"
#include "hybridmap/eval/skeleton_metrics.h"
#include "hybridmap/eval/trajectory.h"

namespace hybridmap {

struct SkeletonEvaluationOptions {
  SkeletonMetricsOptions metrics;
  std::string keypoint_set = "coco17";  // coco17 or body12
  int min_visible = 5;
  bool visible_joints_only = false;
  /// Detected keypoints below this score do not count (0 = all, as the paper's detectors give
  /// every joint).
  double min_score = 0.0;
  bool per_frame = false;
  /// Moves the detections first (world_truth = scale * rotation * world_detected + translation):
  /// skeletons made in another world frame, a drone client's (ReadSimilarityFile).
  std::optional<Similarity3> align;
};

/// The figures of the evaluated ground-truth people of one kind (an activity), pooled over
/// their person-frames: recall, and MPJPE and 3DPCK of each matched person (3DPCK "all" counts
/// a missed person's joints as incorrect).
struct CaseFigures {
  int person_frames = 0;
  int matched = 0;
  double sum_mpjpe_m = 0.0, sum_pck_matched = 0.0;
  void Add(const CaseFigures& o) {
    person_frames += o.person_frames, matched += o.matched;
    sum_mpjpe_m += o.sum_mpjpe_m, sum_pck_matched += o.sum_pck_matched;
  }
};
nlohmann::json ToJson(const CaseFigures& c);

struct SkeletonSequenceEvaluation {
  SkeletonSummary summary;
  std::vector<FrameSkeletonMetrics> frames;
  /// By the ground truth's "activity" (people without one are not listed).
  std::map<std::string, CaseFigures> by_activity;
};

/// One pair of files.
StatusOr<SkeletonSequenceEvaluation> EvaluateSkeletonFiles(
    const std::filesystem::path& detections, const std::filesystem::path& ground_truth,
    const SkeletonEvaluationOptions& options);

/// Several pairs (detections[i] against ground_truth[i]) as JSON: {"options", "sequences":
/// [...], "overall"} (overall: each sequence counts once). Where the ground truth labels its
/// people's activities, each sequence and the overall figures also have "by_activity":
/// {label: {"person_frames", "recall", "mpjpe_m", "pck_matched", "pck_all"}} (pooled over
/// person-frames, over all sequences for the overall).
StatusOr<nlohmann::json> EvaluateSkeletonFilesJson(
    const std::vector<std::filesystem::path>& detections,
    const std::vector<std::filesystem::path>& ground_truth,
    const SkeletonEvaluationOptions& options);

/// A summary, with its identity figures under "identity".
nlohmann::json ToJson(const SkeletonSummary& summary);
nlohmann::json ToJson(const SkeletonIdentity& identity);

}  // namespace hybridmap
