#pragma once
/// `hybridmap eval-skeletons --2d`: the image keypoints of `hybridmap run` (skeletons.jsonl)
/// against 2D ground truth (COCO's keypoint annotations, or a simulator sequence's
/// skeletons.json), with the metrics of eval/keypoint_metrics_2d.h (PCK@alpha of the box size,
/// OKS, COCO's keypoint AP and AR, recall and precision). docs/evaluation/keypoints-2d.md.
///
/// - Keypoint sets: each detection is mapped into COCO-17 by keypoint name (BlazePose-33 holds
///   all of COCO-17); a keypoint its set lacks is missing (it adds 0 to OKS, is incorrect in
///   PCK).
/// - Frames: each detections frame is scored against one ground-truth image; images the
///   detections skip are not scored (not in AP either); a frame the ground truth lacks is an
///   error. COCO: frame i is the i-th image in the natural order of the file names (what `run
///   --format images` or a hybridmap folder of the sorted images gives), or, with an image
///   list, the image named by its i-th entry (one-photo runs: each run's frame 0). Sim: frame =
///   the frame's index.
/// - Figures are pooled over the scored people and images of a sequence; the overall figures
///   pool every sequence's (COCO's AP over all their images together).

#include <filesystem>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "hybridmap/core/status.h"
#include "hybridmap/eval/keypoint_metrics_2d.h"

namespace hybridmap {

struct Keypoint2dEvaluationOptions {
  Keypoints2dOptions metrics;
  /// Detected keypoints below this score are missing (0 = all, as COCO scores every keypoint).
  double min_score = 0.0;
  bool per_frame = false;
};

/// One pair of files: per scored image, its matches and COCOeval's per-image result.
struct Keypoint2dSequenceEvaluation {
  std::vector<Image2dMetrics> images;
  std::vector<std::string> image_names;  // parallel to images (COCO's file_name; sim: empty)
  std::vector<CocoImageResult> coco;     // parallel to images
};

/// `image_names` empty: the default frame rule; else frame i is the image named image_names[i]
/// (COCO ground truth only).
StatusOr<Keypoint2dSequenceEvaluation> EvaluateKeypoints2dFiles(
    const std::filesystem::path& detections, const std::filesystem::path& ground_truth,
    const std::vector<std::string>& image_names, const Keypoint2dEvaluationOptions& options);

/// Pooled figures of images: {"images", "truth_people", "ignored_people", "detections",
/// "matched", "false_positives", "recall", "precision", "pck_matched", "pck_all", "oks_mean",
/// "ap", "ap50", "ap75", "ar", "ar50", "ar75"} (null where there is nothing to average).
nlohmann::json Keypoints2dFiguresJson(const std::vector<const Image2dMetrics*>& images,
                                      const std::vector<const CocoImageResult*>& coco);

/// Several pairs (detections[i] against ground_truth[i]; image_names empty or one list per
/// pair, an empty list the default rule) as JSON: {"mode": "2d", "options", "sequences": [...],
/// "overall"}.
StatusOr<nlohmann::json> EvaluateKeypoints2dFilesJson(
    const std::vector<std::filesystem::path>& detections,
    const std::vector<std::filesystem::path>& ground_truth,
    const std::vector<std::vector<std::string>>& image_names,
    const Keypoint2dEvaluationOptions& options);

}  // namespace hybridmap
