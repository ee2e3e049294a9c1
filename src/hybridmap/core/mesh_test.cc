#include "hybridmap/core/mesh.h"

#include <gtest/gtest.h>

namespace hybridmap {
namespace {

TEST(TriangleMeshTest, NormalsBoundsAndSampling) {
  TriangleMesh m;
  m.vertices = {{0, 0, 0}, {1, 0, 0}, {1, 1, 0}, {0, 1, 0}};
  m.triangles = {{0, 1, 2}, {0, 2, 3}};
  m.ComputeVertexNormals();
  for (const auto& n : m.normals) EXPECT_NEAR((n - Eigen::Vector3f(0, 0, 1)).norm(), 0, 1e-6);
  Eigen::Vector3f lo, hi;
  ASSERT_TRUE(m.Bounds(&lo, &hi));
  EXPECT_EQ(hi, Eigen::Vector3f(1, 1, 0));
  const PointCloud c = m.SampleSurface(0.01);
  // 1 m^2 at 1 cm spacing: about 10^4 points.
  EXPECT_GT(c.size(), 8000u);
  EXPECT_LT(c.size(), 13000u);
  for (const auto& p : c.points) {
    EXPECT_GE(p.x(), 0);
    EXPECT_LE(p.x(), 1);
    EXPECT_EQ(p.z(), 0);
  }
}

}  // namespace
}  // namespace hybridmap
