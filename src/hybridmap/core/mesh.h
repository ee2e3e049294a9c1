#pragma once
/// Triangle meshes and point clouds in world space (metres), with optional per-vertex colour
/// (8-bit RGB) and normals. Triangles are counter-clockwise seen from the side the normal
/// points to.

#include <Eigen/Core>
#include <vector>

#include "hybridmap/core/image.h"

namespace hybridmap {

struct PointCloud {
  std::vector<Eigen::Vector3f> points;
  std::vector<Rgb8> colors;              // empty or one per point
  std::vector<Eigen::Vector3f> normals;  // empty or one per point
  size_t size() const { return points.size(); }
  bool empty() const { return points.empty(); }
};

struct TriangleMesh {
  std::vector<Eigen::Vector3f> vertices;
  std::vector<Rgb8> colors;              // empty or one per vertex
  std::vector<Eigen::Vector3f> normals;  // empty or one per vertex
  std::vector<Eigen::Vector3i> triangles;

  bool empty() const { return vertices.empty(); }
  /// Area-weighted vertex normals from the triangles (replaces `normals`).
  void ComputeVertexNormals();
  /// Axis-aligned bounds of the vertices; returns false for an empty mesh.
  bool Bounds(Eigen::Vector3f* min_corner, Eigen::Vector3f* max_corner) const;
  /// The vertices (with colours and normals) as a point cloud.
  PointCloud ToPointCloud() const;
  /// Points sampled uniformly on the triangles, about one per `spacing_m`^2 of area (at least the
  /// vertices of each triangle's centroid); deterministic.
  PointCloud SampleSurface(double spacing_m) const;
};

}  // namespace hybridmap
