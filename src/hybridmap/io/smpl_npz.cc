// LoadSmplNpz: an SMPL model file (.npz) as a BodyModel.
#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <utility>

#include "hybridmap/io/body_model.h"
#include "hybridmap/io/npz.h"

namespace hybridmap {
namespace {

constexpr int kJoints = BodyModel::kSmpl24Joints;
constexpr std::array<const char*, kJoints> kSmplJointNames = {
    "pelvis",     "left_hip",    "right_hip",    "spine1",      "left_knee",     "right_knee",
    "spine2",     "left_ankle",  "right_ankle",  "spine3",      "left_foot",     "right_foot",
    "neck",       "left_collar", "right_collar", "head",        "left_shoulder", "right_shoulder",
    "left_elbow", "right_elbow", "left_wrist",   "right_wrist", "left_hand",     "right_hand"};

// Adds `scale` times regressor `r` to `out`.
void Accumulate(const VertexRegressor& r, double scale, std::vector<double>* dense) {
  for (size_t k = 0; k < r.vertices.size(); ++k)
    (*dense)[static_cast<size_t>(r.vertices[k])] += scale * r.weights[k];
}

VertexRegressor Sparse(const std::vector<double>& dense) {
  VertexRegressor r;
  for (size_t i = 0; i < dense.size(); ++i) {
    if (dense[i] != 0.0) {
      r.vertices.push_back(static_cast<int>(i));
      r.weights.push_back(dense[i]);
    }
  }
  return r;
}

}  // namespace

StatusOr<BodyModel> LoadSmplNpz(const std::filesystem::path& path) {
  HM_ASSIGN_OR_RETURN(const NpzFile npz, NpzFile::Open(path));
  auto name = [&](const char* key) { return fmt::format("'{}' key '{}'", path.string(), key); };
  // An array with `rank` dimensions; -1 in `dims` matches any extent.
  auto read = [&](const char* key, std::vector<int64_t> dims) -> StatusOr<NpyArray> {
    HM_ASSIGN_OR_RETURN(NpyArray a, npz.Read(key));
    bool ok = a.shape.size() == dims.size();
    for (size_t i = 0; ok && i < dims.size(); ++i) ok = dims[i] < 0 || a.shape[i] == dims[i];
    if (!ok) {
      std::string want, got;
      for (int64_t d : dims) want += (want.empty() ? "" : ", ") + (d < 0 ? "n" : std::to_string(d));
      for (int64_t d : a.shape) got += (got.empty() ? "" : ", ") + std::to_string(d);
      return DataLossError(name(key) + ": shape (" + got + "), expected (" + want + ")");
    }
    for (double v : a.data) {
      if (!std::isfinite(v)) return DataLossError(name(key) + ": holds a non-finite value");
    }
    return a;
  };
  HM_ASSIGN_OR_RETURN(const NpyArray v_template, read("v_template", {-1, 3}));
  const int64_t n = v_template.shape[0];
  if (n < 3) return DataLossError(name("v_template") + ": fewer than 3 vertices");
  HM_ASSIGN_OR_RETURN(const NpyArray shapedirs, read("shapedirs", {n, 3, -1}));
  HM_ASSIGN_OR_RETURN(const NpyArray regressor, read("J_regressor", {kJoints, n}));
  HM_ASSIGN_OR_RETURN(const NpyArray weights, read("weights", {n, kJoints}));
  HM_ASSIGN_OR_RETURN(const NpyArray kintree, read("kintree_table", {2, kJoints}));
  HM_ASSIGN_OR_RETURN(const NpyArray faces, read("f", {-1, 3}));

  BodyModel model;
  model.kind = BodyModelKind::kSmpl;
  model.source = path.string();
  model.vertices.resize(static_cast<size_t>(n));
  model.mesh_vertices.resize(static_cast<size_t>(n));
  for (int64_t i = 0; i < n; ++i) {
    model.vertices[static_cast<size_t>(i)] =
        Eigen::Vector3f(static_cast<float>(v_template.data[static_cast<size_t>(3 * i)]),
                        static_cast<float>(v_template.data[static_cast<size_t>(3 * i + 1)]),
                        static_cast<float>(v_template.data[static_cast<size_t>(3 * i + 2)]));
    model.mesh_vertices[static_cast<size_t>(i)] = static_cast<int>(i);
  }
  for (int64_t t = 0; t < faces.shape[0]; ++t) {
    Eigen::Vector3i tri;
    for (int k = 0; k < 3; ++k) {
      const double v = faces.data[static_cast<size_t>(3 * t + k)];
      if (v < 0 || v >= static_cast<double>(n) || v != std::floor(v)) {
        return DataLossError(
            fmt::format("{}: face {} has vertex {} (the model has {})", name("f"), t, v, n));
      }
      tri[k] = static_cast<int>(v);
    }
    model.triangles.push_back(tri);
  }
  // Joint tree: kintree_table[0] holds the parents (the root's is -1 or 2^32 - 1).
  std::vector<std::vector<int>> children(kJoints);
  for (int j = 0; j < kJoints; ++j) {
    const double p = kintree.data[static_cast<size_t>(j)];
    const double id = kintree.data[static_cast<size_t>(kJoints + j)];
    if (id != j) {
      return DataLossError(fmt::format("{}: column {} names joint {} (joints must be in order)",
                                       name("kintree_table"), j, id));
    }
    BodyJoint joint;
    joint.name = kSmplJointNames[static_cast<size_t>(j)];
    if (j == 0) {
      if (!(p < 0 || p >= kJoints)) {
        return DataLossError(name("kintree_table") + ": joint 0 (the root) has a parent");
      }
    } else {
      if (!(p >= 0 && p < j) || p != std::floor(p)) {
        return DataLossError(fmt::format("{}: joint {} has parent {} (parents must come first)",
                                         name("kintree_table"), j, p));
      }
      joint.parent = static_cast<int>(p);
      children[static_cast<size_t>(joint.parent)].push_back(j);
    }
    std::vector<double> row(regressor.data.begin() + j * n, regressor.data.begin() + (j + 1) * n);
    joint.head = Sparse(row);
    if (joint.head.vertices.empty())
      return DataLossError(fmt::format("{}: row {} is all zeros", name("J_regressor"), j));
    model.joints.push_back(std::move(joint));
  }
  // Tails: the main child (spine1 for the pelvis, the neck for spine3), for leaves the joint
  // extended by half its parent bone.
  for (int j = 0; j < kJoints; ++j) {
    BodyJoint& joint = model.joints[static_cast<size_t>(j)];
    const auto& c = children[static_cast<size_t>(j)];
    std::vector<double> dense(static_cast<size_t>(n), 0.0);
    if (!c.empty()) {
      int child = c[0];
      for (int k : c) {
        if (k == 3 || k == 12) child = k;
      }
      Accumulate(model.joints[static_cast<size_t>(child)].head, 1.0, &dense);
    } else {
      Accumulate(joint.head, 1.5, &dense);
      Accumulate(model.joints[static_cast<size_t>(joint.parent)].head, -0.5, &dense);
    }
    joint.tail = Sparse(dense);
  }
  for (BodyJoint& joint : model.joints) {
    joint.head_rest = joint.head.Apply(model.vertices);
    joint.tail_rest = joint.tail.Apply(model.vertices);
  }
  for (int k = 0; k < kJoints; ++k) model.smpl24[static_cast<size_t>(k)] = {k, false};
  // Skinning: the 4 largest weights per vertex, normalised.
  model.influences.resize(static_cast<size_t>(n));
  for (int64_t i = 0; i < n; ++i) {
    std::vector<std::pair<double, int>> list;
    for (int j = 0; j < kJoints; ++j) {
      const double w = weights.data[static_cast<size_t>(i * kJoints + j)];
      if (w < 0) {
        return DataLossError(
            fmt::format("{}: vertex {} has weight {} (negative)", name("weights"), i, w));
      }
      if (w > 0) list.push_back({w, j});
    }
    std::sort(list.begin(), list.end(), [](const auto& a, const auto& b) {
      return a.first != b.first ? a.first > b.first : a.second < b.second;
    });
    double sum = 0;
    for (size_t k = 0; k < 4 && k < list.size(); ++k) sum += list[k].first;
    if (sum <= 0) {
      return DataLossError(fmt::format("{}: vertex {} has no weight", name("weights"), i));
    }
    SkinInfluence& inf = model.influences[static_cast<size_t>(i)];
    for (size_t k = 0; k < 4 && k < list.size(); ++k) {
      inf.joint[k] = list[k].second;
      inf.weight[k] = static_cast<float>(list[k].first / sum);
    }
  }
  // Shape directions: beta_b moves vertex i by shapedirs[i, :, b].
  const int64_t betas = shapedirs.shape[2];
  for (int64_t b = 0; b < betas; ++b) {
    ShapeDirection s;
    s.name = "beta" + std::to_string(b);
    s.index.resize(static_cast<size_t>(n));
    s.offset.resize(static_cast<size_t>(n));
    for (int64_t i = 0; i < n; ++i) {
      s.index[static_cast<size_t>(i)] = static_cast<int>(i);
      for (int k = 0; k < 3; ++k) {
        s.offset[static_cast<size_t>(i)][k] =
            static_cast<float>(shapedirs.data[static_cast<size_t>((i * 3 + k) * betas + b)]);
      }
    }
    model.shapes.push_back(std::move(s));
  }
  return model;
}

}  // namespace hybridmap
