#include "hybridmap/core/rasterizer.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <utility>

namespace hybridmap {
namespace {

// Fixed-point sub-pixel precision of the projected vertices: 1/256 pixel. Edge functions on
// these integer coordinates are exact, which is what makes shared edges watertight.
constexpr int kSubpixelBits = 8;
constexpr std::int64_t kSubpixelScale = std::int64_t{1} << kSubpixelBits;

// A clipping half-space n . p + w >= 0 in the camera frame.
struct ClipPlane {
  Eigen::Vector3d n;
  double w;
  double Distance(const Eigen::Vector3d& p) const { return n.dot(p) + w; }
};

bool LexLess(const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  if (a.x() != b.x()) return a.x() < b.x();
  if (a.y() != b.y()) return a.y() < b.y();
  return a.z() < b.z();
}

// Where the segment a-b crosses the plane. The endpoints are put in a canonical order first, so
// two triangles sharing the edge get bit-identical points (no cracks along clipped edges).
Eigen::Vector3d Intersect(const ClipPlane& plane, Eigen::Vector3d a, Eigen::Vector3d b) {
  if (LexLess(b, a)) std::swap(a, b);
  const double da = plane.Distance(a);
  const double db = plane.Distance(b);
  const double t = da / (da - db);
  return a + t * (b - a);
}

// Sutherland-Hodgman clipping of the convex polygon `in` against one plane into `out`.
void ClipPolygon(const ClipPlane& plane, const std::vector<Eigen::Vector3d>& in,
                 std::vector<Eigen::Vector3d>* out) {
  out->clear();
  const size_t n = in.size();
  for (size_t i = 0; i < n; ++i) {
    const Eigen::Vector3d& prev = in[(i + n - 1) % n];
    const Eigen::Vector3d& cur = in[i];
    const bool prev_in = plane.Distance(prev) >= 0;
    const bool cur_in = plane.Distance(cur) >= 0;
    if (cur_in) {
      if (!prev_in) out->push_back(Intersect(plane, prev, cur));
      out->push_back(cur);
    } else if (prev_in) {
      out->push_back(Intersect(plane, prev, cur));
    }
  }
}

std::int64_t FloorDiv(std::int64_t a, std::int64_t b) {
  std::int64_t q = a / b;
  if ((a % b != 0) && ((a < 0) != (b < 0))) --q;
  return q;
}

std::int64_t CeilDiv(std::int64_t a, std::int64_t b) { return -FloorDiv(-a, b); }

struct FixedPoint {
  std::int64_t x, y;
  friend bool operator==(const FixedPoint&, const FixedPoint&) = default;
};

}  // namespace

Rasterizer::Rasterizer(PinholeCamera camera, RasterizerOptions options)
    : camera_(camera), options_(options) {
  HM_CHECK(camera_.Validate().ok()) << camera_.Validate().ToString();
  HM_CHECK(options_.z_near_m > 0) << "z_near_m = " << options_.z_near_m;
  depth_ = DepthImage(camera_.width, camera_.height, 0.0f);
  attributes_ = Image<Eigen::Vector3f>(camera_.width, camera_.height, Eigen::Vector3f::Zero());
  ids_ = Image<int>(camera_.width, camera_.height, -1);
}

void Rasterizer::Clear() {
  depth_.Fill(0.0f);
  attributes_.Fill(Eigen::Vector3f::Zero());
  ids_.Fill(-1);
}

int Rasterizer::DrawTriangle(const Eigen::Vector3f& p0_camera, const Eigen::Vector3f& p1_camera,
                             const Eigen::Vector3f& p2_camera, int id) {
  const Eigen::Vector3f zero = Eigen::Vector3f::Zero();
  return DrawTriangle(p0_camera, p1_camera, p2_camera, zero, zero, zero, id);
}

int Rasterizer::DrawTriangle(const Eigen::Vector3f& p0_camera, const Eigen::Vector3f& p1_camera,
                             const Eigen::Vector3f& p2_camera, const Eigen::Vector3f& attr0,
                             const Eigen::Vector3f& attr1, const Eigen::Vector3f& attr2, int id) {
  if (!p0_camera.allFinite() || !p1_camera.allFinite() || !p2_camera.allFinite()) return 0;
  const Eigen::Vector3d p0 = p0_camera.cast<double>();
  const Eigen::Vector3d p1 = p1_camera.cast<double>();
  const Eigen::Vector3d p2 = p2_camera.cast<double>();

  // The ray through pixel (u, v) is t * d with d = ((u - cx) / fx, (v - cy) / fy, 1). With
  // n = (p1 - p0) x (p2 - p0) and D = n . p0, it meets the triangle's plane at z = D / (n . d),
  // and the barycentric weights there are (e_i . d) / (n . d) with e0 = p1 x p2, e1 = p2 x p0,
  // e2 = p0 x p1 (tetrahedron volumes with apex at the camera centre).
  const Eigen::Vector3d n = (p1 - p0).cross(p2 - p0);
  const double big_d = n.dot(p0);
  // D < 0: the camera sees the counter-clockwise (front) side. D == 0: edge-on or degenerate.
  if (big_d == 0 || !std::isfinite(big_d)) return 0;
  if (options_.cull_back_faces && big_d > 0) return 0;
  const Eigen::Vector3d e1 = p2.cross(p0);
  const Eigen::Vector3d e2 = p0.cross(p1);

  // Clip against z >= z_near and a guard band far outside the image, which bounds the projected
  // coordinates (so the fixed-point edge functions cannot overflow) without changing coverage
  // inside the image.
  const double w = camera_.width, h = camera_.height;
  const double guard = 2.0 * std::max(w, h) + 16.0;
  const double fx = camera_.fx, fy = camera_.fy, cx = camera_.cx, cy = camera_.cy;
  const std::array<ClipPlane, 5> planes = {{
      {{0, 0, 1}, -options_.z_near_m},
      {{fx, 0, cx + guard}, 0},       // u >= -guard
      {{-fx, 0, w + guard - cx}, 0},  // u <= w + guard
      {{0, fy, cy + guard}, 0},       // v >= -guard
      {{0, -fy, h + guard - cy}, 0},  // v <= h + guard
  }};
  poly_a_.assign({p0, p1, p2});
  for (const ClipPlane& plane : planes) {
    ClipPolygon(plane, poly_a_, &poly_b_);
    std::swap(poly_a_, poly_b_);
    if (poly_a_.size() < 3) return 0;
  }

  // Project and snap to fixed point; drop repeated vertices (zero-length edges).
  std::array<FixedPoint, 16> fixed;
  int count = 0;
  double z_min = poly_a_[0].z(), z_max = poly_a_[0].z();
  for (const Eigen::Vector3d& p : poly_a_) {
    z_min = std::min(z_min, p.z());
    z_max = std::max(z_max, p.z());
    const double u = fx * p.x() / p.z() + cx;
    const double v = fy * p.y() / p.z() + cy;
    const FixedPoint q{std::llround(u * kSubpixelScale), std::llround(v * kSubpixelScale)};
    if (count > 0 && fixed[count - 1] == q) continue;
    if (count >= static_cast<int>(fixed.size())) break;  // cannot happen: at most 8 vertices
    fixed[count++] = q;
  }
  while (count > 1 && fixed[count - 1] == fixed[0]) --count;
  if (count < 3) return 0;

  // Orient counter-clockwise in (x right, y down) pixel coordinates, i.e. positive shoelace area,
  // so that the edge functions below are positive inside.
  std::int64_t area2 = 0;
  for (int i = 0; i < count; ++i) {
    const FixedPoint& a = fixed[i];
    const FixedPoint& b = fixed[(i + 1) % count];
    area2 += a.x * b.y - b.x * a.y;
  }
  if (area2 == 0) return 0;
  if (area2 < 0) std::reverse(fixed.begin(), fixed.begin() + count);

  // Edge i runs from vertex i to vertex i + 1: E(p) = ex * (py - ay) - ey * (px - ax).
  // Top-left rule: a pixel centre exactly on an edge belongs to the triangle only when the edge
  // is a left edge (ey < 0) or a top edge (ey == 0, ex > 0); bias 1 makes the test E >= 0 there.
  struct Edge {
    std::int64_t ax, ay, ex, ey, bias;
  };
  std::array<Edge, 16> edges;
  std::int64_t min_x = fixed[0].x, max_x = fixed[0].x, min_y = fixed[0].y, max_y = fixed[0].y;
  for (int i = 0; i < count; ++i) {
    const FixedPoint& a = fixed[i];
    const FixedPoint& b = fixed[(i + 1) % count];
    const std::int64_t ex = b.x - a.x, ey = b.y - a.y;
    edges[i] = {a.x, a.y, ex, ey, (ey < 0 || (ey == 0 && ex > 0)) ? 1 : 0};
    min_x = std::min(min_x, a.x);
    max_x = std::max(max_x, a.x);
    min_y = std::min(min_y, a.y);
    max_y = std::max(max_y, a.y);
  }
  const int x0 = static_cast<int>(std::max<std::int64_t>(0, CeilDiv(min_x, kSubpixelScale)));
  const int x1 =
      static_cast<int>(std::min<std::int64_t>(camera_.width - 1, FloorDiv(max_x, kSubpixelScale)));
  const int y0 = static_cast<int>(std::max<std::int64_t>(0, CeilDiv(min_y, kSubpixelScale)));
  const int y1 =
      static_cast<int>(std::min<std::int64_t>(camera_.height - 1, FloorDiv(max_y, kSubpixelScale)));
  if (x0 > x1 || y0 > y1) return 0;

  std::array<std::int64_t, 16> row_value;
  std::array<std::int64_t, 16> x_step;
  int written = 0;
  for (int y = y0; y <= y1; ++y) {
    const std::int64_t py = std::int64_t{y} * kSubpixelScale;
    const std::int64_t px0 = std::int64_t{x0} * kSubpixelScale;
    for (int i = 0; i < count; ++i) {
      const Edge& e = edges[i];
      row_value[i] = e.ex * (py - e.ay) - e.ey * (px0 - e.ax) + e.bias;
      x_step[i] = -e.ey * kSubpixelScale;
    }
    const double dy = (y - cy) / fy;
    float* depth_row = depth_.Row(y);
    for (int x = x0; x <= x1; ++x) {
      bool inside = true;
      for (int i = 0; i < count; ++i) {
        inside = inside && row_value[i] > 0;
        row_value[i] += x_step[i];
      }
      if (!inside) continue;
      const Eigen::Vector3d d((x - cx) / fx, dy, 1.0);
      const double nd = n.dot(d);
      double z = big_d / nd;
      if (!(z > 0) || !std::isfinite(z)) continue;
      // Pixels on the boundary may see the plane just outside the (snapped) polygon.
      z = std::clamp(z, z_min, z_max);
      const float zf = static_cast<float>(z);
      float& stored = depth_row[x];
      if (stored != 0.0f && !(zf < stored)) continue;
      double l1 = std::max(0.0, e1.dot(d) / nd);
      double l2 = std::max(0.0, e2.dot(d) / nd);
      if (l1 + l2 > 1.0) {
        const double s = l1 + l2;
        l1 /= s;
        l2 /= s;
      }
      const double l0 = 1.0 - l1 - l2;
      stored = zf;
      attributes_(x, y) =
          (l0 * attr0.cast<double>() + l1 * attr1.cast<double>() + l2 * attr2.cast<double>())
              .cast<float>();
      ids_(x, y) = id;
      ++written;
    }
  }
  return written;
}

}  // namespace hybridmap
