#pragma once
/// Geometric evaluation of a reconstruction against a reference: nearest-neighbour distances
/// both ways between point clouds (world frame, metres), their statistics, and precision,
/// recall and F-score at a distance threshold (as in the Tanks and Temples benchmark).
///
/// accuracy: distances from each estimate point to the nearest reference point.
/// completeness: distances from each reference point to the nearest estimate point.
/// precision: share of estimate points closer than the threshold to the reference.
/// recall: share of reference points closer than the threshold to the estimate.

#include <cstddef>
#include <limits>
#include <string>
#include <utility>
#include <vector>

#include "hybridmap/core/mesh.h"
#include "hybridmap/core/status.h"
#include "hybridmap/core/thread_pool.h"

namespace hybridmap {

struct ReconstructionEvalOptions {
  /// Distance threshold for precision and recall, metres (> 0).
  double threshold_m = 0.05;
  /// Percentiles to report, each in [0, 100].
  std::vector<double> percentiles = {50, 90, 95};
  /// Distances above this (metres) are left out of the distance statistics (they are counted in
  /// DistanceStats::excluded) but still count as misses for precision and recall. Infinite by
  /// default: every distance is reported as it is, nothing is clamped.
  double max_distance_m = std::numeric_limits<double>::infinity();
};

/// Statistics of a set of distances (metres). All zero when count is 0.
struct DistanceStats {
  size_t count = 0;     // distances included
  size_t excluded = 0;  // distances above max_distance_m, left out
  double mean_m = 0;
  double median_m = 0;
  double rmse_m = 0;
  double max_m = 0;
  /// (percentile in [0, 100], distance), in the order of the options; linear interpolation
  /// between order statistics (numpy's default), so percentile 50 is the median.
  std::vector<std::pair<double, double>> percentiles_m;
};

struct ReconstructionEval {
  DistanceStats accuracy;      // estimate -> reference
  DistanceStats completeness;  // reference -> estimate
  double precision = 0;        // in [0, 1], at threshold_m
  double recall = 0;           // in [0, 1], at threshold_m
  double f_score = 0;          // harmonic mean of precision and recall; 0 when both are 0
  double threshold_m = 0;
  size_t estimate_points = 0;
  size_t reference_points = 0;
};

/// Evaluates `estimate` against `reference` (both world frame, metres). Fails with
/// InvalidArgument when either cloud is empty or an option is out of range. `pool` (optional)
/// parallelises the nearest-neighbour searches.
StatusOr<ReconstructionEval> EvaluateReconstruction(const PointCloud& reference,
                                                    const PointCloud& estimate,
                                                    const ReconstructionEvalOptions& options = {},
                                                    ThreadPool* pool = nullptr);

/// For each point of `from`, the Euclidean distance (metres) to the nearest point of `to`,
/// found with a k-d tree over `to`; +infinity for every point when `to` is empty. Parallel
/// over `from` when `pool` is given.
std::vector<float> NearestDistances(const PointCloud& from, const PointCloud& to,
                                    ThreadPool* pool = nullptr);

/// Statistics of `distances` (metres) with the percentiles and max_distance_m of `options`.
DistanceStats ComputeDistanceStats(const std::vector<float>& distances,
                                   const ReconstructionEvalOptions& options);

/// A JSON object with the keys accuracy_m, accuracy_median_m, accuracy_rmse_m,
/// accuracy_percentiles_m ({"50": value, ...}), the same four for completeness, precision,
/// recall, f_score, threshold_m, estimate_points and reference_points (distances in metres).
std::string ToJson(const ReconstructionEval& eval);

}  // namespace hybridmap
