#pragma once
/// SkeletonTracker: gives world-space skeletons track ids that stay the same across frames.
///
/// - Motion: each track keeps a root (the mid-hip, else the mean of its scored keypoints) and a
///   velocity; its prediction is constant-velocity for at most `max_prediction_s` (a person
///   unseen for longer may have turned). A matched root is blended with the prediction
///   (`position_smoothing` = the weight of the measurement; 1 = no smoothing) and the velocity
///   with the newest one (`velocity_smoothing`; a new track starts at rest).
/// - Identity cue: each track keeps a body-size signature, the lengths of seven COCO bones
///   (shoulder and hip width, upper arm, forearm, torso side, thigh, shin; left and right
///   averaged) from the world keypoints scored at least `signature_min_score`, each smoothed
///   over the frames that measured it (a running mean, then an exponential one of weight
///   `signature_smoothing`). Body size does not change when a person crosses another or leaves
///   the view, unlike position.
/// - Association: optimal (core/assignment.h, PartialAssignment) over the pairs within the
///   gate, `max_match_distance_m` grown by `gate_growth_mps` for every second the track went
///   unseen (a person who left the view for a moment may come back elsewhere); a pair outside
///   it is forbidden, not just expensive. A pair costs, in gates, `distance(root, prediction) /
///   gate + signature_weight * mean |bone difference| / max_match_distance_m` (the bones
///   measured by both; no signature term with fewer than 2 in common), and is worth 3 against
///   leaving the skeleton and the track unmatched: the assignment makes the set of pairs with
///   the most worth, so it does not swap two people only to give both skeletons a track when
///   one fell outside its own track's gate (that one starts a new track instead), and a long
///   unseen track, with its wide gate, does not pull a person away from their own track.
/// - Appearance: where the skeletons carry one (Skeleton::appearance: the clothes' colours on
///   the torso and thighs) and their distance is uncertain (placed without depth), a pair also
///   costs `appearance_weight` times the distance between the skeleton's and the track's (a
///   running blend, `appearance_smoothing`): people placed along uncertain rays keep their own
///   tracks by their clothes. With depth the positions tell people apart better than colours
///   that lighting and occlusion change.
/// - Size: each track also keeps the bone lengths of the body, learned from the skeletons whose
///   distance was measured (the depth image: weight 1 / kMeasuredSigma^2) or placed with a
///   small enough uncertainty (Skeleton::distance_sigma at most `learn_max_sigma`: weight
///   1 / sigma^2), a weighted mean; its uncertainty is 1 / sqrt(the weights' sum), no smaller
///   than `size_sigma_floor`. A matched skeleton whose distance is uncertain (distance_sigma >
///   0, or a guessed placement without one: kGuessedSigma) is scaled about the camera centre
///   towards that size, by the fused scale exp(w log(ratio)) with w = (1 / sigma_track^2) /
///   (1 / sigma_track^2 + 1 / sigma_skeleton^2) (`rescale_guessed`): a person seen whole before
///   keeps their size when they come close, sit down or are cut by the image border. Its
///   distance_sigma becomes the fused one, its evidence gains "track_size", and its placement
///   becomes kTrackSize where the track weighed more. Such a skeleton is also associated at the
///   distance the fused scale gives it.
/// - Unmatched skeletons start new tracks; tracks unseen for longer than `max_missed_s` are
///   dropped.
///
/// Skeletons of any keypoint set work; the signature needs the COCO keypoint names (COCO-17,
/// BlazePose-33, SMPL-24), other sets track on position alone. Not thread-safe: one worker owns
/// it.

#include <Eigen/Core>
#include <array>
#include <optional>
#include <vector>

#include "hybridmap/core/status.h"
#include "hybridmap/people/skeleton.h"
#include "hybridmap/people/skeleton_detector.h"

namespace hybridmap::people {

struct SkeletonTrackerOptions {
  /// A skeleton continues a track when its root is at most this far from the prediction (m).
  double max_match_distance_m = 0.6;
  /// The gate grows by this much per second since the track was last seen (m/s).
  double gate_growth_mps = 0.8;
  /// The constant-velocity prediction stops after this long (s).
  double max_prediction_s = 0.5;
  /// Tracks unseen for longer are dropped (s).
  double max_missed_s = 4.0;
  /// Weight of the newest velocity measurement in the smoothed velocity (0-1).
  double velocity_smoothing = 0.5;
  /// Weight of the measured root against the prediction in the track's root (0-1; 1 = none).
  double position_smoothing = 0.7;
  /// Cost of 1 m of mean bone-length difference, in metres of root distance at the base gate
  /// (0 = position only).
  double signature_weight = 5.0;
  /// Weight of the newest bone lengths in the signature once it has seen 1/weight frames (0-1].
  double signature_smoothing = 0.1;
  /// Keypoints scored below this do not measure bones.
  double signature_min_score = 0.3;
  /// A skeleton whose distance is uncertain is scaled about the camera centre towards its
  /// track's body size learned in earlier frames (when Update is given the camera centre) ...
  bool rescale_guessed = true;
  /// ... once each bone used has been learned from at least this many frames.
  int rescale_min_frames = 3;
  /// Skeletons placed with a larger distance_sigma do not teach the track its size.
  double learn_max_sigma = 0.12;
  /// The track's size is never taken as more certain than this (sd of the log): the pose
  /// model's bone lengths wander from frame to frame together.
  double size_sigma_floor = 0.08;
  /// Cost of the appearance distance (appearance.h: 0 the same colours, 1 none in common), in
  /// gates (0 = no appearance), and the weight of the newest appearance in a track's.
  double appearance_weight = 1.0;
  double appearance_smoothing = 0.2;

  template <typename V>
  void Visit(V& v) {
    v("max_match_distance_m", max_match_distance_m, "association gate on the root (m)");
    v("gate_growth_mps", gate_growth_mps, "gate growth per second unseen (m/s)");
    v("max_prediction_s", max_prediction_s, "constant-velocity prediction horizon (s)");
    v("max_missed_s", max_missed_s, "tracks unseen for longer are dropped (s)");
    v("velocity_smoothing", velocity_smoothing, "weight of the newest velocity (0-1)");
    v("position_smoothing", position_smoothing,
      "weight of the measured root against the prediction (0-1; 1 = no smoothing)");
    v("signature_weight", signature_weight,
      "association cost of 1 m of mean bone-length difference (m per m; 0 = position only)");
    v("signature_smoothing", signature_smoothing,
      "weight of the newest bone lengths in a track's body-size signature (0-1]");
    v("signature_min_score", signature_min_score,
      "keypoints scored below this do not measure bone lengths (0-1)");
    v("rescale_guessed", rescale_guessed,
      "scale uncertain placements towards the track's learned body size");
    v("rescale_min_frames", rescale_min_frames,
      "learned frames a bone needs before it sets an uncertain skeleton's scale");
    v("learn_max_sigma", learn_max_sigma,
      "skeletons placed less certainly do not teach the track its body size (sd of log)");
    v("size_sigma_floor", size_sigma_floor, "least uncertainty of a track's body size");
    v("appearance_weight", appearance_weight,
      "association cost of the clothes' colour distance (0-1), in gates (0 = not used)");
    v("appearance_smoothing", appearance_smoothing,
      "weight of the newest appearance in a track's (0-1]");
  }
  Status Validate() const;
};

/// The root of a skeleton (world, m): its mid-hip when both hips are scored, else the mean of
/// its scored keypoints; empty when none is scored.
std::optional<Eigen::Vector3d> SkeletonRoot(const Skeleton& skeleton);

/// A body-size signature: bone lengths (m), NaN where not measured.
inline constexpr int kSignatureBones = 7;
using BodySignature = std::array<double, kSignatureBones>;

/// The bone lengths of one skeleton from its keypoints scored >= `min_score` (left and right
/// averaged; lengths outside [0.05, 1.2] m are taken as outliers and not measured).
BodySignature MeasureBodySignature(const Skeleton& skeleton, double min_score);

/// Mean absolute difference (m) over the bones measured in both, or 0 when fewer than 2 are.
double SignatureDifference(const BodySignature& a, const BodySignature& b);

class SkeletonTracker {
 public:
  /// `options` must be valid (Validate()).
  explicit SkeletonTracker(const SkeletonTrackerOptions& options = {});

  /// Sets `track_id` of every skeleton of the frame at `timestamp_s` (non-decreasing); ids are
  /// 0, 1, 2, ... in order of creation and never reused. Skeletons without a root get -1.
  /// With the frame's camera centre (world), a matched skeleton whose placement was guessed is
  /// scaled about it to its track's measured body size (`rescale_guessed`): every keypoint keeps
  /// its pixel, only the distance changes.
  void Update(double timestamp_s, std::vector<Skeleton>* skeletons,
              const std::optional<Eigen::Vector3d>& camera_centre = std::nullopt);

  /// Tracks alive after the last Update.
  int active_tracks() const { return static_cast<int>(tracks_.size()); }

  const SkeletonTrackerOptions& options() const { return options_; }

  /// The people the last Update did not see, where they are expected at `timestamp_s` (for
  /// masks: a person the detector loses as the camera comes close, or behind another, is still
  /// there): the last skeleton of every track unseen since it was last matched for at most
  /// `max_unseen_s` (and not seen at `timestamp_s`), moved by the track's constant-velocity
  /// prediction of its root; track ids set, scores and placement as last seen.
  std::vector<Skeleton> Unseen(double timestamp_s, double max_unseen_s) const;

 private:
  struct Track {
    int id = 0;
    Eigen::Vector3d root = Eigen::Vector3d::Zero();
    Eigen::Vector3d velocity = Eigen::Vector3d::Zero();
    double last_seen_s = 0.0;
    BodySignature signature;
    std::array<int, kSignatureBones> signature_count{};
    // The same from measured or certain placements only (the body's true size), a weighted
    // mean, and the weights' sum over the skeletons that taught it.
    BodySignature measured;
    std::array<int, kSignatureBones> measured_count{};
    std::array<double, kSignatureBones> measured_weight{};
    double size_weight = 0.0;
    // The clothes' colours, a running blend of the matched skeletons'.
    std::optional<Appearance> appearance;
    // The last skeleton matched, and its own root (the track's root is smoothed).
    Skeleton last;
    Eigen::Vector3d last_root = Eigen::Vector3d::Zero();
  };
  // The factor that brings `signature` to the track's measured size (the median over the bones
  // measured often enough), or empty.
  std::optional<double> SizeRatio(const Track& track, const BodySignature& signature) const;
  Eigen::Vector3d Predict(const Track& track, double timestamp_s) const;
  void AddToSignature(const BodySignature& measured, Track* track) const;
  // Teaches the track its size from a skeleton of this distance uncertainty (no-op when it
  // is too uncertain).
  void AddToMeasured(const BodySignature& measured, double sigma, Track* track) const;
  // The scale (about the camera centre) that fuses a skeleton of distance uncertainty `sigma`
  // with the track's size, and the fused uncertainty; empty without a size to fuse.
  struct SizeFusion {
    double scale = 1.0, ratio = 1.0, sigma = 0.0, track_sigma = 0.0;
  };
  std::optional<SizeFusion> FuseSize(const Track& track, const BodySignature& signature,
                                     double sigma) const;

  SkeletonTrackerOptions options_;
  std::vector<Track> tracks_;
  int next_id_ = 0;
};

/// One frame's detections through `tracker`: the people placed in the world and not
/// `mask_only` are tracked (track ids set) and returned, to publish. `to_mask`, when given,
/// gets what the frame's people mask should remove: those, the mask-only people, and the
/// tracker's people not seen in this frame for at most `mask_unseen_s` (0: none) where they
/// are expected (SkeletonTracker::Unseen), except those expected within the tracker's gate
/// (`max_match_distance_m`) of a person of the frame: that person is most likely the lost one,
/// found again under a new track or at a mask-only score, and masking both would mask the
/// person twice, once where they were.
std::vector<Skeleton> TrackPeople(std::vector<DetectedPerson> found, double timestamp_s,
                                  const Eigen::Vector3d& camera_centre, double mask_unseen_s,
                                  SkeletonTracker* tracker, std::vector<Skeleton>* to_mask);

/// Appends to `to_mask` the people of `more` (expected, not seen: lost tracks, people found
/// later) except those within `gate_m` of a person already in it: that person is most likely the
/// expected one, and masking both would mask them twice.
void AddPeopleNotNear(std::vector<Skeleton> more, double gate_m, std::vector<Skeleton>* to_mask);

/// One frame's detections, for PeopleFoundLater.
struct DetectedFrame {
  double timestamp_s = 0.0;
  Eigen::Vector3d camera_centre = Eigen::Vector3d::Zero();
  std::vector<DetectedPerson> people;
};

/// Offline, over a sequence's detections in time order: per frame, the people of later frames
/// whom a tracker running backwards in time (TrackPeople with the time reversed) expects there
/// and does not see, for at most `ahead_s` before they were found (0: none); those expected
/// within the gate of a person of the frame are left out, as TrackPeople does. What the
/// detector finds only once well in view: people entering the view, before they are.
std::vector<std::vector<Skeleton>> PeopleFoundLater(const std::vector<DetectedFrame>& frames,
                                                    const SkeletonTrackerOptions& tracking,
                                                    double ahead_s);

}  // namespace hybridmap::people
