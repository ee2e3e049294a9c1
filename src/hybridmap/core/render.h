#pragma once
/// Offscreen pictures of meshes with the CPU rasterizer (no GPU, no display), a viewpoint that
/// shows a whole bounding box, and depth-tested line and point overlays (e.g. skeletons).
/// Poses are world_from_camera; camera axes are OpenCV's (x right, y down, z forward); metres.

#include <Eigen/Core>
#include <vector>

#include "hybridmap/core/camera.h"
#include "hybridmap/core/image.h"
#include "hybridmap/core/mesh.h"
#include "hybridmap/core/transform.h"

namespace hybridmap {

struct RenderOptions {
  /// Colour of pixels that no triangle covers.
  Rgb8 background{255, 255, 255};
  /// Two-sided Lambert plus ambient shading from face normals; false keeps the vertex colours.
  bool shade = true;
  /// Direction towards the light, camera frame (need not be unit): up-left, behind the camera.
  Eigen::Vector3f light_dir_camera = Eigen::Vector3f(-0.3f, -0.6f, -1.0f);
  /// Share of the light that is ambient, in [0, 1].
  float ambient = 0.35f;
  /// Colour of meshes without vertex colours.
  Rgb8 default_color{200, 200, 200};
  /// Skip triangles seen from their back (see RasterizerOptions::cull_back_faces).
  bool cull_back_faces = false;
};

/// A rendered view: colour, camera z per pixel (metres, 0 = background) and the index of the
/// visible triangle per pixel (-1 = background).
struct MeshRender {
  ColorImage color;
  DepthImage depth;
  Image<int> triangle_ids;
};

/// Renders `mesh` (world frame) seen by `camera` at `world_from_camera`. `camera` must be valid.
/// Triangles with out-of-range vertex indices are skipped.
MeshRender RenderMeshWithDepth(const TriangleMesh& mesh, const PinholeCamera& camera,
                               const Rigid3d& world_from_camera, const RenderOptions& options = {});
/// The colour image of RenderMeshWithDepth.
ColorImage RenderMesh(const TriangleMesh& mesh, const PinholeCamera& camera,
                      const Rigid3d& world_from_camera, const RenderOptions& options = {});

/// A world_from_camera pose outside the axis-aligned box [min_corner, max_corner] (world,
/// metres) that looks at the box centre from 35 degrees above the plane perpendicular to
/// `up_world`, 45 degrees around it, with the image's up along `up_world`, just far enough that
/// all 8 corners project inside `camera`'s image with a margin of 5% of its smaller side.
/// `up_world` is the world's up direction (normalised here); when gravity is unknown pass the
/// mean camera up (the cameras' -y axes in world). A zero `up_world` means world +z. A non-zero
/// `view_direction_world` (say, the cameras' mean viewing direction) replaces the 45-degree
/// azimuth: the overview then looks the way it points, seen from above.
Rigid3d OverviewPose(const Eigen::Vector3f& min_corner, const Eigen::Vector3f& max_corner,
                     const PinholeCamera& camera, const Eigen::Vector3d& up_world,
                     const Eigen::Vector3d& view_direction_world = Eigen::Vector3d::Zero());

/// Draws the polyline through `points_camera` (camera frame, metres) into `image`, `width_px`
/// pixels wide. Parts behind the camera are clipped. With `depth` (same size as `image`, e.g.
/// MeshRender::depth), a pixel is painted only where the depth is 0 or the line is no more than
/// `depth_slack_m` behind it; without, everything is painted.
void DrawPolyline3d(const std::vector<Eigen::Vector3f>& points_camera, const PinholeCamera& camera,
                    Rgb8 color, int width_px, const DepthImage* depth, ColorImage* image,
                    float depth_slack_m = 0.02f);
/// Draws a filled disc of `radius_px` pixels around the projection of `point_camera` (camera
/// frame, metres), with the same depth test as DrawPolyline3d. Points behind the camera are
/// skipped.
void DrawPoint3d(const Eigen::Vector3f& point_camera, const PinholeCamera& camera, Rgb8 color,
                 int radius_px, const DepthImage* depth, ColorImage* image,
                 float depth_slack_m = 0.02f);

}  // namespace hybridmap
