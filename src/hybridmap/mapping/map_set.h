#pragma once
/// A map set: the static maps of one session (TSDF and/or octree), fed the same depopulated depth.

#include <memory>
#include <vector>

#include "hybridmap/core/timing.h"
#include "hybridmap/mapping/octree_map.h"
#include "hybridmap/mapping/tsdf.h"

namespace hybridmap {

struct MapSetOptions {
  bool use_tsdf = true;
  bool use_octree = true;
  TsdfOptions tsdf;
  OctreeOptions octree;

  template <typename V>
  void Visit(V& v) {
    v("use_tsdf", use_tsdf, "fuse into a TSDF (mesh.ply, mesh.glb)");
    v("use_octree", use_octree, "fuse into an occupancy octree (octree.bt, octree.ot)");
    v("tsdf", tsdf, "TSDF options");
    v("octree", octree, "octree options");
  }
  Status Validate() const;
};

/// Not thread-safe: one writer.
class MapSet {
 public:
  /// Fails with the first invalid option. `pool` (may be null) must outlive the set.
  static StatusOr<std::unique_ptr<MapSet>> Make(const MapSetOptions& options, ThreadPool* pool);

  /// Fuses `input` into every map; timings go to `stats` (may be null) as "fuse_<name>".
  Status Integrate(const MapInput& input, StageStats* stats);
  /// Saves every map's files into `directory`, creating it.
  Status Save(const std::filesystem::path& directory);
  /// The maps' memory (StaticMap::MemoryBytes, summed).
  size_t MemoryBytes() const;

  const std::vector<std::unique_ptr<StaticMap>>& maps() const { return maps_; }
  /// The TSDF, or null when the set has none.
  TsdfVolume* tsdf() const { return tsdf_; }
  OctreeMap* octree() const { return octree_; }

 private:
  std::vector<std::unique_ptr<StaticMap>> maps_;
  TsdfVolume* tsdf_ = nullptr;
  OctreeMap* octree_ = nullptr;
};

}  // namespace hybridmap
