#include "hybridmap/tracking/bundle_adjustment.h"

#include <ceres/ceres.h>
#include <ceres/rotation.h>
#include <fmt/format.h>

#include <cmath>

namespace hybridmap::tracking {

namespace {

// Residual of one observation: camera_from_world (quaternion x, y, z, w as Eigen stores it, and
// a translation) applied to the point, projected, minus the pixel.
struct Reprojection {
  Reprojection(const PinholeCamera& camera, const Eigen::Vector2d& pixel)
      : fx(camera.fx), fy(camera.fy), cx(camera.cx), cy(camera.cy), u(pixel.x()), v(pixel.y()) {}

  template <typename T>
  bool operator()(const T* q, const T* t, const T* x, T* residual) const {
    const Eigen::Map<const Eigen::Quaternion<T>> rotation(q);
    const Eigen::Map<const Eigen::Matrix<T, 3, 1>> translation(t), point(x);
    const Eigen::Matrix<T, 3, 1> p = rotation * point + translation;
    if (p.z() <= T(1e-9)) {
      residual[0] = residual[1] = T(0);
      return false;
    }
    residual[0] = T(fx) * p.x() / p.z() + T(cx) - T(u);
    residual[1] = T(fy) * p.y() / p.z() + T(cy) - T(v);
    return true;
  }

  double fx, fy, cx, cy, u, v;
};

}  // namespace

std::vector<double> ReprojectionErrors(const PinholeCamera& camera, const BaProblem& problem) {
  std::vector<double> errors;
  errors.reserve(problem.observations.size());
  for (const BaObservation& o : problem.observations) {
    const Eigen::Vector3d p = problem.world_from_camera[static_cast<size_t>(o.camera)].Inverse() *
                              problem.points[static_cast<size_t>(o.point)];
    errors.push_back(p.z() <= 1e-9 ? 1e9 : (camera.Project(p) - o.pixel).norm());
  }
  return errors;
}

StatusOr<BaSummary> BundleAdjust(const PinholeCamera& camera, const BaOptions& options,
                                 BaProblem* problem) {
  const size_t cameras = problem->world_from_camera.size();
  if (problem->camera_fixed.size() != cameras)
    return InvalidArgumentError("bundle adjustment: camera_fixed is not parallel to the poses");
  for (const BaObservation& o : problem->observations) {
    if (o.camera < 0 || static_cast<size_t>(o.camera) >= cameras || o.point < 0 ||
        static_cast<size_t>(o.point) >= problem->points.size()) {
      return InvalidArgumentError(
          fmt::format("bundle adjustment: an observation of point {} by camera {} names neither",
                      o.point, o.camera));
    }
  }
  // Parameter blocks: camera_from_world per camera.
  std::vector<Eigen::Quaterniond> rotations(cameras);
  std::vector<Eigen::Vector3d> translations(cameras);
  for (size_t c = 0; c < cameras; ++c) {
    const Rigid3d camera_from_world = problem->world_from_camera[c].Inverse();
    rotations[c] = camera_from_world.rotation();
    translations[c] = camera_from_world.translation();
  }
  ceres::Problem::Options problem_options;
  problem_options.manifold_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
  ceres::Problem ceres_problem(problem_options);
  ceres::EigenQuaternionManifold quaternion;
  const double huber = options.huber_px;
  std::vector<bool> used(cameras, false);
  for (const BaObservation& o : problem->observations) {
    auto* cost = new ceres::AutoDiffCostFunction<Reprojection, 2, 4, 3, 3>(
        new Reprojection(camera, o.pixel));
    ceres_problem.AddResidualBlock(cost, new ceres::HuberLoss(huber),
                                   rotations[static_cast<size_t>(o.camera)].coeffs().data(),
                                   translations[static_cast<size_t>(o.camera)].data(),
                                   problem->points[static_cast<size_t>(o.point)].data());
    used[static_cast<size_t>(o.camera)] = true;
  }
  for (size_t c = 0; c < cameras; ++c) {
    if (!used[c]) continue;
    ceres_problem.SetManifold(rotations[c].coeffs().data(), &quaternion);
    if (problem->camera_fixed[c]) {
      ceres_problem.SetParameterBlockConstant(rotations[c].coeffs().data());
      ceres_problem.SetParameterBlockConstant(translations[c].data());
    }
  }
  BaSummary summary;
  const auto rms = [&] {
    const std::vector<double> e = ReprojectionErrors(camera, *problem);
    double sum = 0;
    for (const double v : e) sum += std::min(v, 1e3) * std::min(v, 1e3);
    return e.empty() ? 0.0 : std::sqrt(sum / e.size());
  };
  summary.initial_rms_px = rms();
  ceres::Solver::Options solver;
  solver.linear_solver_type = ceres::SPARSE_SCHUR;
  solver.max_num_iterations = options.max_iterations;
  solver.num_threads = options.threads;
  solver.logging_type = ceres::SILENT;
  ceres::Solver::Summary report;
  ceres::Solve(solver, &ceres_problem, &report);
  for (size_t c = 0; c < cameras; ++c) {
    if (problem->camera_fixed[c] || !used[c]) continue;
    problem->world_from_camera[c] = Rigid3d(rotations[c].normalized(), translations[c]).Inverse();
  }
  summary.iterations = static_cast<int>(report.iterations.size());
  summary.final_rms_px = rms();
  return summary;
}

}  // namespace hybridmap::tracking
