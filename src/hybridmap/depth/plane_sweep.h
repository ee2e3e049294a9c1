#pragma once
/// Plane-sweep multi-view stereo from known poses, on the CPU: fronto-parallel planes spaced
/// uniformly in inverse depth, a ZNCC or census cost over a square window between the reference
/// image and each source image warped by the plane's homography, a robust combination over the
/// sources (the mean of the best k, so that a source in which the point is occluded is
/// outvoted), semi-global aggregation along 4 or 8 paths, winner-takes-all with parabolic
/// sub-pixel refinement, and a per-pixel confidence with a multi-view consistency check.
/// The sweep streams rows (a ring of warped rows and running column sums per plane and source),
/// so that its working set stays in the cache; its loops are compiled for AVX2 and for the
/// baseline and chosen at run time.

#include <cstdint>
#include <optional>
#include <span>
#include <string>
#include <utility>
#include <vector>

#include "hybridmap/core/camera.h"
#include "hybridmap/core/image.h"
#include "hybridmap/core/status.h"
#include "hybridmap/core/thread_pool.h"
#include "hybridmap/core/transform.h"
#include "hybridmap/depth/keyframes.h"

namespace hybridmap {

struct PlaneSweepOptions {
  /// Depth hypotheses, uniform in inverse depth over [min_depth_m, max_depth_m].
  int num_planes = 64;
  /// 0.5 m rather than nearer: at 64 planes the step is then about a pixel of disparity for the
  /// HoloLens baselines, and indoors hardly anything is seen nearer (measured:
  /// docs/evaluation/depth.md).
  double min_depth_m = 0.5;
  double max_depth_m = 5.0;
  /// Matching cost: "zncc" (1 - ZNCC in [0, 2]) or "census" (the Hamming distance of census
  /// descriptors over the window, normalised to [0, 2] so that an uncorrelated match costs about
  /// 1 as with ZNCC; the thresholds below apply on that scale).
  std::string cost = "zncc";
  /// Matching window: (2 r + 1)^2 pixels (census: every pixel up to r = 3, every other one for
  /// r in [4, 7]).
  int window_radius_px = 3;
  /// Per plane and pixel, the cost is the mean of the best k source costs (occlusion robust).
  /// 1 (the best source alone) measured better than 2 on the HoloLens sequence: same accuracy,
  /// completeness 0.129 -> 0.115 m (docs/evaluation/depth.md).
  int best_k_sources = 1;
  /// Semi-global aggregation: 0 (off), 4 paths (horizontal and vertical) or 8 (and the
  /// diagonals); penalties on the cost scale.
  int sgm_paths = 4;
  double sgm_p1 = 0.3;
  double sgm_p2 = 3.0;
  bool subpixel = true;
  /// A pixel is kept when its matching cost (1 - ZNCC, mean of the best k) at the chosen depth
  /// is at most this (2 keeps all) ...
  double max_matching_cost = 0.5;
  /// ... its aggregated cost beats every hypothesis more than `margin_exclusion` planes away by
  /// this margin (per path; 0 keeps all; exclusion 0 = num_planes / 64 rounded up, the same
  /// inverse-depth span as one plane of 64) ...
  double min_margin = 0.1;
  int margin_exclusion = 0;
  /// ... at least this many sources (capped at their number) agree, each with a cost of at most
  /// consistency_max_cost at the chosen plane (0 = no consistency check) ...
  /// (Default 1: with best_k_sources 1 the best source must agree, which max_matching_cost
  /// already implies; 2 makes both sources agree: accuracy 0.075 -> 0.071 m, completeness
  /// 0.115 -> 0.132 m on the HoloLens sequence.)
  int min_consistent_views = 1;
  double consistency_max_cost = 0.7;
  /// ... and the reference window is textured: its grey standard deviation is at least this.
  double min_texture_std = 2.0;

  template <typename V>
  void Visit(V& v) {
    v("num_planes", num_planes, "depth hypotheses, uniform in inverse depth");
    v("min_depth_m", min_depth_m, "nearest hypothesis (m)");
    v("max_depth_m", max_depth_m, "farthest hypothesis (m)");
    v("cost", cost, "matching cost: zncc or census");
    v("window_radius_px", window_radius_px, "matching window radius (pixels)");
    v("best_k_sources", best_k_sources, "cost = mean of the best k source costs");
    v("sgm_paths", sgm_paths, "semi-global aggregation paths: 0, 4 or 8");
    v("sgm_p1", sgm_p1, "SGM penalty for a one-plane step (1 - ZNCC scale)");
    v("sgm_p2", sgm_p2, "SGM penalty for a larger jump (1 - ZNCC scale)");
    v("subpixel", subpixel, "parabolic sub-plane refinement");
    v("max_matching_cost", max_matching_cost, "keep pixels with 1 - ZNCC at most this (2: all)");
    v("min_margin", min_margin, "keep pixels whose aggregated cost margin is at least this");
    v("margin_exclusion", margin_exclusion,
      "planes around the best left out of the margin (0 = num_planes / 64)");
    v("min_consistent_views", min_consistent_views,
      "sources that must agree (cost <= consistency_max_cost); 0 = off");
    v("consistency_max_cost", consistency_max_cost, "a source agrees at this cost or less");
    v("min_texture_std", min_texture_std, "reference windows with less grey std are invalid");
  }
  Status Validate() const;
};

/// Testing: with `portable` true, the sweep runs its portable loops even where the CPU has
/// AVX2 and FMA (the explicit AVX2 paths are otherwise chosen at run time). Returns whether the
/// AVX2 paths exist on this CPU (false: the portable loops always run).
bool UsePortablePlaneSweepLoopsForTesting(bool portable);

/// One view: a grey image with its intrinsics and pose.
struct StereoView {
  const GreyImage* grey = nullptr;
  PinholeCamera camera;  // of *grey
  Rigid3d world_from_camera;
};

/// Reuses its buffers between calls (no allocation per frame once the size is stable). Not
/// thread-safe: one caller at a time; it uses `pool` (may be null: one thread) inside.
class PlaneSweepStereo {
 public:
  /// `options` must be valid; `pool` must outlive this object.
  PlaneSweepStereo(const PlaneSweepOptions& options, ThreadPool* pool);
  ~PlaneSweepStereo();
  PlaneSweepStereo(const PlaneSweepStereo&) = delete;
  PlaneSweepStereo& operator=(const PlaneSweepStereo&) = delete;

  /// Depth (metres along the reference's optical axis, 0 = invalid) and confidence (in [0, 1],
  /// 0 where invalid) at the reference's size. Fails when there are no sources or a source's
  /// size differs from the reference's.
  Status Compute(const StereoView& reference, std::span<const StereoView> sources,
                 DepthImage* depth, Image<float>* confidence);

  /// Sweep planes perpendicular to `up` (a world unit vector) at `num_planes` heights
  /// min_height_m..max_height_m along it (floor-parallel planes with up = gravity up) instead of
  /// the fronto-parallel ones; empty: fronto-parallel. Every plane's homography stays linear
  /// along a row, so the sweep runs unchanged; a pixel whose ray does not meet the chosen plane
  /// ahead of the camera (0.1-10 m) is invalid.
  struct PlaneFamily {
    Eigen::Vector3d up = Eigen::Vector3d::UnitZ();
    double min_height_m = 0.0, max_height_m = 1.0;
  };
  void SetPlaneFamily(const std::optional<PlaneFamily>& family) { family_ = family; }
  /// The inverse depth (1/m) of plane i.
  double PlaneInverseDepth(double i) const;
  const PlaneSweepOptions& options() const { return options_; }

 private:
  struct GroupScratch;
  void Resize(int width, int height, int num_sources);
  // Whether the source-agreement check runs (not when the options already imply it).
  bool ConsistencyChecked() const;
  void SweepGroup(int group, const StereoView& reference, std::span<const StereoView> sources);
  void Aggregate();
  void SelectDepth(int y_begin, int y_end, int num_sources, DepthImage* depth,
                   Image<float>* confidence) const;

  PlaneSweepOptions options_;
  ThreadPool* pool_;
  int width_ = 0, height_ = 0, num_sources_ = 0;
  std::vector<float> ref_mean_, ref_inv_std_;  // per pixel, over the window
  std::vector<std::uint64_t> ref_census_;      // per pixel (census cost)
  std::vector<std::pair<int, int>> census_offsets_;
  std::vector<float> ref_sq_, ref_tmp_, ref_sum_, ref_sum_sq_;  // reference statistics scratch
  // Fixed point: cost * 100 (see plane_sweep.cc).
  std::vector<std::uint16_t> cost_;                  // [pixel][plane], matching cost
  std::vector<std::uint16_t> aggregated_;            // [pixel][plane]
  std::vector<std::uint8_t> source_cost_;            // [source][pixel][plane], cost * 100
  std::vector<std::uint16_t> path_prev_, path_cur_;  // SGM rows, width x planes each
  std::vector<std::uint16_t> path_min_;              // SGM: minimum of path_prev_ per column
  std::vector<std::uint16_t> diagonal_agg_;          // 8 paths: the upward diagonals' sum
  std::vector<std::uint16_t> diagonal_rows_;         // 8 paths: [pass][prev, cur][path][x][plane]
  std::vector<std::uint16_t> diagonal_min_;          // 8 paths: [pass][path][prev, cur][x]
  std::vector<GroupScratch> groups_;
  std::vector<Eigen::Vector3f> coeffs_;  // per plane: inverse depth = coeffs . (x, y, 1)
  std::optional<PlaneFamily> family_;
  // Per-source homography pieces (per frame): h = A (x, y, 1) + rho b.
  std::vector<Eigen::Matrix3f> a_;
  std::vector<Eigen::Vector3f> b_;
};

}  // namespace hybridmap
