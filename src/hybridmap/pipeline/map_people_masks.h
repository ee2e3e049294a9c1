#pragma once
/// The map's part in the people masks (`people.free_space`, mapping/free_space.h), the same in
/// `run` and `serve`: after the masker, before depopulation, the mask's pixels in space the
/// octree has seen occupied leave it (but those inside the skeletons' depth volumes), and the
/// depth lying in space it has seen free joins it.

#include <filesystem>
#include <memory>
#include <optional>
#include <vector>

#include "hybridmap/core/frame.h"
#include "hybridmap/mapping/free_space.h"
#include "hybridmap/people/masker_options.h"

namespace hybridmap {

class MapPeopleMasks {
 public:
  /// Off (Apply does nothing) unless options.enabled; `volumes` are the depth volumes whose
  /// pixels the veto spares; `map_file`: an OctoMap file (.ot; empty: none) whose log-odds add
  /// to the live octree's (`with_live`: a map made before, independent evidence) or stand in
  /// for them (a first pass's over the same sequence, which holds the frames before). Fails
  /// with invalid options or an unreadable map file (the error names it).
  static StatusOr<MapPeopleMasks> Make(const FreeSpaceOptions& options,
                                       const people::DepthVolumeOptions& volumes,
                                       const std::filesystem::path& map_file = {},
                                       bool with_live = true);

  bool enabled() const { return options_.enabled; }
  /// Apply reads the map file given to Make alone, not the live octree (which may be null).
  bool map_alone() const { return map_ != nullptr && !with_live_; }
  /// The pixels the veto spares: the depth inside the volumes of `skeletons` (the people
  /// masked), the colour image's size; nullopt without the veto, skeletons or depth. `frame`,
  /// `depth` and `depth_camera` as for people::MakeMaskWithDepth. Thread-safe; needs no map.
  StatusOr<std::optional<Mask>> Spared(Frame* frame, std::optional<DepthImage>* depth,
                                       const PinholeCamera& depth_camera, bool floor_known,
                                       const std::vector<people::Skeleton>& skeletons) const;
  /// Changes `*mask` (the frame's people mask) against `octree` (may be null: nothing) and the
  /// map file's octree, as Make says: the veto but `spared` (may be null), then the free space.
  /// The octree must not change meanwhile (the map file's never does).
  FreeSpaceChange Apply(const OctreeMap* octree, const DepthImage& depth,
                        const PinholeCamera& depth_camera, const Rigid3d& world_from_camera,
                        const Mask* spared, Mask* mask) const;

 private:
  FreeSpaceOptions options_;
  std::shared_ptr<const people::PeopleMasker> keep_;  // the depth volumes; null without veto
  std::shared_ptr<const OctreeMap> map_;              // the map file's; null without one
  bool with_live_ = true;
};

}  // namespace hybridmap
