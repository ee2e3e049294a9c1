#pragma once
/// SkeletonDetector: frame in, people out (2D keypoints in the image and, where the frame allows
/// it, a world-space skeleton). One interface, one options struct with a `type`, one factory
/// (DESIGN section 4); the factory is the only place that names the concrete detectors.
///
/// Types:
///   "movenet"  MoveNet MultiPose (ONNX Runtime): up to 6 people, COCO-17. World placement of
///              each person, the first that the frame allows:
///              - a depth image (unless `use_depth` is false): the body at the median depth of
///                its torso keypoints, plus kTorsoSurfaceM, each seen keypoint at its own depth
///                where that agrees (PlaceAtDepth);
///              - the floor (world z up, z = 0 the floor): the person stands there, found by an
///                ankle in view or else by the usual heights of the hips and shoulders, the
///                body in the vertical plane facing the camera (PlaceOnFloor);
///              otherwise `world` stays empty (the callers list the person as unplaced:
///              skeletons.jsonl's "unplaced"). With the floor known, the knees, ankles, elbows
///              and wrists that the image does not show hang below the seen hips and
///              shoulders of an upright person (CompleteUpright).
///   "movenet_blazepose"  MoveNet MultiPose, then BlazePose GHUM full on the crop of each person
///              with confident hips: `world` is BlazePose-33 from its metric landmarks, placed
///              by a least-squares fit to the 2D keypoints and scaled to the depth image or else
///              the floor (PlaceMetricSkeleton); other people fall back to the "movenet"
///              placement (COCO-17). `image` stays MoveNet's COCO-17. With `proposals` =
///              "movenet+blazepose_detector" (default "movenet") the BlazePose person detector
///              (blazepose_detector.h) also proposes people on the whole frame: each proposal
///              whose mid-hip and mid-shoulder are not already those of a MoveNet person (or of
///              an earlier proposal) gets BlazePose on its body region; BlazePose's presence
///              flag rejects false proposals, and a result whose keypoints repeat a person
///              already found is dropped. These people come after MoveNet's, `image` their
///              COCO-17 keypoints taken from BlazePose-33, placed as above.
///   Both MoveNet types also return the people scoring between `mask_min_person_score` and
///              `movenet.min_person_score` as `mask_only` (COCO-17, no BlazePose): too unsure
///              to track or publish, but worth masking (close people cut by the image border,
///              of whom MoveNet sees a torso or the legs, score low).
///   "ground_truth"  replays a simulator sequence's skeletons.json (`ground_truth_file`) for the
///              frame `frame_index`, optionally with seeded noise (ground_truth_detector.h);
///              needs no model.

#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "hybridmap/core/camera.h"
#include "hybridmap/core/image.h"
#include "hybridmap/core/transform.h"
#include "hybridmap/people/blazepose.h"
#include "hybridmap/people/blazepose_detector.h"
#include "hybridmap/people/movenet.h"
#include "hybridmap/people/onnx_model.h"
#include "hybridmap/people/skeleton.h"

namespace hybridmap::people {

/// What a detector sees of one frame. The pointers must outlive the Detect call.
struct DetectorFrame {
  const ColorImage* color = nullptr;  // RGB, required
  PinholeCamera camera;               // of `color`
  Rigid3d world_from_camera;
  const DepthImage* depth = nullptr;  // metres, same size as `color`; optional
  /// True when world z points up and z = 0 is the floor (the session metadata says so).
  bool floor_known = false;
  /// The frame's index in its sequence (-1 = unknown) and time; the "ground_truth" detector
  /// needs the index.
  int frame_index = -1;
  double timestamp_s = 0.0;
};

struct DetectedPerson {
  Skeleton2d image;
  std::optional<Skeleton> world;
  /// Found with a score too low to track or publish: for people masks only (the callers mask
  /// it, and neither track nor publish it). After the other people.
  bool mask_only = false;
};

class SkeletonDetector {
 public:
  virtual ~SkeletonDetector() = default;
  /// The people in one frame, best first. Thread safety: see each implementation (the built-in
  /// ones are thread-safe).
  virtual StatusOr<std::vector<DetectedPerson>> Detect(const DetectorFrame& frame) const = 0;
  /// The keypoint set of the world skeletons (each Skeleton also names its own: a fallback
  /// placement may use another).
  virtual KeypointSetId keypoint_set() const = 0;
};

struct SkeletonDetectorOptions {
  std::string type = "movenet";
  /// Model folder; empty = DefaultModelDir() ($HYBRIDMAP_MODEL_DIR or the configured cache).
  std::string model_dir;
  /// Intra-op threads of each model session (of the 2 cores, the mapper needs the other).
  int threads = 1;
  /// Keypoints below this score do not count for the world placement.
  double min_keypoint_score = 0.3;
  /// Place people with the frame's depth image when it has one (false: the floor only).
  bool use_depth = true;
  /// How people are placed without a depth image (placement.h).
  PlacementOptions placement;
  MoveNetOptions movenet;
  /// MoveNet people scoring at least this but below movenet.min_person_score are returned as
  /// `mask_only` (>= movenet.min_person_score: none).
  double mask_min_person_score = 0.05;
  /// movenet_blazepose: at most this many people (the best) get BlazePose, ~7 ms each.
  int blazepose_max_people = 6;
  /// movenet_blazepose: BlazePose results with a lower presence flag are not used.
  double blazepose_min_presence = 0.5;
  /// movenet_blazepose: where people come from: "movenet" (MoveNet alone) or
  /// "movenet+blazepose_detector" (also the BlazePose person detector's proposals). The
  /// "movenet" type has no BlazePose and ignores it.
  std::string proposals = "movenet";
  /// movenet_blazepose with the detector's proposals: at most this many people per frame from
  /// them (each costs BlazePose, ~7 ms), and the detector's options.
  int proposals_max_people = 3;
  BlazePoseDetectorOptions blazepose_detector;
  /// ground_truth: the simulator's skeletons.json to replay, the noise added to its world
  /// points (m, standard deviation per coordinate), the noise's seed, and the visible COCO-17
  /// keypoints a person needs to be returned.
  std::string ground_truth_file;
  double ground_truth_noise_m = 0.0;
  int ground_truth_seed = 1;
  int ground_truth_min_visible = 5;

  template <typename V>
  void Visit(V& v) {
    v("type", type, "skeleton detector: movenet, movenet_blazepose or ground_truth");
    v("model_dir", model_dir, "model folder (empty = $HYBRIDMAP_MODEL_DIR or the set-up cache)");
    v("threads", threads, "ONNX Runtime intra-op threads per model (1-16)");
    v("min_keypoint_score", min_keypoint_score, "keypoints below do not place the person (0-1)");
    v("use_depth", use_depth, "place people with the frame's depth image (false: floor only)");
    v("placement", placement, "placement without a depth image");
    v("movenet", movenet, "MoveNet MultiPose");
    v("mask_min_person_score", mask_min_person_score,
      "people scoring from this to movenet.min_person_score are for masks only (0-1)");
    v("blazepose_max_people", blazepose_max_people, "people per frame given BlazePose (0-6)");
    v("blazepose_min_presence", blazepose_min_presence, "BlazePose presence needed (0-1)");
    v("proposals", proposals,
      "movenet_blazepose: person proposals from movenet or movenet+blazepose_detector");
    v("proposals_max_people", proposals_max_people,
      "movenet_blazepose: people per frame from the detector's proposals (0-6)");
    v("blazepose_detector", blazepose_detector, "BlazePose person detector (proposals)");
    v("ground_truth_file", ground_truth_file, "ground_truth: a sim sequence's skeletons.json");
    v("ground_truth_noise_m", ground_truth_noise_m, "ground_truth: noise per coordinate (m)");
    v("ground_truth_seed", ground_truth_seed, "ground_truth: seed of the noise");
    v("ground_truth_min_visible", ground_truth_min_visible,
      "ground_truth: visible COCO-17 keypoints a person needs (0-17)");
  }
  Status Validate() const;
};

/// Makes the detector `options.type`; InvalidArgument for an unknown type, NotFound naming the
/// missing model file, FailedPrecondition when built without ONNX Runtime.
StatusOr<std::unique_ptr<SkeletonDetector>> MakeSkeletonDetector(
    const SkeletonDetectorOptions& options);

/// Places a 2D COCO-17 person in the world on the floor z = 0 (world z up): the mid-ankle (or
/// the one seen ankle) 8 cm above the floor, and every keypoint on the vertical plane through it
/// facing the camera. A keypoint is seen when it reaches `min_score` away from the image border
/// (1 % of the height; an ankle 5 %, since MoveNet puts feet below the image on its last rows).
/// Without a seen ankle, the mid-hip, mid-shoulder and mid-knee, where seen, are put at an
/// adult's usual heights (0.98 m, 1.40 m, 0.50 m) along their rays, each weighted by its ray's
/// squared slope (rays under 8.6 degrees from level are not used); without those either, an
/// ankle seen nearer the border. Empty without any of these,
/// or when the ankle's ray does not reach the floor ahead, or farther than 20 m. Scores are
/// copied.
std::optional<Skeleton> PlaceOnFloor(const Skeleton2d& person, const PinholeCamera& camera,
                                     const Rigid3d& world_from_camera, double min_score);

/// Completes an upright COCO-17 person's world skeleton (world z up, z = 0 the floor) where the
/// image did not show it: a knee or ankle not seen (below `min_score`, or at the image border)
/// under a seen hip goes straight below that hip at the usual height (scaled by the hip's own
/// height), and so do an elbow or wrist under a seen shoulder; joints below the first seen
/// one stay. Only for roots within 0.3 m of an adult's usual hip (0.98 m) or shoulder height
/// (1.40 m). True when it moved a joint.
bool CompleteUpright(const Skeleton2d& person, const PinholeCamera& camera, double min_score,
                     Skeleton* skeleton);

/// Places a 2D COCO-17 person as the "movenet" detector does: PlaceAtDepth with `depth` (when
/// given), else PlaceOnFloor when `floor_known`, then CompleteUpright when `floor_known`. Empty
/// when neither applies.
std::optional<Skeleton> PlaceCoco17(const Skeleton2d& person, const PinholeCamera& camera,
                                    const Rigid3d& world_from_camera, const DepthImage* depth,
                                    bool floor_known, double min_score);

/// Places a 2D person at the median depth of its confident torso keypoints (shoulders, hips)
/// plus kTorsoSurfaceM (the joints lie behind the surface seen), or without them at the median
/// depth of all confident keypoints; each keypoint at that depth on its ray, except that a
/// confident COCO-17 keypoint whose own depth plus its part's joint depth (kHeadSurfaceM,
/// kTorsoSurfaceM, kLimbSurfaceM) lies within 0.35 m of the body's takes that. Empty when no
/// confident keypoint has depth.
std::optional<Skeleton> PlaceAtDepth(const Skeleton2d& person, const PinholeCamera& camera,
                                     const Rigid3d& world_from_camera, const DepthImage& depth,
                                     double min_score);

}  // namespace hybridmap::people
