#pragma once
/// A truncated signed distance field on voxel-block hashing: only 8x8x8-voxel blocks near
/// observed surfaces are allocated. Depth and colour are fused by projective integration with
/// running weighted averages; free space seen through old surfaces carves them away (a person
/// who walked off leaves no permanent ghost). Marching cubes with vertex colours re-meshes only
/// the blocks that changed since the last extraction. World frame, metres.

#include <Eigen/Core>
#include <array>
#include <cstdint>
#include <memory>
#include <unordered_map>
#include <vector>

#include "hybridmap/core/mesh.h"
#include "hybridmap/core/thread_pool.h"
#include "hybridmap/mapping/static_map.h"

namespace hybridmap {

struct TsdfOptions {
  double voxel_size_m = 0.02;
  /// Truncation distance in voxels (the original system: sdf_trunc = 10 x voxel size).
  double truncation_voxels = 10.0;
  double min_depth_m = 0.1;
  /// Depth beyond this is ignored (the paper's 4 m).
  double max_depth_m = 4.0;
  /// Voxel weights saturate here, so that later free-space observations can outvote old ones.
  double max_weight = 64.0;
  /// Update every allocated block in the view frustum, so free space seen in front of the new
  /// depth erases surfaces fused earlier. Off: only blocks near the current surface are updated.
  bool carve_free_space = true;
  /// Weight of one observation that a voxel lies in free space (in front of the surface by more
  /// than the truncation distance); larger carves moved objects faster.
  double free_space_weight = 1.0;
  /// Pixel stride when allocating blocks along rays; 0 = chosen so that neighbouring samples at
  /// the maximum depth are under half a block apart.
  int allocation_stride_px = 0;
  /// Cubes with a corner whose weight is below this are not meshed.
  double min_mesh_weight = 1.0;

  template <typename V>
  void Visit(V& v) {
    v("voxel_size_m", voxel_size_m, "voxel edge length (m)");
    v("truncation_voxels", truncation_voxels, "truncation distance in voxels");
    v("min_depth_m", min_depth_m, "depth below this is ignored (m)");
    v("max_depth_m", max_depth_m, "depth beyond this is ignored (m)");
    v("max_weight", max_weight, "voxel weights saturate here");
    v("carve_free_space", carve_free_space, "erase old surfaces seen through (moving objects)");
    v("free_space_weight", free_space_weight, "weight of a free-space observation");
    v("allocation_stride_px", allocation_stride_px, "pixel stride for block allocation (0 = auto)");
    v("min_mesh_weight", min_mesh_weight, "minimum corner weight for meshing");
  }
  Status Validate() const;
};

class TsdfVolume final : public StaticMap {
 public:
  static constexpr int kBlockSide = 8;
  static constexpr int kBlockVoxels = kBlockSide * kBlockSide * kBlockSide;

  struct Voxel {
    float tsdf = 1.0f;  // signed distance / truncation, in [-1, 1]; positive in front
    float weight = 0.0f;
    Rgb8 color;
    std::uint8_t pad = 0;
  };
  struct Block {
    Eigen::Vector3i index;  // block coordinates: world position / (kBlockSide * voxel size)
    std::array<Voxel, kBlockVoxels> voxels;  // x fastest, then y, then z
  };

  /// `pool` (may be null: single-threaded) must outlive the volume. Options must be valid.
  TsdfVolume(const TsdfOptions& options, ThreadPool* pool);
  ~TsdfVolume() override;

  std::string name() const override { return "tsdf"; }
  Status Integrate(const MapInput& input) override;
  /// Writes mesh.ply and mesh.glb.
  Status Save(const std::filesystem::path& directory) override;
  std::map<std::string, double> Stats() const override;
  size_t MemoryBytes() const override { return memory_bytes(); }

  /// Re-meshes the blocks changed since the last call and returns the whole mesh (vertices
  /// shared between blocks are merged). Vertex normals are set.
  const TriangleMesh& ExtractMesh();

  const TsdfOptions& options() const { return options_; }
  size_t num_blocks() const { return blocks_.size(); }
  size_t memory_bytes() const;
  /// Number of blocks re-meshed by the last ExtractMesh.
  size_t last_remeshed_blocks() const { return last_remeshed_; }
  /// The voxel containing p_world, or null when its block is not allocated.
  const Voxel* FindVoxel(const Eigen::Vector3d& p_world) const;

 private:
  struct BlockMesh;
  Block* FindBlock(const Eigen::Vector3i& index);
  const Block* FindBlock(const Eigen::Vector3i& index) const;
  int AllocateBlock(const Eigen::Vector3i& index);
  void AllocateAlongRays(const MapInput& input, std::vector<int>* touched);
  void SelectFrustumBlocks(const MapInput& input, std::vector<int>* selected) const;
  bool UpdateBlock(Block* block, const MapInput& input) const;
  void MeshBlock(int slot, BlockMesh* out) const;

  TsdfOptions options_;
  ThreadPool* pool_;
  float voxel_size_;
  float block_size_;
  float truncation_m_;
  std::unordered_map<std::uint64_t, int> slot_of_;
  std::vector<std::unique_ptr<Block>> blocks_;
  std::vector<std::uint8_t> dirty_;  // per slot: needs re-meshing
  std::vector<std::unique_ptr<BlockMesh>> block_meshes_;
  TriangleMesh mesh_;
  size_t last_remeshed_ = 0;
  size_t frames_ = 0;
};

/// Packs block coordinates (each in [-2^20, 2^20)) into one hash key.
std::uint64_t PackBlockIndex(const Eigen::Vector3i& index);

}  // namespace hybridmap
