#pragma once
/// Synthetic people: the MakeHuman / MPFB2 body mesh (data/body-model) with macro shape targets,
/// skinned by linear blend skinning on its 31-bone `cmu_mb` rig and animated by CMU BVH clips
/// (data/cmu-mocap) retargeted by bone name (each rig bone takes the global rotation of its BVH
/// joint, corrected by the minimal rotation between the two rest bone directions), walking along
/// a floor path. Clothing, skin and hair colours per triangle. Ground-truth keypoints in the
/// SMPL-24 and COCO-17 sets. World frame: z up, z = 0 the floor, metres.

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

/// A body of one shape and appearance, retargeted to one clip.
class Person {
 public:
  Person(const BodyModel& model, const BodyShape& shape, const Appearance& appearance,
         const WalkCycle& walk);

  /// The body at clip time `clip_time_s` (looped over the walk cycle), standing on the floor at
  /// `position_world` (x, y) and facing `yaw_rad` (0 = +x, counter-clockwise about +z).
  void Pose(double clip_time_s, const Eigen::Vector2d& position_world, double yaw_rad,
            PosedBody* out) const;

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
};

}  // namespace hybridmap::sim
