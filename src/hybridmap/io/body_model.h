#pragma once
/// Skinned body models: a rest mesh, a joint tree, linear-blend-skinning weights and linear shape
/// directions, loaded from the MakeHuman / MPFB2 assets of data/body-model (LoadMpfb2BodyModel)
/// or from an SMPL model file in NumPy's .npz format (LoadSmplNpz). The simulator animates it
/// (sim/body.h); people fits it to skeletons (people/body_fitting.h).
///
/// Model frame (both kinds): metres, y up, the body facing +z, the body's left at +x. MPFB2's
/// rest pose is its base mesh's A-pose, SMPL's its T-pose. Loaded models are immutable values:
/// share them between threads freely.

#include <Eigen/Core>
#include <array>
#include <filesystem>
#include <string>
#include <vector>

#include "hybridmap/core/status.h"

namespace hybridmap {

/// A point of the body as a linear combination of model vertices, so that it follows the shape:
/// the plain mean of `vertices` when `weights` is empty, else sum(weights[i] * v[vertices[i]]).
struct VertexRegressor {
  std::vector<int> vertices;    // indices into BodyModel::vertices
  std::vector<double> weights;  // empty, or one per entry of `vertices`
  Eigen::Vector3d Apply(const std::vector<Eigen::Vector3f>& model_vertices) const;
};

struct BodyJoint {
  std::string name;
  int parent = -1;  // parents come before their children; -1 for the root (joint 0)
  /// The joint (the bone's head) and its bone's tail, from the vertices.
  VertexRegressor head, tail;
  /// `head` and `tail` applied to the unshaped rest vertices.
  Eigen::Vector3d head_rest = Eigen::Vector3d::Zero(), tail_rest = Eigen::Vector3d::Zero();
};

/// The (at most) 4 joints that move one mesh vertex, weights summing to 1 (unused slots have
/// weight 0).
struct SkinInfluence {
  std::array<int, 4> joint{0, 0, 0, 0};
  std::array<float, 4> weight{0, 0, 0, 0};
};

/// A linear shape direction: shaped vertices[index[i]] = vertices[index[i]] + beta * offset[i].
struct ShapeDirection {
  std::string name;
  std::vector<int> index;
  std::vector<Eigen::Vector3f> offset;  // metres
};

enum class BodyModelKind { kMpfb2, kSmpl };

struct BodyModel {
  BodyModelKind kind = BodyModelKind::kMpfb2;
  /// What was loaded (a folder or a file), for messages.
  std::string source;
  /// All model vertices (metres, model frame). For MPFB2 these include the helper geometry (the
  /// joint cubes that place the joints); for SMPL they are the mesh.
  std::vector<Eigen::Vector3f> vertices;
  /// The skinned mesh: its vertices (indices into `vertices`), triangles (indices into
  /// `mesh_vertices`, counter-clockwise seen from outside) and one influence per mesh vertex.
  std::vector<int> mesh_vertices;
  std::vector<Eigen::Vector3i> triangles;
  std::vector<SkinInfluence> influences;
  std::vector<BodyJoint> joints;  // parents before children
  std::vector<ShapeDirection> shapes;

  /// Where each SMPL-24 joint (people's smpl24 keypoint order) is on this model: the head of
  /// `joint`, or its tail when `tail` is set. For SMPL the joints themselves; for MPFB2 the
  /// cmu_mb bones (pelvis = Hips, spine1..3 = LowerBack, Spine, Spine1, the hands = the tails of
  /// LeftHand / RightHand, ...). The bone whose head is an SMPL joint carries that joint's
  /// rotation.
  struct JointRef {
    int joint = -1;
    bool tail = false;
  };
  static constexpr int kSmpl24Joints = 24;
  std::array<JointRef, kSmpl24Joints> smpl24;

  /// MPFB2 only (empty for SMPL): which triangles are eyeballs, and the OBJ vertices of the left
  /// (0) and right (1) eyeball.
  std::vector<bool> triangle_is_eye;
  std::vector<int> eye_vertices[2];

  /// Index of the joint called `name`, or -1.
  int JointIndex(const std::string& name) const;
  /// Index of the shape direction called `name`, or -1.
  int ShapeIndex(const std::string& name) const;
};

/// Loads the MPFB2 body of `dir`: base.obj (decimetres, groups `body`, `helper-l-eye`,
/// `helper-r-eye` and the `joint-*` cubes), rig.cmu_mb.json (31 bones), weights.cmu_mb.json (the
/// 4 largest weights per vertex, normalised) and the macro shape targets of targets/ (named by
/// their file stem, e.g. "male-young-averagemuscle-averageweight-maxheight"). Errors name the
/// file and line or bone.
StatusOr<BodyModel> LoadMpfb2BodyModel(const std::filesystem::path& dir);

/// Loads an SMPL model saved as NumPy .npz (a zip of .npy arrays, stored or deflated) with keys
/// v_template (N,3), shapedirs (N,3,B), J_regressor (24,N, dense), weights (N,24),
/// kintree_table (2,24) and f (F,3); other keys (posedirs, ...) are ignored: the pose-dependent
/// blend shapes are not applied. Joint tails are the first child's joint (spine1 for the pelvis,
/// the neck for spine3), for leaves the joint extended by half its parent bone. Errors name the
/// file and key (a J_regressor pickled as a scipy sparse matrix is refused: save it dense).
StatusOr<BodyModel> LoadSmplNpz(const std::filesystem::path& path);

/// LoadSmplNpz for a path ending in .npz, else LoadMpfb2BodyModel.
StatusOr<BodyModel> LoadBodyModel(const std::filesystem::path& path);

}  // namespace hybridmap
