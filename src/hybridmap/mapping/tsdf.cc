#include "hybridmap/mapping/tsdf.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>

#include "hybridmap/core/log.h"
#include "hybridmap/io/gltf.h"
#include "hybridmap/io/ply.h"
#include "hybridmap/mapping/marching_cubes.h"

namespace hybridmap {

Status TsdfOptions::Validate() const {
  if (!(voxel_size_m > 0.001 && voxel_size_m <= 1.0)) {
    return InvalidArgumentError(
        fmt::format("tsdf.voxel_size_m = {} must be in (0.001, 1] m", voxel_size_m));
  }
  if (!(truncation_voxels >= 1.0 && truncation_voxels <= 100.0)) {
    return InvalidArgumentError(
        fmt::format("tsdf.truncation_voxels = {} must be in [1, 100]", truncation_voxels));
  }
  if (!(min_depth_m >= 0 && max_depth_m > min_depth_m)) {
    return InvalidArgumentError(
        fmt::format("tsdf depth range [{}, {}] m is empty", min_depth_m, max_depth_m));
  }
  if (!(max_weight >= 1.0)) {
    return InvalidArgumentError(fmt::format("tsdf.max_weight = {} must be at least 1", max_weight));
  }
  if (!(free_space_weight > 0)) {
    return InvalidArgumentError(
        fmt::format("tsdf.free_space_weight = {} must be positive", free_space_weight));
  }
  if (allocation_stride_px < 0) {
    return InvalidArgumentError(
        fmt::format("tsdf.allocation_stride_px = {} must be >= 0", allocation_stride_px));
  }
  if (!(min_mesh_weight > 0)) {
    return InvalidArgumentError(
        fmt::format("tsdf.min_mesh_weight = {} must be positive", min_mesh_weight));
  }
  return Status::Ok();
}

namespace {

constexpr int kSide = TsdfVolume::kBlockSide;
constexpr std::int64_t kKeyOffset = 1 << 20;

inline int VoxelOffset(int x, int y, int z) { return x + kSide * (y + kSide * z); }

/// Global voxel coordinates (each within +-2^19) + edge axis -> one key, for merging vertices
/// between blocks.
inline std::uint64_t EdgeKey(std::int64_t x, std::int64_t y, std::int64_t z, int axis) {
  constexpr std::int64_t kOffset = 1 << 19;
  return (static_cast<std::uint64_t>(x + kOffset) << 42) |
         (static_cast<std::uint64_t>(y + kOffset) << 22) |
         (static_cast<std::uint64_t>(z + kOffset) << 2) | static_cast<std::uint64_t>(axis);
}

}  // namespace

std::uint64_t PackBlockIndex(const Eigen::Vector3i& index) {
  return (static_cast<std::uint64_t>(index.x() + kKeyOffset) << 42) |
         (static_cast<std::uint64_t>(index.y() + kKeyOffset) << 21) |
         static_cast<std::uint64_t>(index.z() + kKeyOffset);
}

struct TsdfVolume::BlockMesh {
  std::vector<Eigen::Vector3f> vertices;
  std::vector<Rgb8> colors;
  std::vector<std::uint64_t> keys;
  std::vector<Eigen::Vector3i> triangles;  // local vertex indices
};

TsdfVolume::TsdfVolume(const TsdfOptions& options, ThreadPool* pool)
    : options_(options),
      pool_(pool),
      voxel_size_(static_cast<float>(options.voxel_size_m)),
      block_size_(static_cast<float>(options.voxel_size_m * kSide)),
      truncation_m_(static_cast<float>(options.voxel_size_m * options.truncation_voxels)) {
  HM_CHECK(options.Validate().ok()) << options.Validate().ToString();
}

TsdfVolume::~TsdfVolume() = default;

TsdfVolume::Block* TsdfVolume::FindBlock(const Eigen::Vector3i& index) {
  const auto it = slot_of_.find(PackBlockIndex(index));
  return it == slot_of_.end() ? nullptr : blocks_[it->second].get();
}

const TsdfVolume::Block* TsdfVolume::FindBlock(const Eigen::Vector3i& index) const {
  const auto it = slot_of_.find(PackBlockIndex(index));
  return it == slot_of_.end() ? nullptr : blocks_[it->second].get();
}

int TsdfVolume::AllocateBlock(const Eigen::Vector3i& index) {
  const auto [it, inserted] =
      slot_of_.try_emplace(PackBlockIndex(index), static_cast<int>(blocks_.size()));
  if (inserted) {
    auto block = std::make_unique<Block>();
    block->index = index;
    blocks_.push_back(std::move(block));
    dirty_.push_back(0);
    block_meshes_.push_back(nullptr);
  }
  return it->second;
}

const TsdfVolume::Voxel* TsdfVolume::FindVoxel(const Eigen::Vector3d& p_world) const {
  const Eigen::Vector3d v = p_world / voxel_size_;
  const Eigen::Vector3i g(static_cast<int>(std::floor(v.x())), static_cast<int>(std::floor(v.y())),
                          static_cast<int>(std::floor(v.z())));
  const Eigen::Vector3i b(g.x() >> 3, g.y() >> 3, g.z() >> 3);  // floor division by 8
  const Block* block = FindBlock(b);
  if (block == nullptr) return nullptr;
  return &block->voxels[VoxelOffset(g.x() & 7, g.y() & 7, g.z() & 7)];
}

void TsdfVolume::AllocateAlongRays(const MapInput& in, std::vector<int>* touched) {
  const DepthImage& depth = *in.depth;
  const PinholeCamera& cam = in.depth_camera;
  int stride = options_.allocation_stride_px;
  if (stride == 0) {
    stride = std::max(
        1, static_cast<int>(0.5 * block_size_ * std::min(cam.fx, cam.fy) / options_.max_depth_m));
  }
  const Eigen::Matrix3f r = in.world_from_camera.RotationMatrix().cast<float>();
  const Eigen::Vector3f t = in.world_from_camera.translation().cast<float>();
  const float inv_block = 1.0f / block_size_;
  const float step = 0.5f * block_size_;
  const float min_d = static_cast<float>(options_.min_depth_m);
  const float max_d = static_cast<float>(options_.max_depth_m);
  std::unordered_map<std::uint64_t, Eigen::Vector3i> wanted;
  wanted.reserve(4096);
  for (int y = stride / 2; y < depth.height(); y += stride) {
    const float* row = depth.Row(y);
    for (int x = stride / 2; x < depth.width(); x += stride) {
      const float d = row[x];
      if (!(d >= min_d && d <= max_d)) continue;
      const Eigen::Vector3f ray((x - cam.cx) / cam.fx, (y - cam.cy) / cam.fy, 1.0f);
      const float ray_len = ray.norm();
      const Eigen::Vector3f dir_world = r * (ray / ray_len);
      const float range = d * ray_len;
      const float lo = std::max(0.0f, range - truncation_m_), hi = range + truncation_m_;
      const int steps = static_cast<int>(std::ceil((hi - lo) / step));
      for (int s = 0; s <= steps; ++s) {
        const Eigen::Vector3f p = t + dir_world * std::min(hi, lo + s * step);
        const Eigen::Vector3i b(static_cast<int>(std::floor(p.x() * inv_block)),
                                static_cast<int>(std::floor(p.y() * inv_block)),
                                static_cast<int>(std::floor(p.z() * inv_block)));
        wanted.try_emplace(PackBlockIndex(b), b);
      }
    }
  }
  touched->clear();
  touched->reserve(wanted.size());
  for (const auto& [key, index] : wanted) touched->push_back(AllocateBlock(index));
}

void TsdfVolume::SelectFrustumBlocks(const MapInput& in, std::vector<int>* selected) const {
  const PinholeCamera& cam = in.depth_camera;
  const Rigid3d camera_from_world = in.world_from_camera.Inverse();
  const Eigen::Matrix3f r = camera_from_world.RotationMatrix().cast<float>();
  const Eigen::Vector3f t = camera_from_world.translation().cast<float>();
  const float radius = 0.5f * std::sqrt(3.0f) * block_size_;
  const float z_max = static_cast<float>(options_.max_depth_m) + truncation_m_ + radius;
  for (int slot = 0; slot < static_cast<int>(blocks_.size()); ++slot) {
    const Eigen::Vector3f centre_w =
        (blocks_[slot]->index.cast<float>() + Eigen::Vector3f::Constant(0.5f)) * block_size_;
    const Eigen::Vector3f c = r * centre_w + t;
    if (c.z() + radius <= 0.0f || c.z() - radius > z_max) continue;
    const float z = std::max(c.z(), 1e-3f);
    const float margin_u = cam.fx * radius / z, margin_v = cam.fy * radius / z;
    const float u = cam.fx * c.x() / z + cam.cx, v = cam.fy * c.y() / z + cam.cy;
    if (c.z() > radius && (u < -margin_u - 0.5f || u > cam.width - 0.5f + margin_u ||
                           v < -margin_v - 0.5f || v > cam.height - 0.5f + margin_v)) {
      continue;
    }
    selected->push_back(slot);
  }
}

bool TsdfVolume::UpdateBlock(Block* block, const MapInput& in) const {
  const DepthImage& depth = *in.depth;
  const PinholeCamera& dc = in.depth_camera;
  const bool has_color = in.color != nullptr && !in.color->empty();
  const bool same_color_camera = has_color && in.color_camera == dc;
  const PinholeCamera& cc = in.color_camera;
  const Rigid3d camera_from_world = in.world_from_camera.Inverse();
  const Eigen::Matrix3f r = camera_from_world.RotationMatrix().cast<float>();
  const Eigen::Vector3f t = camera_from_world.translation().cast<float>();
  const Eigen::Vector3f origin_w =
      (block->index.cast<float>() * kSide + Eigen::Vector3f::Constant(0.5f)) * voxel_size_;
  const Eigen::Vector3f base = r * origin_w + t;
  const Eigen::Vector3f dx = r.col(0) * voxel_size_, dy = r.col(1) * voxel_size_,
                        dz = r.col(2) * voxel_size_;
  const float fx = static_cast<float>(dc.fx), fy = static_cast<float>(dc.fy);
  const float cx = static_cast<float>(dc.cx), cy = static_cast<float>(dc.cy);
  const int w = depth.width(), h = depth.height();
  const float min_d = static_cast<float>(options_.min_depth_m);
  const float max_d = static_cast<float>(options_.max_depth_m);
  const float trunc = truncation_m_, inv_trunc = 1.0f / truncation_m_;
  const float max_weight = static_cast<float>(options_.max_weight);
  const float free_weight = static_cast<float>(options_.free_space_weight);
  bool changed = false;
  for (int z = 0; z < kSide; ++z) {
    for (int y = 0; y < kSide; ++y) {
      Eigen::Vector3f p = base + dy * static_cast<float>(y) + dz * static_cast<float>(z);
      Voxel* voxel = &block->voxels[VoxelOffset(0, y, z)];
      for (int x = 0; x < kSide; ++x, p += dx, ++voxel) {
        if (p.z() <= min_d * 0.5f) continue;
        const float inv_z = 1.0f / p.z();
        const int u = static_cast<int>(std::lround(fx * p.x() * inv_z + cx));
        const int v = static_cast<int>(std::lround(fy * p.y() * inv_z + cy));
        if (u < 0 || v < 0 || u >= w || v >= h) continue;
        const float d = depth.Row(v)[u];
        if (!(d >= min_d && d <= max_d)) continue;
        const float sdf = d - p.z();
        if (sdf < -trunc) continue;
        float obs, obs_weight;
        if (sdf > trunc) {
          obs = 1.0f;
          obs_weight = free_weight;
        } else {
          obs = sdf * inv_trunc;
          obs_weight = 1.0f;
        }
        const float wsum = voxel->weight + obs_weight;
        voxel->tsdf = (voxel->tsdf * voxel->weight + obs * obs_weight) / wsum;
        if (has_color && sdf <= trunc) {
          int cu = u, cv = v;
          if (!same_color_camera) {
            cu = static_cast<int>(std::lround(cc.fx * p.x() * inv_z + cc.cx));
            cv = static_cast<int>(std::lround(cc.fy * p.y() * inv_z + cc.cy));
          }
          if (cu >= 0 && cv >= 0 && cu < in.color->width() && cv < in.color->height()) {
            const Rgb8 c = in.color->Row(cv)[cu];
            const float a = voxel->weight / wsum, b = obs_weight / wsum;
            voxel->color.r = static_cast<std::uint8_t>(voxel->color.r * a + c.r * b + 0.5f);
            voxel->color.g = static_cast<std::uint8_t>(voxel->color.g * a + c.g * b + 0.5f);
            voxel->color.b = static_cast<std::uint8_t>(voxel->color.b * a + c.b * b + 0.5f);
          }
        }
        voxel->weight = std::min(wsum, max_weight);
        changed = true;
      }
    }
  }
  return changed;
}

Status TsdfVolume::Integrate(const MapInput& in) {
  if (in.depth == nullptr || in.depth->empty())
    return InvalidArgumentError("tsdf: no depth image to integrate");
  HM_RETURN_IF_ERROR(in.depth_camera.Validate().WithContext("tsdf: depth camera"));
  if (in.depth->width() != in.depth_camera.width || in.depth->height() != in.depth_camera.height) {
    return InvalidArgumentError(fmt::format("tsdf: depth image is {}x{} but its camera is {}x{}",
                                            in.depth->width(), in.depth->height(),
                                            in.depth_camera.width, in.depth_camera.height));
  }
  std::vector<int> touched;
  AllocateAlongRays(in, &touched);
  std::vector<int> selected;
  if (options_.carve_free_space) {
    SelectFrustumBlocks(in, &selected);
  } else {
    selected = std::move(touched);
  }
  std::vector<std::uint8_t> changed(selected.size(), 0);
  auto body = [&](int begin, int end) {
    for (int i = begin; i < end; ++i) changed[i] = UpdateBlock(blocks_[selected[i]].get(), in);
  };
  if (pool_ != nullptr) {
    pool_->ParallelFor(static_cast<int>(selected.size()), body);
  } else {
    body(0, static_cast<int>(selected.size()));
  }
  for (size_t i = 0; i < selected.size(); ++i) {
    if (!changed[i]) continue;
    // Cubes that read this block's voxels belong to it and to its lower neighbours.
    const Eigen::Vector3i b = blocks_[selected[i]]->index;
    for (int n = 0; n < 8; ++n) {
      const Eigen::Vector3i nb = b - Eigen::Vector3i(n & 1, (n >> 1) & 1, (n >> 2) & 1);
      const auto it = slot_of_.find(PackBlockIndex(nb));
      if (it != slot_of_.end()) dirty_[it->second] = 1;
    }
  }
  ++frames_;
  return Status::Ok();
}

void TsdfVolume::MeshBlock(int slot, BlockMesh* out) const {
  out->vertices.clear();
  out->colors.clear();
  out->keys.clear();
  out->triangles.clear();
  const Block& block = *blocks_[slot];
  // Neighbours in +x, +y, +z and their combinations (index n: bit 0 = +x, bit 1 = +y, bit 2 = +z).
  std::array<const Block*, 8> nb{};
  for (int n = 0; n < 8; ++n) {
    nb[n] = FindBlock(block.index + Eigen::Vector3i(n & 1, (n >> 1) & 1, (n >> 2) & 1));
  }
  auto voxel_at = [&](int x, int y, int z) -> const Voxel* {
    const int n = (x >= kSide) | ((y >= kSide) << 1) | ((z >= kSide) << 2);
    const Block* b = nb[n];
    if (b == nullptr) return nullptr;
    return &b->voxels[VoxelOffset(x & 7, y & 7, z & 7)];
  };
  const float min_weight = static_cast<float>(options_.min_mesh_weight);
  const Eigen::Vector3i g0 = block.index * kSide;
  std::unordered_map<std::uint64_t, int> local;
  for (int z = 0; z < kSide; ++z) {
    for (int y = 0; y < kSide; ++y) {
      for (int x = 0; x < kSide; ++x) {
        std::array<const Voxel*, 8> c{};
        int cas = 0;
        bool complete = true;
        for (int i = 0; i < 8 && complete; ++i) {
          c[i] = voxel_at(x + (i & 1), y + ((i >> 1) & 1), z + ((i >> 2) & 1));
          if (c[i] == nullptr || c[i]->weight < min_weight) {
            complete = false;
          } else if (c[i]->tsdf < 0.0f) {
            cas |= 1 << i;
          }
        }
        if (!complete || cas == 0 || cas == 255) continue;
        std::array<int, 12> vertex_of_edge;
        vertex_of_edge.fill(-1);
        for (const auto& tri : mc::CaseTriangles(cas)) {
          Eigen::Vector3i t;
          for (int k = 0; k < 3; ++k) {
            const int e = tri[k];
            if (vertex_of_edge[e] < 0) {
              const int a = mc::kEdgeCorners[e][0], b = mc::kEdgeCorners[e][1];
              const int axis = e / 4;
              const std::int64_t gx = g0.x() + x + (a & 1), gy = g0.y() + y + ((a >> 1) & 1),
                                 gz = g0.z() + z + ((a >> 2) & 1);
              const std::uint64_t key = EdgeKey(gx, gy, gz, axis);
              const auto [it, inserted] =
                  local.try_emplace(key, static_cast<int>(out->vertices.size()));
              if (inserted) {
                const float fa = c[a]->tsdf, fb = c[b]->tsdf;
                const float s = fa / (fa - fb);
                Eigen::Vector3f p(gx + 0.5f, gy + 0.5f, gz + 0.5f);
                p[axis] += s;
                out->vertices.push_back(p * voxel_size_);
                const Rgb8 ca = c[a]->color, cb = c[b]->color;
                out->colors.push_back({static_cast<std::uint8_t>(ca.r + s * (cb.r - ca.r) + 0.5f),
                                       static_cast<std::uint8_t>(ca.g + s * (cb.g - ca.g) + 0.5f),
                                       static_cast<std::uint8_t>(ca.b + s * (cb.b - ca.b) + 0.5f)});
                out->keys.push_back(key);
              }
              vertex_of_edge[e] = it->second;
            }
            t[k] = vertex_of_edge[e];
          }
          if (t[0] != t[1] && t[1] != t[2] && t[0] != t[2]) out->triangles.push_back(t);
        }
      }
    }
  }
}

const TriangleMesh& TsdfVolume::ExtractMesh() {
  std::vector<int> todo;
  for (int slot = 0; slot < static_cast<int>(blocks_.size()); ++slot) {
    if (dirty_[slot] || block_meshes_[slot] == nullptr) todo.push_back(slot);
  }
  for (int slot : todo) {
    if (block_meshes_[slot] == nullptr) block_meshes_[slot] = std::make_unique<BlockMesh>();
  }
  auto body = [&](int begin, int end) {
    for (int i = begin; i < end; ++i) MeshBlock(todo[i], block_meshes_[todo[i]].get());
  };
  if (pool_ != nullptr) {
    pool_->ParallelFor(static_cast<int>(todo.size()), body);
  } else {
    body(0, static_cast<int>(todo.size()));
  }
  for (int slot : todo) dirty_[slot] = 0;
  last_remeshed_ = todo.size();

  mesh_ = TriangleMesh();
  std::unordered_map<std::uint64_t, int> global;
  std::vector<int> remap;
  for (const auto& bm : block_meshes_) {
    if (bm == nullptr || bm->triangles.empty()) continue;
    remap.resize(bm->vertices.size());
    for (size_t i = 0; i < bm->vertices.size(); ++i) {
      const auto [it, inserted] =
          global.try_emplace(bm->keys[i], static_cast<int>(mesh_.vertices.size()));
      if (inserted) {
        mesh_.vertices.push_back(bm->vertices[i]);
        mesh_.colors.push_back(bm->colors[i]);
      }
      remap[i] = it->second;
    }
    for (const Eigen::Vector3i& t : bm->triangles)
      mesh_.triangles.emplace_back(remap[t[0]], remap[t[1]], remap[t[2]]);
  }
  mesh_.ComputeVertexNormals();
  return mesh_;
}

size_t TsdfVolume::memory_bytes() const {
  size_t bytes =
      blocks_.size() * (sizeof(Block) + sizeof(std::unique_ptr<Block>) + 2 * sizeof(void*) + 16);
  for (const auto& bm : block_meshes_) {
    if (bm == nullptr) continue;
    bytes += bm->vertices.capacity() * sizeof(Eigen::Vector3f) +
             bm->colors.capacity() * sizeof(Rgb8) + bm->keys.capacity() * 8 +
             bm->triangles.capacity() * sizeof(Eigen::Vector3i);
  }
  return bytes;
}

std::map<std::string, double> TsdfVolume::Stats() const {
  return {{"blocks", static_cast<double>(blocks_.size())},
          {"voxels", static_cast<double>(blocks_.size() * kBlockVoxels)},
          {"memory_bytes", static_cast<double>(memory_bytes())},
          {"frames", static_cast<double>(frames_)},
          {"voxel_size_m", options_.voxel_size_m},
          {"mesh_vertices", static_cast<double>(mesh_.vertices.size())},
          {"mesh_triangles", static_cast<double>(mesh_.triangles.size())}};
}

Status TsdfVolume::Save(const std::filesystem::path& directory) {
  const TriangleMesh& mesh = ExtractMesh();
  if (mesh.vertices.empty()) {
    HM_LOG_WARN("the TSDF holds no surface: mesh.ply and mesh.glb are empty");
  }
  HM_RETURN_IF_ERROR(
      WritePly((directory / "mesh.ply").string(), mesh, PlyFormat::kBinaryLittleEndian));
  return WriteGlb((directory / "mesh.glb").string(), mesh);
}

}  // namespace hybridmap
