#pragma once
/// Reading the skeleton files that `hybridmap eval-skeletons` compares:
/// - detections: `skeletons.jsonl` as `hybridmap run` writes it, one JSON object per line:
///   {"frame", "timestamp_s", "people": [{"track_id", "keypoint_set", "keypoints":
///   [[x, y, z, score], ...]}]} (world, metres);
/// - ground truth: the simulator's `skeletons.json`: {"frames": [{"index", "timestamp_s",
///   "people": [{"id", "coco17", "coco17_visible", "smpl24", "smpl24_visible", ...}]}]}.
/// Both become frames of people, each with one or more keypoint lists named by keypoint set
/// (eval knows no keypoint set; the caller maps them). Errors name the file, the line (jsonl)
/// or frame, and the field.

#include <Eigen/Core>
#include <filesystem>
#include <map>
#include <string>
#include <vector>

#include "hybridmap/core/status.h"

namespace hybridmap {

/// One person's keypoints in one keypoint set: world points and a confidence each (a
/// detection's score; for ground truth 1 = visible in the image, 0 = not).
struct KeypointList {
  std::vector<Eigen::Vector3d> points;
  std::vector<float> confidence;
};

struct FilePerson {
  int id = -1;  // track id (detections) or person id (ground truth)
  /// Keypoint set name ("coco17", "blazepose33", "smpl24", ...) -> keypoints.
  std::map<std::string, KeypointList> sets;
  /// Ground truth only, where given: what the person is doing ("walking", "sitting", ...).
  std::string activity;
};

struct FileSkeletonFrame {
  int frame = -1;
  double timestamp_s = 0.0;
  int line = 0;  // of a .jsonl file (1-based; 0 for others)
  std::vector<FilePerson> people;
};

/// Reads a `hybridmap run` skeletons.jsonl (blank lines skipped). Frames in file order.
StatusOr<std::vector<FileSkeletonFrame>> ReadDetectionsJsonl(const std::filesystem::path& path);

/// Reads a simulator skeletons.json; every keypoint set the people carry ("coco17", "smpl24")
/// with its `*_visible` flags as confidence, and each person's optional "activity".
StatusOr<std::vector<FileSkeletonFrame>> ReadGroundTruthSkeletons(
    const std::filesystem::path& path);

}  // namespace hybridmap
