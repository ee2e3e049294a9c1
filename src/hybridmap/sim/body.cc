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

void Person::Pose(double clip_time_s, const Eigen::Vector2d& position, double yaw_rad,
                  PosedBody* out) const {
  const BodyModel& model = *model_;
  const size_t nb = model.joints.size();
  std::vector<Eigen::Quaterniond> delta(nb, Eigen::Quaterniond::Identity());
  std::vector<Eigen::Vector3d> head(nb);
  Eigen::Vector3d sway = Eigen::Vector3d::Zero();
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
  for (size_t b = 0; b < nb; ++b) {
    const int p = model.joints[b].parent;
    head[b] = p < 0 ? head_rest_[b] + sway
                    : head[static_cast<size_t>(p)] +
                          delta[static_cast<size_t>(p)] *
                              (head_rest_[b] - head_rest_[static_cast<size_t>(p)]);
  }
  std::vector<Eigen::Matrix3f> rot_f(nb);
  std::vector<Eigen::Vector3f> trans_f(nb);
  for (size_t b = 0; b < nb; ++b) {
    const Eigen::Matrix3d r = delta[b].toRotationMatrix();
    rot_f[b] = r.cast<float>();
    trans_f[b] = (head[b] - r * head_rest_[b]).cast<float>();
  }
  // Skin in the OBJ frame.
  std::vector<Eigen::Vector3f> posed(rest_.size());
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
  // To the world: yaw about +z, feet on the floor.
  const Eigen::Matrix3d world_from_obj =
      Eigen::AngleAxisd(yaw_rad, Eigen::Vector3d::UnitZ()).toRotationMatrix() * ObjToWorld();
  const Eigen::Vector3d offset(position.x(), position.y(), -static_cast<double>(min_y));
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

}  // namespace hybridmap::sim
