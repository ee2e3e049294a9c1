#pragma once
/// Writing a map set's outputs into a folder, shared by `hybridmap serve` sessions:
/// the maps' files (mesh.ply, mesh.glb, octree.bt, octree.ot) and map.png.

#include <filesystem>
#include <string>
#include <vector>

#include "hybridmap/mapping/map_set.h"
#include "hybridmap/server/offline_run.h"

namespace hybridmap {

/// Saves every map of `maps` and, when it has a TSDF, a picture of its mesh seen from above
/// along the cameras' mean viewing direction (`poses`: the fused frames' world_from_camera).
/// Appends the names of the files written to `outputs`.
Status WriteMapOutputs(MapSet& maps, const std::vector<Rigid3d>& poses,
                       const PictureOptions& picture, const std::filesystem::path& directory,
                       std::vector<std::string>* outputs);

/// The overview picture alone.
Status WriteMapPicture(const TriangleMesh& mesh, const std::vector<Rigid3d>& poses,
                       const PictureOptions& options, const std::filesystem::path& path);

}  // namespace hybridmap
