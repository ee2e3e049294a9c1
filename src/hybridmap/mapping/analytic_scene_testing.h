#pragma once
/// Test-only: analytic scenes (spheres, axis-aligned boxes seen from outside, a box room seen from
/// inside) ray-cast to exact depth, and camera poses looking at a point.

#include <Eigen/Geometry>
#include <cmath>
#include <limits>
#include <vector>

#include "hybridmap/core/camera.h"
#include "hybridmap/core/image.h"
#include "hybridmap/core/transform.h"

namespace hybridmap::testing {

/// The core LookAt, for the tests that name it testing::LookAt.
using ::hybridmap::LookAt;

struct Sphere {
  Eigen::Vector3d centre;
  double radius;
};
struct Box {  // solid box seen from outside
  Eigen::Vector3d min, max;
};

struct AnalyticScene {
  std::vector<Sphere> spheres;
  std::vector<Box> boxes;
  bool has_room = false;
  Box room;  // seen from inside: its walls, floor and ceiling

  /// Distance along the unit ray to the first surface, or +inf.
  double Cast(const Eigen::Vector3d& o, const Eigen::Vector3d& d) const {
    double best = std::numeric_limits<double>::infinity();
    for (const Sphere& s : spheres) {
      const Eigen::Vector3d oc = o - s.centre;
      const double b = oc.dot(d), c = oc.squaredNorm() - s.radius * s.radius;
      const double disc = b * b - c;
      if (disc < 0) continue;
      const double t = -b - std::sqrt(disc);
      if (t > 1e-9 && t < best) best = t;
    }
    for (const Box& box : boxes) {
      double t0 = 0, t1 = std::numeric_limits<double>::infinity();
      bool hit = true;
      for (int a = 0; a < 3 && hit; ++a) {
        if (std::abs(d[a]) < 1e-15) {
          if (o[a] < box.min[a] || o[a] > box.max[a]) hit = false;
          continue;
        }
        double ta = (box.min[a] - o[a]) / d[a], tb = (box.max[a] - o[a]) / d[a];
        if (ta > tb) std::swap(ta, tb);
        t0 = std::max(t0, ta);
        t1 = std::min(t1, tb);
        if (t0 > t1) hit = false;
      }
      if (hit && t0 > 1e-9 && t0 < best) best = t0;
    }
    if (has_room) {
      for (int a = 0; a < 3; ++a) {
        if (std::abs(d[a]) < 1e-15) continue;
        const double t = ((d[a] > 0 ? room.max[a] : room.min[a]) - o[a]) / d[a];
        if (t > 1e-9 && t < best) best = t;
      }
    }
    return best;
  }

  /// Exact depth (z along the optical axis, metres; 0 where nothing is hit) at every pixel centre.
  DepthImage Render(const PinholeCamera& cam, const Rigid3d& world_from_camera) const {
    DepthImage depth(cam.width, cam.height, 0.0f);
    const Eigen::Matrix3d r = world_from_camera.RotationMatrix();
    const Eigen::Vector3d& o = world_from_camera.translation();
    for (int v = 0; v < cam.height; ++v) {
      for (int u = 0; u < cam.width; ++u) {
        const Eigen::Vector3d ray_c = cam.Unproject(u, v, 1.0);
        const double t = Cast(o, (r * ray_c).normalized());
        if (std::isfinite(t)) depth(u, v) = static_cast<float>(t / ray_c.norm());
      }
    }
    return depth;
  }

  /// Distance from p to the nearest surface of the scene.
  double SurfaceDistance(const Eigen::Vector3d& p) const {
    double best = std::numeric_limits<double>::infinity();
    for (const Sphere& s : spheres)
      best = std::min(best, std::abs((p - s.centre).norm() - s.radius));
    auto box_distance = [](const Box& b, const Eigen::Vector3d& q) {
      const Eigen::Vector3d outside = (b.min - q).cwiseMax(q - b.max).cwiseMax(0.0);
      const double inside = std::min((q - b.min).minCoeff(), (b.max - q).minCoeff());
      return outside.norm() > 0 ? outside.norm() : inside;
    };
    for (const Box& b : boxes) best = std::min(best, box_distance(b, p));
    if (has_room) best = std::min(best, box_distance(room, p));
    return best;
  }
};

}  // namespace hybridmap::testing
