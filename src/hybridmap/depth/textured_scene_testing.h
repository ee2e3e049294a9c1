#pragma once
/// Test-only: a textured analytic scene (a box room seen from inside, with solid boxes in it)
/// ray-cast to exact depth and a procedural colour texture, for multi-view stereo tests.

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <vector>

#include "hybridmap/core/frame.h"

namespace hybridmap::testing {

/// The core LookAt, for the tests that name it testing::LookAt.
using ::hybridmap::LookAt;

struct TexturedBox {
  Eigen::Vector3d min, max;
};

struct TexturedScene {
  TexturedBox room{{-2.0, -2.5, 0.0}, {2.0, 2.5, 2.6}};  // seen from inside
  std::vector<TexturedBox> boxes;                        // solid, seen from outside
};

/// Smooth value noise in [0, 1] on a lattice of spacing 1 (hash of the lattice corners).
inline double ValueNoise(double u, double v, std::uint32_t seed) {
  auto hash = [seed](std::int64_t i, std::int64_t j) {
    std::uint32_t h = static_cast<std::uint32_t>(i * 73856093) ^
                      static_cast<std::uint32_t>(j * 19349663) ^ (seed * 83492791u);
    h ^= h >> 13;
    h *= 0x5bd1e995u;
    h ^= h >> 15;
    return (h & 0xffff) / 65535.0;
  };
  const double fu = std::floor(u), fv = std::floor(v);
  const auto i = static_cast<std::int64_t>(fu), j = static_cast<std::int64_t>(fv);
  double a = u - fu, b = v - fv;
  a = a * a * (3 - 2 * a);
  b = b * b * (3 - 2 * b);
  const double top = hash(i, j) + a * (hash(i + 1, j) - hash(i, j));
  const double bottom = hash(i, j + 1) + a * (hash(i + 1, j + 1) - hash(i, j + 1));
  return top + b * (bottom - top);
}

/// Grey level in [20, 235] of a surface point (metres), from its two in-plane coordinates.
inline double SurfaceTexture(double u, double v, int face) {
  const std::uint32_t seed = static_cast<std::uint32_t>(face) + 1u;
  const double n = 0.5 * ValueNoise(u / 0.06, v / 0.06, seed) +
                   0.3 * ValueNoise(u / 0.15, v / 0.15, seed + 17) +
                   0.2 * ValueNoise(u / 0.4, v / 0.4, seed + 31);
  return 20.0 + 215.0 * std::clamp(n, 0.0, 1.0);
}

/// Ray-casts the scene: the distance along `dir` (unit) from `origin` to the first surface, and
/// the texture value there; false when nothing is hit.
inline bool CastRay(const TexturedScene& scene, const Eigen::Vector3d& origin,
                    const Eigen::Vector3d& dir, double* t_hit, double* grey) {
  double best = std::numeric_limits<double>::infinity();
  int face = -1;
  Eigen::Vector3d hit;
  // Room walls from inside: the exit point of the room box.
  for (int a = 0; a < 3; ++a) {
    if (std::abs(dir[a]) < 1e-12) continue;
    const double bound = dir[a] > 0 ? scene.room.max[a] : scene.room.min[a];
    const double t = (bound - origin[a]) / dir[a];
    if (t > 1e-9 && t < best) {
      best = t;
      face = a * 2 + (dir[a] > 0);
    }
  }
  // Solid boxes from outside (slab method).
  for (size_t k = 0; k < scene.boxes.size(); ++k) {
    const TexturedBox& b = scene.boxes[k];
    double t0 = 0, t1 = std::numeric_limits<double>::infinity();
    int axis = -1;
    bool miss = false;
    for (int a = 0; a < 3 && !miss; ++a) {
      if (std::abs(dir[a]) < 1e-12) {
        miss = origin[a] < b.min[a] || origin[a] > b.max[a];
        continue;
      }
      double ta = (b.min[a] - origin[a]) / dir[a], tb = (b.max[a] - origin[a]) / dir[a];
      if (ta > tb) std::swap(ta, tb);
      if (ta > t0) {
        t0 = ta;
        axis = a;
      }
      t1 = std::min(t1, tb);
      miss = t0 > t1;
    }
    if (!miss && axis >= 0 && t0 > 1e-9 && t0 < best) {
      best = t0;
      face = 6 + static_cast<int>(k) * 3 + axis;
    }
  }
  if (face < 0) return false;
  hit = origin + best * dir;
  const int axis = face < 6 ? face / 2 : (face - 6) % 3;
  const double u = hit[(axis + 1) % 3], v = hit[(axis + 2) % 3];
  *t_hit = best;
  *grey = SurfaceTexture(u, v, face);
  return true;
}

/// A frame of the scene: colour (grey texture as RGB, 2x2 supersampled) and exact depth.
inline Frame RenderTexturedFrame(const TexturedScene& scene, const PinholeCamera& camera,
                                 const Rigid3d& world_from_camera, int index) {
  Frame f;
  f.index = index;
  f.timestamp_s = index / 30.0;
  f.color_camera = camera;
  f.depth_camera = camera;
  f.world_from_camera = world_from_camera;
  f.color = ColorImage(camera.width, camera.height);
  DepthImage depth(camera.width, camera.height);
  const Eigen::Matrix3d r = world_from_camera.RotationMatrix();
  const Eigen::Vector3d origin = world_from_camera.translation();
  for (int y = 0; y < camera.height; ++y) {
    for (int x = 0; x < camera.width; ++x) {
      double sum = 0;
      for (int s = 0; s < 4; ++s) {
        const double dx = (s % 2) * 0.5 - 0.25, dy = (s / 2) * 0.5 - 0.25;
        const Eigen::Vector3d ray_c = camera.Unproject(x + dx, y + dy, 1.0);
        const Eigen::Vector3d dir = (r * ray_c).normalized();
        double t, g;
        if (CastRay(scene, origin, dir, &t, &g)) sum += g;
      }
      const auto g8 = static_cast<std::uint8_t>(std::lround(sum / 4));
      f.color(x, y) = Rgb8{g8, g8, g8};
      const Eigen::Vector3d ray_c = camera.Unproject(x, y, 1.0);
      const Eigen::Vector3d dir = r * ray_c;
      double t, g;
      if (CastRay(scene, origin, dir.normalized(), &t, &g)) {
        depth(x, y) = static_cast<float>(t / dir.norm());  // z = t / |ray at z = 1|
      }
    }
  }
  f.depth = std::move(depth);
  return f;
}

/// A small default scene: the room with a table-like box and a tall cabinet.
inline TexturedScene DefaultTexturedScene() {
  TexturedScene s;
  s.boxes.push_back({{-0.6, 0.4, 0.0}, {0.4, 1.2, 0.8}});
  s.boxes.push_back({{1.0, -1.0, 0.0}, {1.6, -0.4, 1.8}});
  return s;
}

/// A 270x180 camera with a 60-degree horizontal field of view.
inline PinholeCamera TestCamera(int width = 270, int height = 180) {
  PinholeCamera c;
  c.width = width;
  c.height = height;
  c.fx = c.fy = 0.5 * width / std::tan(30.0 * M_PI / 180.0);
  c.cx = 0.5 * width - 0.5;
  c.cy = 0.5 * height - 0.5;
  return c;
}

}  // namespace hybridmap::testing
