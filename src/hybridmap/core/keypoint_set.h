#pragma once
/// Named keypoint sets and their bone lists: COCO-17, BlazePose-33, SMPL-24 and, for
/// compatibility with the original system, LCR-Net 15 and XNect 19 (reference: the original
/// system's skeleton detectors). Left/right are the person's own. All data is static and
/// immutable (thread-safe).

#include <span>
#include <string_view>
#include <utility>

#include "hybridmap/core/status.h"

namespace hybridmap::people {

enum class KeypointSetId { kCoco17, kBlazePose33, kSmpl24, kLcrNet15, kXNect19 };

/// A bone joins two keypoints of the same set (indices into `names`).
using Bone = std::pair<int, int>;

struct KeypointSet {
  KeypointSetId id;
  /// "coco17", "blazepose33", "smpl24", "lcrnet15", "xnect19".
  std::string_view name;
  std::span<const std::string_view> names;
  std::span<const Bone> bones;

  int size() const { return static_cast<int>(names.size()); }
  /// Index of the keypoint called `keypoint`, or -1.
  int Find(std::string_view keypoint) const;
};

const KeypointSet& GetKeypointSet(KeypointSetId id);
/// The set called `name` (as KeypointSet::name); InvalidArgument names the known sets.
StatusOr<KeypointSetId> ParseKeypointSet(std::string_view name);

/// COCO-17 indices (the order of MoveNet and of COCO's annotations).
namespace coco17 {
inline constexpr int kNose = 0, kLeftEye = 1, kRightEye = 2, kLeftEar = 3, kRightEar = 4,
                     kLeftShoulder = 5, kRightShoulder = 6, kLeftElbow = 7, kRightElbow = 8,
                     kLeftWrist = 9, kRightWrist = 10, kLeftHip = 11, kRightHip = 12,
                     kLeftKnee = 13, kRightKnee = 14, kLeftAnkle = 15, kRightAnkle = 16;
inline constexpr int kCount = 17;
}  // namespace coco17

/// BlazePose-33 index of each COCO-17 keypoint (BlazePose is a superset of COCO-17).
std::span<const int> BlazePose33FromCoco17();

}  // namespace hybridmap::people
