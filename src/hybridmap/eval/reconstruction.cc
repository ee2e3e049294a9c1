#include "hybridmap/eval/reconstruction.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <nanoflann.hpp>
#include <nlohmann/json.hpp>

namespace hybridmap {
namespace {

// nanoflann's view of a point vector.
class PointsAdaptor {
 public:
  explicit PointsAdaptor(const std::vector<Eigen::Vector3f>& points) : points_(points) {}
  size_t kdtree_get_point_count() const { return points_.size(); }
  float kdtree_get_pt(size_t index, size_t dim) const {
    return points_[index][static_cast<Eigen::Index>(dim)];
  }
  template <class BBox>
  bool kdtree_get_bbox(BBox& /*bbox*/) const {
    return false;  // let nanoflann compute it
  }

 private:
  const std::vector<Eigen::Vector3f>& points_;
};

using KdTree =
    nanoflann::KDTreeSingleIndexAdaptor<nanoflann::L2_Simple_Adaptor<float, PointsAdaptor>,
                                        PointsAdaptor, 3, size_t>;

// Linear interpolation between order statistics of sorted values (numpy's default).
double Percentile(const std::vector<float>& sorted, double percentile) {
  if (sorted.empty()) return 0;
  const double position = percentile / 100.0 * static_cast<double>(sorted.size() - 1);
  const size_t lo = static_cast<size_t>(std::floor(position));
  const size_t hi = std::min(lo + 1, sorted.size() - 1);
  const double frac = position - static_cast<double>(lo);
  return sorted[lo] + frac * (static_cast<double>(sorted[hi]) - sorted[lo]);
}

double ShareBelow(const std::vector<float>& distances, double threshold) {
  size_t n = 0;
  for (float d : distances) n += d < threshold;
  return distances.empty() ? 0.0 : static_cast<double>(n) / static_cast<double>(distances.size());
}

Status ValidateOptions(const ReconstructionEvalOptions& options) {
  if (!(options.threshold_m > 0) || !std::isfinite(options.threshold_m)) {
    return InvalidArgumentError(
        fmt::format("reconstruction eval threshold_m={} must be positive", options.threshold_m));
  }
  for (double p : options.percentiles) {
    if (!(p >= 0 && p <= 100)) {
      return InvalidArgumentError(
          fmt::format("reconstruction eval percentile {} is outside [0, 100]", p));
    }
  }
  if (!(options.max_distance_m > 0)) {
    return InvalidArgumentError(fmt::format(
        "reconstruction eval max_distance_m={} must be positive", options.max_distance_m));
  }
  return Status::Ok();
}

std::string PercentileKey(double percentile) { return fmt::format("{}", percentile); }

}  // namespace

std::vector<float> NearestDistances(const PointCloud& from, const PointCloud& to,
                                    ThreadPool* pool) {
  std::vector<float> distances(from.size(), std::numeric_limits<float>::infinity());
  if (from.empty() || to.empty()) return distances;
  const PointsAdaptor adaptor(to.points);
  const KdTree tree(3, adaptor, nanoflann::KDTreeSingleIndexAdaptorParams(10));
  auto search = [&](int begin, int end) {
    for (int i = begin; i < end; ++i) {
      size_t index = 0;
      float squared = 0;
      nanoflann::KNNResultSet<float> result(1);
      result.init(&index, &squared);
      tree.findNeighbors(result, from.points[i].data(), nanoflann::SearchParams());
      if (result.size() == 1) distances[i] = std::sqrt(squared);
    }
  };
  HM_CHECK(from.size() <= static_cast<size_t>(std::numeric_limits<int>::max()));
  const int count = static_cast<int>(from.size());
  if (pool != nullptr) {
    pool->ParallelFor(count, search);
  } else {
    search(0, count);
  }
  return distances;
}

DistanceStats ComputeDistanceStats(const std::vector<float>& distances,
                                   const ReconstructionEvalOptions& options) {
  DistanceStats stats;
  std::vector<float> kept;
  kept.reserve(distances.size());
  for (float d : distances) {
    if (static_cast<double>(d) <= options.max_distance_m) {
      kept.push_back(d);
    } else {
      ++stats.excluded;
    }
  }
  stats.count = kept.size();
  for (double p : options.percentiles) stats.percentiles_m.emplace_back(p, 0.0);
  if (kept.empty()) return stats;
  std::sort(kept.begin(), kept.end());
  double sum = 0, sum_squares = 0;
  for (float d : kept) {
    sum += d;
    sum_squares += static_cast<double>(d) * d;
  }
  const double n = static_cast<double>(kept.size());
  stats.mean_m = sum / n;
  stats.rmse_m = std::sqrt(sum_squares / n);
  stats.median_m = Percentile(kept, 50);
  stats.max_m = kept.back();
  for (auto& [p, value] : stats.percentiles_m) value = Percentile(kept, p);
  return stats;
}

StatusOr<ReconstructionEval> EvaluateReconstruction(const PointCloud& reference,
                                                    const PointCloud& estimate,
                                                    const ReconstructionEvalOptions& options,
                                                    ThreadPool* pool) {
  if (reference.empty()) return InvalidArgumentError("reconstruction eval: reference is empty");
  if (estimate.empty()) return InvalidArgumentError("reconstruction eval: estimate is empty");
  HM_RETURN_IF_ERROR(ValidateOptions(options));
  const std::vector<float> to_reference = NearestDistances(estimate, reference, pool);
  const std::vector<float> to_estimate = NearestDistances(reference, estimate, pool);

  ReconstructionEval eval;
  eval.accuracy = ComputeDistanceStats(to_reference, options);
  eval.completeness = ComputeDistanceStats(to_estimate, options);
  eval.precision = ShareBelow(to_reference, options.threshold_m);
  eval.recall = ShareBelow(to_estimate, options.threshold_m);
  const double sum = eval.precision + eval.recall;
  eval.f_score = sum > 0 ? 2.0 * eval.precision * eval.recall / sum : 0.0;
  eval.threshold_m = options.threshold_m;
  eval.estimate_points = estimate.size();
  eval.reference_points = reference.size();
  return eval;
}

std::string ToJson(const ReconstructionEval& eval) {
  auto percentiles = [](const DistanceStats& stats) {
    nlohmann::ordered_json object = nlohmann::ordered_json::object();
    for (const auto& [p, value] : stats.percentiles_m) object[PercentileKey(p)] = value;
    return object;
  };
  nlohmann::ordered_json j;
  j["accuracy_m"] = eval.accuracy.mean_m;
  j["accuracy_median_m"] = eval.accuracy.median_m;
  j["accuracy_rmse_m"] = eval.accuracy.rmse_m;
  j["accuracy_percentiles_m"] = percentiles(eval.accuracy);
  j["completeness_m"] = eval.completeness.mean_m;
  j["completeness_median_m"] = eval.completeness.median_m;
  j["completeness_rmse_m"] = eval.completeness.rmse_m;
  j["completeness_percentiles_m"] = percentiles(eval.completeness);
  j["precision"] = eval.precision;
  j["recall"] = eval.recall;
  j["f_score"] = eval.f_score;
  j["threshold_m"] = eval.threshold_m;
  j["estimate_points"] = eval.estimate_points;
  j["reference_points"] = eval.reference_points;
  return j.dump(2);
}

}  // namespace hybridmap
