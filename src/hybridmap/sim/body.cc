#include "hybridmap/sim/body.h"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <map>
#include <sstream>

namespace hybridmap::sim {
namespace {

namespace fs = std::filesystem;

// Rig bone <- BVH joint (CMU 3ds-max release names). Bones not listed follow their parent.
const std::map<std::string, std::string>& RetargetMap() {
  static const std::map<std::string, std::string> m = {
      {"Hips", "Hips"},
      {"LHipJoint", "LHipJoint"},
      {"LeftUpLeg", "LeftHip"},
      {"LeftLeg", "LeftKnee"},
      {"LeftFoot", "LeftAnkle"},
      {"LeftToeBase", "LeftToe"},
      {"RHipJoint", "RHipJoint"},
      {"RightUpLeg", "RightHip"},
      {"RightLeg", "RightKnee"},
      {"RightFoot", "RightAnkle"},
      {"RightToeBase", "RightToe"},
      {"LowerBack", "lowerback"},
      {"Spine", "Chest"},
      {"Spine1", "Chest2"},
      {"Neck", "lowerneck"},
      {"Neck1", "Neck"},
      {"Head", "Head"},
      {"LeftShoulder", "LeftCollar"},
      {"LeftArm", "LeftShoulder"},
      {"LeftForeArm", "LeftElbow"},
      {"LeftHand", "LeftWrist"},
      {"RightShoulder", "RightCollar"},
      {"RightArm", "RightShoulder"},
      {"RightForeArm", "RightElbow"},
      {"RightHand", "RightWrist"},
  };
  return m;
}

// Obj (y up, +z forward, +x left) to world (z up): forward -> +x, left -> +y, up -> +z.
Eigen::Matrix3d ObjToWorld() {
  Eigen::Matrix3d m;
  m << 0, 0, 1, 1, 0, 0, 0, 1, 0;
  return m;
}

Eigen::Vector3d Mean(const std::vector<Eigen::Vector3f>& v, const std::vector<int>& ids) {
  Eigen::Vector3d s = Eigen::Vector3d::Zero();
  for (int i : ids) s += v[static_cast<size_t>(i)].cast<double>();
  return ids.empty() ? s : s / static_cast<double>(ids.size());
}

Eigen::Vector3f ToLinear(Rgb8 c) { return Eigen::Vector3f(c.r, c.g, c.b) / 255.0f; }

Rgb8 Jitter(std::mt19937_64& rng, Rgb8 c, int amount) {
  std::uniform_int_distribution<int> d(-amount, amount);
  auto q = [&](int v) { return static_cast<std::uint8_t>(std::clamp(v + d(rng), 0, 255)); };
  return Rgb8{q(c.r), q(c.g), q(c.b)};
}

}  // namespace

const std::array<const char*, kSmpl24Count>& Smpl24Names() {
  static const std::array<const char*, kSmpl24Count> names = {
      "pelvis",     "left_hip",    "right_hip",    "spine1",      "left_knee",     "right_knee",
      "spine2",     "left_ankle",  "right_ankle",  "spine3",      "left_foot",     "right_foot",
      "neck",       "left_collar", "right_collar", "head",        "left_shoulder", "right_shoulder",
      "left_elbow", "right_elbow", "left_wrist",   "right_wrist", "left_hand",     "right_hand"};
  return names;
}

const std::array<const char*, kCoco17Count>& Coco17Names() {
  static const std::array<const char*, kCoco17Count> names = {
      "nose",           "left_eye",   "right_eye",   "left_ear",   "right_ear",   "left_shoulder",
      "right_shoulder", "left_elbow", "right_elbow", "left_wrist", "right_wrist", "left_hip",
      "right_hip",      "left_knee",  "right_knee",  "left_ankle", "right_ankle"};
  return names;
}

Appearance RandomAppearance(std::mt19937_64& rng) {
  const std::vector<Rgb8> skins = {{236, 200, 170}, {224, 180, 145}, {198, 145, 105},
                                   {160, 110, 75},  {115, 78, 55},   {85, 58, 42}};
  const std::vector<Rgb8> hairs = {{25, 20, 18},    {70, 45, 30},    {120, 80, 45},
                                   {200, 170, 110}, {150, 150, 150}, {110, 40, 25}};
  const std::vector<Rgb8> clothes = {{200, 40, 40},   {40, 90, 180},   {30, 140, 70},
                                     {230, 200, 60},  {240, 240, 240}, {30, 30, 35},
                                     {120, 60, 150},  {240, 130, 40},  {90, 90, 95},
                                     {150, 190, 220}, {180, 140, 100}, {60, 40, 30}};
  const std::vector<Rgb8> trousers = {{35, 45, 80}, {30, 30, 32},  {110, 100, 80},
                                      {80, 85, 90}, {60, 70, 120}, {150, 130, 100}};
  auto pick = [&](const std::vector<Rgb8>& p) {
    return p[std::uniform_int_distribution<size_t>(0, p.size() - 1)(rng)];
  };
  Appearance a;
  a.skin = Jitter(rng, pick(skins), 8);
  a.hair = Jitter(rng, pick(hairs), 8);
  a.shirt = Jitter(rng, pick(clothes), 15);
  a.trousers = Jitter(rng, pick(trousers), 10);
  a.shoes = Jitter(rng, pick({{25, 25, 25}, {240, 240, 240}, {90, 60, 40}, {40, 40, 90}}), 8);
  std::bernoulli_distribution coin(0.5), rare(0.2);
  a.long_sleeves = coin(rng);
  a.shorts = rare(rng);
  a.striped = rare(rng);
  return a;
}

BodyShape RandomShape(std::mt19937_64& rng) {
  BodyShape s;
  s.gender = std::uniform_int_distribution<int>(0, 1)(rng);
  s.weight = std::uniform_real_distribution<double>(-0.8, 0.8)(rng);
  s.height = std::uniform_real_distribution<double>(-0.8, 0.8)(rng);
  return s;
}

StatusOr<WalkCycle> FindWalkCycle(const BvhClip& clip) {
  const int n = static_cast<int>(clip.frames.size());
  const int window = std::max(1, static_cast<int>(std::lround(0.25 / clip.frame_time_s)));
  if (n < 3 * window) return InvalidArgumentError("BVH clip too short for a walk cycle");
  std::vector<Eigen::Vector3d> root(static_cast<size_t>(n));
  std::vector<Eigen::Quaterniond> r;
  std::vector<Eigen::Vector3d> p;
  for (int f = 0; f < n; ++f) {
    clip.Pose(f, &r, &p);
    root[static_cast<size_t>(f)] = p[0];
  }
  // Walking: faster than 55 % of the clip's top speed (and 0.2 m/s).
  std::vector<double> speed(static_cast<size_t>(n), 0.0);
  double top = 0.0;
  for (int f = 0; f + window < n; ++f) {
    const Eigen::Vector3d d = root[static_cast<size_t>(f + window)] - root[static_cast<size_t>(f)];
    speed[static_cast<size_t>(f)] = std::hypot(d.x(), d.z()) / (window * clip.frame_time_s);
    top = std::max(top, speed[static_cast<size_t>(f)]);
  }
  std::vector<bool> walking(static_cast<size_t>(n), false);
  for (int f = 0; f < n; ++f) {
    walking[static_cast<size_t>(f)] = speed[static_cast<size_t>(f)] > std::max(0.2, 0.55 * top);
  }
  int best_first = 0, best_len = 0;
  for (int f = 0; f < n;) {
    if (!walking[static_cast<size_t>(f)]) {
      ++f;
      continue;
    }
    int g = f;
    while (g < n && walking[static_cast<size_t>(g)]) ++g;
    if (g - f > best_len) {
      best_len = g - f;
      best_first = f;
    }
    f = g;
  }
  if (best_len < 2 * window) return InvalidArgumentError("BVH clip has no walking part");
  WalkCycle w;
  w.clip = &clip;
  w.first = best_first;
  w.last = best_first + best_len;
  const Eigen::Vector3d d =
      root[static_cast<size_t>(w.last - 1)] - root[static_cast<size_t>(w.first)];
  const double duration = (w.last - 1 - w.first) * clip.frame_time_s;
  w.speed_mps = std::hypot(d.x(), d.z()) / duration;
  const double heading = std::atan2(d.x(), d.z());  // of travel, about +y, from +z
  w.heading_fix = Eigen::AngleAxisd(-heading, Eigen::Vector3d::UnitY());
  return w;
}

Person::Person(const BodyModel& model, const BodyShape& shape, const Appearance& appearance,
               const WalkCycle& walk)
    : model_(&model), walk_(walk) {
  // Shape: blend the targets into the full vertex set (the joint cubes move with it).
  std::vector<Eigen::Vector3f> v = model.vertices;
  auto apply = [&](const char* target, double w) {
    const ShapeDirection& t =
        model.shapes[static_cast<size_t>(std::max(model.ShapeIndex(target), 0))];
    if (w <= 0.0) return;
    for (size_t i = 0; i < t.index.size(); ++i) {
      const int k = t.index[i];
      if (k >= 0 && k < static_cast<int>(v.size()))
        v[static_cast<size_t>(k)] += static_cast<float>(w) * t.offset[i];
    }
  };
  const int g = std::clamp(shape.gender, 0, 1);
  const std::string gender = g == 0 ? "female" : "male";
  apply(("universal-" + gender + "-young-averagemuscle-maxweight").c_str(), shape.weight);
  apply(("universal-" + gender + "-young-averagemuscle-minweight").c_str(), -shape.weight);
  apply("male-young-averagemuscle-averageweight-maxheight", shape.height);
  apply("male-young-averagemuscle-averageweight-minheight", -shape.height);
  rest_.resize(model.mesh_vertices.size());
  for (size_t i = 0; i < rest_.size(); ++i)
    rest_[i] = v[static_cast<size_t>(model.mesh_vertices[i])];
  const size_t nb = model.joints.size();
  head_rest_.resize(nb);
  tail_rest_.resize(nb);
  bvh_joint_.assign(nb, -1);
  alignment_.assign(nb, Eigen::Quaterniond::Identity());
  for (size_t b = 0; b < nb; ++b) {
    head_rest_[b] = model.joints[b].head.Apply(v);
    tail_rest_[b] = model.joints[b].tail.Apply(v);
    auto it = RetargetMap().find(model.joints[b].name);
    if (it == RetargetMap().end() || walk.clip == nullptr) continue;
    const int j = walk.clip->JointIndex(it->second);
    if (j < 0) continue;
    bvh_joint_[b] = j;
    const Eigen::Vector3d d_bvh = walk.clip->joints[static_cast<size_t>(j)].rest_direction;
    const Eigen::Vector3d d_rig = tail_rest_[b] - head_rest_[b];
    if (model.joints[b].parent >= 0 && d_bvh.norm() > 1e-6 && d_rig.norm() > 1e-6) {
      alignment_[b] = Eigen::Quaterniond::FromTwoVectors(d_rig, d_bvh);
    }
  }
  float min_y = 1e9f, max_y = -1e9f;
  for (const auto& p : rest_) {
    min_y = std::min(min_y, p.y());
    max_y = std::max(max_y, p.y());
  }
  height_m_ = max_y - min_y;
  rest_min_y_ = min_y;
  auto bone = [&](const char* name) { return model.JointIndex(name); };
  bones_.hips = bone("Hips");
  bones_.lower_back = bone("LowerBack");
  bones_.spine = bone("Spine");
  bones_.spine1 = bone("Spine1");
  bones_.neck = bone("Neck");
  bones_.neck1 = bone("Neck1");
  bones_.head = bone("Head");
  bones_.hip_joint = {bone("LHipJoint"), bone("RHipJoint")};
  bones_.up_leg = {bone("LeftUpLeg"), bone("RightUpLeg")};
  bones_.leg = {bone("LeftLeg"), bone("RightLeg")};
  bones_.foot = {bone("LeftFoot"), bone("RightFoot")};
  bones_.clavicle = {bone("LeftShoulder"), bone("RightShoulder")};
  bones_.arm = {bone("LeftArm"), bone("RightArm")};
  bones_.fore_arm = {bone("LeftForeArm"), bone("RightForeArm")};
  bones_.hand = {bone("LeftHand"), bone("RightHand")};
  if (HasActivityRig()) {
    ankle_mid_rest_ = 0.5 * (head_rest_[static_cast<size_t>(bones_.foot[0])] +
                             head_rest_[static_cast<size_t>(bones_.foot[1])]);
    CalibrateSit();
  }

  // Face keypoints on the rest mesh.
  const auto& rv = model.mesh_vertices;
  std::vector<int> compact(model.vertices.size(), -1);
  for (size_t i = 0; i < rv.size(); ++i) compact[static_cast<size_t>(rv[i])] = static_cast<int>(i);
  Eigen::Vector3d eye_centre[2];
  for (int e = 0; e < 2; ++e) {
    eye_centre[e] = Mean(v, model.eye_vertices[e]);
    int best = -1;
    for (int k : model.eye_vertices[e]) {
      if (best < 0 || v[static_cast<size_t>(k)].z() > v[static_cast<size_t>(best)].z()) best = k;
    }
    face_vertex_[1 + e] = best >= 0 ? compact[static_cast<size_t>(best)] : 0;
  }
  // helper-l-eye should be at +x (the body's left); swap if the file says otherwise.
  if (eye_centre[0].x() < eye_centre[1].x()) std::swap(face_vertex_[1], face_vertex_[2]);
  const double eye_y = 0.5 * (eye_centre[0].y() + eye_centre[1].y());
  const double eye_z = 0.5 * (eye_centre[0].z() + eye_centre[1].z());
  int nose = 0, ear_l = 0, ear_r = 0;
  float nose_z = -1e9f, ear_lx = -1e9f, ear_rx = 1e9f;
  for (size_t i = 0; i < rest_.size(); ++i) {
    const Eigen::Vector3f& p = rest_[i];
    if (p.y() > eye_y - 0.07 && p.y() < eye_y && std::abs(p.x()) < 0.02f && p.z() > nose_z) {
      nose_z = p.z();
      nose = static_cast<int>(i);
    }
    if (std::abs(p.y() - eye_y) < 0.02 && p.z() < eye_z - 0.06 && std::abs(p.x()) < 0.12f) {
      if (p.x() > ear_lx) {
        ear_lx = p.x();
        ear_l = static_cast<int>(i);
      }
      if (p.x() < ear_rx) {
        ear_rx = p.x();
        ear_r = static_cast<int>(i);
      }
    }
  }
  face_vertex_[0] = nose;
  face_vertex_[3] = ear_l;
  face_vertex_[4] = ear_r;

  // Appearance per triangle from the dominant bone and the rest height.
  const int hips = model.JointIndex("Hips");
  const double waist_y = head_rest_[static_cast<size_t>(std::max(hips, 0))].y() + 0.12;
  const double head_centre_z =
      head_rest_[static_cast<size_t>(std::max(model.JointIndex("Head"), 0))].z();
  std::mt19937_64 rng(0x5EED0000u + static_cast<std::uint64_t>(appearance.shirt.r) * 65536u +
                      appearance.shirt.g * 256u + appearance.shirt.b);
  std::uniform_real_distribution<float> noise(0.94f, 1.06f);
  triangle_albedo_.resize(model.triangles.size());
  for (size_t t = 0; t < model.triangles.size(); ++t) {
    const Eigen::Vector3i& tri = model.triangles[t];
    const Eigen::Vector3f c = (rest_[tri[0]] + rest_[tri[1]] + rest_[tri[2]]) / 3.0f;
    Rgb8 col = appearance.skin;
    if (model.triangle_is_eye[t]) {
      const bool left = c.x() > 0;
      const Eigen::Vector3d centre = eye_centre[left == (eye_centre[0].x() > 0) ? 0 : 1];
      col = (c.z() > centre.z() + 0.009) ? Rgb8{50, 35, 25} : Rgb8{235, 235, 230};
    } else {
      const std::string& bone =
          model.joints[static_cast<size_t>(model.influences[static_cast<size_t>(tri[0])].joint[0])]
              .name;
      auto is = [&](std::initializer_list<const char*> names) {
        for (const char* n : names) {
          if (bone == n) return true;
        }
        return false;
      };
      const auto bone_index = [&](const char* n) {
        return static_cast<size_t>(std::max(model.JointIndex(n), 0));
      };
      if (is({"Head", "Neck1"})) {
        const bool hair =
            c.y() > eye_y + 0.035 || (c.z() < head_centre_z - 0.02 && c.y() > eye_y - 0.08);
        col = hair ? appearance.hair : appearance.skin;
        if (!hair && std::abs(c.y() - (eye_y + 0.018)) < 0.005 && c.z() > eye_z - 0.01 &&
            std::abs(c.x()) > 0.01 && std::abs(c.x()) < 0.05) {
          col = appearance.hair;  // brows
        }
      } else if (is({"Neck"})) {
        col = appearance.skin;
      } else if (is({"Hips", "LowerBack", "Spine", "Spine1", "LeftShoulder", "RightShoulder"})) {
        col = c.y() < waist_y ? appearance.trousers : appearance.shirt;
        if (c.y() >= waist_y && appearance.striped &&
            static_cast<int>(std::floor(c.y() / 0.04)) % 2 == 0) {
          col = Rgb8{245, 245, 245};
        }
      } else if (is({"LeftArm", "RightArm"})) {
        const size_t b = bone_index(bone.c_str());
        const bool sleeve =
            appearance.long_sleeves || (c.cast<double>() - head_rest_[b]).norm() < 0.13;
        col = sleeve ? appearance.shirt : appearance.skin;
      } else if (is({"LeftForeArm", "RightForeArm"})) {
        col = appearance.long_sleeves ? appearance.shirt : appearance.skin;
      } else if (is({"LHipJoint", "RHipJoint", "LeftUpLeg", "RightUpLeg"})) {
        col = appearance.trousers;
      } else if (is({"LeftLeg", "RightLeg"})) {
        const size_t b = bone_index(bone.c_str());
        col = (appearance.shorts && c.y() < head_rest_[b].y() + 0.05) ? appearance.skin
                                                                      : appearance.trousers;
      } else if (is({"LeftFoot", "RightFoot", "LeftToeBase", "RightToeBase"})) {
        col = appearance.shoes;
      }
    }
    triangle_albedo_[t] = (ToLinear(col) * noise(rng)).cwiseMin(1.0f);
  }
}

void Person::WalkDeltas(double clip_time_s, std::vector<Eigen::Quaterniond>* delta_out,
                        Eigen::Vector3d* sway_out) const {
  const BodyModel& model = *model_;
  const size_t nb = model.joints.size();
  std::vector<Eigen::Quaterniond>& delta = *delta_out;
  delta.assign(nb, Eigen::Quaterniond::Identity());
  Eigen::Vector3d& sway = *sway_out;
  sway = Eigen::Vector3d::Zero();
  if (walk_.clip != nullptr && walk_.last > walk_.first) {
    const BvhClip& clip = *walk_.clip;
    const int len = walk_.last - walk_.first;
    long frame_offset = std::lround(clip_time_s / clip.frame_time_s) % len;
    if (frame_offset < 0) frame_offset += len;
    const int f = walk_.first + static_cast<int>(frame_offset);
    std::vector<Eigen::Quaterniond> rot;
    std::vector<Eigen::Vector3d> pos, pos0;
    clip.Pose(walk_.first, &rot, &pos0);
    clip.Pose(f, &rot, &pos);
    const Eigen::Vector3d travelled = walk_.heading_fix * (pos[0] - pos0[0]);
    sway = Eigen::Vector3d(travelled.x(), 0.0,
                           travelled.z() - walk_.speed_mps * frame_offset * clip.frame_time_s);
    sway = sway.cwiseMax(-0.15).cwiseMin(0.15);
    for (size_t b = 0; b < nb; ++b) {
      const int j = bvh_joint_[b];
      if (j >= 0) {
        delta[b] = walk_.heading_fix * rot[static_cast<size_t>(j)] * alignment_[b];
      } else if (model.joints[b].parent >= 0) {
        delta[b] = delta[static_cast<size_t>(model.joints[b].parent)];
      }
    }
  }
}

std::vector<Eigen::Vector3d> Person::ForwardKinematics(const std::vector<Eigen::Quaterniond>& delta,
                                                       const Eigen::Vector3d& root) const {
  const BodyModel& model = *model_;
  const size_t nb = model.joints.size();
  std::vector<Eigen::Vector3d> head(nb);
  for (size_t b = 0; b < nb; ++b) {
    const int p = model.joints[b].parent;
    head[b] = p < 0 ? head_rest_[b] + root
                    : head[static_cast<size_t>(p)] +
                          delta[static_cast<size_t>(p)] *
                              (head_rest_[b] - head_rest_[static_cast<size_t>(p)]);
  }
  return head;
}

void Person::Skin(const std::vector<Eigen::Quaterniond>& delta,
                  const std::vector<Eigen::Vector3d>& head, std::vector<Eigen::Vector3f>* posed_out,
                  float* min_y_out) const {
  const BodyModel& model = *model_;
  const size_t nb = model.joints.size();
  std::vector<Eigen::Matrix3f> rot_f(nb);
  std::vector<Eigen::Vector3f> trans_f(nb);
  for (size_t b = 0; b < nb; ++b) {
    const Eigen::Matrix3d r = delta[b].toRotationMatrix();
    rot_f[b] = r.cast<float>();
    trans_f[b] = (head[b] - r * head_rest_[b]).cast<float>();
  }
  // Skin in the OBJ frame.
  std::vector<Eigen::Vector3f>& posed = *posed_out;
  posed.resize(rest_.size());
  float min_y = 1e9f;
  for (size_t i = 0; i < rest_.size(); ++i) {
    const SkinInfluence& inf = model.influences[i];
    Eigen::Vector3f p = Eigen::Vector3f::Zero();
    for (int k = 0; k < 4; ++k) {
      if (inf.weight[k] == 0.0f) continue;
      const size_t b = static_cast<size_t>(inf.joint[k]);
      p += inf.weight[k] * (rot_f[b] * rest_[i] + trans_f[b]);
    }
    posed[i] = p;
    min_y = std::min(min_y, p.y());
  }
  *min_y_out = min_y;
}

void Person::Place(const std::vector<Eigen::Vector3f>& posed,
                   const std::vector<Eigen::Vector3d>& head,
                   const std::vector<Eigen::Quaterniond>& delta, const Eigen::Vector2d& position,
                   double yaw_rad, double offset_y, PosedBody* out) const {
  const BodyModel& model = *model_;
  // To the world: yaw about +z, feet on the floor.
  const Eigen::Matrix3d world_from_obj =
      Eigen::AngleAxisd(yaw_rad, Eigen::Vector3d::UnitZ()).toRotationMatrix() * ObjToWorld();
  const Eigen::Vector3d offset(position.x(), position.y(), offset_y);
  const Eigen::Matrix3f wf = world_from_obj.cast<float>();
  const Eigen::Vector3f of = offset.cast<float>();
  out->vertices.resize(posed.size());
  for (size_t i = 0; i < posed.size(); ++i) out->vertices[i] = wf * posed[i] + of;
  out->normals.assign(posed.size(), Eigen::Vector3f::Zero());
  for (const Eigen::Vector3i& t : model.triangles) {
    const Eigen::Vector3f n = (out->vertices[t[1]] - out->vertices[t[0]])
                                  .cross(out->vertices[t[2]] - out->vertices[t[0]]);
    for (int k = 0; k < 3; ++k) out->normals[t[k]] += n;
  }
  for (auto& n : out->normals) {
    const float len = n.norm();
    n = len > 0 ? Eigen::Vector3f(n / len) : Eigen::Vector3f::UnitZ();
  }
  auto to_world = [&](const Eigen::Vector3d& p_obj) {
    return Eigen::Vector3d(world_from_obj * p_obj + offset);
  };
  auto vertex = [&](int i) { return out->vertices[static_cast<size_t>(i)].cast<double>(); };
  std::array<Eigen::Vector3d, kSmpl24Count> smpl;
  for (int k = 0; k < kSmpl24Count; ++k) {
    const BodyModel::JointRef& ref = model.smpl24[static_cast<size_t>(k)];
    const size_t b = static_cast<size_t>(ref.joint);
    smpl[static_cast<size_t>(k)] =
        ref.tail ? to_world(head[b] + delta[b] * (tail_rest_[b] - head_rest_[b]))
                 : to_world(head[b]);
  }
  out->smpl24 = smpl;
  // COCO hips sit above the femoral heads (about 5 % of the height, as detectors place them).
  const Eigen::Vector3d hip_up =
      (delta[static_cast<size_t>(std::max(model.JointIndex("Hips"), 0))] *
       Eigen::Vector3d::UnitY());
  const Eigen::Vector3d hip_lift = world_from_obj * hip_up * (0.05 * height_m_);
  out->coco17 = {vertex(face_vertex_[0]),
                 vertex(face_vertex_[1]),
                 vertex(face_vertex_[2]),
                 vertex(face_vertex_[3]),
                 vertex(face_vertex_[4]),
                 smpl[16],
                 smpl[17],
                 smpl[18],
                 smpl[19],
                 smpl[20],
                 smpl[21],
                 smpl[1] + hip_lift,
                 smpl[2] + hip_lift,
                 smpl[4],
                 smpl[5],
                 smpl[7],
                 smpl[8]};
}

void Person::Pose(double clip_time_s, const Eigen::Vector2d& position, double yaw_rad,
                  PosedBody* out) const {
  std::vector<Eigen::Quaterniond> delta;
  Eigen::Vector3d sway;
  WalkDeltas(clip_time_s, &delta, &sway);
  const std::vector<Eigen::Vector3d> head = ForwardKinematics(delta, sway);
  std::vector<Eigen::Vector3f> posed;
  float min_y = 0.0f;
  Skin(delta, head, &posed, &min_y);
  Place(posed, head, delta, position, yaw_rad, -static_cast<double>(min_y), out);
}

// ---------------------------------------------------------------------------------------------
// Procedural poses. OBJ frame: x left, y up, z forward; the floor at rest_min_y_; the point
// between the feet at x = z = 0.

namespace {

// The rotation that takes the frame (a0, p0) to (a1, p1): a the bone direction, p the pole (the
// direction the bone's middle joint sticks out), each pole made orthogonal to its bone.
Eigen::Quaterniond FromFrames(const Eigen::Vector3d& a0, const Eigen::Vector3d& p0,
                              const Eigen::Vector3d& a1, const Eigen::Vector3d& p1) {
  const Eigen::Vector3d u0 = a0.normalized(), u1 = a1.normalized();
  Eigen::Vector3d v0 = p0 - p0.dot(u0) * u0, v1 = p1 - p1.dot(u1) * u1;
  if (v0.norm() < 1e-6 || v1.norm() < 1e-6) return Eigen::Quaterniond::FromTwoVectors(u0, u1);
  v0.normalize();
  v1.normalize();
  Eigen::Matrix3d m0, m1;
  m0 << u0, v0, u0.cross(v0);
  m1 << u1, v1, u1.cross(v1);
  return Eigen::Quaterniond(m1 * m0.transpose()).normalized();
}

// Two-bone inverse kinematics from `root` towards `target` with bone lengths l1, l2, the middle
// joint on the side of `pole`. Returns the middle and end joints; the end stops short of a target
// out of reach.
struct TwoBone {
  Eigen::Vector3d middle, end, pole;
};
TwoBone SolveTwoBone(const Eigen::Vector3d& root, const Eigen::Vector3d& target, double l1,
                     double l2, const Eigen::Vector3d& pole) {
  Eigen::Vector3d d = target - root;
  double dist = d.norm();
  const Eigen::Vector3d u = dist > 1e-9 ? Eigen::Vector3d(d / dist) : Eigen::Vector3d(0, -1, 0);
  dist = std::clamp(dist, std::abs(l1 - l2) + 1e-4, l1 + l2 - 1e-6);
  const double cos_a = std::clamp((l1 * l1 + dist * dist - l2 * l2) / (2 * l1 * dist), -1.0, 1.0);
  const double sin_a = std::sqrt(1 - cos_a * cos_a);
  Eigen::Vector3d v = pole - pole.dot(u) * u;
  if (v.norm() < 1e-9) v = u.unitOrthogonal();
  v.normalize();
  return {root + l1 * (cos_a * u + sin_a * v), root + dist * u, v};
}

// How far the seated buttocks sink into the seat's top (a cushion gives).
constexpr double kSeatSink_m = 0.025;

double SmoothStep(double x) {
  x = std::clamp(x, 0.0, 1.0);
  return x * x * (3 - 2 * x);
}

Eigen::Quaterniond Euler(double yaw, double pitch, double roll) {
  return Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitY()) *
         Eigen::AngleAxisd(pitch, Eigen::Vector3d::UnitX()) *
         Eigen::AngleAxisd(roll, Eigen::Vector3d::UnitZ());
}

}  // namespace

const char* ActivityKindName(ActivityKind kind) {
  switch (kind) {
    case ActivityKind::kStand:
      return "stand";
    case ActivityKind::kSit:
      return "sit";
    case ActivityKind::kBend:
      return "bend";
    case ActivityKind::kCrouch:
      return "crouch";
    case ActivityKind::kGesture:
      return "gesture";
  }
  return "stand";
}

const char* GestureName(Gesture gesture) {
  switch (gesture) {
    case Gesture::kWaveRight:
      return "wave_right";
    case Gesture::kWaveLeft:
      return "wave_left";
    case Gesture::kPointRight:
      return "point_right";
    case Gesture::kPointLeft:
      return "point_left";
    case Gesture::kArmsUp:
      return "arms_up";
    case Gesture::kLookAround:
      return "look_around";
  }
  return "wave_right";
}

/// The parameters of a procedural pose (OBJ frame), blended linearly between two poses.
struct Person::PoseParams {
  Eigen::Vector3d pelvis = Eigen::Vector3d::Zero();       // the root bone's head
  double pelvis_pitch = 0, pelvis_yaw = 0;                // rad; pitch > 0 tilts forward
  double spine_pitch = 0, spine_yaw = 0, spine_roll = 0;  // over LowerBack, Spine, Spine1
  double neck_pitch = 0, head_pitch = 0, head_yaw = 0;    // yaw > 0 turns left
  std::array<Eigen::Vector3d, 2> ankle, knee_pole, hand, elbow_pole;
  std::array<double, 2> clavicle_raise{0, 0};

  static PoseParams Lerp(const PoseParams& a, const PoseParams& b, double w) {
    auto mix = [w](const auto& x, const auto& y) { return (1 - w) * x + w * y; };
    PoseParams p;
    p.pelvis = mix(a.pelvis, b.pelvis);
    p.pelvis_pitch = mix(a.pelvis_pitch, b.pelvis_pitch);
    p.pelvis_yaw = mix(a.pelvis_yaw, b.pelvis_yaw);
    p.spine_pitch = mix(a.spine_pitch, b.spine_pitch);
    p.spine_yaw = mix(a.spine_yaw, b.spine_yaw);
    p.spine_roll = mix(a.spine_roll, b.spine_roll);
    p.neck_pitch = mix(a.neck_pitch, b.neck_pitch);
    p.head_pitch = mix(a.head_pitch, b.head_pitch);
    p.head_yaw = mix(a.head_yaw, b.head_yaw);
    for (int i = 0; i < 2; ++i) {
      p.ankle[i] = mix(a.ankle[i], b.ankle[i]);
      p.knee_pole[i] = mix(a.knee_pole[i], b.knee_pole[i]);
      p.hand[i] = mix(a.hand[i], b.hand[i]);
      p.elbow_pole[i] = mix(a.elbow_pole[i], b.elbow_pole[i]);
      p.clavicle_raise[i] = mix(a.clavicle_raise[i], b.clavicle_raise[i]);
    }
    return p;
  }
};

bool Person::HasActivityRig() const {
  const Bones& b = bones_;
  if (b.hips != 0 || b.lower_back < 0 || b.spine < 0 || b.spine1 < 0 || b.neck < 0 || b.neck1 < 0 ||
      b.head < 0)
    return false;
  for (int i = 0; i < 2; ++i) {
    if (b.hip_joint[i] < 0 || b.up_leg[i] < 0 || b.leg[i] < 0 || b.foot[i] < 0 ||
        b.clavicle[i] < 0 || b.arm[i] < 0 || b.fore_arm[i] < 0 || b.hand[i] < 0)
      return false;
  }
  return true;
}

void Person::ParamsToDeltas(const PoseParams& p, std::vector<Eigen::Quaterniond>* delta_out,
                            std::vector<Eigen::Vector3d>* head_out) const {
  const BodyModel& model = *model_;
  const Bones& r = bones_;
  const size_t nb = model.joints.size();
  std::vector<Eigen::Quaterniond>& delta = *delta_out;
  delta.assign(nb, Eigen::Quaterniond::Identity());
  std::vector<Eigen::Vector3d> head(nb);
  auto rest = [&](int b) { return head_rest_[static_cast<size_t>(b)]; };
  auto length = [&](int from, int to) { return (rest(to) - rest(from)).norm(); };
  for (size_t b = 0; b < nb; ++b) {
    const int parent = model.joints[b].parent;
    const int bi = static_cast<int>(b);
    head[b] = parent < 0 ? p.pelvis
                         : head[static_cast<size_t>(parent)] +
                               delta[static_cast<size_t>(parent)] *
                                   (head_rest_[b] - head_rest_[static_cast<size_t>(parent)]);
    const Eigen::Quaterniond follow =
        parent < 0 ? Eigen::Quaterniond::Identity() : delta[static_cast<size_t>(parent)];
    if (bi == r.hips) {
      delta[b] = Euler(p.pelvis_yaw, p.pelvis_pitch, 0.0);
    } else if (bi == r.lower_back || bi == r.spine || bi == r.spine1) {
      const double share = bi == r.lower_back ? 0.4 : bi == r.spine ? 0.35 : 0.25;
      delta[b] = follow * Euler(share * p.spine_yaw, share * p.spine_pitch, share * p.spine_roll);
    } else if (bi == r.neck || bi == r.neck1) {
      delta[b] = follow * Euler(0.0, 0.5 * p.neck_pitch, 0.0);
    } else if (bi == r.head) {
      delta[b] = follow * Euler(p.head_yaw, p.head_pitch, 0.0);
    } else if (bi == r.leg[0] || bi == r.leg[1] || bi == r.fore_arm[0] || bi == r.fore_arm[1]) {
      // Set with the thigh or the upper arm.
    } else if (bi == r.foot[0] || bi == r.foot[1]) {
      delta[b] = Eigen::Quaterniond::Identity();  // flat on the floor, as at rest
    } else {
      delta[b] = follow;
      for (int i = 0; i < 2; ++i) {
        const double side = i == 0 ? 1.0 : -1.0;  // the body's left is +x
        if (bi == r.clavicle[i]) {
          delta[b] =
              follow * Eigen::AngleAxisd(side * p.clavicle_raise[i], Eigen::Vector3d::UnitZ());
        } else if (bi == r.up_leg[i]) {
          const TwoBone ik = SolveTwoBone(head[b], p.ankle[i], length(r.up_leg[i], r.leg[i]),
                                          length(r.leg[i], r.foot[i]), p.knee_pole[i]);
          const Eigen::Vector3d pole0 = Eigen::Vector3d::UnitZ();  // knees point forward
          delta[b] =
              FromFrames(rest(r.leg[i]) - rest(r.up_leg[i]), pole0, ik.middle - head[b], ik.pole);
          delta[static_cast<size_t>(r.leg[i])] =
              FromFrames(rest(r.foot[i]) - rest(r.leg[i]), pole0, ik.end - ik.middle, ik.pole);
        } else if (bi == r.arm[i]) {
          const TwoBone ik = SolveTwoBone(head[b], p.hand[i], length(r.arm[i], r.fore_arm[i]),
                                          length(r.fore_arm[i], r.hand[i]), p.elbow_pole[i]);
          const Eigen::Vector3d pole0 = -Eigen::Vector3d::UnitZ();  // elbows point back
          delta[b] =
              FromFrames(rest(r.fore_arm[i]) - rest(r.arm[i]), pole0, ik.middle - head[b], ik.pole);
          delta[static_cast<size_t>(r.fore_arm[i])] =
              FromFrames(rest(r.hand[i]) - rest(r.fore_arm[i]), pole0, ik.end - ik.middle, ik.pole);
        }
      }
    }
  }
  if (head_out != nullptr) *head_out = std::move(head);
}

Person::PoseParams Person::StandParams(const ActivityPose& a) const {
  const Bones& r = bones_;
  const Eigen::Vector3d centre(ankle_mid_rest_.x(), 0.0, ankle_mid_rest_.z());
  auto wave = [&](double period_s, double offset) {
    return std::sin(2 * M_PI * a.time_s / period_s + a.phase + offset);
  };
  PoseParams p;
  p.pelvis = head_rest_[static_cast<size_t>(r.hips)] - centre;
  p.spine_yaw = 0.05 * wave(6.1, 0.0);
  p.spine_pitch = 0.02 * wave(4.3, 0.5);
  p.head_yaw = 0.3 * wave(7.3, 1.0);
  p.head_pitch = 0.05 * wave(5.1, 2.0);
  std::vector<Eigen::Quaterniond> delta;
  std::vector<Eigen::Vector3d> head;
  for (int i = 0; i < 2; ++i) {
    p.ankle[i] = head_rest_[static_cast<size_t>(r.foot[i])] - centre;
    p.knee_pole[i] = Eigen::Vector3d::UnitZ();
    p.hand[i] = Eigen::Vector3d::Zero();
    p.elbow_pole[i] = Eigen::Vector3d(i == 0 ? 0.3 : -0.3, 0.0, -1.0);
  }
  ParamsToDeltas(p, &delta, &head);
  for (int i = 0; i < 2; ++i) {
    const double side = i == 0 ? 1.0 : -1.0;
    const double reach =
        (head_rest_[static_cast<size_t>(r.hand[i])] -
         head_rest_[static_cast<size_t>(r.fore_arm[i])])
            .norm() +
        (head_rest_[static_cast<size_t>(r.fore_arm[i])] - head_rest_[static_cast<size_t>(r.arm[i])])
            .norm();
    p.hand[i] = head[static_cast<size_t>(r.arm[i])] +
                Eigen::Vector3d(side * 0.07, -0.95 * reach, 0.05 + 0.02 * wave(3.7, i));
  }
  return p;
}

Person::PoseParams Person::ActivityParams(const ActivityPose& a) const {
  const Bones& r = bones_;
  PoseParams p = StandParams(a);
  auto wave = [&](double period_s, double offset) {
    return std::sin(2 * M_PI * a.time_s / period_s + a.phase + offset);
  };
  auto rest = [&](int b) { return head_rest_[static_cast<size_t>(b)]; };
  std::array<double, 2> reach{};
  for (int i = 0; i < 2; ++i) {
    reach[i] = (rest(r.hand[i]) - rest(r.fore_arm[i])).norm() +
               (rest(r.fore_arm[i]) - rest(r.arm[i])).norm();
  }
  const double floor_y = rest_min_y_;
  std::vector<Eigen::Quaterniond> delta;
  std::vector<Eigen::Vector3d> head;
  auto shoulders = [&]() {
    ParamsToDeltas(p, &delta, &head);
    return std::array<Eigen::Vector3d, 2>{head[static_cast<size_t>(r.arm[0])],
                                          head[static_cast<size_t>(r.arm[1])]};
  };
  switch (a.kind) {
    case ActivityKind::kStand:
      break;
    case ActivityKind::kSit: {
      double knees_z = 0.0;
      p = SitParams(a.seat_height_m, &knees_z);
      p.spine_pitch = 0.15 + 0.05 * wave(5.3, 0.0);
      p.spine_yaw = 0.08 * wave(6.7, 1.0);
      p.head_yaw = 0.45 * wave(8.1, 2.0);
      p.head_pitch = 0.05 + 0.05 * wave(4.9, 3.0);
      shoulders();  // and the knees
      for (int i = 0; i < 2; ++i) {
        const double side = i == 0 ? 1.0 : -1.0;
        const Eigen::Vector3d knee = head[static_cast<size_t>(r.leg[i])];
        p.hand[i] = knee + Eigen::Vector3d(-side * 0.02, 0.11, -0.16 + 0.03 * wave(5.9, i));
        p.elbow_pole[i] = Eigen::Vector3d(side * 0.4, -0.2, -1.0);
      }
      // Now and then the right hand comes up, as in talking.
      const double talk = std::pow(std::max(0.0, wave(9.7, 4.0)), 2);
      p.hand[1] += talk * Eigen::Vector3d(-0.1, 0.22, 0.12);
      break;
    }
    case ActivityKind::kBend: {
      const double tilt = std::clamp(a.bend_rad, 0.0, 1.7);
      // Shares that give the pelvis-to-neck line the tilt.
      p.pelvis_pitch = 0.56 * tilt;
      p.spine_pitch = 0.69 * tilt;
      p.pelvis.z() -= 0.17 * std::sin(tilt);
      p.pelvis.y() -= 0.03 + 0.04 * std::sin(tilt);
      p.neck_pitch = -0.15 * tilt;
      p.head_pitch = -0.35 * tilt;
      p.head_yaw = 0.25 * wave(6.3, 1.0);
      const auto s = shoulders();
      for (int i = 0; i < 2; ++i) {
        const double side = i == 0 ? 1.0 : -1.0;
        if (a.reach) {
          p.hand[i] = Eigen::Vector3d(side * 0.13, floor_y + 0.1, 0.38 + 0.04 * wave(2.9, i));
        } else {
          p.hand[i] =
              s[i] + Eigen::Vector3d(side * 0.04, -0.93 * reach[i], 0.07 + 0.04 * wave(2.3, i));
        }
        p.elbow_pole[i] = Eigen::Vector3d(side * 0.4, 0.6, -1.0);
      }
      break;
    }
    case ActivityKind::kCrouch: {
      p.pelvis.y() = floor_y + std::clamp(a.crouch_height, 0.15, 0.5) * height_m_;
      p.pelvis.z() -= 0.17;
      p.pelvis_pitch = 0.3;
      p.spine_pitch = 0.35 + 0.04 * wave(4.1, 0.0);
      p.neck_pitch = -0.2;
      p.head_pitch = -0.45;
      p.head_yaw = 0.3 * wave(6.9, 1.0);
      for (int i = 0; i < 2; ++i) {
        const double side = i == 0 ? 1.0 : -1.0;
        p.ankle[i] += Eigen::Vector3d(side * 0.06, 0.0, 0.0);  // the feet a little apart
        p.knee_pole[i] = Eigen::Vector3d(side * 0.45, 0.2, 1.0);
      }
      shoulders();
      for (int i = 0; i < 2; ++i) {
        const double side = i == 0 ? 1.0 : -1.0;
        // The hands between the knees, busy with something on the floor.
        p.hand[i] = Eigen::Vector3d(side * 0.11, floor_y + 0.14 + 0.03 * wave(1.9, i),
                                    0.3 + 0.05 * wave(2.7, i));
        p.elbow_pole[i] = Eigen::Vector3d(side * 1.0, 0.2, -0.4);
      }
      break;
    }
    case ActivityKind::kGesture: {
      const auto s = shoulders();
      auto arm_up_wave = [&](int i) {
        const double side = i == 0 ? 1.0 : -1.0;
        p.clavicle_raise[i] = 0.25;
        p.hand[i] = s[i] + Eigen::Vector3d(side * (0.2 + 0.12 * wave(0.9, 0.0)), 0.42, 0.1);
        p.elbow_pole[i] = Eigen::Vector3d(side * 1.0, -0.6, 0.0);
      };
      auto point = [&](int i) {
        const double side = i == 0 ? 1.0 : -1.0;
        const double yaw = side * (0.5 + 0.15 * wave(3.1, 0.0));
        const Eigen::Vector3d dir =
            Eigen::Vector3d(std::sin(yaw), 0.15, std::cos(yaw)).normalized();
        p.hand[i] = s[i] + 0.97 * reach[i] * dir;
        p.elbow_pole[i] = Eigen::Vector3d(0.0, -1.0, 0.0);
        p.head_yaw = 0.8 * yaw;
        p.spine_yaw = 0.2 * yaw;
      };
      switch (a.gesture) {
        case Gesture::kWaveRight:
          arm_up_wave(1);
          break;
        case Gesture::kWaveLeft:
          arm_up_wave(0);
          break;
        case Gesture::kPointRight:
          point(1);
          break;
        case Gesture::kPointLeft:
          point(0);
          break;
        case Gesture::kArmsUp:
          for (int i = 0; i < 2; ++i) {
            const double side = i == 0 ? 1.0 : -1.0;
            p.clavicle_raise[i] = 0.3;
            p.hand[i] =
                s[i] + Eigen::Vector3d(side * (0.16 + 0.1 * wave(1.1, 0.0)), 0.92 * reach[i], 0.06);
            p.elbow_pole[i] = Eigen::Vector3d(side * 1.0, 0.0, 0.0);
          }
          break;
        case Gesture::kLookAround:
          p.head_yaw = 0.9 * wave(4.7, 0.0);
          p.spine_yaw = 0.3 * wave(4.7, 0.0);
          p.head_pitch = 0.1 * wave(3.3, 1.0);
          break;
      }
      break;
    }
  }
  return p;
}

Person::PoseParams Person::SitParams(double seat_height_m, double* knees_z) const {
  const Bones& r = bones_;
  auto rest = [&](int b) { return head_rest_[static_cast<size_t>(b)]; };
  PoseParams p = StandParams(ActivityPose{});
  p.spine_yaw = p.spine_pitch = p.head_yaw = p.head_pitch = 0.0;
  p.pelvis_pitch = -0.12;  // rolled back a little
  p.pelvis = Eigen::Vector3d(rest(r.hips).x() - ankle_mid_rest_.x(),
                             rest_min_y_ + seat_height_m + sit_clearance_m_ - kSeatSink_m, 0.0);
  const Eigen::Quaterniond pelvis_rotation = Euler(0.0, p.pelvis_pitch, 0.0);
  double ankle_z = 0.0, knee_z = 0.0;
  for (int i = 0; i < 2; ++i) {
    const double side = i == 0 ? 1.0 : -1.0;
    const Eigen::Vector3d hip = p.pelvis + pelvis_rotation * (rest(r.up_leg[i]) - rest(r.hips));
    const double l1 = (rest(r.leg[i]) - rest(r.up_leg[i])).norm();
    const double l2 = (rest(r.foot[i]) - rest(r.leg[i])).norm();
    const double ankle_y = rest(r.foot[i]).y();
    // The thigh as level as the seat allows, the shin a little forward of vertical.
    const double ahead = 0.1;
    const double pitch = std::asin(
        std::clamp((ankle_y + std::sqrt(l2 * l2 - ahead * ahead) - hip.y()) / l1, -0.3, 0.45));
    const Eigen::Vector3d knee =
        hip + l1 * Eigen::Vector3d(side * 0.08, std::sin(pitch), std::cos(pitch)).normalized();
    const double drop = knee.y() - ankle_y;
    const Eigen::Vector3d ankle =
        drop >= l2 ? Eigen::Vector3d(knee - Eigen::Vector3d(0, l2, 0))
                   : Eigen::Vector3d(knee + Eigen::Vector3d(side * 0.02, -drop,
                                                            std::sqrt(l2 * l2 - drop * drop)));
    p.ankle[i] = ankle;
    p.knee_pole[i] = knee - 0.5 * (hip + ankle);
    ankle_z += 0.5 * ankle.z();
    knee_z += 0.5 * knee.z();
  }
  // The point between the feet at the origin.
  p.pelvis.z() -= ankle_z;
  for (int i = 0; i < 2; ++i) p.ankle[i].z() -= ankle_z;
  *knees_z = knee_z - ankle_z;
  return p;
}

void Person::CalibrateSit() {
  const BodyModel& model = *model_;
  // How far the seated pelvis is above the underside of the buttocks and thighs.
  double knees_z = 0.0;
  const PoseParams sit = SitParams(0.45, &knees_z);
  std::vector<Eigen::Quaterniond> delta;
  std::vector<Eigen::Vector3d> head;
  ParamsToDeltas(sit, &delta, &head);
  std::vector<Eigen::Vector3f> posed;
  float lowest_any = 0.0f;
  Skin(delta, head, &posed, &lowest_any);
  double lowest = 1e9;
  for (size_t i = 0; i < posed.size(); ++i) {
    const int j = model.influences[i].joint[0];
    const bool seat_part = j == bones_.hips || j == bones_.hip_joint[0] ||
                           j == bones_.hip_joint[1] || j == bones_.up_leg[0] ||
                           j == bones_.up_leg[1];
    // The buttocks: around and behind the pelvis (the thighs may slope down to the knees).
    if (seat_part && posed[i].z() < sit.pelvis.z() + 0.1) {
      lowest = std::min(lowest, double{posed[i].y()});
    }
  }
  if (lowest < 1e8) sit_clearance_m_ = sit.pelvis.y() - lowest;
}

SitLayout Person::SitLayoutFor(double seat_height_m) const {
  SitLayout layout;
  if (!HasActivityRig()) return layout;
  double knees_z = 0.0;
  const PoseParams p = SitParams(seat_height_m, &knees_z);
  layout.stance_ahead_m = -p.pelvis.z();
  layout.edge_ahead_m = knees_z - p.pelvis.z() - 0.08;  // the calves' thickness behind the knees
  return layout;
}

void Person::Pose(double clip_time_s, const Eigen::Vector2d& position, double yaw_rad,
                  const ActivityPose& activity, PosedBody* out) const {
  const double walk_weight = std::clamp(activity.walk_weight, 0.0, 1.0);
  if (walk_weight >= 1.0 || !HasActivityRig()) {
    Pose(clip_time_s, position, yaw_rad, out);
    return;
  }
  const Bones& r = bones_;
  const double w = SmoothStep(activity.weight);
  PoseParams p = PoseParams::Lerp(StandParams(activity), ActivityParams(activity), w);
  if (activity.kind == ActivityKind::kSit || activity.kind == ActivityKind::kCrouch) {
    // People lean forward to sit down, to stand up, to crouch.
    const double lean = std::sin(M_PI * w);
    p.spine_pitch += 0.35 * lean;
    p.pelvis_pitch += 0.2 * lean;
  }
  std::vector<Eigen::Quaterniond> delta;
  ParamsToDeltas(p, &delta);
  Eigen::Vector3d root = p.pelvis - head_rest_[static_cast<size_t>(r.hips)];
  std::vector<Eigen::Vector3d> head;
  if (walk_weight > 0.0) {
    std::vector<Eigen::Quaterniond> walk_delta;
    Eigen::Vector3d sway;
    WalkDeltas(clip_time_s, &walk_delta, &sway);
    for (size_t b = 0; b < delta.size(); ++b) {
      delta[b] = walk_delta[b].slerp(1.0 - walk_weight, delta[b]);
    }
    root = walk_weight * sway + (1.0 - walk_weight) * root;
    head = ForwardKinematics(delta, root);
    // Keep the point between the feet where the blend of the two poses puts it.
    const std::vector<Eigen::Vector3d> walk_head = ForwardKinematics(walk_delta, sway);
    auto feet = [&](const std::vector<Eigen::Vector3d>& h) {
      return Eigen::Vector3d(
          0.5 * (h[static_cast<size_t>(r.foot[0])] + h[static_cast<size_t>(r.foot[1])]));
    };
    const Eigen::Vector3d want =
        walk_weight * feet(walk_head) + (1.0 - walk_weight) * 0.5 * (p.ankle[0] + p.ankle[1]);
    Eigen::Vector3d shift = want - feet(head);
    shift.y() = 0.0;
    for (auto& h : head) h += shift;
  } else {
    head = ForwardKinematics(delta, root);
  }
  std::vector<Eigen::Vector3f> posed;
  float min_y = 0.0f;
  Skin(delta, head, &posed, &min_y);
  // The procedural poses keep the soles at their rest height (above it on a high seat); a blend
  // with the walking clip stands on its lowest point, as the clip does.
  const double floor_y = walk_weight > 0.0 ? static_cast<double>(min_y) : rest_min_y_;
  Place(posed, head, delta, position, yaw_rad, -floor_y, out);
}

}  // namespace hybridmap::sim
