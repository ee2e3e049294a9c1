#include "hybridmap/server/map_people_masks.h"

namespace hybridmap {

StatusOr<MapPeopleMasks> MapPeopleMasks::Make(const FreeSpaceOptions& options,
                                              const people::DepthVolumeOptions& volumes) {
  HM_RETURN_IF_ERROR(options.Validate());
  MapPeopleMasks m;
  m.options_ = options;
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

StatusOr<FreeSpaceChange> MapPeopleMasks::Apply(const OctreeMap* octree, Frame* frame,
                                                std::optional<DepthImage>* depth,
                                                const PinholeCamera& depth_camera, bool floor_known,
                                                const std::vector<people::Skeleton>& skeletons,
                                                Mask* mask) const {
  if (!options_.enabled || octree == nullptr || depth == nullptr || !depth->has_value())
    return FreeSpaceChange{};
  std::optional<Mask> keep;
  if (keep_ != nullptr && !skeletons.empty()) {
    HM_ASSIGN_OR_RETURN(keep, people::MakeMaskWithDepth(*keep_, frame, depth, depth_camera,
                                                        floor_known, skeletons));
  }
  return AddFreeSpace(octree, **depth, depth_camera, frame->world_from_camera, options_, mask,
                      keep.has_value() ? &*keep : nullptr);
}

}  // namespace hybridmap
