#pragma once
/// Post-processing of estimated depth, the paper's section III-C.3, each step switchable:
///  0. (original code only) zero a border of `border_px`;
///  1. temporal inconsistency filtering: a pixel is kept only if, back-projected to the world
///     and projected into the previous depth image, it lands on a valid previous depth whose
///     world point is within `temporal_max_distance_m`;
///  2. truncation: depth beyond `max_depth_m` is dropped;
///     (original code) the whole image is dropped when less than `min_valid_fraction` is valid;
///  3. small depth-region removal: a 5x5 depth-edge map (a pixel is an edge if a neighbour's depth
///     differs by more than `region_edge_threshold_m`), 8-connected components of non-edge pixels
///     smaller than the scaled `min_region_px` are dropped, and so are the edge pixels;
///  4. a 5x5 median filter.
/// "Previous depth" is the previous frame's *raw* estimate (as the original code, `temporal_
/// previous = raw`) or its post-processed result (`filtered`).

#include <cstdint>
#include <deque>
#include <optional>
#include <string>
#include <vector>

#include "hybridmap/core/camera.h"
#include "hybridmap/core/image.h"
#include "hybridmap/core/status.h"
#include "hybridmap/core/transform.h"

namespace hybridmap {

struct PostProcessOptions {
  int border_px = 0;  // the original code: 40 (at the input resolution)
  bool temporal_filter = true;
  double temporal_max_distance_m = 0.1;
  /// "raw" (the original code: the previous unprocessed estimate) or "filtered".
  std::string temporal_previous = "raw";
  /// The original code returns nothing for the first estimate (it only starts the history).
  bool temporal_drop_first = false;
  /// Generalisation: compare with the last `temporal_frames` previous depths and keep a pixel
  /// consistent with at least `temporal_min_consistent` of them (capped at the history's size).
  /// 1 and 1: the paper's filter.
  int temporal_frames = 1;
  int temporal_min_consistent = 1;
  bool truncate = true;
  double max_depth_m = 4.0;
  double min_valid_fraction = 0.0;
  /// Off by default: measured on the HoloLens sequence it removes most estimated depth (see
  /// docs/evaluation/depth.md, "Monocular depth").
  bool remove_small_regions = false;
  int region_window_px = 5;
  double region_edge_threshold_m = 0.05;
  /// Components smaller than min_region_px * (pixels / min_region_reference_pixels) are removed
  /// (the threshold scales with the image area; reference 0: no scaling).
  int min_region_px = 5000;
  int min_region_reference_pixels = 640 * 480;
  /// Whether invalid (zero) neighbours make a pixel an edge (the original code: yes). With
  /// holes in the depth that shatters the image into small regions, so the default is no.
  bool invalid_neighbours_are_edges = false;
  bool median = true;
  int median_px = 5;
  /// The median of the valid neighbours only, and only at valid pixels (holes neither grow nor
  /// shrink); off: OpenCV's medianBlur over all pixels, zeros included (the original code).
  bool median_valid_only = true;

  template <typename V>
  void Visit(V& v) {
    v("border_px", border_px, "zero this many border pixels first (the original code: 40)");
    v("temporal_filter", temporal_filter, "drop pixels inconsistent with the previous depth");
    v("temporal_max_distance_m", temporal_max_distance_m, "world-space distance allowed (m)");
    v("temporal_previous", temporal_previous, "previous depth: raw (the original's) or filtered");
    v("temporal_drop_first", temporal_drop_first, "no output for the first frame (original)");
    v("temporal_frames", temporal_frames, "previous depths compared with (1 = the paper's)");
    v("temporal_min_consistent", temporal_min_consistent,
      "keep pixels consistent with at least this many of them");
    v("truncate", truncate, "drop depth beyond max_depth_m");
    v("max_depth_m", max_depth_m, "truncation depth (m)");
    v("min_valid_fraction", min_valid_fraction, "drop the whole image below this valid fraction");
    v("remove_small_regions", remove_small_regions, "drop small connected depth regions");
    v("region_window_px", region_window_px, "edge-map window (pixels, odd)");
    v("region_edge_threshold_m", region_edge_threshold_m, "edge when a neighbour differs more (m)");
    v("min_region_px", min_region_px, "smallest kept region at the reference size (pixels)");
    v("min_region_reference_pixels", min_region_reference_pixels,
      "image area at which min_region_px applies (scaled by area; 0 = unscaled)");
    v("invalid_neighbours_are_edges", invalid_neighbours_are_edges,
      "invalid neighbours make edges (the original's; shatters depth with holes)");
    v("median", median, "median filter");
    v("median_px", median_px, "median window: 3 or 5");
    v("median_valid_only", median_valid_only,
      "median of valid neighbours at valid pixels (off: the original's, zeros included)");
  }
  Status Validate() const;

  /// The paper's / original code's full post-processing (with its 40 px border and invalid
  /// neighbours as edges).
  static PostProcessOptions Original();
  /// Spatial steps only (truncation, region removal, median), as the paper's ablation.
  static PostProcessOptions SpatialOnly();
  /// Every step off.
  static PostProcessOptions None();
};

/// The per-step functions (each in place; 0 = invalid).
void ZeroBorder(int border_px, DepthImage* depth);
void TruncateDepth(double max_depth_m, DepthImage* depth);
/// Keeps pixels consistent with `previous` (taken at `world_from_previous` with `camera`; same
/// size as `depth`). Returns the number of pixels removed.
/// Adds 1 to `counts` (one per pixel of `depth`) where the pixel is consistent with `previous`.
void CountTemporalConsistency(const DepthImage& previous, const Rigid3d& world_from_previous,
                              const Rigid3d& world_from_current, const PinholeCamera& camera,
                              double max_distance_m, const DepthImage& depth,
                              std::vector<std::uint8_t>* counts);
size_t FilterTemporalInconsistencies(const DepthImage& previous, const Rigid3d& world_from_previous,
                                     const Rigid3d& world_from_current, const PinholeCamera& camera,
                                     double max_distance_m, DepthImage* depth);
/// The effective minimum region size for an image of `pixels` pixels.
int ScaledMinRegionPx(const PostProcessOptions& options, size_t pixels);
/// Small-region removal (edge map, 8-connected components, min_region_px already scaled).
Status RemoveSmallRegions(int window_px, double edge_threshold_m, int min_region_px,
                          bool invalid_neighbours_are_edges, DepthImage* depth);
/// `valid_only`: see PostProcessOptions::median_valid_only.
Status MedianFilter(int window_px, bool valid_only, DepthImage* depth);

/// Runs the enabled steps in order and keeps the temporal history. Not thread-safe.
class DepthPostProcessor {
 public:
  explicit DepthPostProcessor(const PostProcessOptions& options) : options_(options) {}

  /// Post-processes `depth` (in `camera`, at `world_from_camera`) in place. Returns false when
  /// the image is dropped entirely (first frame with temporal_drop_first, or too few valid).
  StatusOr<bool> Process(const Rigid3d& world_from_camera, const PinholeCamera& camera,
                         DepthImage* depth);
  void Reset() { history_.clear(); }
  const PostProcessOptions& options() const { return options_; }

 private:
  struct Previous {
    DepthImage depth;
    Rigid3d world_from_camera;
    PinholeCamera camera;
  };
  void PushHistory(Previous&& previous);

  PostProcessOptions options_;
  std::deque<Previous> history_;  // newest last
  std::vector<std::uint8_t> counts_;
};

}  // namespace hybridmap
