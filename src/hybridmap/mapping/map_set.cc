#include "hybridmap/mapping/map_set.h"

#include <system_error>

namespace hybridmap {

Status MapSetOptions::Validate() const {
  if (!use_tsdf && !use_octree) {
    return InvalidArgumentError(
        "maps: both use_tsdf and use_octree are false; enable at least one map");
  }
  if (use_tsdf) HM_RETURN_IF_ERROR(tsdf.Validate());
  if (use_octree) HM_RETURN_IF_ERROR(octree.Validate());
  return Status::Ok();
}

StatusOr<std::unique_ptr<MapSet>> MapSet::Make(const MapSetOptions& options, ThreadPool* pool) {
  HM_RETURN_IF_ERROR(options.Validate());
  auto set = std::unique_ptr<MapSet>(new MapSet());
  if (options.use_tsdf) {
    auto tsdf = std::make_unique<TsdfVolume>(options.tsdf, pool);
    set->tsdf_ = tsdf.get();
    set->maps_.push_back(std::move(tsdf));
  }
  if (options.use_octree) {
    auto octree = std::make_unique<OctreeMap>(options.octree);
    set->octree_ = octree.get();
    set->maps_.push_back(std::move(octree));
  }
  return set;
}

Status MapSet::Integrate(const MapInput& input, StageStats* stats) {
  for (const auto& map : maps_) {
    ScopedTimer timer(stats, "fuse_" + map->name());
    HM_RETURN_IF_ERROR(map->Integrate(input));
  }
  return Status::Ok();
}

size_t MapSet::MemoryBytes() const {
  size_t bytes = 0;
  for (const auto& map : maps_) bytes += map->MemoryBytes();
  return bytes;
}

Status MapSet::Save(const std::filesystem::path& directory) {
  std::error_code ec;
  std::filesystem::create_directories(directory, ec);
  if (ec)
    return IoError("cannot create output directory '" + directory.string() + "': " + ec.message());
  for (const auto& map : maps_) HM_RETURN_IF_ERROR(map->Save(directory));
  return Status::Ok();
}

}  // namespace hybridmap
