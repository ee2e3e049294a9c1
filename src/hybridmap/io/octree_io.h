#pragma once
/// OctoMap occupancy octree files. ".bt" (writeBinary): maximum-likelihood occupied/free only,
/// compact. ".ot" (full write): log-odds of every node kept. Coordinates are the tree's (world
/// frame, metres). Errors name the file; corrupt or truncated files are detected before OctoMap
/// parses them.

#include <octomap/OcTree.h>

#include <filesystem>
#include <memory>

#include "hybridmap/core/status.h"

namespace hybridmap {

/// Writes the compact binary format (".bt"); the tree is not modified.
Status WriteOctreeBt(const std::filesystem::path& path, const octomap::OcTree& tree);
/// Writes the full format with probabilities (".ot").
Status WriteOctreeOt(const std::filesystem::path& path, const octomap::OcTree& tree);

/// Reads either format, recognised by the file's first line (not by its extension). Fails with
/// NotFound for a missing file, DataLoss for a corrupt or truncated one, and InvalidArgument when
/// an .ot file holds another tree type (e.g. ColorOcTree).
StatusOr<std::unique_ptr<octomap::OcTree>> ReadOctree(const std::filesystem::path& path);

}  // namespace hybridmap
