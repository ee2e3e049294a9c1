#include "hybridmap/tracking/scale_drift.h"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <random>

namespace hybridmap::tracking {

namespace {
// Below this altitude (m) the floor is seen at grazing angles only (the drone before take-off).
constexpr double kMinAltitudeM = 0.25;
// The least standard deviation of a log scale (the anchor's, a floor's).
constexpr double kMinSigma = 0.005;
// The floor's normal is within this of the up axis (degrees).
constexpr double kMaxFloorTiltDeg = 10.0;
constexpr int kRansacIterations = 150;
// The floor's points spread across at least this share of their spread along.
constexpr double kMinFloorAspect = 0.25;
// The smoother starts from knowing nothing (a log scale's variance).
constexpr double kDiffuseVariance = 100.0;
}  // namespace

std::optional<FloorObservation> ObserveFloor(double t, const Eigen::Vector3d& camera_centre,
                                             const std::vector<Eigen::Vector3d>& points,
                                             const Eigen::Vector3d& up, double altitude_m,
                                             double scale, const ScaleDriftOptions& options) {
  if (altitude_m < kMinAltitudeM || scale <= 0 || points.empty()) return std::nullopt;
  // The candidates: points about the expected height below the camera along `up`. The floor's
  // own normal comes from them: a degree's error in `up` moves a floor point 3 m ahead by 5 cm.
  const double expected = std::log(altitude_m / scale);
  std::vector<Eigen::Vector3d> window;
  for (const Eigen::Vector3d& p : points) {
    const double below = up.dot(camera_centre - p);
    if (below > 0 && std::abs(std::log(below) - expected) <= options.search) window.push_back(p);
  }
  const int n_window = static_cast<int>(window.size());
  if (n_window < options.min_points) return std::nullopt;
  const double band = options.band * altitude_m / scale;  // in the tracker's unit
  const double cos_tilt = std::cos(kMaxFloorTiltDeg * M_PI / 180.0);
  const auto inliers_of = [&](const Eigen::Vector3d& normal, double offset) {
    std::vector<int> in;
    for (int i = 0; i < n_window; ++i) {
      if (std::abs(normal.dot(window[static_cast<size_t>(i)]) - offset) <= band) in.push_back(i);
    }
    return in;
  };
  // RANSAC of a plane within the tilt of `up`, with a fixed seed so that a run repeats.
  std::mt19937 random(12345);
  std::uniform_int_distribution<int> pick(0, n_window - 1);
  // The plane with the most inliers (the first found of those with as many).
  std::vector<int> best;
  for (int it = 0; it < kRansacIterations; ++it) {
    const Eigen::Vector3d& a = window[static_cast<size_t>(pick(random))];
    const Eigen::Vector3d& b = window[static_cast<size_t>(pick(random))];
    const Eigen::Vector3d& c = window[static_cast<size_t>(pick(random))];
    Eigen::Vector3d normal = (b - a).cross(c - a);
    if (normal.norm() < 1e-12) continue;
    normal.normalize();
    if (normal.dot(up) < 0) normal = -normal;
    if (normal.dot(up) < cos_tilt) continue;
    std::vector<int> in = inliers_of(normal, normal.dot(a));
    if (in.size() > best.size()) best = std::move(in);
  }
  if (static_cast<int>(best.size()) < options.min_points) return std::nullopt;
  // Least squares on the inliers, twice (the inliers of the refined plane).
  Eigen::Vector3d normal = up, centroid = Eigen::Vector3d::Zero();
  for (int pass = 0; pass < 2; ++pass) {
    centroid.setZero();
    for (const int i : best) centroid += window[static_cast<size_t>(i)];
    centroid /= static_cast<double>(best.size());
    Eigen::Matrix3d scatter = Eigen::Matrix3d::Zero();
    for (const int i : best) {
      const Eigen::Vector3d d = window[static_cast<size_t>(i)] - centroid;
      scatter += d * d.transpose();
    }
    const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eigen(scatter);
    // A floor spreads both ways; points along one line (a wall's row) do not make one.
    if (eigen.eigenvalues()(1) < kMinFloorAspect * kMinFloorAspect * eigen.eigenvalues()(2))
      return std::nullopt;
    normal = eigen.eigenvectors().col(0);
    if (normal.dot(up) < 0) normal = -normal;
    if (normal.dot(up) < cos_tilt) return std::nullopt;
    if (pass == 0) {
      best = inliers_of(normal, normal.dot(centroid));
      if (static_cast<int>(best.size()) < options.min_points) return std::nullopt;
    }
  }
  const int n = static_cast<int>(best.size());
  const double expected_in_band =
      static_cast<double>(n_window) * options.band / options.search;  // a spread-out window's
  if (n < options.min_contrast * expected_in_band) return std::nullopt;
  const double distance = normal.dot(camera_centre - centroid);
  if (distance <= 0) return std::nullopt;
  // The uncertainty: the points' scatter about the plane, through its offset and, at the
  // camera's horizontal distance from the points, through its tilt.
  double residual2 = 0, spread2 = 0;
  for (const int i : best) {
    const Eigen::Vector3d d = window[static_cast<size_t>(i)] - centroid;
    const double along = normal.dot(d);
    residual2 += along * along;
    spread2 += (d - along * normal).squaredNorm();
  }
  residual2 /= n;
  spread2 /= n;
  const Eigen::Vector3d offset = camera_centre - centroid;
  const double lever2 = (offset - normal.dot(offset) * normal).squaredNorm();
  const double distance_var = residual2 / n * (1 + lever2 / std::max(spread2, 1e-12));
  const double altitude_share = options.altitude_sigma_m / altitude_m;
  FloorObservation o;
  o.t = t;
  o.log_scale = std::log(altitude_m / distance);
  o.sigma =
      std::max({kMinSigma, options.point_sigma / std::sqrt(n),
                std::sqrt(distance_var / (distance * distance) + altitude_share * altitude_share)});
  o.points = n;
  o.normal = normal;
  return o;
}

ScaleDrift::ScaleDrift(double t, double scale, double sigma, const Eigen::Vector3d& up,
                       const ScaleDriftOptions& options)
    : options_(options), up_(up.normalized()) {
  anchor_.t = t;
  anchor_.log_scale = std::log(scale);
  anchor_.sigma = std::max(kMinSigma, sigma);
  mean_ = anchor_.log_scale;
  variance_ = anchor_.sigma * anchor_.sigma;
  t_ = t;
}

void ScaleDrift::Predict(double t) {
  variance_ += options_.drift_per_sqrt_s * options_.drift_per_sqrt_s * std::abs(t - t_);
  t_ = t;
}

void ScaleDrift::Update(double log_scale, double sigma) {
  const double gain = variance_ / (variance_ + sigma * sigma);
  mean_ += gain * (log_scale - mean_);
  variance_ *= 1 - gain;
}

std::optional<FloorObservation> ScaleDrift::AddKeyframe(double t,
                                                        const Eigen::Vector3d& camera_centre,
                                                        const std::vector<Eigen::Vector3d>& points,
                                                        double altitude_m) {
  // The anchor holds at its time: a keyframe after it that the filter reaches from before it
  // takes the anchor in on the way.
  if (!anchored_ && t >= anchor_.t) {
    if (t_ < anchor_.t) {
      Predict(anchor_.t);
      Update(anchor_.log_scale, anchor_.sigma);
    }
    anchored_ = true;
  }
  Predict(t);
  std::optional<FloorObservation> o =
      ObserveFloor(t, camera_centre, points, up_, altitude_m, std::exp(mean_), options_);
  if (!o) return std::nullopt;
  if (std::abs(o->log_scale - mean_) >
      options_.gate_sigmas * std::sqrt(variance_ + o->sigma * o->sigma)) {
    ++rejected_;
    return std::nullopt;
  }
  Update(o->log_scale, o->sigma);
  observations_.push_back(*o);
  return o;
}

double ScaleDrift::Current() const { return std::exp(mean_); }

std::optional<Eigen::Vector3d> ScaleDrift::FloorUp() const {
  if (static_cast<int>(observations_.size()) < options_.min_floors_for_up) return std::nullopt;
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  for (const FloorObservation& o : observations_) mean += o.normal;
  mean.normalize();
  const double cos_outlier = std::cos(options_.up_outlier_deg * M_PI / 180.0);
  Eigen::Vector3d kept = Eigen::Vector3d::Zero();
  int n = 0;
  for (const FloorObservation& o : observations_) {
    if (o.normal.dot(mean) < cos_outlier) continue;
    kept += o.normal;
    ++n;
  }
  if (n < options_.min_floors_for_up) return std::nullopt;
  return Eigen::Vector3d(kept.normalized());
}

std::vector<double> ScaleDrift::Smoothed(const std::vector<double>& times) const {
  // Events in time order: the anchor and the observations update, the queried times only read.
  struct Event {
    double t;
    int query;  // index into times, or -1 for a measurement
    double value, sigma;
  };
  std::vector<Event> events;
  events.push_back({anchor_.t, -1, anchor_.log_scale, anchor_.sigma});
  for (const FloorObservation& o : observations_) events.push_back({o.t, -1, o.log_scale, o.sigma});
  for (size_t i = 0; i < times.size(); ++i) events.push_back({times[i], static_cast<int>(i), 0, 0});
  std::stable_sort(events.begin(), events.end(),
                   [](const Event& a, const Event& b) { return a.t < b.t; });
  const size_t n = events.size();
  std::vector<double> predicted_mean(n), predicted_var(n), filtered_mean(n), filtered_var(n);
  const double q = options_.drift_per_sqrt_s * options_.drift_per_sqrt_s;
  double mean = anchor_.log_scale, var = kDiffuseVariance;
  for (size_t k = 0; k < n; ++k) {
    if (k > 0) var += q * (events[k].t - events[k - 1].t);
    predicted_mean[k] = mean;
    predicted_var[k] = var;
    if (events[k].query < 0) {
      const double r = events[k].sigma * events[k].sigma;
      const double gain = var / (var + r);
      mean += gain * (events[k].value - mean);
      var *= 1 - gain;
    }
    filtered_mean[k] = mean;
    filtered_var[k] = var;
  }
  std::vector<double> smoothed(n);
  smoothed[n - 1] = filtered_mean[n - 1];
  for (size_t k = n - 1; k-- > 0;) {
    const double c = filtered_var[k] / predicted_var[k + 1];
    smoothed[k] = filtered_mean[k] + c * (smoothed[k + 1] - predicted_mean[k + 1]);
  }
  std::vector<double> out(times.size());
  for (size_t k = 0; k < n; ++k) {
    if (events[k].query >= 0) out[static_cast<size_t>(events[k].query)] = std::exp(smoothed[k]);
  }
  return out;
}

}  // namespace hybridmap::tracking
