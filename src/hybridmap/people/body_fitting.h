#pragma once
/// Lifting world skeletons to skinned bodies: the paper's three-step fitting (section III-B,
/// "Body fitting") of a body model (io/body_model.h: the MPFB2 body of data/body-model by
/// default, or an SMPL .npz) to a skeleton whose keypoints have positions but no orientations.
///
///  1. A global frame per keypoint k from its y-target k_y and a triangle (k0, k1, k2):
///     y = normalise(t_ky - t_k), n = normalise((t_k1 - t_k0) x (t_k2 - t_k0)),
///     x = normalise(y x n), z = x x y (some frames use a vector t_k1 - t_k0 as n).
///  2. Local rotations: with mR_k the frame of k in the model's rest pose (relative to the
///     mid-hip, whose rest frame is the model frame), the body joint j driven by k gets the
///     global rotation G_j = wR_k mR_k^-1 and the local rotation G_parent(j)^-1 G_j, the parent
///     being j's parent in the body's own joint tree. That is the paper's
///     mR_pi(k) wR_pi(k)^-1 wR_k mR_k^-1 with pi(k) the nearest driven ancestor in the body. Body
///     joints without a corresponding keypoint get the identity. Differences from the original
///     system: the rest frames are computed from the model's rest joints (not fixed matrices that
///     assume SMPL's T-pose, so MPFB2's A-pose works), and the shoulders are relative to their
///     parent in the body's chain (spine3 -> collar), not to the neck frame whose rotation the
///     body never applies to them (`original_shoulder_chain` reproduces the original).
///  3. Shape from the torso length l of skeleton and body (the paper's mid-hip to neck =
///     mid-shoulder distance; for SMPL-24 skeletons the spine chain pelvis - spine1 - spine2 -
///     spine3 - neck, which the spine's pose does not change): for SMPL
///     beta_2 = kappa (l_skeleton - l_body), kappa = 100 (the paper's). MPFB2 has no torso shape
///     direction; its equivalent is two parameters: the size, the weight h in [-1, 1] of its
///     height targets (averageweight-maxheight for h > 0, -minheight for h < 0) for which the
///     observed limb bones add up to the skeleton's (bisection), and the paper's torso step as
///     a torso stretch t (metres, |t| <= 0.25: spine3 and all above it up by t, the spine below
///     ramping) with t = kappa (l_skeleton - l_body), kappa = 1 / (dl/dt) of the model (about 1
///     per metre). MPFB2's hip bones (LHipJoint, RHipJoint) take the skeleton's hip joints;
///     for COCO-like sets the pelvis is then estimated above the hip joints' midpoint, as far
///     as the hip bones reach, and l runs from it.
///
/// A frame needs its keypoint and y-target; a missing twist keypoint (or a degenerate triangle)
/// takes the twist from the pelvis' forward axis instead (the original skipped the frame).
///
/// Supported keypoint sets: SMPL-24 (every SMPL joint with a child keypoint gets a frame), and
/// COCO-17, BlazePose-33, LCR-Net 15, XNect 19 (by keypoint name: pelvis from the hips and the
/// neck = mid-shoulder, thighs, shins, upper torso, upper arms and forearms; the upper torso
/// drives spine1, the head, spine2/3, collars, wrists and ankles stay at the identity). COCO and
/// BlazePose hips sit above the hip joints (`coco_hip_lift`).
///
/// Everything is const and stateless: one fitter serves every person, call and thread.

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <array>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "hybridmap/core/mesh.h"
#include "hybridmap/core/status.h"
#include "hybridmap/io/body_model.h"
#include "hybridmap/people/body_plausibility.h"
#include "hybridmap/people/skeleton.h"

namespace hybridmap::people {

struct BodyFittingOptions {
  /// A folder of MPFB2 assets or an SMPL .npz file; empty: DefaultBodyModelPath().
  std::string body_model;
  /// Step 3 (torso-length shape); false keeps the neutral shape.
  bool fit_shape = true;
  /// beta_2 = smpl_kappa * (l_skeleton - l_body) for SMPL models (per metre).
  double smpl_kappa = 100.0;
  /// COCO-17 / BlazePose-33 hips sit this fraction of the body height above the hip joints
  /// along the pelvis' up axis (as detectors and the simulator place them).
  double coco_hip_lift = 0.05;
  /// The original system's shoulder chain: shoulder rotations relative to the neck frame, and
  /// (for COCO-like sets) the upper-torso frame driving the neck joint. For comparison only.
  bool original_shoulder_chain = false;
  /// Keypoints scored below this (or not finite) are missing.
  double min_score = 0.0;
  /// Which skeletons should get no body (body_plausibility.h). Fit does not apply it: callers
  /// that publish or draw bodies call BodyFitter::CheckPlausibility first.
  BodyPlausibilityOptions plausibility;

  template <typename V>
  void Visit(V& v) {
    VisitFitting(v);
    v("plausibility", plausibility, "skeletons that get no body (implausible)");
  }
  /// Every field but `plausibility` (for users that fit every skeleton: the silhouette masker).
  template <typename V>
  void VisitFitting(V& v) {
    v("body_model", body_model, "MPFB2 folder or SMPL .npz (empty: data/body-model)");
    v("fit_shape", fit_shape, "fit the torso-length shape parameter");
    v("smpl_kappa", smpl_kappa, "SMPL: beta_2 per metre of torso length difference");
    v("coco_hip_lift", coco_hip_lift, "COCO hips above the hip joints (fraction of height)");
    v("original_shoulder_chain", original_shoulder_chain,
      "reproduce the original system's shoulder rotations (comparison only)");
    v("min_score", min_score, "keypoints scored below this are missing");
  }
  Status Validate() const;
};

/// A config section of the BodyFittingOptions fields but `plausibility`.
struct BodyFittingSelection {
  BodyFittingOptions* options;
  template <typename V>
  void Visit(V& v) {
    options->VisitFitting(v);
  }
};

/// The body model used when BodyFittingOptions::body_model is empty: data/body-model of the
/// source tree (compiled in).
std::string DefaultBodyModelPath();

/// Pose parameters of a body.
struct BodyPose {
  /// Per model joint, relative to its parent; the root's is world_from_model.
  std::vector<Eigen::Quaterniond> local_rotations;
  /// The root joint's position in the world (metres).
  Eigen::Vector3d root_world = Eigen::Vector3d::Zero();
  /// SMPL: beta_2; MPFB2: the height-target weight h in [-1, 1].
  double shape = 0.0;
  /// MPFB2 only: the torso stretch (metres, in [-0.25, 0.25]).
  double torso_stretch_m = 0.0;
};

/// A posed body in the world frame (metres).
struct FittedBody {
  BodyPose pose;
  std::vector<Eigen::Vector3f> vertices_world;  // one per model mesh vertex
  std::vector<Eigen::Vector3d> joints_world;    // one per model joint (its head)
  std::array<Eigen::Vector3d, BodyModel::kSmpl24Joints> smpl24_world;
  /// Standing height (m) of the shaped body.
  double height_m = 0.0;
  /// The model: its `triangles` index vertices_world.
  std::shared_ptr<const BodyModel> model;

  /// The posed mesh (vertices, triangles, vertex normals).
  TriangleMesh Mesh() const;
};

class BodyFitter {
 public:
  /// Loads the body model of `options` (validated).
  static StatusOr<BodyFitter> Create(const BodyFittingOptions& options);
  /// A fitter of an already loaded model; the options must be valid.
  static StatusOr<BodyFitter> Create(std::shared_ptr<const BodyModel> model,
                                     const BodyFittingOptions& options);

  /// Fits the body to `skeleton` (world keypoints). InvalidArgument for a malformed skeleton
  /// or an unsupported keypoint set; FailedPrecondition when the hips and neck (or, for
  /// SMPL-24, pelvis, hips and spine1) needed for the body's orientation are missing.
  StatusOr<FittedBody> Fit(const Skeleton& skeleton) const;
  /// CheckBodyPlausibility with options().plausibility and the keypoints Fit uses; `up` the
  /// world's up axis where known (+z with floor_known).
  PlausibilityResult CheckPlausibility(const Skeleton& skeleton,
                                       const std::optional<Eigen::Vector3d>& up) const {
    return CheckBodyPlausibility(skeleton, options_.plausibility, options_.min_score, up);
  }

  /// Forward kinematics and linear blend skinning of `pose` (local_rotations: one per joint).
  FittedBody Pose(const BodyPose& pose) const;
  /// The rest pose at the origin (identity rotations, neutral shape).
  BodyPose RestPose() const;

  /// The keypoints of a posed body in `set` (SMPL-24, COCO-17 or BlazePose-33), scores 1, the
  /// body's world positions. Face, hand and foot keypoints the body model does not name
  /// (COCO's nose, eyes, ears; BlazePose's hand and foot points) get score 0 and the position of
  /// the nearest joint (head, wrist, ankle).
  StatusOr<Skeleton> Keypoints(const FittedBody& body, KeypointSetId set) const;

  const BodyModel& model() const { return *model_; }
  const std::shared_ptr<const BodyModel>& shared_model() const { return model_; }
  const BodyFittingOptions& options() const { return options_; }

 private:
  BodyFitter() = default;
  // Rest heads / tails / mesh vertices at shape s.
  Eigen::Vector3d HeadAt(size_t joint, double s, double t) const;
  Eigen::Vector3d TailAt(size_t joint, double s, double t) const;
  double HeightAt(double s, double t) const;
  double ClampShape(double s) const;

  std::shared_ptr<const BodyModel> model_;
  BodyFittingOptions options_;
  // Shape: value(s) = base + (s >= 0 ? s * pos : -s * neg).
  std::vector<Eigen::Vector3d> head0_, head_pos_, head_neg_, tail0_, tail_pos_, tail_neg_;
  std::vector<Eigen::Vector3f> mesh0_, mesh_pos_, mesh_neg_;
  // MPFB2's torso stretch: offsets per metre.
  std::vector<Eigen::Vector3d> head_torso_, tail_torso_;
  std::vector<Eigen::Vector3f> mesh_torso_;
  bool has_torso_ = false;
  // Bones between the pelvis and the hips, from the pelvis' head (MPFB2's LHipJoint, RHipJoint).
  bool hip_bones_ = false;
  std::array<double, 3> height_{};  // at s = -1, 0, 1
  bool has_shape_ = false;
  int root_ = 0;
};

/// The posed body meshes (world) of a frame's skeletons, in order; an empty mesh for a skeleton
/// that cannot be fitted for want of keypoints. InvalidArgument for a malformed skeleton.
StatusOr<std::vector<TriangleMesh>> PosedBodyMeshes(const BodyFitter& fitter,
                                                    const std::vector<Skeleton>& skeletons);

}  // namespace hybridmap::people
