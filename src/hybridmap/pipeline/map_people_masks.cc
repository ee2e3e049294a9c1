#include "hybridmap/pipeline/map_people_masks.h"

namespace hybridmap {

StatusOr<MapPeopleMasks> MapPeopleMasks::Make(const FreeSpaceOptions& options,
                                              const people::DepthVolumeOptions& volumes,
                                              const std::filesystem::path& map_file,
                                              bool with_live) {
  HM_RETURN_IF_ERROR(options.Validate());
  MapPeopleMasks m;
  m.options_ = options;
  m.with_live_ = with_live;
  if (options.enabled && !map_file.empty()) {
    StatusOr<std::unique_ptr<OctreeMap>> map = OctreeMap::Read(map_file);
    if (!map.ok()) return map.status().WithContext("the free space's map file");
    m.map_ = std::move(*map);
  }
  if (options.enabled && options.veto_log_odds > 0.0) {
    people::PeopleMaskerOptions keep;
    keep.type = "depth_volumes";
    keep.depth_volumes = volumes;
    HM_ASSIGN_OR_RETURN(std::unique_ptr<people::PeopleMasker> masker,
                        people::MakePeopleMasker(keep));
    m.keep_ = std::move(masker);
  }
  return m;
}

StatusOr<std::optional<Mask>> MapPeopleMasks::Spared(
    Frame* frame, std::optional<DepthImage>* depth, const PinholeCamera& depth_camera,
    bool floor_known, const std::vector<people::Skeleton>& skeletons) const {
  if (!options_.enabled || keep_ == nullptr || skeletons.empty() || depth == nullptr ||
      !depth->has_value())
    return std::optional<Mask>();
  HM_ASSIGN_OR_RETURN(Mask spared, people::MakeMaskWithDepth(*keep_, frame, depth, depth_camera,
                                                             floor_known, skeletons));
  return std::optional<Mask>(std::move(spared));
}

FreeSpaceChange MapPeopleMasks::Apply(const OctreeMap* octree, const DepthImage& depth,
                                      const PinholeCamera& depth_camera,
                                      const Rigid3d& world_from_camera, const Mask* spared,
                                      Mask* mask) const {
  if (map_ == nullptr) {
    return AddFreeSpace(octree, depth, depth_camera, world_from_camera, options_, mask, spared);
  }
  if (!with_live_ || octree == nullptr) {
    return AddFreeSpace(map_.get(), depth, depth_camera, world_from_camera, options_, mask, spared);
  }
  return AddFreeSpace(octree, depth, depth_camera, world_from_camera, options_, mask, spared,
                      map_.get());
}

}  // namespace hybridmap
