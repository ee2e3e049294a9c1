#include "hybridmap/mapping/octree_map.h"

#include <fmt/format.h>
#include <octomap/OcTree.h>

#include <algorithm>
#include <cmath>

#include "hybridmap/io/octree_io.h"

namespace hybridmap {

Status OctreeOptions::Validate() const {
  if (!(resolution_m >= 0.005 && resolution_m <= 2.0)) {
    return InvalidArgumentError(
        fmt::format("octree.resolution_m = {} must be in [0.005, 2] m", resolution_m));
  }
  if (!(occupancy_threshold > 0.0 && occupancy_threshold < 1.0)) {
    return InvalidArgumentError(
        fmt::format("octree.occupancy_threshold = {} must be in (0, 1)", occupancy_threshold));
  }
  if (!(prob_hit > 0.5 && prob_hit < 1.0)) {
    return InvalidArgumentError(fmt::format("octree.prob_hit = {} must be in (0.5, 1)", prob_hit));
  }
  if (!(prob_miss > 0.0 && prob_miss < 0.5)) {
    return InvalidArgumentError(
        fmt::format("octree.prob_miss = {} must be in (0, 0.5)", prob_miss));
  }
  if (!(max_depth_m > 0)) {
    return InvalidArgumentError(
        fmt::format("octree.max_depth_m = {} must be positive", max_depth_m));
  }
  if (far_free_stride_px < 0) {
    return InvalidArgumentError(
        fmt::format("octree.far_free_stride_px = {} must be >= 0", far_free_stride_px));
  }
  if (pixel_stride < 1) {
    return InvalidArgumentError(fmt::format("octree.pixel_stride = {} must be >= 1", pixel_stride));
  }
  return Status::Ok();
}

OctreeMap::OctreeMap(const OctreeOptions& options)
    : options_(options), tree_(std::make_unique<octomap::OcTree>(options.resolution_m)) {
  HM_CHECK(options.Validate().ok()) << options.Validate().ToString();
  tree_->setOccupancyThres(options.occupancy_threshold);
  tree_->setProbHit(options.prob_hit);
  tree_->setProbMiss(options.prob_miss);
}

OctreeMap::OctreeMap(const OctreeOptions& options, std::unique_ptr<octomap::OcTree> tree)
    : options_(options), tree_(std::move(tree)) {}

OctreeMap::~OctreeMap() = default;

StatusOr<std::unique_ptr<OctreeMap>> OctreeMap::Read(const std::filesystem::path& path,
                                                     const OctreeOptions& options) {
  HM_ASSIGN_OR_RETURN(std::unique_ptr<octomap::OcTree> tree, ReadOctree(path));
  OctreeOptions read = options;
  read.resolution_m = tree->getResolution();
  read.occupancy_threshold = tree->getOccupancyThres();
  read.prob_hit = tree->getProbHit();
  read.prob_miss = tree->getProbMiss();
  if (Status valid = read.Validate(); !valid.ok())
    return valid.WithContext("octree file '" + path.string() + "'");
  return std::unique_ptr<OctreeMap>(new OctreeMap(read, std::move(tree)));
}

Status OctreeMap::Integrate(const MapInput& in) {
  if (in.depth == nullptr || in.depth->empty())
    return InvalidArgumentError("octree: no depth image to integrate");
  HM_RETURN_IF_ERROR(in.depth_camera.Validate().WithContext("octree: depth camera"));
  const DepthImage& depth = *in.depth;
  const PinholeCamera& cam = in.depth_camera;
  const Eigen::Matrix3d r = in.world_from_camera.RotationMatrix();
  const Eigen::Vector3d t = in.world_from_camera.translation();
  octomap::Pointcloud cloud, far;
  cloud.reserve(depth.size() / static_cast<size_t>(options_.pixel_stride * options_.pixel_stride));
  const int s = options_.pixel_stride;
  for (int y = s / 2; y < depth.height(); y += s) {
    const float* row = depth.Row(y);
    for (int x = s / 2; x < depth.width(); x += s) {
      const double d = row[x];
      if (!(d > 0.0 && d <= options_.max_depth_m)) continue;
      const Eigen::Vector3d p = r * cam.Unproject(x, y, d) + t;
      cloud.push_back(static_cast<float>(p.x()), static_cast<float>(p.y()),
                      static_cast<float>(p.z()));
    }
  }
  // Depth beyond max_depth_m: rays that say the space up to max_depth_m along them is free.
  if (const int fs = options_.far_free_stride_px; fs > 0) {
    for (int y = fs / 2; y < depth.height(); y += fs) {
      const float* row = depth.Row(y);
      for (int x = fs / 2; x < depth.width(); x += fs) {
        const double d = row[x];
        if (!(d > options_.max_depth_m) || !std::isfinite(d)) continue;
        const Eigen::Vector3d p = r * cam.Unproject(x, y, d) + t;
        far.push_back(static_cast<float>(p.x()), static_cast<float>(p.y()),
                      static_cast<float>(p.z()));
      }
    }
  }
  const octomap::point3d origin(static_cast<float>(t.x()), static_cast<float>(t.y()),
                                static_cast<float>(t.z()));
  // OctoMap's insertPointCloud, with the far rays' free leaves added (cut at max_depth_m: no
  // occupied end); a leaf that a point of this frame ends in is not also counted free.
  octomap::KeySet free_cells, occupied_cells;
  if (options_.discretize) {
    tree_->computeDiscreteUpdate(cloud, origin, free_cells, occupied_cells, options_.max_range_m);
  } else {
    tree_->computeUpdate(cloud, origin, free_cells, occupied_cells, options_.max_range_m);
  }
  if (far.size() > 0) {
    octomap::KeySet far_free, far_occupied;  // no occupied: every far ray is cut
    const double cut = options_.max_range_m > 0.0
                           ? std::min(options_.max_range_m, options_.max_depth_m)
                           : options_.max_depth_m;
    if (options_.discretize) {
      tree_->computeDiscreteUpdate(far, origin, far_free, far_occupied, cut);
    } else {
      tree_->computeUpdate(far, origin, far_free, far_occupied, cut);
    }
    for (const octomap::OcTreeKey& key : far_free) {
      if (occupied_cells.find(key) == occupied_cells.end()) free_cells.insert(key);
    }
  }
  for (const octomap::OcTreeKey& key : free_cells) tree_->updateNode(key, false);
  for (const octomap::OcTreeKey& key : occupied_cells) tree_->updateNode(key, true);
  points_ += cloud.size();
  ++frames_;
  return Status::Ok();
}

double OctreeMap::hit_log_odds() const {
  return std::log(options_.prob_hit / (1.0 - options_.prob_hit));
}

int OctreeMap::Occupancy(const Eigen::Vector3d& p) const {
  const octomap::OcTreeNode* node = tree_->search(p.x(), p.y(), p.z());
  if (node == nullptr) return -1;
  return tree_->isNodeOccupied(node) ? 1 : 0;
}

std::optional<float> OctreeMap::LogOdds(const Eigen::Vector3d& p) const {
  const octomap::OcTreeNode* node = tree_->search(p.x(), p.y(), p.z());
  if (node == nullptr) return std::nullopt;
  return node->getLogOdds();
}

Status OctreeMap::Save(const std::filesystem::path& directory) {
  HM_RETURN_IF_ERROR(WriteOctreeBt((directory / "octree.bt").string(), *tree_));
  return WriteOctreeOt((directory / "octree.ot").string(), *tree_);
}

size_t OctreeMap::MemoryBytes() const {
  return tree_->size() * (tree_->memoryUsageNode() + sizeof(void*));
}

std::map<std::string, double> OctreeMap::Stats() const {
  size_t occupied = 0, free = 0;
  for (auto it = tree_->begin_leafs(), end = tree_->end_leafs(); it != end; ++it) {
    if (tree_->isNodeOccupied(*it)) {
      ++occupied;
    } else {
      ++free;
    }
  }
  return {{"nodes", static_cast<double>(tree_->size())},
          {"memory_bytes", static_cast<double>(tree_->memoryUsage())},
          {"occupied_leaves", static_cast<double>(occupied)},
          {"free_leaves", static_cast<double>(free)},
          {"frames", static_cast<double>(frames_)},
          {"points_inserted", static_cast<double>(points_)},
          {"resolution_m", options_.resolution_m}};
}

}  // namespace hybridmap
