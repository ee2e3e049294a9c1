#pragma once
/// A CPU triangle rasterizer with a z-buffer, for synthetic depth, masks and pictures.
///
/// Vertices are given in the camera frame (OpenCV axes: x right, y down, z forward; metres).
/// Triangles are clipped against the plane z = z_near (and against a guard band well outside the
/// image), so a triangle that crosses the camera plane keeps its visible part. Coverage is decided
/// at pixel centres (integer pixel coordinates, see camera.h) with exact fixed-point edge
/// functions and the top-left fill rule: triangles that share an edge cover every pixel centre
/// along it exactly once, with neither overlap nor cracks. Depth and attributes at a pixel come
/// from the exact intersection of the pixel's ray with the original triangle (perspective-correct
/// by construction), not from the clipped, snapped polygon.

#include <Eigen/Core>
#include <vector>

#include "hybridmap/core/camera.h"
#include "hybridmap/core/image.h"

namespace hybridmap {

struct RasterizerOptions {
  /// Near clipping plane, metres along the optical axis (> 0).
  double z_near_m = 1e-3;
  /// Skip triangles seen from their back. A triangle's front is the side its counter-clockwise
  /// winding p0 -> p1 -> p2 faces (the side (p1 - p0) x (p2 - p0) points to; see mesh.h).
  bool cull_back_faces = false;
};

class Rasterizer {
 public:
  /// `camera` must be valid (see PinholeCamera::Validate); the buffers get its size.
  explicit Rasterizer(PinholeCamera camera, RasterizerOptions options = {});

  /// Resets the buffers: depth 0, attributes zero, ids -1.
  void Clear();

  /// Draws one triangle with camera-frame vertices (metres) and one attribute per vertex, which
  /// is interpolated perspective-correctly (barycentric on the 3D triangle). Pixels whose centre
  /// the triangle covers and where it is nearer than what is already there (strictly smaller z)
  /// get depth z (metres), the attribute and `id`. Triangles that are degenerate, edge-on to the
  /// camera, wholly behind z_near or (when culling) back-facing draw nothing. Returns the number
  /// of pixels written.
  int DrawTriangle(const Eigen::Vector3f& p0_camera, const Eigen::Vector3f& p1_camera,
                   const Eigen::Vector3f& p2_camera, const Eigen::Vector3f& attr0,
                   const Eigen::Vector3f& attr1, const Eigen::Vector3f& attr2, int id = 0);
  /// The same with zero attributes (depth and ids only).
  int DrawTriangle(const Eigen::Vector3f& p0_camera, const Eigen::Vector3f& p1_camera,
                   const Eigen::Vector3f& p2_camera, int id = 0);

  const PinholeCamera& camera() const { return camera_; }
  const RasterizerOptions& options() const { return options_; }
  void set_cull_back_faces(bool cull) { options_.cull_back_faces = cull; }

  /// Camera z (metres) of the nearest surface per pixel; 0 where nothing was drawn.
  const DepthImage& depth() const { return depth_; }
  /// Interpolated attribute of the nearest surface per pixel; zero where nothing was drawn.
  const Image<Eigen::Vector3f>& attributes() const { return attributes_; }
  /// Id passed with the nearest surface's draw call per pixel; -1 where nothing was drawn.
  const Image<int>& ids() const { return ids_; }

 private:
  PinholeCamera camera_;
  RasterizerOptions options_;
  DepthImage depth_;
  Image<Eigen::Vector3f> attributes_;
  Image<int> ids_;
  // Reused scratch space for clipping.
  std::vector<Eigen::Vector3d> poly_a_, poly_b_;
};

}  // namespace hybridmap
