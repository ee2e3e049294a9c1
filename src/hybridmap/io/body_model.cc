#include "hybridmap/io/body_model.h"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <map>
#include <sstream>
#include <utility>

#include "hybridmap/io/json_io.h"

namespace hybridmap {
namespace {

namespace fs = std::filesystem;

// OBJ decimetres to metres.
constexpr float kObjScale = 0.1f;

StatusOr<ShapeDirection> ReadTarget(const fs::path& path) {
  std::ifstream in(path);
  if (!in) return NotFoundError("cannot open shape target '" + path.string() + "'");
  ShapeDirection t;
  t.name = path.stem().string();
  std::string line;
  int line_no = 0;
  while (std::getline(in, line)) {
    ++line_no;
    if (line.empty() || line[0] == '#') continue;
    std::istringstream s(line);
    int i;
    float x, y, z;
    if (!(s >> i >> x >> y >> z)) {
      return DataLossError("shape target '" + path.string() + "' line " + std::to_string(line_no) +
                           " is not 'index dx dy dz'");
    }
    t.index.push_back(i);
    t.offset.emplace_back(x * kObjScale, y * kObjScale, z * kObjScale);
  }
  return t;
}

// The cmu_mb bone at each SMPL-24 joint (heads; the hands are the tails of the hand bones).
constexpr std::array<std::pair<const char*, bool>, BodyModel::kSmpl24Joints> kMpfb2Smpl24 = {{
    {"Hips", false},        {"LeftUpLeg", false},    {"RightUpLeg", false},
    {"LowerBack", false},   {"LeftLeg", false},      {"RightLeg", false},
    {"Spine", false},       {"LeftFoot", false},     {"RightFoot", false},
    {"Spine1", false},      {"LeftToeBase", false},  {"RightToeBase", false},
    {"Neck", false},        {"LeftShoulder", false}, {"RightShoulder", false},
    {"Head", false},        {"LeftArm", false},      {"RightArm", false},
    {"LeftForeArm", false}, {"RightForeArm", false}, {"LeftHand", false},
    {"RightHand", false},   {"LeftHand", true},      {"RightHand", true},
}};

}  // namespace

Eigen::Vector3d VertexRegressor::Apply(const std::vector<Eigen::Vector3f>& v) const {
  Eigen::Vector3d s = Eigen::Vector3d::Zero();
  if (weights.empty()) {
    for (int i : vertices) s += v[static_cast<size_t>(i)].cast<double>();
    return vertices.empty() ? s : s / static_cast<double>(vertices.size());
  }
  for (size_t k = 0; k < vertices.size(); ++k)
    s += weights[k] * v[static_cast<size_t>(vertices[k])].cast<double>();
  return s;
}

int BodyModel::JointIndex(const std::string& name) const {
  for (size_t i = 0; i < joints.size(); ++i) {
    if (joints[i].name == name) return static_cast<int>(i);
  }
  return -1;
}

int BodyModel::ShapeIndex(const std::string& name) const {
  for (size_t i = 0; i < shapes.size(); ++i) {
    if (shapes[i].name == name) return static_cast<int>(i);
  }
  return -1;
}

StatusOr<BodyModel> LoadMpfb2BodyModel(const fs::path& dir) {
  BodyModel model;
  model.kind = BodyModelKind::kMpfb2;
  model.source = dir.string();
  // Mesh.
  const fs::path obj_path = dir / "base.obj";
  std::ifstream obj(obj_path);
  if (!obj) return NotFoundError("cannot open body mesh '" + obj_path.string() + "'");
  std::map<std::string, std::vector<int>> group_vertices;
  std::vector<std::array<int, 4>> quads;  // -1 in [3] for a triangle
  std::vector<int> quad_group;            // 0 body, 1 left eye, 2 right eye, -1 other
  std::string line, group;
  int line_no = 0;
  while (std::getline(obj, line)) {
    ++line_no;
    if (line.size() < 2) continue;
    if (line[0] == 'v' && line[1] == ' ') {
      std::istringstream s(line.substr(2));
      float x, y, z;
      if (!(s >> x >> y >> z)) {
        return DataLossError("'" + obj_path.string() + "' line " + std::to_string(line_no) +
                             ": bad vertex");
      }
      model.vertices.emplace_back(x * kObjScale, y * kObjScale, z * kObjScale);
    } else if (line[0] == 'g' && line[1] == ' ') {
      group = line.substr(2);
    } else if (line[0] == 'f' && line[1] == ' ') {
      std::istringstream s(line.substr(2));
      std::string item;
      std::array<int, 4> f{-1, -1, -1, -1};
      int n = 0;
      while (s >> item && n < 4) {
        const int v = std::atoi(item.c_str()) - 1;
        if (v < 0 || v >= static_cast<int>(model.vertices.size())) {
          return DataLossError("'" + obj_path.string() + "' line " + std::to_string(line_no) +
                               ": face vertex out of range");
        }
        f[static_cast<size_t>(n++)] = v;
      }
      if (n < 3) continue;
      for (int k = 0; k < n; ++k) group_vertices[group].push_back(f[static_cast<size_t>(k)]);
      const int g = group == "body"           ? 0
                    : group == "helper-l-eye" ? 1
                    : group == "helper-r-eye" ? 2
                                              : -1;
      if (g >= 0) {
        quads.push_back(f);
        quad_group.push_back(g);
      }
    }
  }
  if (quads.empty()) return DataLossError("'" + obj_path.string() + "' has no 'body' group");
  std::vector<int> compact(model.vertices.size(), -1);
  auto use = [&](int v) {
    if (compact[static_cast<size_t>(v)] < 0) {
      compact[static_cast<size_t>(v)] = static_cast<int>(model.mesh_vertices.size());
      model.mesh_vertices.push_back(v);
    }
    return compact[static_cast<size_t>(v)];
  };
  for (size_t q = 0; q < quads.size(); ++q) {
    const auto& f = quads[q];
    const int a = use(f[0]), b = use(f[1]), c = use(f[2]);
    model.triangles.emplace_back(a, b, c);
    model.triangle_is_eye.push_back(quad_group[q] != 0);
    if (f[3] >= 0) {
      model.triangles.emplace_back(a, c, use(f[3]));
      model.triangle_is_eye.push_back(quad_group[q] != 0);
    }
    if (quad_group[q] > 0) {
      for (int v : f) {
        if (v >= 0) model.eye_vertices[quad_group[q] - 1].push_back(v);
      }
    }
  }
  for (auto& e : model.eye_vertices) {
    std::sort(e.begin(), e.end());
    e.erase(std::unique(e.begin(), e.end()), e.end());
  }

  // Rig.
  const fs::path rig_path = dir / "rig.cmu_mb.json";
  HM_ASSIGN_OR_RETURN(const nlohmann::json rig, ReadJsonFile(rig_path));
  const std::string rig_name = std::string("'").append(rig_path.string()).append("'");
  auto joint_vertices = [&](const nlohmann::json& j, const std::string& bone,
                            std::vector<int>* out) -> Status {
    const std::string strategy = j.value("strategy", "");
    if (strategy == "CUBE") {
      const std::string cube = j.value("cube_name", "");
      auto it = group_vertices.find(cube);
      if (it == group_vertices.end()) {
        return DataLossError(rig_name + " bone '" + bone + "': cube '" + cube +
                             "' is not a group of base.obj");
      }
      *out = it->second;
      std::sort(out->begin(), out->end());
      out->erase(std::unique(out->begin(), out->end()), out->end());
    } else if (strategy == "MEAN") {
      for (const auto& v : j.at("vertex_indices")) {
        const int i = v.get<int>();
        if (i < 0 || i >= static_cast<int>(model.vertices.size())) {
          return DataLossError(rig_name + " bone '" + bone + "': vertex " + std::to_string(i) +
                               " is not in base.obj");
        }
        out->push_back(i);
      }
    } else {
      return DataLossError(rig_name + " bone '" + bone + "': unknown strategy '" + strategy + "'");
    }
    return Status::Ok();
  };
  // Order bones parents first (std::map iteration is by name: deterministic).
  std::map<std::string, std::string> parent_of;
  try {
    for (const auto& [name, bone] : rig.items())
      parent_of[name] = bone.at("parent").get<std::string>();
  } catch (const nlohmann::json::exception& e) {
    return DataLossError(rig_name + ": " + e.what());
  }
  while (model.joints.size() < parent_of.size()) {
    const size_t before = model.joints.size();
    for (const auto& [name, parent] : parent_of) {
      if (model.JointIndex(name) >= 0) continue;
      const int p = parent.empty() ? -1 : model.JointIndex(parent);
      if (!parent.empty() && p < 0) continue;
      BodyJoint b;
      b.name = name;
      b.parent = p;
      try {
        HM_RETURN_IF_ERROR(joint_vertices(rig.at(name).at("head"), name, &b.head.vertices));
        HM_RETURN_IF_ERROR(joint_vertices(rig.at(name).at("tail"), name, &b.tail.vertices));
      } catch (const nlohmann::json::exception& e) {
        return DataLossError(rig_name + " bone '" + name + "': " + e.what());
      }
      b.head_rest = b.head.Apply(model.vertices);
      b.tail_rest = b.tail.Apply(model.vertices);
      model.joints.push_back(std::move(b));
    }
    if (model.joints.size() == before) {
      return DataLossError(rig_name + ": bone parents form a cycle or are missing");
    }
  }
  if (model.joints.empty() || model.joints[0].parent != -1) {
    return DataLossError(rig_name + ": no root bone");
  }
  for (int k = 0; k < BodyModel::kSmpl24Joints; ++k) {
    const auto& [bone, tail] = kMpfb2Smpl24[static_cast<size_t>(k)];
    model.smpl24[static_cast<size_t>(k)] = {model.JointIndex(bone), tail};
    if (model.smpl24[static_cast<size_t>(k)].joint < 0)
      return DataLossError(rig_name + ": no bone '" + bone + "' (the cmu_mb rig has one)");
  }

  // Weights: the 4 largest per render vertex, normalised.
  const fs::path weights_path = dir / "weights.cmu_mb.json";
  HM_ASSIGN_OR_RETURN(const nlohmann::json weights_json, ReadJsonFile(weights_path));
  std::vector<std::vector<std::pair<float, int>>> per_vertex(model.mesh_vertices.size());
  try {
    for (const auto& [name, list] : weights_json.at("weights").items()) {
      const int b = model.JointIndex(name);
      if (b < 0) {
        return DataLossError("'" + weights_path.string() + "': bone '" + name +
                             "' is not in the rig");
      }
      for (const auto& pair : list) {
        const int v = pair.at(0).get<int>();
        if (v < 0 || v >= static_cast<int>(compact.size())) continue;
        const int c = compact[static_cast<size_t>(v)];
        if (c >= 0) per_vertex[static_cast<size_t>(c)].push_back({pair.at(1).get<float>(), b});
      }
    }
  } catch (const nlohmann::json::exception& e) {
    return DataLossError("'" + weights_path.string() + "': " + e.what());
  }
  const int head_bone = model.JointIndex("Head");
  model.influences.resize(model.mesh_vertices.size());
  for (size_t v = 0; v < per_vertex.size(); ++v) {
    auto& list = per_vertex[v];
    std::sort(list.begin(), list.end(), [](const auto& a, const auto& b) {
      return a.first != b.first ? a.first > b.first : a.second < b.second;
    });
    SkinInfluence& inf = model.influences[v];
    float sum = 0.0f;
    for (size_t k = 0; k < 4 && k < list.size(); ++k) sum += list[k].first;
    if (list.empty() || sum <= 0.0f) {
      inf.joint[0] = std::max(head_bone, 0);
      inf.weight[0] = 1.0f;
      continue;
    }
    for (size_t k = 0; k < 4 && k < list.size(); ++k) {
      inf.joint[k] = list[k].second;
      inf.weight[k] = list[k].first / sum;
    }
  }

  // Macro shape targets.
  for (const char* name : {"universal-female-young-averagemuscle-maxweight",
                           "universal-female-young-averagemuscle-minweight",
                           "universal-male-young-averagemuscle-maxweight",
                           "universal-male-young-averagemuscle-minweight",
                           "male-young-averagemuscle-averageweight-maxheight",
                           "male-young-averagemuscle-averageweight-minheight"}) {
    HM_ASSIGN_OR_RETURN(ShapeDirection t,
                        ReadTarget(dir / "targets" / (std::string(name) + ".target")));
    for (int i : t.index) {
      if (i < 0 || i >= static_cast<int>(model.vertices.size())) {
        return DataLossError("shape target '" + (dir / "targets" / name).string() +
                             ".target': vertex " + std::to_string(i) + " is not in base.obj");
      }
    }
    model.shapes.push_back(std::move(t));
  }
  return model;
}

StatusOr<BodyModel> LoadBodyModel(const fs::path& path) {
  if (path.extension() == ".npz") return LoadSmplNpz(path);
  return LoadMpfb2BodyModel(path);
}

}  // namespace hybridmap
