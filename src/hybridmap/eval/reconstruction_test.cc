#include "hybridmap/eval/reconstruction.h"

#include <gtest/gtest.h>

#include <cmath>
#include <nlohmann/json.hpp>
#include <random>

namespace hybridmap {
namespace {

// A square grid in the z = `z` plane, x and y in [x0, x0 + n * spacing).
PointCloud Grid(int n, double spacing, double x0 = 0, double z = 0) {
  PointCloud c;
  for (int j = 0; j < n; ++j) {
    for (int i = 0; i < n; ++i) c.points.emplace_back(x0 + i * spacing, j * spacing, z);
  }
  return c;
}

PointCloud RandomCloud(int n, std::mt19937* rng) {
  std::uniform_real_distribution<float> u(-2.0f, 2.0f);
  PointCloud c;
  for (int i = 0; i < n; ++i) c.points.emplace_back(u(*rng), u(*rng), u(*rng));
  return c;
}

TEST(ReconstructionEvalTest, IdenticalCloudsAreExact) {
  const PointCloud c = Grid(30, 0.01);
  const StatusOr<ReconstructionEval> eval = EvaluateReconstruction(c, c, {});
  ASSERT_TRUE(eval.ok()) << eval.status().ToString();
  EXPECT_EQ(eval->accuracy.mean_m, 0);
  EXPECT_EQ(eval->accuracy.max_m, 0);
  EXPECT_EQ(eval->completeness.rmse_m, 0);
  EXPECT_EQ(eval->precision, 1);
  EXPECT_EQ(eval->recall, 1);
  EXPECT_EQ(eval->f_score, 1);
  EXPECT_EQ(eval->estimate_points, 900u);
  EXPECT_EQ(eval->reference_points, 900u);
  EXPECT_EQ(eval->accuracy.count, 900u);
  EXPECT_EQ(eval->threshold_m, 0.05);
}

TEST(ReconstructionEvalTest, PlaneShiftedAlongItsNormal) {
  // A dense plane (5 mm spacing) and the same plane 1 cm above: every distance is 1 cm.
  const PointCloud reference = Grid(60, 0.005);
  const PointCloud estimate = Grid(60, 0.005, 0.0, 0.01);
  ThreadPool pool(2);
  const StatusOr<ReconstructionEval> eval = EvaluateReconstruction(reference, estimate, {}, &pool);
  ASSERT_TRUE(eval.ok());
  EXPECT_NEAR(eval->accuracy.mean_m, 0.01, 1e-6);
  EXPECT_NEAR(eval->accuracy.median_m, 0.01, 1e-6);
  EXPECT_NEAR(eval->accuracy.rmse_m, 0.01, 1e-6);
  EXPECT_NEAR(eval->completeness.mean_m, 0.01, 1e-6);
  EXPECT_EQ(eval->f_score, 1);
  // At a threshold below the shift nothing matches.
  ReconstructionEvalOptions strict;
  strict.threshold_m = 0.005;
  const StatusOr<ReconstructionEval> strict_eval =
      EvaluateReconstruction(reference, estimate, strict);
  ASSERT_TRUE(strict_eval.ok());
  EXPECT_EQ(strict_eval->precision, 0);
  EXPECT_EQ(strict_eval->recall, 0);
  EXPECT_EQ(strict_eval->f_score, 0);
}

TEST(ReconstructionEvalTest, DisjointPartsGiveKnownPrecisionAndRecall) {
  // Reference = A + B, estimate = A + C; B and C are far from everything.
  const PointCloud a = Grid(10, 0.01);             // 100 points
  const PointCloud b = Grid(10, 0.01, 5.0);        // 100 points
  const PointCloud c = Grid(10, 0.01, -5.0, 1.0);  // 100 points
  PointCloud reference = a, estimate = a;
  reference.points.insert(reference.points.end(), b.points.begin(), b.points.end());
  for (int k = 0; k < 3; ++k) {
    for (const auto& p : c.points) estimate.points.push_back(p + Eigen::Vector3f(0, 0, k));
  }
  const StatusOr<ReconstructionEval> eval = EvaluateReconstruction(reference, estimate, {});
  ASSERT_TRUE(eval.ok());
  EXPECT_DOUBLE_EQ(eval->precision, 100.0 / 400.0);
  EXPECT_DOUBLE_EQ(eval->recall, 100.0 / 200.0);
  EXPECT_NEAR(eval->f_score, 1.0 / 3.0, 1e-12);
  EXPECT_EQ(eval->estimate_points, 400u);
  EXPECT_EQ(eval->reference_points, 200u);
}

TEST(ReconstructionEvalTest, PercentilesOfAKnownDistribution) {
  // One reference point at the origin, estimate points at 0, 1, ..., 100 cm from it.
  PointCloud reference;
  reference.points.emplace_back(0, 0, 0);
  PointCloud estimate;
  for (int i = 100; i >= 0; --i) estimate.points.emplace_back(0.01f * i, 0, 0);
  ReconstructionEvalOptions options;
  options.percentiles = {0, 25, 50, 90, 95, 99.5, 100};
  options.threshold_m = 0.045;
  const StatusOr<ReconstructionEval> eval = EvaluateReconstruction(reference, estimate, options);
  ASSERT_TRUE(eval.ok());
  const DistanceStats& acc = eval->accuracy;
  EXPECT_EQ(acc.count, 101u);
  EXPECT_NEAR(acc.mean_m, 0.5, 1e-6);
  EXPECT_NEAR(acc.median_m, 0.5, 1e-6);
  EXPECT_NEAR(acc.max_m, 1.0, 1e-6);
  // rmse = sqrt(sum i^2 / 101) cm = sqrt(100 * 101 * 201 / 6 / 101) cm.
  EXPECT_NEAR(acc.rmse_m, 0.01 * std::sqrt(100.0 * 201.0 / 6.0), 1e-6);
  ASSERT_EQ(acc.percentiles_m.size(), options.percentiles.size());
  for (size_t k = 0; k < options.percentiles.size(); ++k) {
    EXPECT_EQ(acc.percentiles_m[k].first, options.percentiles[k]);
    EXPECT_NEAR(acc.percentiles_m[k].second, 0.01 * options.percentiles[k], 1e-6);
  }
  EXPECT_EQ(eval->completeness.max_m, 0);
  EXPECT_NEAR(eval->precision, 5.0 / 101.0, 1e-12);  // 0..4 cm are below 4.5 cm
  EXPECT_EQ(eval->recall, 1);

  // max_distance_m leaves the far distances out of the statistics only.
  options.max_distance_m = 0.495;
  const StatusOr<ReconstructionEval> capped = EvaluateReconstruction(reference, estimate, options);
  ASSERT_TRUE(capped.ok());
  EXPECT_EQ(capped->accuracy.count, 50u);
  EXPECT_EQ(capped->accuracy.excluded, 51u);
  EXPECT_NEAR(capped->accuracy.max_m, 0.49, 1e-6);
  EXPECT_NEAR(capped->precision, 5.0 / 101.0, 1e-12);
}

TEST(ReconstructionEvalTest, PercentileInterpolatesBetweenOrderStatistics) {
  ReconstructionEvalOptions options;
  options.percentiles = {50, 75};
  const DistanceStats s = ComputeDistanceStats({4.0f, 1.0f, 2.0f, 3.0f}, options);
  EXPECT_DOUBLE_EQ(s.median_m, 2.5);
  EXPECT_DOUBLE_EQ(s.percentiles_m[1].second, 3.25);
  EXPECT_DOUBLE_EQ(s.mean_m, 2.5);
  const DistanceStats empty = ComputeDistanceStats({}, options);
  EXPECT_EQ(empty.count, 0u);
  EXPECT_EQ(empty.mean_m, 0);
  EXPECT_EQ(empty.percentiles_m.size(), 2u);
}

TEST(ReconstructionEvalTest, RejectsEmptyCloudsAndBadOptions) {
  const PointCloud c = Grid(3, 0.1);
  EXPECT_EQ(EvaluateReconstruction(PointCloud{}, c, {}).status().code(),
            StatusCode::kInvalidArgument);
  EXPECT_EQ(EvaluateReconstruction(c, PointCloud{}, {}).status().code(),
            StatusCode::kInvalidArgument);
  ReconstructionEvalOptions bad;
  bad.threshold_m = 0;
  EXPECT_FALSE(EvaluateReconstruction(c, c, bad).ok());
  bad = {};
  bad.percentiles = {101};
  EXPECT_NE(EvaluateReconstruction(c, c, bad).status().message().find("101"), std::string::npos);
}

TEST(NearestDistancesTest, MatchesBruteForce) {
  std::mt19937 rng(42);
  const PointCloud to = RandomCloud(700, &rng);
  const PointCloud from = RandomCloud(500, &rng);
  ThreadPool pool(3);
  const std::vector<float> serial = NearestDistances(from, to);
  const std::vector<float> parallel = NearestDistances(from, to, &pool);
  ASSERT_EQ(serial.size(), from.size());
  EXPECT_EQ(serial, parallel);
  for (size_t i = 0; i < from.size(); ++i) {
    double best = std::numeric_limits<double>::infinity();
    for (const auto& q : to.points) {
      best = std::min(best, (from.points[i] - q).cast<double>().norm());
    }
    EXPECT_NEAR(serial[i], best, 1e-5) << i;
  }
  // Nothing to search: infinite distances.
  const std::vector<float> none = NearestDistances(from, PointCloud{});
  ASSERT_EQ(none.size(), from.size());
  EXPECT_TRUE(std::isinf(none[0]));
  EXPECT_TRUE(NearestDistances(PointCloud{}, to).empty());
}

TEST(ReconstructionEvalTest, JsonHasTheDocumentedKeys) {
  PointCloud reference;
  reference.points.emplace_back(0, 0, 0);
  PointCloud estimate;
  for (int i = 0; i <= 10; ++i) estimate.points.emplace_back(0.01f * i, 0, 0);
  ReconstructionEvalOptions options;
  options.percentiles = {50, 90, 99.5};
  const StatusOr<ReconstructionEval> eval = EvaluateReconstruction(reference, estimate, options);
  ASSERT_TRUE(eval.ok());
  const nlohmann::json j = nlohmann::json::parse(ToJson(*eval));
  for (const char* key :
       {"accuracy_m", "accuracy_median_m", "completeness_m", "completeness_median_m",
        "accuracy_percentiles_m", "completeness_percentiles_m", "accuracy_rmse_m",
        "completeness_rmse_m", "precision", "recall", "f_score", "threshold_m", "estimate_points",
        "reference_points"}) {
    EXPECT_TRUE(j.contains(key)) << key;
  }
  EXPECT_EQ(j.size(), 14u);
  EXPECT_NEAR(j["accuracy_m"].get<double>(), 0.05, 1e-6);
  EXPECT_NEAR(j["accuracy_percentiles_m"]["50"].get<double>(), 0.05, 1e-6);
  EXPECT_NEAR(j["accuracy_percentiles_m"]["90"].get<double>(), 0.09, 1e-6);
  EXPECT_TRUE(j["accuracy_percentiles_m"].contains("99.5"));
  EXPECT_EQ(j["completeness_percentiles_m"]["50"].get<double>(), 0.0);
  EXPECT_EQ(j["estimate_points"].get<int>(), 11);
  EXPECT_EQ(j["reference_points"].get<int>(), 1);
  EXPECT_EQ(j["threshold_m"].get<double>(), 0.05);
}

}  // namespace
}  // namespace hybridmap
