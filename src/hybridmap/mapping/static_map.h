#pragma once
/// The face every static map (TSDF, occupancy octree, ...) shows to the pipeline: depopulated
/// depth plus pose in, files and statistics out.

#include <filesystem>
#include <map>
#include <string>

#include "hybridmap/core/camera.h"
#include "hybridmap/core/image.h"
#include "hybridmap/core/status.h"
#include "hybridmap/core/transform.h"

namespace hybridmap {

/// One depth observation to fuse. `depth` is metres (0 = invalid) in `depth_camera`; `color`
/// (optional, RGB) is registered to the same pose and may have another size (`color_camera`).
struct MapInput {
  const DepthImage* depth = nullptr;
  PinholeCamera depth_camera;
  const ColorImage* color = nullptr;  // may be null
  PinholeCamera color_camera;
  Rigid3d world_from_camera;
};

/// Not thread-safe: one writer at a time (the static mapping worker).
class StaticMap {
 public:
  virtual ~StaticMap() = default;
  /// Short name used in logs and metrics ("tsdf", "octree").
  virtual std::string name() const = 0;
  virtual Status Integrate(const MapInput& input) = 0;
  /// Writes this map's files into `directory` (which exists).
  virtual Status Save(const std::filesystem::path& directory) = 0;
  /// Sizes and counts for metrics.json (memory in bytes, block or node counts, ...).
  virtual std::map<std::string, double> Stats() const = 0;
  /// The memory the map holds (an estimate, in bytes; cheap enough to ask after every frame).
  virtual size_t MemoryBytes() const = 0;
};

}  // namespace hybridmap
