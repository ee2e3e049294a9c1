#include "hybridmap/core/transform.h"

#include <algorithm>
#include <cmath>
#include <sstream>

namespace hybridmap {

StatusOr<Rigid3d> Rigid3d::FromMatrix(const Eigen::Matrix4d& m, double tolerance) {
  if (!m.allFinite()) return InvalidArgumentError("pose matrix has non-finite entries");
  const Eigen::Matrix3d r = m.topLeftCorner<3, 3>();
  const double orthonormality =
      (r * r.transpose() - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff();
  const double det = r.determinant();
  if (orthonormality > tolerance || std::abs(det - 1.0) > tolerance) {
    std::ostringstream os;
    os << "pose matrix is not a rigid transform (|R R^T - I| = " << orthonormality
       << ", det R = " << det << ")";
    return InvalidArgumentError(os.str());
  }
  const Eigen::RowVector4d last = m.row(3);
  if ((last - Eigen::RowVector4d(0, 0, 0, 1)).cwiseAbs().maxCoeff() > tolerance) {
    return InvalidArgumentError("pose matrix last row is not 0 0 0 1");
  }
  // Re-orthonormalise so that small rounding in files does not accumulate.
  Eigen::JacobiSVD<Eigen::Matrix3d> svd(r, Eigen::ComputeFullU | Eigen::ComputeFullV);
  const Eigen::Matrix3d r_clean = svd.matrixU() * svd.matrixV().transpose();
  return Rigid3d(r_clean, m.topRightCorner<3, 1>());
}

Eigen::Matrix4d Rigid3d::Matrix() const {
  Eigen::Matrix4d m = Eigen::Matrix4d::Identity();
  m.topLeftCorner<3, 3>() = RotationMatrix();
  m.topRightCorner<3, 1>() = translation_;
  return m;
}

double Rigid3d::AngleRad() const {
  const double w = std::clamp(std::abs(rotation_.w()), 0.0, 1.0);
  return 2.0 * std::acos(w);
}

Rigid3d LookAt(const Eigen::Vector3d& eye, const Eigen::Vector3d& target,
               const Eigen::Vector3d& up_world) {
  Eigen::Vector3d z = target - eye;
  if (z.norm() < 1e-9) z = Eigen::Vector3d::UnitX();
  z.normalize();
  Eigen::Vector3d x = z.cross(up_world);
  if (x.norm() < 1e-6) x = Eigen::Vector3d::UnitX();
  x.normalize();
  const Eigen::Vector3d y = z.cross(x);
  Eigen::Matrix3d r;
  r.col(0) = x;
  r.col(1) = y;
  r.col(2) = z;
  return Rigid3d(r, eye);
}

double RotationAngleBetweenRad(const Rigid3d& a, const Rigid3d& b) {
  return (a.Inverse() * b).AngleRad();
}

double TranslationBetweenM(const Rigid3d& a, const Rigid3d& b) {
  return (a.translation() - b.translation()).norm();
}

}  // namespace hybridmap
