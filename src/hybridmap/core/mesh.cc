#include "hybridmap/core/mesh.h"

#include <Eigen/Geometry>
#include <cmath>

namespace hybridmap {

void TriangleMesh::ComputeVertexNormals() {
  normals.assign(vertices.size(), Eigen::Vector3f::Zero());
  for (const Eigen::Vector3i& t : triangles) {
    const Eigen::Vector3f n =
        (vertices[t[1]] - vertices[t[0]]).cross(vertices[t[2]] - vertices[t[0]]);
    for (int k = 0; k < 3; ++k) normals[t[k]] += n;
  }
  for (Eigen::Vector3f& n : normals) {
    const float len = n.norm();
    if (len > 0) n /= len;
  }
}

bool TriangleMesh::Bounds(Eigen::Vector3f* min_corner, Eigen::Vector3f* max_corner) const {
  if (vertices.empty()) return false;
  Eigen::Vector3f lo = vertices[0], hi = vertices[0];
  for (const Eigen::Vector3f& v : vertices) {
    lo = lo.cwiseMin(v);
    hi = hi.cwiseMax(v);
  }
  *min_corner = lo;
  *max_corner = hi;
  return true;
}

PointCloud TriangleMesh::ToPointCloud() const {
  PointCloud cloud;
  cloud.points = vertices;
  cloud.colors = colors;
  cloud.normals = normals;
  return cloud;
}

PointCloud TriangleMesh::SampleSurface(double spacing_m) const {
  PointCloud cloud;
  const bool has_color = colors.size() == vertices.size();
  const float inv_area = static_cast<float>(1.0 / (spacing_m * spacing_m));
  for (const Eigen::Vector3i& t : triangles) {
    const Eigen::Vector3f& a = vertices[t[0]];
    const Eigen::Vector3f& b = vertices[t[1]];
    const Eigen::Vector3f& c = vertices[t[2]];
    const float area = 0.5f * (b - a).cross(c - a).norm();
    // A regular barycentric grid with n subdivisions gives n*(n+1)/2 points per triangle.
    const int n = std::max(1, static_cast<int>(std::ceil(std::sqrt(2.0f * area * inv_area))));
    for (int i = 0; i < n; ++i) {
      for (int j = 0; j < n - i; ++j) {
        const float u = (i + 1.0f / 3.0f) / n, v = (j + 1.0f / 3.0f) / n;
        const float w = 1.0f - u - v;
        cloud.points.push_back(w * a + u * b + v * c);
        if (has_color) {
          const Rgb8 &ca = colors[t[0]], &cb = colors[t[1]], &cc = colors[t[2]];
          auto mix = [&](std::uint8_t x, std::uint8_t y, std::uint8_t z) {
            return static_cast<std::uint8_t>(std::lround(w * x + u * y + v * z));
          };
          cloud.colors.push_back(
              {mix(ca.r, cb.r, cc.r), mix(ca.g, cb.g, cc.g), mix(ca.b, cb.b, cc.b)});
        }
      }
    }
  }
  return cloud;
}

}  // namespace hybridmap
