#pragma once
/// People as keypoints: 2D detections in an image and world-space 3D skeletons.

#include <Eigen/Core>
#include <optional>
#include <vector>

#include "hybridmap/core/keypoint_set.h"
#include "hybridmap/people/appearance.h"
#include "hybridmap/people/posture.h"

namespace hybridmap::people {

/// An axis-aligned box in pixels (x right, y down; min inclusive, max exclusive).
struct Box2d {
  double min_x = 0, min_y = 0, max_x = 0, max_y = 0;
  double width() const { return max_x - min_x; }
  double height() const { return max_y - min_y; }
  double Area() const { return width() > 0 && height() > 0 ? width() * height() : 0.0; }
};

/// Intersection over union of two boxes (0 when either is empty).
double IoU(const Box2d& a, const Box2d& b);

/// One person found in one image: keypoints in pixels of that image (OpenCV convention: pixel
/// centres at integer coordinates), a confidence in [0, 1] per keypoint and for the person.
struct Skeleton2d {
  KeypointSetId keypoint_set = KeypointSetId::kCoco17;
  std::vector<Eigen::Vector2d> points_px;
  std::vector<float> scores;
  Box2d box_px;
  float score = 0.0f;
};

/// How a world skeleton's distance from the camera was found: measured (the depth image, the
/// feet on the floor) or guessed from priors (the usual heights of an adult's hips and
/// shoulders, the pose model's own metric size), or the body size its track learned, or the
/// static map behind the person. Unknown (other sources: the ground truth, a remote detector's
/// own 3D) counts as measured.
enum class Placement { kUnknown, kDepth, kFeet, kBodyHeights, kModelSize, kTrackSize, kMapBound };
inline bool IsGuessed(Placement p) {
  return p == Placement::kBodyHeights || p == Placement::kModelSize;
}
/// "unknown", "depth", "feet", "body_heights", "model_size", "track_size", "map_bound".
const char* PlacementName(Placement p);

/// One piece of evidence on a person's distance from the camera: the distance of the root
/// (the mid-hip) that it asks for (m) and its uncertainty (the standard deviation of the log
/// of that distance: 0.1 is about 10 %).
struct DistanceEvidence {
  Placement source = Placement::kUnknown;
  double distance_m = 0.0;
  double sigma = 0.0;
};

/// One person in the world: keypoints in metres in the world frame, a confidence in [0, 1]
/// each (0 = not observed; the point is then a guess), a track id that is stable across
/// frames (-1 = not yet tracked), and how it was placed. A tracker's prediction of a person
/// this frame did not see (SkeletonTracker::Unseen) says for how long they have been unseen.
struct Skeleton {
  KeypointSetId keypoint_set = KeypointSetId::kCoco17;
  std::vector<Eigen::Vector3d> points_world;
  std::vector<float> scores;
  int track_id = -1;
  Placement placement = Placement::kUnknown;
  /// The uncertainty of the distance from the camera (standard deviation of its log; 0 = not
  /// given, counted as measured), and the evidence it was fused from (placement is the one
  /// that weighed most), where the placement says.
  double distance_sigma = 0.0;
  std::vector<DistanceEvidence> evidence;
  /// The posture estimated from the 3D keypoints, where the placement knew up.
  Posture posture = Posture::kUnknown;
  double unseen_s = 0.0;
  /// The detection in this frame's image it was placed from (pixels, the detector's 2D
  /// keypoints and scores); none for a tracker's prediction of an unseen person.
  std::optional<Skeleton2d> image;
  /// The colours of the person's clothes in this frame's image (appearance.h), where measured:
  /// the tracker tells people apart by it.
  std::optional<Appearance> appearance;
};

}  // namespace hybridmap::people
