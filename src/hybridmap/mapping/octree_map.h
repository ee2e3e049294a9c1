#pragma once
/// Occupancy octree (OctoMap): each depth pixel's point is inserted with a ray from the camera
/// centre that marks the cells along it free and the end cell occupied.

#include <memory>
#include <optional>

#include "hybridmap/mapping/static_map.h"

namespace octomap {
class OcTree;
}

namespace hybridmap {

struct OctreeOptions {
  /// Leaf size (the original system's default, 5 cm).
  double resolution_m = 0.05;
  /// Cells above this occupancy probability count as occupied (the original: 0.7).
  double occupancy_threshold = 0.7;
  /// OctoMap's sensor model (its library defaults, which the original kept).
  double prob_hit = 0.7;
  double prob_miss = 0.4;
  /// Rays are cut at this range (m); < 0: unlimited. Depth beyond max_depth_m is dropped first.
  double max_range_m = -1.0;
  double max_depth_m = 4.0;
  /// Discretise the cloud to leaf cells before ray casting (OctoMap's `discretize`), which the
  /// original used: one ray per distinct end cell instead of one per pixel.
  bool discretize = true;
  /// Use every n-th pixel in x and y.
  int pixel_stride = 1;
  /// Depth beyond max_depth_m: every n-th pixel's ray marks the leaves along it free up to
  /// max_depth_m (OctoMap's ray cut at a maximum range: no occupied end); 0 = dropped, as the
  /// original. The space in front of far walls is then known free (the people masks' free-space
  /// test, mapping/free_space.h, needs it).
  int far_free_stride_px = 0;

  template <typename V>
  void Visit(V& v) {
    v("resolution_m", resolution_m, "leaf cell size (m)");
    v("occupancy_threshold", occupancy_threshold, "occupied above this probability");
    v("prob_hit", prob_hit, "sensor model: probability of a hit");
    v("prob_miss", prob_miss, "sensor model: probability of a miss");
    v("max_range_m", max_range_m, "ray length limit (m), < 0 unlimited");
    v("max_depth_m", max_depth_m, "depth beyond this is dropped (m)");
    v("discretize", discretize, "one ray per distinct end cell");
    v("pixel_stride", pixel_stride, "use every n-th pixel");
    v("far_free_stride_px", far_free_stride_px,
      "depth beyond max_depth_m: every n-th pixel's ray carves free space (0 = dropped)");
  }
  Status Validate() const;
};

/// Not thread-safe.
class OctreeMap final : public StaticMap {
 public:
  explicit OctreeMap(const OctreeOptions& options);
  ~OctreeMap() override;
  /// A map read from an OctoMap file (io/octree_io.h: ".ot" keeps the log-odds, ".bt" only
  /// occupied or free, read as OctoMap's clamping bounds); its resolution and sensor model are
  /// the file's, the other options `options`'. Errors name the file.
  static StatusOr<std::unique_ptr<OctreeMap>> Read(const std::filesystem::path& path,
                                                   const OctreeOptions& options = {});

  std::string name() const override { return "octree"; }
  Status Integrate(const MapInput& input) override;
  /// Writes octree.bt (binary, occupancy only) and octree.ot (full, with probabilities).
  Status Save(const std::filesystem::path& directory) override;
  std::map<std::string, double> Stats() const override;
  /// The nodes' size and a child pointer each (OctoMap's exact figure walks the tree).
  size_t MemoryBytes() const override;

  const octomap::OcTree& tree() const { return *tree_; }
  /// Occupancy of the leaf at p_world: +1 occupied, 0 free, -1 unknown.
  int Occupancy(const Eigen::Vector3d& p_world) const;
  /// The occupancy log-odds of the leaf at p_world (> 0 occupied-leaning, OctoMap's clamping
  /// keeps it in [-2, 3.5]); nullopt where nothing was seen.
  std::optional<float> LogOdds(const Eigen::Vector3d& p_world) const;
  double resolution_m() const { return options_.resolution_m; }
  /// The log-odds one hit adds (the sensor model's prob_hit: 0.85 by default).
  double hit_log_odds() const;

 private:
  OctreeMap(const OctreeOptions& options, std::unique_ptr<octomap::OcTree> tree);

  OctreeOptions options_;
  std::unique_ptr<octomap::OcTree> tree_;
  size_t frames_ = 0;
  size_t points_ = 0;
};

}  // namespace hybridmap
