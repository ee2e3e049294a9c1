#include "hybridmap/tracking/scale_estimator.h"

#include <fmt/format.h>

#include <Eigen/Dense>
#include <cmath>

namespace hybridmap::tracking {

namespace {
constexpr double kRadToDeg = 180.0 / M_PI;
// A direction whose spread of positions is below this share of the largest is one the camera
// did not move in.
constexpr double kUnexcitedRatio = 0.02;
}  // namespace

StatusOr<double> PaperScale(const std::vector<Eigen::Vector3d>& positions,
                            const std::vector<double>& altitudes_m, double min_step_m) {
  if (positions.size() != altitudes_m.size())
    return InvalidArgumentError(
        fmt::format("{} positions for {} altitudes", positions.size(), altitudes_m.size()));
  if (positions.empty()) return FailedPreconditionError("no altitude samples");
  double sum_h = 0, sum_p = 0;
  size_t last = 0;
  for (size_t i = 1; i < positions.size(); ++i) {
    const double dh = std::abs(altitudes_m[i] - altitudes_m[last]);
    if (dh < min_step_m) continue;
    sum_h += dh;
    sum_p += (positions[i] - positions[last]).norm();
    last = i;
  }
  if (sum_h == 0 || sum_p <= 0) {
    return FailedPreconditionError(fmt::format(
        "the altitude never moved {} m: no vertical motion to learn the scale from", min_step_m));
  }
  return sum_h / sum_p;
}

namespace {

// h = x theta by iteratively reweighted least squares with Huber weights, and what the
// uncertainty needs: X^T W X and the residuals' variance (from the weighted residuals, with a
// floor of 5 mm, the sensor's resolution, so that exact data do not claim certainty).
struct LinearFit {
  Eigen::VectorXd theta;
  Eigen::MatrixXd normal;
  double sigma2 = 0;
  double residual_rms = 0;
};

LinearFit HuberLinearFit(const Eigen::MatrixXd& x, const Eigen::VectorXd& h,
                         const AltitudeFitOptions& options) {
  LinearFit f;
  Eigen::VectorXd w = Eigen::VectorXd::Ones(h.size());
  f.theta = Eigen::VectorXd::Zero(x.cols());
  for (int it = 0; it < std::max(1, options.iterations); ++it) {
    const Eigen::MatrixXd xw = w.asDiagonal() * x;
    f.normal = x.transpose() * xw;
    f.theta = f.normal.ldlt().solve(xw.transpose() * h);
    const Eigen::VectorXd r = h - x * f.theta;
    for (Eigen::Index i = 0; i < r.size(); ++i) {
      const double a = std::abs(r(i));
      w(i) = a <= options.huber_m ? 1.0 : options.huber_m / a;
    }
  }
  const Eigen::VectorXd r = h - x * f.theta;
  double weighted = 0;
  for (Eigen::Index i = 0; i < r.size(); ++i) weighted += w(i) * r(i) * r(i);
  f.sigma2 =
      std::max(weighted / std::max(w.sum() - static_cast<double>(x.cols()), 1.0), 0.005 * 0.005);
  f.residual_rms = std::sqrt(r.squaredNorm() / static_cast<double>(r.size()));
  return f;
}

// When the camera has not moved in every direction (a training climb moves along one line, a
// level flight in a plane), the full fit cannot tell the up axis from the noise across the
// directions it did not move in; the paper's assumption then fills in: the up axis lies in
// the directions it moved in. altitude = g . (B^T (p - c)) + b, with B the directions of the
// motion; a = B g. Returns `full` unchanged (not determined, with its reason) when the camera
// moved in every direction or the scale is still uncertain.
AltitudeFit SubspaceFit(const std::vector<Eigen::Vector3d>& positions,
                        const std::vector<double>& altitudes_m, const Eigen::Vector3d& centre,
                        const AltitudeFitOptions& options, const AltitudeFit& full) {
  const size_t n = positions.size();
  Eigen::Matrix3d spread = Eigen::Matrix3d::Zero();
  for (const Eigen::Vector3d& p : positions) spread += (p - centre) * (p - centre).transpose();
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eigen(spread);
  const Eigen::Vector3d values = eigen.eigenvalues();  // ascending
  if (!(values(2) > 0)) return full;
  int k = 0;
  for (int i = 0; i < 3; ++i) k += values(i) >= kUnexcitedRatio * values(2);
  if (k == 3) return full;
  const Eigen::MatrixXd basis = eigen.eigenvectors().rightCols(k);  // 3 x k
  Eigen::MatrixXd x(n, k + 1);
  Eigen::VectorXd h(n);
  for (size_t i = 0; i < n; ++i) {
    const auto r = static_cast<Eigen::Index>(i);
    x.row(r).head(k) = (basis.transpose() * (positions[i] - centre)).transpose();
    x(r, k) = 1.0;
    h(r) = altitudes_m[i];
  }
  const LinearFit lf = HuberLinearFit(x, h, options);
  const Eigen::VectorXd g = lf.theta.head(k);
  const double scale = g.norm();
  const Eigen::FullPivLU<Eigen::MatrixXd> lu(lf.normal);
  if (scale <= 1e-12 || !lu.isInvertible()) return full;
  const Eigen::MatrixXd cov = lf.sigma2 * lu.inverse().topLeftCorner(k, k);
  const Eigen::VectorXd along = g / scale;
  const double scale_sigma =
      std::sqrt(std::max(0.0, double(along.transpose() * cov * along))) / scale;
  if (!std::isfinite(scale_sigma) || scale_sigma > options.max_scale_sigma) return full;
  AltitudeFit fit = full;
  fit.scale = scale;
  fit.up = basis * along;
  fit.floor_offset_m = lf.theta(k) - scale * fit.up.dot(centre);
  fit.scale_sigma = scale_sigma;
  fit.residual_rms_m = lf.residual_rms;
  fit.determined = true;
  fit.up_assumed = true;
  fit.why = fmt::format(
      "the camera moved {}: the up axis is taken to lie in {} (across {} the fit's sigma is "
      "{:.1f} degrees)",
      k == 1 ? "along one line only" : "in one plane only", k == 1 ? "that line" : "that plane",
      k == 1 ? "it" : "the plane", full.up_sigma_deg);
  return fit;
}

}  // namespace

StatusOr<AltitudeFit> FitAltitude(const std::vector<Eigen::Vector3d>& positions,
                                  const std::vector<double>& altitudes_m,
                                  const AltitudeFitOptions& options) {
  const size_t n = positions.size();
  if (n != altitudes_m.size())
    return InvalidArgumentError(
        fmt::format("{} positions for {} altitudes", n, altitudes_m.size()));
  if (n < 5) return FailedPreconditionError(fmt::format("{} altitude samples, 5 needed", n));
  for (size_t i = 0; i < n; ++i) {
    if (!positions[i].allFinite() || !std::isfinite(altitudes_m[i]))
      return InvalidArgumentError(fmt::format("sample {} is not finite", i));
  }
  // altitude = a . (p - c) + b' about the positions' centre c, iteratively reweighted (Huber).
  Eigen::Vector3d centre = Eigen::Vector3d::Zero();
  for (const Eigen::Vector3d& p : positions) centre += p;
  centre /= static_cast<double>(n);
  Eigen::MatrixXd x(n, 4);
  Eigen::VectorXd h(n);
  for (size_t i = 0; i < n; ++i) {
    x.row(static_cast<Eigen::Index>(i)) << (positions[i] - centre).transpose(), 1.0;
    h(static_cast<Eigen::Index>(i)) = altitudes_m[i];
  }
  const LinearFit lf = HuberLinearFit(x, h, options);
  AltitudeFit fit;
  fit.samples = static_cast<int>(n);
  fit.residual_rms_m = lf.residual_rms;
  const Eigen::Vector3d a = lf.theta.head<3>();
  fit.scale = a.norm();
  fit.floor_offset_m = lf.theta(3) - a.dot(centre);
  // The covariance of (a, b): sigma^2 (X^T W X)^-1.
  const Eigen::Matrix4d normal = lf.normal;
  const double sigma2 = lf.sigma2;
  const Eigen::FullPivLU<Eigen::Matrix4d> lu(normal);
  if (fit.scale <= 1e-12 || !lu.isInvertible()) {
    fit.determined = false;
    fit.why =
        "the camera has not moved in three directions (no vertical motion yet, say): the scale "
        "and the up axis are not determined";
    return SubspaceFit(positions, altitudes_m, centre, options, fit);
  }
  fit.up = a / fit.scale;
  const Eigen::Matrix3d cov_a = sigma2 * lu.inverse().topLeftCorner<3, 3>();
  fit.scale_sigma =
      std::sqrt(std::max(0.0, double(fit.up.transpose() * cov_a * fit.up))) / fit.scale;
  const Eigen::Matrix3d across = Eigen::Matrix3d::Identity() - fit.up * fit.up.transpose();
  fit.up_sigma_deg =
      std::atan(std::sqrt(std::max(0.0, (across * cov_a * across).trace())) / fit.scale) *
      kRadToDeg;
  if (!std::isfinite(fit.scale_sigma) || fit.scale_sigma > options.max_scale_sigma) {
    fit.why = fmt::format(
        "the scale is not determined yet (sigma {:.1f} % of it): the motion has not excited the "
        "vertical enough",
        100 * fit.scale_sigma);
    return SubspaceFit(positions, altitudes_m, centre, options, fit);
  }
  if (!std::isfinite(fit.up_sigma_deg) || fit.up_sigma_deg > options.max_up_sigma_deg) {
    fit.why = fmt::format(
        "the up axis is not determined yet (sigma {:.1f} degrees): the camera has moved in too "
        "few directions",
        fit.up_sigma_deg);
    return SubspaceFit(positions, altitudes_m, centre, options, fit);
  }
  fit.determined = true;
  return fit;
}

Rigid3d AltitudeFit::WorldRotation() const {
  // z along `up`; x the tracker's x made level (or y, when x is nearly vertical).
  const Eigen::Vector3d z = up.normalized();
  Eigen::Vector3d x = Eigen::Vector3d::UnitX() - z.x() * z;
  if (x.norm() < 0.1) x = Eigen::Vector3d::UnitY() - z.y() * z;
  x.normalize();
  Eigen::Matrix3d world_from_tracker;
  world_from_tracker.row(0) = x.transpose();
  world_from_tracker.row(1) = z.cross(x).transpose();
  world_from_tracker.row(2) = z.transpose();
  return Rigid3d(world_from_tracker, Eigen::Vector3d::Zero());
}

Eigen::Vector3d AltitudeFit::ToWorld(const Eigen::Vector3d& p) const {
  Eigen::Vector3d w = scale * (WorldRotation() * p);
  w.z() += floor_offset_m;
  return w;
}

}  // namespace hybridmap::tracking
