#include "hybridmap/people/body_fitting.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <span>
#include <string_view>

#ifndef HYBRIDMAP_DEFAULT_BODY_MODEL
#define HYBRIDMAP_DEFAULT_BODY_MODEL "data/body-model"
#endif

namespace hybridmap::people {
namespace {

// Canonical points: 0..23 the SMPL-24 joints (people's smpl24 order), then the points of
// COCO-like sets that are not SMPL joints.
enum : int {
  kPelvis = 0,
  kLHip = 1,
  kRHip = 2,
  kSpine1 = 3,
  kLKnee = 4,
  kRKnee = 5,
  kSpine2 = 6,
  kLAnkle = 7,
  kRAnkle = 8,
  kSpine3 = 9,
  kLFoot = 10,
  kRFoot = 11,
  kSmplNeck = 12,
  kLCollar = 13,
  kRCollar = 14,
  kHead = 15,
  kLShoulder = 16,
  kRShoulder = 17,
  kLElbow = 18,
  kRElbow = 19,
  kLWrist = 20,
  kRWrist = 21,
  kLHand = 22,
  kRHand = 23,
  kMidHip = 24,   // mean of the (detector) hips
  kNeck = 25,     // mid-shoulder, or the set's own neck
  kLHipDet = 26,  // the detector's hips (COCO: above the hip joints)
  kRHipDet = 27,
  kPointCount = 28,
};

using Points = std::array<Eigen::Vector3d, kPointCount>;
using Have = std::array<bool, kPointCount>;

// Step 1's definition of one keypoint frame, and the SMPL-24 joint it drives. n is the normal
// of (k0, k1, k2), or the vector k1 - k0 when `vector_n`.
struct FrameDef {
  int drives;
  int origin, target, k0, k1, k2;
  bool vector_n;
  // Drives the parent bone of SMPL joint `drives` instead (MPFB2's LHipJoint / RHipJoint
  // between the pelvis and the hips; skipped where that parent is the pelvis itself).
  bool parent_bone = false;
};

constexpr FrameDef kSmplFrames[] = {
    {kPelvis, kPelvis, kSpine1, kRHip, kLHip, kSpine1, false},  // first: the pelvis
    {kLHip, kLHip, kLKnee, kRHip, kLHip, kSpine1, false},
    {kRHip, kRHip, kRKnee, kRHip, kLHip, kSpine1, false},
    {kLHip, kPelvis, kLHip, kRHip, kLHip, kSpine1, false, true},
    {kRHip, kPelvis, kRHip, kRHip, kLHip, kSpine1, false, true},
    {kLKnee, kLKnee, kLAnkle, kRHip, kLHip, kSpine1, false},
    {kRKnee, kRKnee, kRAnkle, kRHip, kLHip, kSpine1, false},
    {kLAnkle, kLAnkle, kLFoot, kRHip, kLHip, 0, true},
    {kRAnkle, kRAnkle, kRFoot, kRHip, kLHip, 0, true},
    {kSpine1, kSpine1, kSpine2, kRHip, kLHip, 0, true},
    {kSpine2, kSpine2, kSpine3, kRCollar, kLCollar, 0, true},
    {kSpine3, kSpine3, kSmplNeck, kRCollar, kLCollar, 0, true},
    {kSmplNeck, kSmplNeck, kHead, kRCollar, kLCollar, 0, true},
    {kLCollar, kLCollar, kLShoulder, kSpine3, kSmplNeck, 0, true},
    {kRCollar, kRCollar, kRShoulder, kSpine3, kSmplNeck, 0, true},
    {kLShoulder, kLShoulder, kLElbow, kLShoulder, kLHip, kLWrist, false},
    {kRShoulder, kRShoulder, kRElbow, kRShoulder, kRWrist, kRHip, false},
    {kLElbow, kLElbow, kLWrist, kLElbow, kLHip, kLWrist, false},
    {kRElbow, kRElbow, kRWrist, kRElbow, kRWrist, kRHip, false},
    {kLWrist, kLWrist, kLHand, kLElbow, kLHip, kLWrist, false},
    {kRWrist, kRWrist, kRHand, kRElbow, kRWrist, kRHip, false},
};

// COCO-like sets: the paper's table (reference: the original system's KeypointOrienter), the
// upper torso ("Neck") frame driving spine1 (the neck joint with original_shoulder_chain).
constexpr int kTorsoFrame = 5;
constexpr FrameDef kCocoFrames[] = {
    {kPelvis, kMidHip, kNeck, kRHipDet, kLHipDet, kNeck, false},  // first: the pelvis
    {kLHip, kLHip, kLKnee, kRHipDet, kLHipDet, kNeck, false},
    {kRHip, kRHip, kRKnee, kRHipDet, kLHipDet, kNeck, false},
    {kLKnee, kLKnee, kLAnkle, kRHipDet, kLHipDet, kNeck, false},
    {kRKnee, kRKnee, kRAnkle, kRHipDet, kLHipDet, kNeck, false},
    {kSpine1, kNeck, kMidHip, kLShoulder, kRShoulder, kMidHip, false},  // kTorsoFrame
    {kLHip, kPelvis, kLHip, kRHipDet, kLHipDet, kNeck, false, true},
    {kRHip, kPelvis, kRHip, kRHipDet, kLHipDet, kNeck, false, true},
    {kLShoulder, kLShoulder, kLElbow, kLShoulder, kLHipDet, kLWrist, false},
    {kRShoulder, kRShoulder, kRElbow, kRShoulder, kRWrist, kRHipDet, false},
    {kLElbow, kLElbow, kLWrist, kLElbow, kLHipDet, kLWrist, false},
    {kRElbow, kRElbow, kRWrist, kRElbow, kRWrist, kRHipDet, false},
};

// Keypoint names of COCO-like sets (both spellings) -> canonical point.
struct NamedPoint {
  std::string_view name;
  int point;
};
constexpr NamedPoint kCocoNames[] = {
    {"left_shoulder", kLShoulder},
    {"right_shoulder", kRShoulder},
    {"left_elbow", kLElbow},
    {"right_elbow", kRElbow},
    {"left_wrist", kLWrist},
    {"right_wrist", kRWrist},
    {"left_hip", kLHipDet},
    {"right_hip", kRHipDet},
    {"left_knee", kLKnee},
    {"right_knee", kRKnee},
    {"left_ankle", kLAnkle},
    {"right_ankle", kRAnkle},
    {"LShoulder", kLShoulder},
    {"RShoulder", kRShoulder},
    {"LElbow", kLElbow},
    {"RElbow", kRElbow},
    {"LWrist", kLWrist},
    {"RWrist", kRWrist},
    {"LHip", kLHipDet},
    {"RHip", kRHipDet},
    {"LKnee", kLKnee},
    {"RKnee", kRKnee},
    {"LAnkle", kLAnkle},
    {"RAnkle", kRAnkle},
    {"Neck", kNeck},
    {"MidHip", kMidHip},
};

bool LiftsHips(KeypointSetId set) {
  return set == KeypointSetId::kCoco17 || set == KeypointSetId::kBlazePose33;
}

// Step 1. False when the keypoint or its y-target is missing, or the frame is degenerate even
// with `fallback_n`. A missing twist keypoint (k0, k1, k2), a (near) collinear triangle or an n
// along y take the twist from `fallback_n` (the pelvis' forward axis) instead, as does
// `force_fallback` (for the rest frame of a posed frame that fell back); `fell_back` says which.
bool MakeFrame(const FrameDef& f, const Points& p, const Have& have,
               const Eigen::Vector3d& fallback_n, Eigen::Matrix3d* r, bool force_fallback = false,
               bool* fell_back = nullptr) {
  if (!have[f.origin] || !have[f.target]) return false;
  Eigen::Vector3d y = p[f.target] - p[f.origin];
  if (y.norm() < 1e-9) return false;
  y.normalize();
  const bool twist = !force_fallback && have[f.k0] && have[f.k1] && (f.vector_n || have[f.k2]);
  Eigen::Vector3d n = Eigen::Vector3d::Zero();
  if (twist) {
    n = f.vector_n ? Eigen::Vector3d(p[f.k1] - p[f.k0])
                   : Eigen::Vector3d((p[f.k1] - p[f.k0]).cross(p[f.k2] - p[f.k0]));
  }
  Eigen::Vector3d x = y.cross(n);
  if (fell_back) *fell_back = false;
  if (!(n.norm() > 1e-12) || x.norm() < 1e-3 * n.norm()) {
    if (fell_back) *fell_back = true;
    x = y.cross(fallback_n);
    if (x.norm() < 1e-6) return false;
  }
  x.normalize();
  r->col(0) = x;
  r->col(1) = y;
  r->col(2) = x.cross(y);
  return true;
}

Eigen::Vector3d Interp(const Eigen::Vector3d& base, const Eigen::Vector3d& pos,
                       const Eigen::Vector3d& neg, double s) {
  return s >= 0 ? Eigen::Vector3d(base + s * pos) : Eigen::Vector3d(base - s * neg);
}

// MPFB2's torso stretch: up to this many metres either way.
constexpr double kMaxTorsoStretchM = 0.25;

}  // namespace

Status BodyFittingOptions::Validate() const {
  if (!(smpl_kappa > 0 && smpl_kappa <= 1000))
    return InvalidArgumentError(fmt::format("smpl_kappa = {} must be in (0, 1000]", smpl_kappa));
  if (!(coco_hip_lift >= 0 && coco_hip_lift <= 0.2)) {
    return InvalidArgumentError(
        fmt::format("coco_hip_lift = {} must be in [0, 0.2]", coco_hip_lift));
  }
  if (!(min_score >= 0 && min_score <= 1))
    return InvalidArgumentError(fmt::format("min_score = {} must be in [0, 1]", min_score));
  return plausibility.Validate().WithContext("plausibility");
}

std::string DefaultBodyModelPath() { return HYBRIDMAP_DEFAULT_BODY_MODEL; }

TriangleMesh FittedBody::Mesh() const {
  TriangleMesh mesh;
  mesh.vertices = vertices_world;
  if (model) mesh.triangles = model->triangles;
  mesh.ComputeVertexNormals();
  return mesh;
}

StatusOr<BodyFitter> BodyFitter::Create(const BodyFittingOptions& options) {
  HM_RETURN_IF_ERROR(options.Validate().WithContext("body fitting"));
  const std::string path = options.body_model.empty() ? DefaultBodyModelPath() : options.body_model;
  HM_ASSIGN_OR_RETURN(BodyModel model, LoadBodyModel(path));
  return Create(std::make_shared<const BodyModel>(std::move(model)), options);
}

StatusOr<BodyFitter> BodyFitter::Create(std::shared_ptr<const BodyModel> model,
                                        const BodyFittingOptions& options) {
  HM_RETURN_IF_ERROR(options.Validate().WithContext("body fitting"));
  HM_CHECK(model != nullptr);
  const BodyModel& m = *model;
  const std::string name = "body model '" + m.source + "'";
  if (m.joints.empty() || m.joints[0].parent != -1)
    return InvalidArgumentError(name + ": joint 0 is not the root");
  for (size_t j = 1; j < m.joints.size(); ++j) {
    if (m.joints[j].parent < 0 || m.joints[j].parent >= static_cast<int>(j))
      return InvalidArgumentError(name + ": joint '" + m.joints[j].name + "' before its parent");
  }
  for (const BodyModel::JointRef& r : m.smpl24) {
    if (r.joint < 0 || r.joint >= static_cast<int>(m.joints.size()))
      return InvalidArgumentError(name + ": an SMPL-24 joint is not mapped");
  }
  if (m.smpl24[kPelvis].joint != 0 || m.smpl24[kPelvis].tail)
    return InvalidArgumentError(name + ": the pelvis is not the root joint");
  if (m.influences.size() != m.mesh_vertices.size())
    return InvalidArgumentError(name + ": one skin influence per mesh vertex expected");

  BodyFitter f;
  f.model_ = model;
  f.options_ = options;
  // The shape direction of step 3, on both sides of the neutral shape.
  const ShapeDirection* pos = nullptr;
  const ShapeDirection* neg = nullptr;
  double neg_sign = 1.0;
  if (m.kind == BodyModelKind::kSmpl) {
    if (m.shapes.size() > 2) {
      pos = neg = &m.shapes[2];
      neg_sign = -1.0;
    }
  } else {
    const int p = m.ShapeIndex("male-young-averagemuscle-averageweight-maxheight");
    const int n = m.ShapeIndex("male-young-averagemuscle-averageweight-minheight");
    if (p >= 0 && n >= 0) {
      pos = &m.shapes[static_cast<size_t>(p)];
      neg = &m.shapes[static_cast<size_t>(n)];
    }
  }
  f.has_shape_ = pos != nullptr;
  for (int hip : {kLHip, kRHip}) {
    const BodyModel::JointRef& r = m.smpl24[static_cast<size_t>(hip)];
    const int parent = m.joints[static_cast<size_t>(r.joint)].parent;
    f.hip_bones_ =
        !r.tail && parent > 0 && m.joints[static_cast<size_t>(parent)].parent == 0 &&
        (m.joints[static_cast<size_t>(parent)].head_rest - m.joints[0].head_rest).norm() < 1e-3;
    if (!f.hip_bones_) break;
  }
  auto shaped = [&](const ShapeDirection* d, double w) {
    std::vector<Eigen::Vector3f> v = m.vertices;
    if (d == nullptr) return v;
    for (size_t i = 0; i < d->index.size(); ++i) {
      const int k = d->index[i];
      if (k >= 0 && k < static_cast<int>(v.size()))
        v[static_cast<size_t>(k)] += static_cast<float>(w) * d->offset[i];
    }
    return v;
  };
  const std::vector<Eigen::Vector3f> v_pos = shaped(pos, 1.0), v_neg = shaped(neg, neg_sign);
  const size_t nj = m.joints.size();
  f.head0_.resize(nj);
  f.head_pos_.resize(nj);
  f.head_neg_.resize(nj);
  f.tail0_.resize(nj);
  f.tail_pos_.resize(nj);
  f.tail_neg_.resize(nj);
  for (size_t j = 0; j < nj; ++j) {
    const BodyJoint& joint = m.joints[j];
    f.head0_[j] = joint.head.Apply(m.vertices);
    f.tail0_[j] = joint.tail.Apply(m.vertices);
    f.head_pos_[j] = joint.head.Apply(v_pos) - f.head0_[j];
    f.head_neg_[j] = joint.head.Apply(v_neg) - f.head0_[j];
    f.tail_pos_[j] = joint.tail.Apply(v_pos) - f.tail0_[j];
    f.tail_neg_[j] = joint.tail.Apply(v_neg) - f.tail0_[j];
  }
  const size_t nv = m.mesh_vertices.size();
  f.mesh0_.resize(nv);
  f.mesh_pos_.resize(nv);
  f.mesh_neg_.resize(nv);
  std::array<float, 3> min_y, max_y;
  min_y.fill(std::numeric_limits<float>::max());
  max_y.fill(std::numeric_limits<float>::lowest());
  for (size_t i = 0; i < nv; ++i) {
    const size_t k = static_cast<size_t>(m.mesh_vertices[i]);
    if (k >= m.vertices.size()) return InvalidArgumentError(name + ": mesh vertex out of range");
    f.mesh0_[i] = m.vertices[k];
    f.mesh_pos_[i] = v_pos[k] - m.vertices[k];
    f.mesh_neg_[i] = v_neg[k] - m.vertices[k];
    const float ys[3] = {v_neg[k].y(), m.vertices[k].y(), v_pos[k].y()};
    for (int s = 0; s < 3; ++s) {
      min_y[static_cast<size_t>(s)] = std::min(min_y[static_cast<size_t>(s)], ys[s]);
      max_y[static_cast<size_t>(s)] = std::max(max_y[static_cast<size_t>(s)], ys[s]);
    }
  }
  for (size_t s = 0; s < 3; ++s) f.height_[s] = nv == 0 ? 0.0 : max_y[s] - min_y[s];

  // MPFB2's torso stretch (step 3): 1 m up for spine3 (Spine1) and everything above it, the
  // spine between the pelvis and spine3 ramping from 0 to 1 with the rest height, and the skin
  // following its bones' share.
  f.head_torso_.assign(nj, Eigen::Vector3d::Zero());
  f.tail_torso_.assign(nj, Eigen::Vector3d::Zero());
  f.mesh_torso_.assign(nv, Eigen::Vector3f::Zero());
  if (m.kind == BodyModelKind::kMpfb2 && !m.smpl24[kSpine3].tail && m.smpl24[kSpine3].joint > 0) {
    const size_t s3 = static_cast<size_t>(m.smpl24[kSpine3].joint);
    const double y0 = f.head0_[0].y(), y1 = f.head0_[s3].y();
    std::vector<int> kind(nj, 0);  // 0 fixed, 1 ramps (root and spine), 2 moves by 1
    for (size_t j = 0; j < nj; ++j) {
      for (int a = static_cast<int>(j); a >= 0; a = m.joints[static_cast<size_t>(a)].parent) {
        if (static_cast<size_t>(a) == s3) kind[j] = 2;
      }
    }
    for (int a = m.joints[s3].parent; a >= 0; a = m.joints[static_cast<size_t>(a)].parent)
      kind[static_cast<size_t>(a)] = 1;
    if (y1 > y0 + 0.05) {
      auto ramp = [&](double y) { return std::clamp((y - y0) / (y1 - y0), 0.0, 1.0); };
      for (size_t j = 0; j < nj; ++j) {
        if (kind[j] == 2) {
          f.head_torso_[j] = f.tail_torso_[j] = Eigen::Vector3d::UnitY();
        } else if (kind[j] == 1) {
          f.head_torso_[j] = Eigen::Vector3d::UnitY() * ramp(f.head0_[j].y());
          f.tail_torso_[j] = Eigen::Vector3d::UnitY() * ramp(f.tail0_[j].y());
        }
      }
      for (size_t i = 0; i < nv; ++i) {
        const SkinInfluence& inf = m.influences[i];
        double up = 0.0;
        for (size_t k = 0; k < 4; ++k) {
          const int c = kind[static_cast<size_t>(inf.joint[k])];
          up += inf.weight[k] * (c == 2 ? 1.0 : c == 1 ? ramp(f.mesh0_[i].y()) : 0.0);
        }
        f.mesh_torso_[i] = Eigen::Vector3f(0.0f, static_cast<float>(up), 0.0f);
      }
      f.has_torso_ = true;
    }
  }
  return f;
}

Eigen::Vector3d BodyFitter::HeadAt(size_t j, double s, double t) const {
  return Interp(head0_[j], head_pos_[j], head_neg_[j], s) + t * head_torso_[j];
}
Eigen::Vector3d BodyFitter::TailAt(size_t j, double s, double t) const {
  return Interp(tail0_[j], tail_pos_[j], tail_neg_[j], s) + t * tail_torso_[j];
}
double BodyFitter::HeightAt(double s, double t) const {
  return (s >= 0 ? height_[1] + s * (height_[2] - height_[1])
                 : height_[1] - s * (height_[0] - height_[1])) +
         t;
}
double BodyFitter::ClampShape(double s) const {
  if (!has_shape_) return 0.0;
  // MPFB2's targets are defined on [-1, 1]; SMPL's beta_2 is the paper's unclamped value.
  return model_->kind == BodyModelKind::kMpfb2 ? std::clamp(s, -1.0, 1.0) : s;
}

BodyPose BodyFitter::RestPose() const {
  BodyPose p;
  p.local_rotations.assign(model_->joints.size(), Eigen::Quaterniond::Identity());
  p.root_world = head0_[0];
  return p;
}

FittedBody BodyFitter::Pose(const BodyPose& pose) const {
  const BodyModel& m = *model_;
  const size_t nj = m.joints.size();
  HM_CHECK(pose.local_rotations.size() == nj)
      << pose.local_rotations.size() << " rotations for " << nj << " joints";
  const double s = ClampShape(pose.shape);
  const double t =
      has_torso_ ? std::clamp(pose.torso_stretch_m, -kMaxTorsoStretchM, kMaxTorsoStretchM) : 0.0;
  FittedBody out;
  out.pose = pose;
  out.pose.shape = s;
  out.pose.torso_stretch_m = t;
  out.model = model_;
  out.height_m = HeightAt(s, t);
  std::vector<Eigen::Matrix3d> g(nj);
  std::vector<Eigen::Vector3d> head_rest(nj);
  out.joints_world.resize(nj);
  for (size_t j = 0; j < nj; ++j) {
    const int p = m.joints[j].parent;
    const Eigen::Matrix3d l = pose.local_rotations[j].normalized().toRotationMatrix();
    head_rest[j] = HeadAt(j, s, t);
    if (p < 0) {
      g[j] = l;
      out.joints_world[j] = pose.root_world;
    } else {
      const size_t q = static_cast<size_t>(p);
      g[j] = g[q] * l;
      out.joints_world[j] = out.joints_world[q] + g[q] * (head_rest[j] - head_rest[q]);
    }
  }
  for (int k = 0; k < BodyModel::kSmpl24Joints; ++k) {
    const BodyModel::JointRef& r = m.smpl24[static_cast<size_t>(k)];
    const size_t j = static_cast<size_t>(r.joint);
    out.smpl24_world[static_cast<size_t>(k)] =
        r.tail ? Eigen::Vector3d(out.joints_world[j] + g[j] * (TailAt(j, s, t) - head_rest[j]))
               : out.joints_world[j];
  }
  // Linear blend skinning.
  std::vector<Eigen::Matrix3f> rot(nj);
  std::vector<Eigen::Vector3f> trans(nj);
  for (size_t j = 0; j < nj; ++j) {
    rot[j] = g[j].cast<float>();
    trans[j] = (out.joints_world[j] - g[j] * head_rest[j]).cast<float>();
  }
  const size_t nv = mesh0_.size();
  out.vertices_world.resize(nv);
  const float sf = static_cast<float>(s), tf = static_cast<float>(t);
  for (size_t i = 0; i < nv; ++i) {
    const Eigen::Vector3f v = (sf >= 0 ? Eigen::Vector3f(mesh0_[i] + sf * mesh_pos_[i])
                                       : Eigen::Vector3f(mesh0_[i] - sf * mesh_neg_[i])) +
                              tf * mesh_torso_[i];
    const SkinInfluence& inf = m.influences[i];
    Eigen::Vector3f p = Eigen::Vector3f::Zero();
    for (int k = 0; k < 4; ++k) {
      if (inf.weight[static_cast<size_t>(k)] == 0.0f) continue;
      const size_t j = static_cast<size_t>(inf.joint[static_cast<size_t>(k)]);
      p += inf.weight[static_cast<size_t>(k)] * (rot[j] * v + trans[j]);
    }
    out.vertices_world[i] = p;
  }
  return out;
}

StatusOr<FittedBody> BodyFitter::Fit(const Skeleton& skeleton) const {
  const BodyModel& m = *model_;
  const KeypointSet& set = GetKeypointSet(skeleton.keypoint_set);
  if (skeleton.points_world.size() != static_cast<size_t>(set.size())) {
    return InvalidArgumentError(
        fmt::format("body fitting: skeleton has {} keypoints, its set {} "
                    "has {}",
                    skeleton.points_world.size(), set.name, set.size()));
  }
  if (!skeleton.scores.empty() && skeleton.scores.size() != skeleton.points_world.size()) {
    return InvalidArgumentError(fmt::format("body fitting: skeleton has {} scores for {} keypoints",
                                            skeleton.scores.size(), skeleton.points_world.size()));
  }
  auto usable = [&](int i) {
    const size_t k = static_cast<size_t>(i);
    return skeleton.points_world[k].allFinite() &&
           (skeleton.scores.empty() || skeleton.scores[k] >= options_.min_score);
  };
  const bool smpl_style = skeleton.keypoint_set == KeypointSetId::kSmpl24;
  const double lift = LiftsHips(skeleton.keypoint_set) ? options_.coco_hip_lift : 0.0;

  // The skeleton's canonical points.
  Points p;
  Have have{};
  if (smpl_style) {
    for (int k = 0; k < BodyModel::kSmpl24Joints; ++k) {
      if (usable(k)) {
        p[static_cast<size_t>(k)] = skeleton.points_world[static_cast<size_t>(k)];
        have[static_cast<size_t>(k)] = true;
      }
    }
  } else {
    int used = 0;
    for (const NamedPoint& np : kCocoNames) {
      const int i = set.Find(np.name);
      if (i < 0) continue;
      ++used;
      if (!usable(i)) continue;
      p[static_cast<size_t>(np.point)] = skeleton.points_world[static_cast<size_t>(i)];
      have[static_cast<size_t>(np.point)] = true;
    }
    if (used == 0) {
      return InvalidArgumentError("body fitting: keypoint set " + std::string(set.name) +
                                  " is not supported");
    }
    if (!have[kMidHip] && have[kLHipDet] && have[kRHipDet]) {
      p[kMidHip] = 0.5 * (p[kLHipDet] + p[kRHipDet]);
      have[kMidHip] = true;
    }
    if (!have[kNeck] && have[kLShoulder] && have[kRShoulder]) {
      p[kNeck] = 0.5 * (p[kLShoulder] + p[kRShoulder]);
      have[kNeck] = true;
    }
  }
  // Torso length of a point set: the paper's mid-hip to neck (mid-shoulder) distance; for
  // SMPL-24 the length of the spine chain pelvis - spine1 - spine2 - spine3 - neck, which the
  // spine's pose does not change.
  bool torso_from_pelvis = false;
  auto torso = [&](const Points& q, const Have& h, double* l) {
    if (smpl_style) {
      if (!h[kPelvis] || !h[kSpine1] || !h[kSpine2] || !h[kSpine3] || !h[kSmplNeck]) return false;
      *l = (q[kSpine1] - q[kPelvis]).norm() + (q[kSpine2] - q[kSpine1]).norm() +
           (q[kSpine3] - q[kSpine2]).norm() + (q[kSmplNeck] - q[kSpine3]).norm();
      return true;
    }
    // With MPFB2's hip bones the pelvis is estimated (below): from there.
    const int base = torso_from_pelvis ? kPelvis : kMidHip;
    if (!h[base] || !h[kNeck]) return false;
    *l = (q[base] - q[kNeck]).norm();
    return true;
  };
  // The body's canonical points at rest with shape s and torso stretch t.
  Have all;
  all.fill(true);
  auto rest_points = [&](double s, double t) {
    Points q;
    for (int k = 0; k < BodyModel::kSmpl24Joints; ++k) {
      const BodyModel::JointRef& r = m.smpl24[static_cast<size_t>(k)];
      q[static_cast<size_t>(k)] = r.tail ? TailAt(static_cast<size_t>(r.joint), s, t)
                                         : HeadAt(static_cast<size_t>(r.joint), s, t);
    }
    const Eigen::Vector3d up = Eigen::Vector3d::UnitY() * (lift * HeightAt(s, t));
    q[kLHipDet] = q[kLHip] + up;
    q[kRHipDet] = q[kRHip] + up;
    q[kMidHip] = 0.5 * (q[kLHipDet] + q[kRHipDet]);
    q[kNeck] = 0.5 * (q[kLShoulder] + q[kRShoulder]);
    return q;
  };

  // Step 3 first (the rest frames depend on the shape).
  double s = 0.0, t = 0.0, l_skeleton = 0.0;
  if (options_.fit_shape && m.kind == BodyModelKind::kMpfb2 && has_shape_) {
    // MPFB2's size: the height-target weight whose limb bones (as long as in any pose) add up
    // to the skeleton's.
    static constexpr std::pair<int, int> kLimbs[] = {
        {kLHip, kLKnee},       {kRHip, kRKnee},       {kLKnee, kLAnkle},  {kRKnee, kRAnkle},
        {kLShoulder, kLElbow}, {kRShoulder, kRElbow}, {kLElbow, kLWrist}, {kRElbow, kRWrist}};
    double l_limbs = 0.0;
    std::vector<std::pair<int, int>> seen;
    for (const auto& [a, b] : kLimbs) {
      // COCO-like hips are not the joints (they are found after the pelvis frame).
      if (!smpl_style && (a == kLHip || a == kRHip)) continue;
      if (!have[static_cast<size_t>(a)] || !have[static_cast<size_t>(b)]) continue;
      l_limbs += (p[static_cast<size_t>(a)] - p[static_cast<size_t>(b)]).norm();
      seen.emplace_back(a, b);
    }
    auto limbs_at = [&](double v) {
      const Points q = rest_points(v, 0.0);
      double l = 0.0;
      for (const auto& [a, b] : seen)
        l += (q[static_cast<size_t>(a)] - q[static_cast<size_t>(b)]).norm();
      return l;
    };
    if (!seen.empty()) {
      if (limbs_at(-1.0) >= l_limbs) {
        s = -1.0;
      } else if (limbs_at(1.0) <= l_limbs) {
        s = 1.0;
      } else {
        double lo = -1.0, hi = 1.0;
        for (int it = 0; it < 40; ++it) {
          const double mid = 0.5 * (lo + hi);
          (limbs_at(mid) < l_limbs ? lo : hi) = mid;
        }
        s = 0.5 * (lo + hi);
      }
    }
  }

  // Step 1 for the pelvis, at the shape so far: its orientation places the COCO-like hip joints
  // (below the detector's hips) and, for a model with hip bones (MPFB2's LHipJoint / RHipJoint,
  // which take the skeleton's hip width), the pelvis.
  const std::span<const FrameDef> defs =
      smpl_style ? std::span<const FrameDef>(kSmplFrames) : std::span<const FrameDef>(kCocoFrames);
  std::vector<Eigen::Matrix3d> world(defs.size()), rest_frame(defs.size());
  std::vector<bool> ok(defs.size(), false);
  if (!MakeFrame(defs[0], p, have, Eigen::Vector3d::Zero(), &world[0]) ||
      !MakeFrame(defs[0], rest_points(s, 0.0), all, Eigen::Vector3d::UnitZ(), &rest_frame[0])) {
    return FailedPreconditionError(
        fmt::format("body fitting: the {} skeleton lacks the keypoints of the pelvis frame ({})",
                    set.name, smpl_style ? "pelvis, hips, spine1" : "hips and shoulders"));
  }
  const Eigen::Matrix3d g0 = world[0] * rest_frame[0].transpose();
  // Two passes: the hip lift and the pelvis depend on the height, which step 3 changes.
  for (int pass = 0; pass < 2; ++pass) {
    if (!smpl_style) {
      const Eigen::Vector3d down = g0 * Eigen::Vector3d::UnitY() * (lift * HeightAt(s, t));
      for (auto [joint, det] : {std::pair{kLHip, kLHipDet}, std::pair{kRHip, kRHipDet}}) {
        if (have[det]) {
          p[joint] = p[det] - down;
          have[joint] = true;
        }
      }
      if (hip_bones_ && have[kLHip] && have[kRHip]) {
        // The pelvis above the hip joints' midpoint, as far as the hip bones reach.
        const Points q = rest_points(s, t);
        const Eigen::Vector3d mid_rest = 0.5 * (q[kLHip] + q[kRHip]);
        const double reach =
            0.5 * ((q[kLHip] - q[kPelvis]).norm() + (q[kRHip] - q[kPelvis]).norm());
        const double half = 0.5 * (p[kLHip] - p[kRHip]).norm();
        const double up = std::sqrt(std::max(0.0, reach * reach - half * half));
        p[kPelvis] = 0.5 * (p[kLHip] + p[kRHip]) +
                     g0 * Eigen::Vector3d(0.0, up, q[kPelvis].z() - mid_rest.z());
        have[kPelvis] = true;
      }
    }
    // Step 3: the torso length.
    torso_from_pelvis = !smpl_style && have[kPelvis];
    if (!options_.fit_shape || !torso(p, have, &l_skeleton)) break;
    auto l_body = [&](double v, double w) {
      double l = 0.0;
      torso(rest_points(v, w), all, &l);
      return l;
    };
    if (m.kind == BodyModelKind::kSmpl) {
      // The paper: beta_2 = kappa (l_skeleton - l_body).
      if (has_shape_) s = ClampShape(options_.smpl_kappa * (l_skeleton - l_body(0.0, 0.0)));
    } else if (has_torso_) {
      // The same with MPFB2's torso stretch, kappa = 1 / (dl / dt) of the model (about 1).
      for (int it = 0; it < 2; ++it) {
        const double slope = (l_body(s, t + 0.01) - l_body(s, t)) / 0.01;
        if (!(slope > 0.1)) break;
        t = std::clamp(t + (l_skeleton - l_body(s, t)) / slope, -kMaxTorsoStretchM,
                       kMaxTorsoStretchM);
      }
    }
  }
  const Points rest = rest_points(s, t);

  // Step 1 at the final shape; the pelvis first (its forward axis is the fallback twist).
  if (!MakeFrame(defs[0], rest, all, Eigen::Vector3d::UnitZ(), &rest_frame[0])) {
    return InternalError("body fitting: degenerate rest pelvis frame of '" + m.source + "'");
  }
  ok[0] = true;
  const Eigen::Matrix3d g_root = world[0] * rest_frame[0].transpose();
  for (size_t i = 1; i < defs.size(); ++i) {
    bool fell_back = false;
    ok[i] = MakeFrame(defs[i], p, have, world[0].col(2), &world[i], false, &fell_back) &&
            MakeFrame(defs[i], rest, all, rest_frame[0].col(2), &rest_frame[i], fell_back);
  }

  // Step 2: global rotations of the driven body joints, then local ones along the body's tree.
  const size_t nj = m.joints.size();
  std::vector<Eigen::Matrix3d> g(nj);
  std::vector<int> driver(nj, -1);  // frame driving each model joint
  int neck_frame = -1;
  for (size_t i = 0; i < defs.size(); ++i) {
    if (!ok[i]) continue;
    int drives = defs[i].drives;
    if (options_.original_shoulder_chain && !smpl_style && static_cast<int>(i) == kTorsoFrame)
      drives = kSmplNeck;
    if (drives == kSmplNeck) neck_frame = static_cast<int>(i);
    const BodyModel::JointRef& r = m.smpl24[static_cast<size_t>(drives)];
    if (r.tail) continue;
    int joint = r.joint;
    if (defs[i].parent_bone) {
      joint = m.joints[static_cast<size_t>(joint)].parent;
      if (joint <= 0) continue;  // the pelvis itself (SMPL): it has its own frame
    }
    driver[static_cast<size_t>(joint)] = static_cast<int>(i);
  }
  BodyPose pose;
  pose.shape = s;
  pose.torso_stretch_m = t;
  pose.local_rotations.resize(nj);
  for (size_t j = 0; j < nj; ++j) {
    const int parent = m.joints[j].parent;
    const int d = driver[j];
    if (d >= 0) {
      g[j] = world[static_cast<size_t>(d)] * rest_frame[static_cast<size_t>(d)].transpose();
    } else {
      g[j] = parent < 0 ? Eigen::Matrix3d::Identity() : g[static_cast<size_t>(parent)];
    }
    Eigen::Matrix3d local = parent < 0 ? g[j] : g[static_cast<size_t>(parent)].transpose() * g[j];
    // The original's shoulders: relative to the neck frame, applied under the collar.
    const bool shoulder = static_cast<int>(j) == m.smpl24[kLShoulder].joint ||
                          static_cast<int>(j) == m.smpl24[kRShoulder].joint;
    if (options_.original_shoulder_chain && shoulder && d >= 0 && neck_frame >= 0) {
      const size_t n = static_cast<size_t>(neck_frame), k = static_cast<size_t>(d);
      local = rest_frame[n] * world[n].transpose() * world[k] * rest_frame[k].transpose();
    }
    pose.local_rotations[j] = Eigen::Quaterniond(local).normalized();
  }
  // Placement: the pelvis on the skeleton's (given or estimated), else the pelvis frame's
  // origin (the COCO mid-hip) on the skeleton's.
  const int anchor = have[kPelvis] ? kPelvis : defs[0].origin;
  pose.root_world = p[static_cast<size_t>(anchor)] -
                    g_root * (rest[static_cast<size_t>(anchor)] - HeadAt(0, s, t));
  return Pose(pose);
}

StatusOr<Skeleton> BodyFitter::Keypoints(const FittedBody& body, KeypointSetId set_id) const {
  const auto& j = body.smpl24_world;
  Skeleton s;
  s.keypoint_set = set_id;
  if (set_id == KeypointSetId::kSmpl24) {
    s.points_world.assign(j.begin(), j.end());
    s.scores.assign(j.size(), 1.0f);
    return s;
  }
  if (set_id != KeypointSetId::kCoco17 && set_id != KeypointSetId::kBlazePose33) {
    return InvalidArgumentError("body keypoints: set " + std::string(GetKeypointSet(set_id).name) +
                                " is not supported");
  }
  const Eigen::Matrix3d g_root = body.pose.local_rotations.empty()
                                     ? Eigen::Matrix3d::Identity()
                                     : body.pose.local_rotations[0].toRotationMatrix();
  const Eigen::Vector3d lift =
      g_root * Eigen::Vector3d::UnitY() * (options_.coco_hip_lift * body.height_m);
  std::array<Eigen::Vector3d, coco17::kCount> coco;
  std::array<float, coco17::kCount> score;
  score.fill(1.0f);
  for (int k = coco17::kNose; k <= coco17::kRightEar; ++k) {
    coco[static_cast<size_t>(k)] = j[kHead];
    score[static_cast<size_t>(k)] = 0.0f;
  }
  coco[coco17::kLeftShoulder] = j[kLShoulder];
  coco[coco17::kRightShoulder] = j[kRShoulder];
  coco[coco17::kLeftElbow] = j[kLElbow];
  coco[coco17::kRightElbow] = j[kRElbow];
  coco[coco17::kLeftWrist] = j[kLWrist];
  coco[coco17::kRightWrist] = j[kRWrist];
  coco[coco17::kLeftHip] = j[kLHip] + lift;
  coco[coco17::kRightHip] = j[kRHip] + lift;
  coco[coco17::kLeftKnee] = j[kLKnee];
  coco[coco17::kRightKnee] = j[kRKnee];
  coco[coco17::kLeftAnkle] = j[kLAnkle];
  coco[coco17::kRightAnkle] = j[kRAnkle];
  if (set_id == KeypointSetId::kCoco17) {
    s.points_world.assign(coco.begin(), coco.end());
    s.scores.assign(score.begin(), score.end());
    return s;
  }
  // BlazePose-33: the COCO subset; the rest (face, hands, feet) unobserved near their joints.
  const KeypointSet& bp = GetKeypointSet(KeypointSetId::kBlazePose33);
  s.points_world.assign(static_cast<size_t>(bp.size()), j[kHead]);
  s.scores.assign(static_cast<size_t>(bp.size()), 0.0f);
  for (int i = 0; i < bp.size(); ++i) {
    const std::string_view n = bp.names[static_cast<size_t>(i)];
    const bool left = n.starts_with("left");
    if (n.ends_with("pinky") || n.ends_with("index") || n.ends_with("thumb")) {
      s.points_world[static_cast<size_t>(i)] = j[left ? kLWrist : kRWrist];
    } else if (n.ends_with("heel") || n.ends_with("foot_index")) {
      s.points_world[static_cast<size_t>(i)] = j[left ? kLAnkle : kRAnkle];
    }
  }
  const std::span<const int> from_coco = BlazePose33FromCoco17();
  for (int k = 0; k < coco17::kCount; ++k) {
    s.points_world[static_cast<size_t>(from_coco[static_cast<size_t>(k)])] =
        coco[static_cast<size_t>(k)];
    s.scores[static_cast<size_t>(from_coco[static_cast<size_t>(k)])] =
        score[static_cast<size_t>(k)];
  }
  return s;
}

StatusOr<std::vector<TriangleMesh>> PosedBodyMeshes(const BodyFitter& fitter,
                                                    const std::vector<Skeleton>& skeletons) {
  std::vector<TriangleMesh> meshes;
  meshes.reserve(skeletons.size());
  for (const Skeleton& s : skeletons) {
    StatusOr<FittedBody> body = fitter.Fit(s);
    if (!body.ok()) {
      if (body.status().code() != StatusCode::kFailedPrecondition) return body.status();
      meshes.emplace_back();
      continue;
    }
    meshes.push_back(body->Mesh());
  }
  return meshes;
}

}  // namespace hybridmap::people
