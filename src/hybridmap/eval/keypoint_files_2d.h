#pragma once
/// Reading the files of `hybridmap eval-skeletons --2d` (docs/evaluation/keypoints-2d.md):
/// - detections: `hybridmap run`'s skeletons.jsonl, each person's image detection: the
///   "image" of each entry of "people" and every entry of "unplaced", {"keypoint_set",
///   "keypoints": [[u, v, score], ...], "box", "score"} (pixels);
/// - ground truth, either COCO's keypoint annotations ({"images", "annotations", ...}) or the
///   simulator's skeletons.json (its "coco17_px", "coco17_visible", "mask_pixels").
/// Errors name the file, the line (jsonl) or the entry, and the field.

#include <Eigen/Core>
#include <filesystem>
#include <string>
#include <vector>

#include "hybridmap/core/status.h"

namespace hybridmap {

/// One image detection of a run.
struct ImageDetection {
  std::string keypoint_set;                // "coco17", "blazepose33", ...
  std::vector<Eigen::Vector2d> points_px;  // in the set's order
  std::vector<float> scores;
  double score = 0.0;  // the person's
};

struct ImageDetectionFrame {
  int frame = -1;
  int line = 0;  // 1-based
  std::vector<ImageDetection> people;
};

/// Reads a skeletons.jsonl (blank lines skipped), frames in file order.
StatusOr<std::vector<ImageDetectionFrame>> ReadImageDetectionsJsonl(
    const std::filesystem::path& path);

/// A ground-truth person in the image, COCO-17.
struct TruthPerson2d {
  int id = -1;  // the annotation's id (COCO) or the person's (sim)
  std::vector<Eigen::Vector2d> points_px;
  std::vector<bool> labelled;          // COCO's v > 0; sim: visible
  Eigen::Vector4d box_px{0, 0, 0, 0};  // x, y, width, height
  double area_px2 = 0.0;               // OKS's scale s^2
  bool crowd = false;
};

struct TruthImage2d {
  int frame = -1;     // the detections' frame it is scored against
  std::string name;   // COCO: file_name; sim: empty
  int image_id = -1;  // COCO: the image's id; sim: the frame's index
  std::vector<TruthPerson2d> people;
};

/// COCO's keypoint annotations. Images in the natural order of their file_name (runs of
/// digits compared by value, as `run --format images` orders a folder), frame = the position
/// in that order. Only category 1 (person) is read; an annotation without "keypoints" is
/// skipped. Per annotation: "keypoints" 51 numbers, "bbox" 4, "area" (default: the box's),
/// "iscrowd" (default 0), "num_keypoints" (default: the labelled count).
StatusOr<std::vector<TruthImage2d>> ReadCocoKeypoints(const std::filesystem::path& path);

/// The simulator's skeletons.json: frame = "index"; per person its "coco17_px" and
/// "coco17_visible" (labelled = visible), the box of its visible keypoints, and s^2 its
/// "mask_pixels" (its visible segment's area, as COCO's area; the box's area without it).
/// People with no visible keypoint are out of view and left out.
StatusOr<std::vector<TruthImage2d>> ReadSimSkeletons2d(const std::filesystem::path& path);

/// Either: COCO's (an object with "annotations") or the simulator's (with "frames").
StatusOr<std::vector<TruthImage2d>> ReadTruth2d(const std::filesystem::path& path);

}  // namespace hybridmap
