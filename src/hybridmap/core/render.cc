#include "hybridmap/core/render.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <array>
#include <cmath>
#include <numbers>

#include "hybridmap/core/rasterizer.h"

namespace hybridmap {
namespace {

constexpr float kLineZNear = 1e-3f;

std::uint8_t ToByte(float v) {
  return static_cast<std::uint8_t>(std::clamp(std::lround(v * 255.0f), 0L, 255L));
}

Eigen::Vector3f ToUnit(const Rgb8& c) { return Eigen::Vector3f(c.r, c.g, c.b) / 255.0f; }

// Paints the pixels of a disc of `radius` around pixel (x, y) where the depth test passes.
void Stamp(int x, int y, float radius, float z, Rgb8 color, const DepthImage* depth,
           float depth_slack_m, ColorImage* image) {
  const int r = static_cast<int>(std::floor(radius));
  const float r2 = radius * radius;
  for (int dy = -r; dy <= r; ++dy) {
    for (int dx = -r; dx <= r; ++dx) {
      if (static_cast<float>(dx * dx + dy * dy) > r2) continue;
      const int px = x + dx, py = y + dy;
      if (!image->Contains(px, py)) continue;
      if (depth != nullptr) {
        const float d = (*depth)(px, py);
        if (d > 0 && z > d + depth_slack_m) continue;
      }
      (*image)(px, py) = color;
    }
  }
}

// Liang-Barsky: narrows [*s0, *s1] to where a + s (b - a) lies in [lo, hi] on one axis.
bool ClipAxis(double a, double b, double lo, double hi, double* s0, double* s1) {
  const double d = b - a;
  if (d == 0) return a >= lo && a <= hi;
  double t_lo = (lo - a) / d, t_hi = (hi - a) / d;
  if (t_lo > t_hi) std::swap(t_lo, t_hi);
  *s0 = std::max(*s0, t_lo);
  *s1 = std::min(*s1, t_hi);
  return *s0 <= *s1;
}

void DrawSegment(Eigen::Vector3f a, Eigen::Vector3f b, const PinholeCamera& camera, Rgb8 color,
                 float radius, const DepthImage* depth, float depth_slack_m, ColorImage* image) {
  if (!a.allFinite() || !b.allFinite()) return;
  if (a.z() < kLineZNear && b.z() < kLineZNear) return;
  if (a.z() < kLineZNear) a = a + (kLineZNear - a.z()) / (b.z() - a.z()) * (b - a);
  if (b.z() < kLineZNear) b = b + (kLineZNear - b.z()) / (a.z() - b.z()) * (a - b);
  const Eigen::Vector2d pa = camera.Project(a.cast<double>());
  const Eigen::Vector2d pb = camera.Project(b.cast<double>());
  // 1/z is affine along the projected segment.
  const double inv_za = 1.0 / a.z(), inv_zb = 1.0 / b.z();
  double s0 = 0, s1 = 1;
  const double pad = radius + 1.0;
  if (!ClipAxis(pa.x(), pb.x(), -pad, camera.width - 1 + pad, &s0, &s1)) return;
  if (!ClipAxis(pa.y(), pb.y(), -pad, camera.height - 1 + pad, &s0, &s1)) return;
  const double length_px = (pb - pa).norm() * (s1 - s0);
  const int steps = static_cast<int>(std::ceil(length_px / 0.5));
  for (int i = 0; i <= steps; ++i) {
    const double s = steps == 0 ? s0 : s0 + (s1 - s0) * i / steps;
    const Eigen::Vector2d p = pa + s * (pb - pa);
    const double z = 1.0 / ((1 - s) * inv_za + s * inv_zb);
    Stamp(static_cast<int>(std::lround(p.x())), static_cast<int>(std::lround(p.y())), radius,
          static_cast<float>(z), color, depth, depth_slack_m, image);
  }
}

}  // namespace

MeshRender RenderMeshWithDepth(const TriangleMesh& mesh, const PinholeCamera& camera,
                               const Rigid3d& world_from_camera, const RenderOptions& options) {
  RasterizerOptions raster_options;
  raster_options.cull_back_faces = options.cull_back_faces;
  Rasterizer raster(camera, raster_options);

  const Rigid3d camera_from_world = world_from_camera.Inverse();
  const Eigen::Matrix3f rotation = camera_from_world.RotationMatrix().cast<float>();
  const Eigen::Vector3f translation = camera_from_world.translation().cast<float>();
  std::vector<Eigen::Vector3f> vertices(mesh.vertices.size());
  for (size_t i = 0; i < vertices.size(); ++i) {
    vertices[i] = rotation * mesh.vertices[i] + translation;
  }
  const bool has_colors = mesh.colors.size() == mesh.vertices.size();
  const Eigen::Vector3f default_color = ToUnit(options.default_color);
  Eigen::Vector3f light = options.light_dir_camera;
  light = light.norm() > 0 ? light.normalized() : Eigen::Vector3f(0, 0, -1);
  const float ambient = std::clamp(options.ambient, 0.0f, 1.0f);

  const int num_vertices = static_cast<int>(vertices.size());
  for (size_t i = 0; i < mesh.triangles.size(); ++i) {
    const Eigen::Vector3i& t = mesh.triangles[i];
    if ((t.array() < 0).any() || (t.array() >= num_vertices).any()) continue;
    const Eigen::Vector3f& p0 = vertices[t[0]];
    const Eigen::Vector3f& p1 = vertices[t[1]];
    const Eigen::Vector3f& p2 = vertices[t[2]];
    float shade = 1.0f;
    if (options.shade) {
      const Eigen::Vector3f n = (p1 - p0).cross(p2 - p0);
      const float len = n.norm();
      if (!(len > 0)) continue;
      shade = ambient + (1.0f - ambient) * std::abs(n.dot(light)) / len;
    }
    std::array<Eigen::Vector3f, 3> attr;
    for (int k = 0; k < 3; ++k) {
      attr[k] = shade * (has_colors ? ToUnit(mesh.colors[t[k]]) : default_color);
    }
    raster.DrawTriangle(p0, p1, p2, attr[0], attr[1], attr[2], static_cast<int>(i));
  }

  MeshRender out;
  out.color = ColorImage(camera.width, camera.height, options.background);
  for (int y = 0; y < camera.height; ++y) {
    for (int x = 0; x < camera.width; ++x) {
      if (raster.ids()(x, y) < 0) continue;
      const Eigen::Vector3f& c = raster.attributes()(x, y);
      out.color(x, y) = Rgb8{ToByte(c.x()), ToByte(c.y()), ToByte(c.z())};
    }
  }
  out.depth = raster.depth();
  out.triangle_ids = raster.ids();
  return out;
}

ColorImage RenderMesh(const TriangleMesh& mesh, const PinholeCamera& camera,
                      const Rigid3d& world_from_camera, const RenderOptions& options) {
  return RenderMeshWithDepth(mesh, camera, world_from_camera, options).color;
}

Rigid3d OverviewPose(const Eigen::Vector3f& min_corner, const Eigen::Vector3f& max_corner,
                     const PinholeCamera& camera, const Eigen::Vector3d& up_world,
                     const Eigen::Vector3d& view_direction_world) {
  const Eigen::Vector3d lo = min_corner.cast<double>().cwiseMin(max_corner.cast<double>());
  const Eigen::Vector3d hi = min_corner.cast<double>().cwiseMax(max_corner.cast<double>());
  const Eigen::Vector3d centre = 0.5 * (lo + hi);
  const Eigen::Vector3d up = up_world.norm() > 0 ? up_world.normalized() : Eigen::Vector3d::UnitZ();

  // A horizontal basis: start from the world axis least aligned with up.
  Eigen::Index axis = 0;
  up.cwiseAbs().minCoeff(&axis);
  const Eigen::Vector3d ref = Eigen::Vector3d::Unit(axis);
  const Eigen::Vector3d h1 = (ref - ref.dot(up) * up).normalized();
  const Eigen::Vector3d h2 = up.cross(h1);
  const double elevation = 35.0 * std::numbers::pi / 180.0,
               azimuth = 45.0 * std::numbers::pi / 180.0;
  Eigen::Vector3d horizontal = std::cos(azimuth) * h1 + std::sin(azimuth) * h2;
  const Eigen::Vector3d hint = view_direction_world - view_direction_world.dot(up) * up;
  if (hint.norm() > 1e-6 * std::max(1.0, view_direction_world.norm()))
    horizontal = -hint.normalized();
  const Eigen::Vector3d towards_camera =
      std::cos(elevation) * horizontal + std::sin(elevation) * up;

  // Camera axes in world: z forward (to the centre), y down (image up along `up`), x = y cross z.
  const Eigen::Vector3d z_axis = -towards_camera;
  const Eigen::Vector3d y_axis = (-up - (-up).dot(z_axis) * z_axis).normalized();
  const Eigen::Vector3d x_axis = y_axis.cross(z_axis);
  Eigen::Matrix3d world_from_camera_rotation;
  world_from_camera_rotation << x_axis, y_axis, z_axis;

  // With the camera at centre + d * towards_camera, a corner at r = R^T (q - centre) relative to
  // the centre is at r + (0, 0, d) in the camera frame. Each image border gives a lower bound on
  // d: fx * r.x / (r.z + d) <= room to that border.
  double margin = 0.05 * std::min(camera.width, camera.height);
  const double left0 = camera.cx + 0.5, right0 = camera.width - 0.5 - camera.cx;
  const double top0 = camera.cy + 0.5, bottom0 = camera.height - 0.5 - camera.cy;
  margin = std::min(margin, 0.5 * std::min({left0, right0, top0, bottom0}));
  const double left = left0 - margin, right = right0 - margin;
  const double top = top0 - margin, bottom = bottom0 - margin;

  const double half_diagonal = 0.5 * (hi - lo).norm();
  double d = std::max(1.05 * half_diagonal, 0.1);
  for (int i = 0; i < 8; ++i) {
    const Eigen::Vector3d q((i & 1) ? hi.x() : lo.x(), (i & 2) ? hi.y() : lo.y(),
                            (i & 4) ? hi.z() : lo.z());
    const Eigen::Vector3d r = world_from_camera_rotation.transpose() * (q - centre);
    const double room_x = r.x() >= 0 ? right : left;
    const double room_y = r.y() >= 0 ? bottom : top;
    d = std::max(d, camera.fx * std::abs(r.x()) / room_x - r.z());
    d = std::max(d, camera.fy * std::abs(r.y()) / room_y - r.z());
  }
  d *= 1.0 + 1e-6;
  return Rigid3d(world_from_camera_rotation, centre + d * towards_camera);
}

void DrawPolyline3d(const std::vector<Eigen::Vector3f>& points_camera, const PinholeCamera& camera,
                    Rgb8 color, int width_px, const DepthImage* depth, ColorImage* image,
                    float depth_slack_m) {
  HM_CHECK(image != nullptr);
  HM_CHECK(depth == nullptr ||
           (depth->width() == image->width() && depth->height() == image->height()));
  const float radius = std::max(0.5f, 0.5f * static_cast<float>(width_px));
  if (points_camera.size() == 1) {
    DrawPoint3d(points_camera[0], camera, color, static_cast<int>(radius), depth, image,
                depth_slack_m);
  }
  for (size_t i = 1; i < points_camera.size(); ++i) {
    DrawSegment(points_camera[i - 1], points_camera[i], camera, color, radius, depth, depth_slack_m,
                image);
  }
}

void DrawPoint3d(const Eigen::Vector3f& point_camera, const PinholeCamera& camera, Rgb8 color,
                 int radius_px, const DepthImage* depth, ColorImage* image, float depth_slack_m) {
  HM_CHECK(image != nullptr);
  HM_CHECK(depth == nullptr ||
           (depth->width() == image->width() && depth->height() == image->height()));
  if (!point_camera.allFinite() || point_camera.z() < kLineZNear) return;
  const Eigen::Vector2d p = camera.Project(point_camera.cast<double>());
  const double limit = 1e6;  // far off-image points: nothing to draw, and no int overflow
  if (std::abs(p.x()) > limit || std::abs(p.y()) > limit) return;
  Stamp(static_cast<int>(std::lround(p.x())), static_cast<int>(std::lround(p.y())),
        std::max(0.5f, static_cast<float>(radius_px)), point_camera.z(), color, depth,
        depth_slack_m, image);
}

}  // namespace hybridmap
