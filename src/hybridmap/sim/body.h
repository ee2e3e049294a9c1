#pragma once
/// Synthetic people: the MakeHuman / MPFB2 body mesh (data/body-model) with macro shape targets,
/// skinned by linear blend skinning on its 31-bone `cmu_mb` rig and animated by CMU BVH clips
/// (data/cmu-mocap) retargeted by bone name (each rig bone takes the global rotation of its BVH
/// joint, corrected by the minimal rotation between the two rest bone directions), walking along
/// a floor path. Besides walking, procedural poses on the same rig (ActivityPose): standing,
/// sitting, bending over, crouching and gesturing, blended from the walking clip. Clothing, skin
/// and hair colours per triangle. Ground-truth keypoints in the SMPL-24 and COCO-17 sets. World
/// frame: z up, z = 0 the floor, metres.

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <array>
#include <filesystem>
#include <random>
#include <string>
#include <vector>

#include "hybridmap/core/image.h"
#include "hybridmap/core/status.h"
#include "hybridmap/io/body_model.h"
#include "hybridmap/sim/bvh.h"

namespace hybridmap::sim {

inline constexpr int kSmpl24Count = 24;
inline constexpr int kCoco17Count = 17;
/// SMPL-24 joint names, in order.
const std::array<const char*, kSmpl24Count>& Smpl24Names();
/// COCO-17 keypoint names, in order.
const std::array<const char*, kCoco17Count>& Coco17Names();

/// The MPFB2 body asset (io/body_model.h, LoadMpfb2BodyModel): rest mesh in the OBJ's frame (y
/// up, facing +z, left at +x), the cmu_mb rig ("bones" are its joints), weights and shape targets.
using BodyModel = ::hybridmap::BodyModel;

/// Body shape (the macro targets): gender 0 female / 1 male, weight and height in [-1, 1].
struct BodyShape {
  int gender = 0;
  double weight = 0.0;
  double height = 0.0;
};

/// Clothing and skin colours (sRGB).
struct Appearance {
  Rgb8 skin{220, 180, 150}, hair{60, 40, 30}, shirt{40, 80, 160}, trousers{40, 40, 50},
      shoes{30, 30, 30};
  bool long_sleeves = false;
  bool shorts = false;
  bool striped = false;
};

/// A random appearance and shape.
Appearance RandomAppearance(std::mt19937_64& rng);
BodyShape RandomShape(std::mt19937_64& rng);

/// The walking part of a clip: the frames [first, last) where the root moves at walking speed,
/// its mean speed (m/s) and the rotation (about the vertical) that turns its direction of
/// travel to +z.
struct WalkCycle {
  const BvhClip* clip = nullptr;
  int first = 0, last = 0;
  double speed_mps = 1.0;
  Eigen::Quaterniond heading_fix = Eigen::Quaterniond::Identity();
};
StatusOr<WalkCycle> FindWalkCycle(const BvhClip& clip);

/// One posed person in the world frame.
struct PosedBody {
  std::vector<Eigen::Vector3f> vertices;  // world, one per render vertex
  std::vector<Eigen::Vector3f> normals;   // world, unit, one per render vertex
  std::array<Eigen::Vector3d, kSmpl24Count> smpl24;
  std::array<Eigen::Vector3d, kCoco17Count> coco17;
};

/// What a person does when not walking: a procedural pose of the rig (legs and arms placed by
/// two-bone inverse kinematics, the feet flat on the floor where the pose allows).
enum class ActivityKind { kStand, kSit, kBend, kCrouch, kGesture };
/// The gestures of ActivityKind::kGesture.
enum class Gesture { kWaveRight, kWaveLeft, kPointRight, kPointLeft, kArmsUp, kLookAround };
inline constexpr int kGestureCount = 6;
/// "stand", "sit", "bend", "crouch", "gesture"; "wave_right", ..., "look_around".
const char* ActivityKindName(ActivityKind kind);
const char* GestureName(Gesture gesture);

/// A pose between the walking clip, standing still and an activity. The activity's pose is
/// reached from standing by blending its parameters (pelvis, torso angles, feet and hand
/// targets), so the feet stay planted; standing is reached from the walking clip by slerping
/// every bone's rotation. `position` of Person::Pose is then the point between the feet.
struct ActivityPose {
  ActivityKind kind = ActivityKind::kStand;
  /// 0 = standing still, 1 = the activity's full pose.
  double weight = 1.0;
  /// Share of the walking clip's pose (frozen at the clip time): 1 = walking, 0 = procedural.
  double walk_weight = 0.0;
  /// Seconds since the activity began: drives the idle motion (head, torso, arms) and gestures.
  double time_s = 0.0;
  /// Per-person phase of the idle motion (rad).
  double phase = 0.0;
  /// kSit: height of the seat's top above the floor (m).
  double seat_height_m = 0.45;
  /// kBend: forward tilt of the torso (pelvis to neck) from the vertical (rad).
  double bend_rad = 1.2;
  /// kBend: the hands reach down in front of the feet instead of hanging.
  bool reach = false;
  /// kCrouch: height of the pelvis above the floor as a share of the standing height.
  double crouch_height = 0.28;
  Gesture gesture = Gesture::kWaveRight;
};

/// Where a seated person sits (Person::SitLayoutFor): horizontal distances along the facing
/// direction from the seated pelvis (SMPL pelvis) to the stance point (`position` of
/// Person::Pose: the feet) and to the seat's front edge, the farthest forward the edge may be
/// for the calves to clear it.
struct SitLayout {
  double stance_ahead_m = 0.5;
  double edge_ahead_m = 0.35;
};

/// A body of one shape and appearance, retargeted to one clip.
class Person {
 public:
  Person(const BodyModel& model, const BodyShape& shape, const Appearance& appearance,
         const WalkCycle& walk);

  /// The body at clip time `clip_time_s` (looped over the walk cycle), standing on the floor at
  /// `position_world` (x, y) and facing `yaw_rad` (0 = +x, counter-clockwise about +z).
  void Pose(double clip_time_s, const Eigen::Vector2d& position_world, double yaw_rad,
            PosedBody* out) const;
  /// The body in `activity` (blended with the walking clip at `clip_time_s` by its walk_weight)
  /// standing at `position_world` (for walk_weight 0: the point between the feet) and facing
  /// `yaw_rad`. With walk_weight = 1 it is exactly the walking Pose above.
  void Pose(double clip_time_s, const Eigen::Vector2d& position_world, double yaw_rad,
            const ActivityPose& activity, PosedBody* out) const;
  /// The layout of this body seated on a seat of height `seat_height_m` (m).
  SitLayout SitLayoutFor(double seat_height_m) const;

  /// Albedo (linear 0..1 RGB) per triangle of BodyModel::triangles.
  const std::vector<Eigen::Vector3f>& triangle_albedo() const { return triangle_albedo_; }
  /// Standing height (m) of the shaped body.
  double height_m() const { return height_m_; }
  const BodyModel& model() const { return *model_; }

 private:
  const BodyModel* model_;
  WalkCycle walk_;
  std::vector<Eigen::Vector3f> rest_;  // shaped rest positions of the render vertices
  std::vector<Eigen::Vector3d> head_rest_, tail_rest_;
  std::vector<int> bvh_joint_;                 // per bone, -1: follows its parent
  std::vector<Eigen::Quaterniond> alignment_;  // per bone
  std::vector<Eigen::Vector3f> triangle_albedo_;
  // Face keypoints: render-vertex indices of nose, left/right eye fronts, left/right ears.
  std::array<int, 5> face_vertex_{};
  double height_m_ = 0.0;

  // The procedural poses (body.cc): bone indices by role (index 0 left, 1 right).
  struct PoseParams;
  struct Bones {
    int hips = -1, lower_back = -1, spine = -1, spine1 = -1, neck = -1, neck1 = -1, head = -1;
    std::array<int, 2> hip_joint{-1, -1}, up_leg{-1, -1}, leg{-1, -1}, foot{-1, -1},
        clavicle{-1, -1}, arm{-1, -1}, fore_arm{-1, -1}, hand{-1, -1};
  };
  bool HasActivityRig() const;
  void WalkDeltas(double clip_time_s, std::vector<Eigen::Quaterniond>* delta,
                  Eigen::Vector3d* sway) const;
  std::vector<Eigen::Vector3d> ForwardKinematics(const std::vector<Eigen::Quaterniond>& delta,
                                                 const Eigen::Vector3d& root) const;
  PoseParams StandParams(const ActivityPose& a) const;
  PoseParams ActivityParams(const ActivityPose& a) const;
  PoseParams SitParams(double seat_height_m, double* knees_z) const;
  void CalibrateSit();
  void ParamsToDeltas(const PoseParams& p, std::vector<Eigen::Quaterniond>* delta,
                      std::vector<Eigen::Vector3d>* head = nullptr) const;
  void Skin(const std::vector<Eigen::Quaterniond>& delta, const std::vector<Eigen::Vector3d>& head,
            std::vector<Eigen::Vector3f>* posed, float* min_y) const;
  void Place(const std::vector<Eigen::Vector3f>& posed, const std::vector<Eigen::Vector3d>& head,
             const std::vector<Eigen::Quaterniond>& delta, const Eigen::Vector2d& position,
             double yaw_rad, double offset_y, PosedBody* out) const;
  Bones bones_;
  Eigen::Vector3d ankle_mid_rest_ = Eigen::Vector3d::Zero();  // rest, OBJ frame
  double rest_min_y_ = 0.0;       // the rest soles' height (the floor of the OBJ frame)
  double sit_clearance_m_ = 0.1;  // seated: pelvis above the underside of the buttocks
};

}  // namespace hybridmap::sim
