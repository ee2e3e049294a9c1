#include "hybridmap/core/transform.h"

#include <gtest/gtest.h>

#include <cmath>

namespace hybridmap {
namespace {

TEST(Rigid3dTest, ComposeInverseAndNaming) {
  const Rigid3d world_from_a(Eigen::AngleAxisd(0.3, Eigen::Vector3d::UnitZ()).toRotationMatrix(),
                             Eigen::Vector3d(1, 2, 3));
  const Rigid3d a_from_b(
      Eigen::AngleAxisd(-0.7, Eigen::Vector3d(1, 1, 0).normalized()).toRotationMatrix(),
      Eigen::Vector3d(-0.5, 0.1, 0.2));
  const Eigen::Vector3d p_b(0.3, -0.2, 1.5);
  const Rigid3d world_from_b = world_from_a * a_from_b;
  EXPECT_LT((world_from_b * p_b - world_from_a * (a_from_b * p_b)).norm(), 1e-12);
  EXPECT_LT((world_from_b.Inverse() * (world_from_b * p_b) - p_b).norm(), 1e-12);
  EXPECT_NEAR(world_from_a.AngleRad(), 0.3, 1e-12);
  EXPECT_NEAR(RotationAngleBetweenRad(world_from_a, world_from_a * a_from_b), 0.7, 1e-9);
  EXPECT_NEAR(TranslationBetweenM(world_from_a, Rigid3d()), std::sqrt(14.0), 1e-12);
}

TEST(Rigid3dTest, FromMatrixValidates) {
  Eigen::Matrix4d m = Eigen::Matrix4d::Identity();
  m.topRightCorner<3, 1>() = Eigen::Vector3d(1, 2, 3);
  auto ok = Rigid3d::FromMatrix(m);
  ASSERT_TRUE(ok.ok());
  EXPECT_LT((ok->Matrix() - m).norm(), 1e-12);
  m(0, 0) = 2.0;
  EXPECT_FALSE(Rigid3d::FromMatrix(m).ok());
  m(0, 0) = 1.0;
  m(3, 0) = 0.5;
  EXPECT_FALSE(Rigid3d::FromMatrix(m).ok());
  m(3, 0) = std::nan("");
  EXPECT_FALSE(Rigid3d::FromMatrix(m).ok());
}

}  // namespace
}  // namespace hybridmap

namespace hybridmap {
namespace {

TEST(LookAtTest, OpenCvAxesWithImageUpAlongWorldUp) {
  const Rigid3d pose = LookAt({1, 2, 3}, {4, 2, 3});
  const Eigen::Matrix3d r = pose.RotationMatrix();
  EXPECT_LT((r.col(2) - Eigen::Vector3d::UnitX()).norm(), 1e-12) << "z looks at the target";
  EXPECT_LT((r.col(1) + Eigen::Vector3d::UnitZ()).norm(), 1e-12) << "y points down";
  EXPECT_LT((pose.translation() - Eigen::Vector3d(1, 2, 3)).norm(), 1e-12);
  EXPECT_NEAR(r.determinant(), 1.0, 1e-12);
  // Degenerate: looking straight up still gives a rotation.
  EXPECT_NEAR(LookAt({0, 0, 0}, {0, 0, 5}).RotationMatrix().determinant(), 1.0, 1e-12);
}

}  // namespace
}  // namespace hybridmap
