#pragma once
/// People maskers: a frame and the world-space skeletons of the people in it in, a people mask
/// (0/255, the colour image's size) out. The mask depopulates the frame's depth before fusion.
///
/// One interface (PeopleMasker), one options struct with a type (PeopleMaskerOptions,
/// masker_options.h), one factory (MakePeopleMasker), the only place that names the concrete
/// maskers (DESIGN section 4). Types:
///   "bounding_volumes"  capsules and spheres around the skeletons' bones (BoundingVolumeMasker)
///   "segmentation"      a learned person segmentation on a crop around each skeleton's
///                       projection (SegmentationMasker, segmentation_masker.h)
///   "body_silhouettes"  the silhouettes of bodies fitted to the skeletons (BodySilhouetteMasker,
///                       body_silhouette_masker.h)
///   "depth_volumes"     the pixels whose depth lies inside the skeletons' bounding volumes
///                       (DepthVolumeMasker)
///   "union"             the OR of the maskers named in `union_of`, or with `union_fallback_share`
///                       the first of them, and the others only for the limbs and people it misses
/// and `dilation_px` grows the mask of any of them.

#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "hybridmap/core/config.h"
#include "hybridmap/core/frame.h"
#include "hybridmap/core/status.h"
#include "hybridmap/people/skeleton.h"

namespace hybridmap::people {

/// Conservative bounding volumes around each skeleton's bones, rendered (on the CPU) into the
/// mask: the original system's shapes and radii. Each limb is a tapered cylinder from its base
/// keypoint to base + stretch * (top - base): forearms 0.2 m (stretched x3 to cover the hand),
/// upper arms 0.2 m (x1.5), thighs 0.2 -> 0.15 m (x1.25), shins 0.15 m (x1.5, the foot), the
/// torso nose -> mid-hip 0.4 m, and the head a sphere on the nose of 1.25 x |nose - neck| (neck =
/// mid-shoulder). Keypoints with a score below `min_score` are not used.
struct BoundingVolumeOptions {
  double forearm_radius_m = 0.2, forearm_stretch = 3.0;
  double upper_arm_radius_m = 0.2, upper_arm_stretch = 1.5;
  double thigh_base_radius_m = 0.2, thigh_top_radius_m = 0.15, thigh_stretch = 1.25;
  double shin_radius_m = 0.15, shin_stretch = 1.5;
  double torso_radius_m = 0.4;
  double head_radius_factor = 1.25;
  double min_score = 0.0;
  /// Cylinder and sphere tessellation.
  int slices = 12;
  /// Square dilation of the mask, in pixels (0: none, as the original). The same as
  /// PeopleMaskerOptions::dilation_px (kept because the server and older configs set it here).
  int dilation_px = 0;

  template <typename V>
  void Visit(V& v) {
    v("forearm_radius_m", forearm_radius_m, "radius around elbow -> wrist (m)");
    v("forearm_stretch", forearm_stretch, "forearm length factor (covers the hand)");
    v("upper_arm_radius_m", upper_arm_radius_m, "radius around shoulder -> elbow (m)");
    v("upper_arm_stretch", upper_arm_stretch, "upper arm length factor");
    v("thigh_base_radius_m", thigh_base_radius_m, "radius at the hip (m)");
    v("thigh_top_radius_m", thigh_top_radius_m, "radius at the knee (m)");
    v("thigh_stretch", thigh_stretch, "thigh length factor");
    v("shin_radius_m", shin_radius_m, "radius around knee -> ankle (m)");
    v("shin_stretch", shin_stretch, "shin length factor (covers the foot)");
    v("torso_radius_m", torso_radius_m, "radius around nose -> mid-hip (m)");
    v("head_radius_factor", head_radius_factor, "head sphere radius / |nose - neck|");
    v("min_score", min_score, "keypoints below this score are not used");
    v("slices", slices, "tessellation of cylinders and spheres");
    v("dilation_px", dilation_px, "square dilation of the mask (pixels)");
  }
  Status Validate() const;
};

/// The learned segmentation masker (SegmentationMasker): for each skeleton, the box of its
/// projected keypoints (in front of the camera; see box_from_all_keypoints), grown by `box_margin`
/// of its larger side on every side, is where the person is segmented: the person probabilities are
/// pasted back inside it and thresholded at `threshold`.
///   model "blazepose": BlazePose GHUM full's `segmentation` output (blazepose-full.onnx) on the
///     person's square crop (MediaPipe's region: centred on the mid-hip, 2.5 x 1.15 the distance
///     to the farthest keypoint, turned upright; the box's square without hips and shoulders);
///   model "selfie": MediaPipe selfie segmentation (selfie-segmentation.onnx) on the square
///     around the box's part in the image (see `crop`);
///   model "blazepose+selfie": both, the larger probability of the two.
/// Defaults chosen on two tuning sequences (docs/evaluation/people-masks.md, "People masks").
struct SegmentationMaskerOptions {
  std::string model = "blazepose";
  /// Model folder; empty = DefaultModelDir() ($HYBRIDMAP_MODEL_DIR or the configured cache).
  std::string model_dir;
  /// ONNX Runtime intra-op threads of the model session.
  int threads = 1;
  /// Person probability at or above which a pixel is on the mask.
  double threshold = 0.5;
  /// The box of the projected keypoints grows by this share of its larger side on every side
  /// (keypoints are joints: the head top, hands, feet and flesh lie outside them).
  double box_margin = 0.15;
  /// A person is segmented when at least `min_seen_keypoints` of its keypoints reach
  /// `min_keypoint_score` (a person nobody sees, hidden behind furniture, is not); its box holds
  /// those keypoints, or with `box_from_all_keypoints` every keypoint (a close person's hidden
  /// or unsure joints still bound its body).
  double min_keypoint_score = 0.3;
  int min_seen_keypoints = 1;
  bool box_from_all_keypoints = true;
  /// The network's square: "body" (the whole person: MediaPipe's region, or the box's square),
  /// "visible" (the square around the box clipped to the image: a close person cut by the
  /// image border fills it) or "auto" (measured best: body for blazepose, visible for selfie).
  std::string crop = "auto";
  /// Also segment the whole frame (letterboxed into the network's square; with
  /// "blazepose+selfie" by the selfie network alone), for the people without a skeleton (the
  /// detector missed them): the boxes then no longer bound the mask.
  bool full_frame = false;
  /// At most this many people (the largest boxes) are segmented per frame.
  int max_people = 6;

  template <typename V>
  void Visit(V& v) {
    v("model", model, "blazepose (BlazePose GHUM), selfie (MediaPipe selfie) or blazepose+selfie",
      config::OneOf{"blazepose, selfie, blazepose+selfie"});
    v("model_dir", model_dir, "model folder (empty = $HYBRIDMAP_MODEL_DIR or the set-up cache)");
    v("threads", threads, "ONNX Runtime intra-op threads (1-16)", config::Range{1, 16});
    v("threshold", threshold, "person probability threshold (0-1)");
    v("box_margin", box_margin, "person box growth per side, share of its larger side (0-1)");
    v("min_keypoint_score", min_keypoint_score, "score of a seen keypoint (0-1)");
    v("min_seen_keypoints", min_seen_keypoints, "seen keypoints a person needs (1-33)");
    v("box_from_all_keypoints", box_from_all_keypoints,
      "the box holds every keypoint, not only seen ones");
    v("crop", crop, "network square: auto, body (the whole person) or visible (its part in view)",
      config::OneOf{"auto, body, visible"});
    v("full_frame", full_frame, "also segment the whole frame (people without a skeleton)");
    v("max_people", max_people, "people segmented per frame (1-32)");
  }
  Status Validate() const;
};

/// Which masker, and the options of every type: masker_options.h.
struct PeopleMaskerOptions;

/// `mask` grown by a (2 px + 1)-pixel square (px = 0: unchanged).
Mask DilateMask(const Mask& mask, int px);

class PeopleMasker {
 public:
  virtual ~PeopleMasker() = default;
  /// The people mask of `frame` (its colour camera and pose) given the people's skeletons.
  /// Thread-safe.
  virtual StatusOr<Mask> MakeMask(const Frame& frame,
                                  const std::vector<Skeleton>& skeletons) const = 0;
  /// The mask cut into pieces that a fallback (UnionMasker) adds one by one: a label per pixel
  /// (-1: off the mask). By default one piece per person (its mask made alone, label = its
  /// index; where people overlap the first wins).
  virtual StatusOr<Image<int>> MakeParts(const Frame& frame,
                                         const std::vector<Skeleton>& skeletons) const;
};

/// One bounding volume of a skeleton (world, metres): a tapered cylinder from `a` (radius_a) to
/// `b` (radius_b), or a sphere on `a` when a == b; `part` as kBoundingVolumeParts numbers them.
struct BodyVolume {
  Eigen::Vector3d a, b;
  double radius_a = 0.0, radius_b = 0.0;
  int part = 0;
  bool is_sphere() const { return a == b; }
};

/// The bounding volumes of one skeleton (BoundingVolumeOptions' shapes and radii), the volumes
/// whose keypoints are missing or scored below `min_score` left out. InvalidArgument when the
/// skeleton's keypoints do not match its set.
StatusOr<std::vector<BodyVolume>> SkeletonVolumes(const Skeleton& skeleton,
                                                  const BoundingVolumeOptions& options);

/// The depth-volume masker (DepthVolumeMasker): the pixels whose depth, back-projected, lies
/// inside a skeleton's bounding volumes (`volumes`, every radius grown by `margin_m`). Unlike
/// the rendered volumes it leaves out what is seen behind or in front of a person (the wall
/// behind a misplaced skeleton), and it finds a person's pixels wherever the depth puts them
/// near the skeleton, whatever their colour. Where the frame's floor is known (Frame::floor_known:
/// world z up, z = 0 the floor), points lower than `floor_clearance_m` are the floor, not feet. A
/// frame without depth gets an empty mask. The depth image may be smaller than the colour image
/// (the same camera, scaled, as DepopulateDepth assumes). `volumes.dilation_px` dilates the mask;
/// `volumes.slices` is not used (nothing is rendered).
struct DepthVolumeOptions {
  BoundingVolumeOptions volumes;
  double margin_m = 0.15;
  /// A tracker's prediction of a person unseen for t seconds (Skeleton::unseen_s) gets
  /// margin_m + t * this, up to max_margin_m (the prediction's error grows with t).
  double margin_growth_mps = 0.0;
  double max_margin_m = 0.6;
  /// With the frame's floor known (Frame::floor_known), points lower are the floor (m).
  double floor_clearance_m = 0.03;

  template <typename V>
  void Visit(V& v) {
    v("volumes", volumes, "the volumes a depth point must lie in");
    v("margin_m", margin_m, "added to every volume radius (m)");
    v("margin_growth_mps", margin_growth_mps,
      "margin growth per second a predicted person has been unseen (m/s)");
    v("max_margin_m", max_margin_m, "largest margin of a predicted person (m)");
    v("floor_clearance_m", floor_clearance_m, "with floor_known: lower points are floor (m)");
  }
  Status Validate() const;
};

/// Bounding volumes per person (BoundingVolumeMasker::MakeParts labels person * this + volume:
/// the left forearm, upper arm, thigh and shin 0-3, the right ones 4-7, torso 8, head 9).
inline constexpr int kBoundingVolumeParts = 10;

class BoundingVolumeMasker final : public PeopleMasker {
 public:
  /// Options must be valid.
  explicit BoundingVolumeMasker(const BoundingVolumeOptions& options);
  StatusOr<Mask> MakeMask(const Frame& frame,
                          const std::vector<Skeleton>& skeletons) const override;
  /// Each volume its own piece (kBoundingVolumeParts per person), undilated.
  StatusOr<Image<int>> MakeParts(const Frame& frame,
                                 const std::vector<Skeleton>& skeletons) const override;

 private:
  BoundingVolumeOptions options_;
};

class DepthVolumeMasker final : public PeopleMasker {
 public:
  /// Options must be valid.
  explicit DepthVolumeMasker(const DepthVolumeOptions& options);
  StatusOr<Mask> MakeMask(const Frame& frame,
                          const std::vector<Skeleton>& skeletons) const override;

 private:
  DepthVolumeOptions options_;
};

/// The OR of several maskers (all must give masks of the frame's size); with a fallback share
/// (PeopleMaskerOptions::union_fallback_share): the first part's mask, and each piece of the
/// other parts (PeopleMasker::MakeParts: one bounding volume, or one person's mask) where the
/// first's mask covers less than the share of it.
class UnionMasker final : public PeopleMasker {
 public:
  /// `parts` must not be empty or hold null; 0 <= fallback_share <= 1; `per_person`: the
  /// fallback's pieces are people, not MakeParts.
  explicit UnionMasker(std::vector<std::unique_ptr<PeopleMasker>> parts,
                       double fallback_share = 0.0, bool per_person = false);
  StatusOr<Mask> MakeMask(const Frame& frame,
                          const std::vector<Skeleton>& skeletons) const override;

 private:
  std::vector<std::unique_ptr<PeopleMasker>> parts_;
  double fallback_share_;
  bool per_person_;
};

/// Another masker's mask, dilated.
class DilatedMasker final : public PeopleMasker {
 public:
  /// `inner` not null, 0 < dilation_px <= 100.
  DilatedMasker(std::unique_ptr<PeopleMasker> inner, int dilation_px);
  StatusOr<Mask> MakeMask(const Frame& frame,
                          const std::vector<Skeleton>& skeletons) const override;

 private:
  std::unique_ptr<PeopleMasker> inner_;
  int dilation_px_;
};

/// Another masker's mask refined by colour with GrabCut (OpenCV), one region per connected
/// piece of the mask grown by the band: the mask is probable foreground, the band probable
/// background, the rest of the region background; the result is what GrabCut labels
/// foreground (it trims what the mask has of the background and takes in what of the person
/// it missed within the band). With `keep_px` > 0 the mask's pixels farther than that inside
/// its edge are sure foreground instead: GrabCut trims only the mask's rim. With a `keep`
/// masker (the depth volumes) its mask joins the mask as sure foreground.
class GrabCutRefinedMasker final : public PeopleMasker {
 public:
  /// `inner` not null, band_px in 1..100, iterations in 1..20; a piece whose box has more than
  /// `max_pixels` pixels (> 0) is cut at the scale that brings it to that many; keep_px in
  /// 0..100.
  /// `keep` (optional): its mask joins as sure foreground.
  GrabCutRefinedMasker(std::unique_ptr<PeopleMasker> inner, int band_px, int iterations,
                       int max_pixels = 0, int keep_px = 0,
                       std::unique_ptr<PeopleMasker> keep = nullptr);
  StatusOr<Mask> MakeMask(const Frame& frame,
                          const std::vector<Skeleton>& skeletons) const override;

 private:
  std::unique_ptr<PeopleMasker> inner_;
  std::unique_ptr<PeopleMasker> keep_;
  int band_px_;
  int iterations_;
  int max_pixels_;
  int keep_px_;
};

/// `masker`'s mask of `frame` with `depth` (seen by `depth_camera`: the depth about to be
/// fused, sensor or estimated, which the depth volumes test) in place of the frame's own, and
/// `floor_known`; the frame is as it was afterwards.
StatusOr<Mask> MakeMaskWithDepth(const PeopleMasker& masker, Frame* frame,
                                 std::optional<DepthImage>* depth,
                                 const PinholeCamera& depth_camera, bool floor_known,
                                 const std::vector<Skeleton>& skeletons);

/// Makes the masker `options.type` (PeopleMaskerOptions: masker_options.h): InvalidArgument
/// for an unknown type or bad options, NotFound naming a missing model or body-model file,
/// FailedPrecondition when built without ONNX Runtime.
StatusOr<std::unique_ptr<PeopleMasker>> MakePeopleMasker(const PeopleMaskerOptions& options);

/// The same with the default options of every type but the volumes: "bounding_volumes",
/// "segmentation", "union", or "body_silhouettes" (body_silhouette_masker.h: the default body
/// model, `volumes.dilation_px`).
StatusOr<std::unique_ptr<PeopleMasker>> MakePeopleMasker(const std::string& type,
                                                         const BoundingVolumeOptions& volumes);

}  // namespace hybridmap::people
