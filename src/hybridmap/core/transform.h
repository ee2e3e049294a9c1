#pragma once
/// Rigid transforms. Naming: `a_from_b` maps points expressed in frame b into frame a, so
/// `p_a = a_from_b * p_b` and `a_from_c = a_from_b * b_from_c`. A frame's pose is
/// `world_from_camera`. Camera axes are OpenCV's: x right, y down, z forward. Units: metres.

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "hybridmap/core/status.h"

namespace hybridmap {

class Rigid3d {
 public:
  Rigid3d() : rotation_(Eigen::Quaterniond::Identity()), translation_(Eigen::Vector3d::Zero()) {}
  Rigid3d(const Eigen::Quaterniond& rotation, const Eigen::Vector3d& translation)
      : rotation_(rotation.normalized()), translation_(translation) {}
  Rigid3d(const Eigen::Matrix3d& rotation, const Eigen::Vector3d& translation)
      : rotation_(Eigen::Quaterniond(rotation).normalized()), translation_(translation) {}

  static Rigid3d Identity() { return Rigid3d(); }
  /// From a 4x4 homogeneous matrix. Fails when the top-left block is not a rotation (within
  /// `tolerance` of orthonormal with determinant +1) or the last row is not 0 0 0 1.
  static StatusOr<Rigid3d> FromMatrix(const Eigen::Matrix4d& m, double tolerance = 1e-3);

  const Eigen::Quaterniond& rotation() const { return rotation_; }
  const Eigen::Vector3d& translation() const { return translation_; }
  Eigen::Matrix3d RotationMatrix() const { return rotation_.toRotationMatrix(); }
  Eigen::Matrix4d Matrix() const;

  Rigid3d Inverse() const {
    const Eigen::Quaterniond r_inv = rotation_.conjugate();
    return Rigid3d(r_inv, -(r_inv * translation_));
  }
  Rigid3d operator*(const Rigid3d& b_from_c) const {
    return Rigid3d(rotation_ * b_from_c.rotation_,
                   rotation_ * b_from_c.translation_ + translation_);
  }
  Eigen::Vector3d operator*(const Eigen::Vector3d& p) const { return rotation_ * p + translation_; }

  /// Rotation angle of this transform (radians, in [0, pi]).
  double AngleRad() const;

 private:
  Eigen::Quaterniond rotation_;
  Eigen::Vector3d translation_;
};

/// world_from_camera of a camera at `eye` looking at `target` (OpenCV axes: z forward, y down),
/// with the image's up along `up_world` as far as it can be. Degenerate inputs (eye on the
/// target, looking along `up_world`) fall back to world x.
Rigid3d LookAt(const Eigen::Vector3d& eye, const Eigen::Vector3d& target,
               const Eigen::Vector3d& up_world = Eigen::Vector3d::UnitZ());

/// Angle between the rotations and distance between the origins of two poses.
double RotationAngleBetweenRad(const Rigid3d& a, const Rigid3d& b);
double TranslationBetweenM(const Rigid3d& a, const Rigid3d& b);

}  // namespace hybridmap
