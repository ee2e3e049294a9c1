#include "hybridmap/core/rasterizer.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <random>
#include <vector>

namespace hybridmap {
namespace {

PinholeCamera Cam() { return {80, 60, 70.0, 65.0, 39.5, 29.5}; }

Eigen::Vector3f At(const PinholeCamera& c, double u, double v, double z) {
  return c.Unproject(u, v, z).cast<float>();
}

// The camera ray through pixel (x, y), with unit z.
Eigen::Vector3d Ray(const PinholeCamera& c, int x, int y) { return c.Unproject(x, y, 1.0); }

TEST(RasterizerTest, FrontoParallelQuadFillsExactlyItsPixels) {
  const PinholeCamera cam = Cam();
  Rasterizer r(cam);
  const float z = 2.5f;
  // Pixel centres 10..30 x 5..20; the quad's edges lie on the pixel borders.
  const Eigen::Vector3f a = At(cam, 9.5, 4.5, z), b = At(cam, 30.5, 4.5, z),
                        c = At(cam, 30.5, 20.5, z), d = At(cam, 9.5, 20.5, z);
  const int n0 = r.DrawTriangle(a, b, c, 7);
  const int n1 = r.DrawTriangle(a, c, d, 8);
  EXPECT_EQ(n0 + n1, 21 * 16);
  for (int y = 0; y < cam.height; ++y) {
    for (int x = 0; x < cam.width; ++x) {
      const bool inside = x >= 10 && x <= 30 && y >= 5 && y <= 20;
      if (inside) {
        EXPECT_EQ(r.depth()(x, y), z) << x << "," << y;
        EXPECT_TRUE(r.ids()(x, y) == 7 || r.ids()(x, y) == 8);
      } else {
        EXPECT_EQ(r.depth()(x, y), 0.0f) << x << "," << y;
        EXPECT_EQ(r.ids()(x, y), -1);
      }
    }
  }
  r.Clear();
  EXPECT_EQ(CountValid(r.depth()), 0u);
  EXPECT_EQ(r.ids()(15, 10), -1);
}

TEST(RasterizerTest, SlantedPlaneDepthMatchesRayPlaneIntersection) {
  const PinholeCamera cam = Cam();
  Rasterizer r(cam);
  // Plane n . p = c.
  const Eigen::Vector3d n = Eigen::Vector3d(0.3, -0.2, 1.0).normalized();
  const double c = n.dot(Eigen::Vector3d(0, 0, 3));
  auto on_plane = [&](double x, double y) {
    return Eigen::Vector3f(x, y, (c - n.x() * x - n.y() * y) / n.z());
  };
  const Eigen::Vector3f a = on_plane(-5, -5), b = on_plane(5, -5), cc = on_plane(5, 5),
                        d = on_plane(-5, 5);
  r.DrawTriangle(a, b, cc, 0);
  r.DrawTriangle(a, cc, d, 1);
  ASSERT_EQ(CountValid(r.depth()), static_cast<size_t>(cam.width * cam.height));
  for (int y = 0; y < cam.height; ++y) {
    for (int x = 0; x < cam.width; ++x) {
      const Eigen::Vector3d ray = Ray(cam, x, y);
      const double z = c / n.dot(ray);
      EXPECT_NEAR(r.depth()(x, y), z, 1e-4) << x << "," << y;
    }
  }
}

// Draws every triangle into its own cleared buffer and counts how often each pixel is covered.
Image<int> CoverageCount(const PinholeCamera& cam, const std::vector<Eigen::Vector3f>& vertices,
                         const std::vector<Eigen::Vector3i>& triangles) {
  Image<int> count(cam.width, cam.height, 0);
  Rasterizer r(cam);
  for (const Eigen::Vector3i& t : triangles) {
    r.Clear();
    r.DrawTriangle(vertices[t[0]], vertices[t[1]], vertices[t[2]], 0);
    for (int y = 0; y < cam.height; ++y) {
      for (int x = 0; x < cam.width; ++x) count(x, y) += r.ids()(x, y) == 0;
    }
  }
  return count;
}

// A grid of vertices over and beyond the image at random depths (so the mesh is not planar),
// two triangles per cell with alternating diagonals.
void GridMesh(const PinholeCamera& cam, double jitter_px, bool integer_jitter, unsigned seed,
              std::vector<Eigen::Vector3f>* vertices, std::vector<Eigen::Vector3i>* triangles) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> depth(1.0, 4.0);
  std::uniform_real_distribution<double> offset(-jitter_px, jitter_px);
  const int step = 8;
  const int nx = 13, ny = 10;  // u from -8 to 88, v from -8 to 64
  for (int j = 0; j < ny; ++j) {
    for (int i = 0; i < nx; ++i) {
      const bool border = i == 0 || j == 0 || i == nx - 1 || j == ny - 1;
      double du = border ? 0 : offset(rng), dv = border ? 0 : offset(rng);
      if (integer_jitter) {
        du = std::round(du);
        dv = std::round(dv);
      }
      const double u = -8 + step * i + du;
      const double v = -8 + step * j + dv;
      vertices->push_back(At(cam, u, v, depth(rng)));
    }
  }
  for (int j = 0; j + 1 < ny; ++j) {
    for (int i = 0; i + 1 < nx; ++i) {
      const int a = j * nx + i, b = a + 1, c = a + nx + 1, d = a + nx;
      if ((i + j) % 2 == 0) {
        triangles->push_back({a, b, c});
        triangles->push_back({a, c, d});
      } else {
        triangles->push_back({a, b, d});
        triangles->push_back({b, c, d});
      }
    }
  }
}

TEST(RasterizerTest, SharedEdgesCoverEachPixelExactlyOnce) {
  const PinholeCamera cam = Cam();
  // Jitter 0: vertices on pixel centres, so edges run exactly through pixel centres (horizontal,
  // vertical and 45-degree ties). Integer jitter: vertices still on pixel centres, edges of many
  // slopes through pixel centres. Then non-integer vertices. The jitter stays below a quarter of
  // a cell, so no triangle folds over.
  struct Case {
    double jitter;
    bool integer;
    unsigned seed;
  };
  for (const Case& c : {Case{0.0, false, 5}, Case{1.9, true, 6}, Case{1.9, true, 7},
                        Case{1.9, false, 8}, Case{1.9, false, 9}}) {
    std::vector<Eigen::Vector3f> vertices;
    std::vector<Eigen::Vector3i> triangles;
    GridMesh(cam, c.jitter, c.integer, c.seed, &vertices, &triangles);
    const Image<int> count = CoverageCount(cam, vertices, triangles);
    for (int y = 0; y < cam.height; ++y) {
      for (int x = 0; x < cam.width; ++x) {
        EXPECT_EQ(count(x, y), 1) << "seed " << c.seed << " pixel " << x << "," << y;
      }
    }
  }
}

TEST(RasterizerTest, ClippedSharedEdgesStayWatertight) {
  const PinholeCamera cam = Cam();
  // A floor 0.5 m below the camera from 2 m behind it to 10 m ahead, cut into triangles whose
  // edges cross the near plane and the guard band. Its far edge projects to v = 32.75.
  std::vector<Eigen::Vector3f> vertices;
  std::vector<Eigen::Vector3i> triangles;
  const int nx = 17, nz = 13;
  for (int k = 0; k < nz; ++k) {
    for (int i = 0; i < nx; ++i) vertices.emplace_back(-20.0f + 2.5f * i, 0.5f, -2.0f + k);
  }
  for (int k = 0; k + 1 < nz; ++k) {
    for (int i = 0; i + 1 < nx; ++i) {
      const int a = k * nx + i;
      triangles.push_back({a, a + 1, a + nx + 1});
      triangles.push_back({a, a + nx + 1, a + nx});
    }
  }
  const Image<int> count = CoverageCount(cam, vertices, triangles);
  for (int y = 0; y < cam.height; ++y) {
    for (int x = 0; x < cam.width; ++x) EXPECT_EQ(count(x, y), y >= 33 ? 1 : 0) << x << "," << y;
  }
}

TEST(RasterizerTest, FanAroundSharedVertexOnPixelCentre) {
  const PinholeCamera cam = Cam();
  // Eight triangles around a vertex on a pixel centre; the outer ring is a square whose edges
  // lie on pixel borders, so exactly the pixels inside it are covered, each once.
  std::vector<Eigen::Vector3f> v = {At(cam, 40, 30, 2.0)};
  const std::vector<Eigen::Vector2d> ring = {{20.5, 10.5}, {40, 10.5}, {60.5, 10.5}, {60.5, 30},
                                             {60.5, 50.5}, {40, 50.5}, {20.5, 50.5}, {20.5, 30}};
  for (const auto& p : ring) v.push_back(At(cam, p.x(), p.y(), 3.0));
  std::vector<Eigen::Vector3i> tris;
  for (int i = 0; i < 8; ++i) tris.push_back({0, 1 + i, 1 + (i + 1) % 8});
  const Image<int> count = CoverageCount(cam, v, tris);
  for (int y = 0; y < cam.height; ++y) {
    for (int x = 0; x < cam.width; ++x) {
      const bool inside = x >= 21 && x <= 60 && y >= 11 && y <= 50;
      EXPECT_EQ(count(x, y), inside ? 1 : 0) << x << "," << y;
    }
  }
}

TEST(RasterizerTest, PerspectiveCorrectInterpolation) {
  const PinholeCamera cam = Cam();
  Rasterizer r(cam);
  // A strongly slanted triangle; the attribute is the vertex position itself, so the
  // interpolated value at a pixel must be the 3D point where the pixel's ray meets it.
  const Eigen::Vector3f p0(-1.5f, -1.0f, 1.0f), p1(1.5f, -0.5f, 6.0f), p2(-0.5f, 1.2f, 3.0f);
  const int n = r.DrawTriangle(p0, p1, p2, p0, p1, p2, 3);
  ASSERT_GT(n, 200);
  const Eigen::Vector3d normal = (p1 - p0).cross(p2 - p0).cast<double>();
  const double c = normal.dot(p0.cast<double>());
  double screen_linear_error = 0;
  for (int y = 0; y < cam.height; ++y) {
    for (int x = 0; x < cam.width; ++x) {
      if (r.ids()(x, y) != 3) continue;
      const Eigen::Vector3d ray = Ray(cam, x, y);
      const Eigen::Vector3d hit = ray * (c / normal.dot(ray));
      EXPECT_NEAR(r.depth()(x, y), hit.z(), 1e-4);
      EXPECT_LT((r.attributes()(x, y).cast<double>() - hit).norm(), 1e-4) << x << "," << y;
      // The attribute's x is not affine in screen space; make sure the test would notice.
      screen_linear_error = std::max(screen_linear_error, std::abs(hit.z() - 3.0));
    }
  }
  EXPECT_GT(screen_linear_error, 0.5);
}

TEST(RasterizerTest, DepthTestKeepsNearerSurface) {
  const PinholeCamera cam = Cam();
  for (const bool near_first : {true, false}) {
    Rasterizer r(cam);
    auto quad = [&](double u0, double u1, float z, int id) {
      const Eigen::Vector3f a = At(cam, u0, 9.5, z), b = At(cam, u1, 9.5, z),
                            c = At(cam, u1, 40.5, z), d = At(cam, u0, 40.5, z);
      r.DrawTriangle(a, b, c, Eigen::Vector3f::Constant(id), Eigen::Vector3f::Constant(id),
                     Eigen::Vector3f::Constant(id), id);
      r.DrawTriangle(a, c, d, Eigen::Vector3f::Constant(id), Eigen::Vector3f::Constant(id),
                     Eigen::Vector3f::Constant(id), id);
    };
    if (near_first) {
      quad(19.5, 50.5, 2.0f, 1);
      quad(29.5, 70.5, 3.0f, 2);
    } else {
      quad(29.5, 70.5, 3.0f, 2);
      quad(19.5, 50.5, 2.0f, 1);
    }
    EXPECT_EQ(r.depth()(25, 20), 2.0f);
    EXPECT_EQ(r.depth()(40, 20), 2.0f);
    EXPECT_EQ(r.ids()(40, 20), 1);
    EXPECT_EQ(r.attributes()(40, 20), Eigen::Vector3f::Constant(1));
    EXPECT_EQ(r.depth()(60, 20), 3.0f);
    EXPECT_EQ(r.ids()(60, 20), 2);
    EXPECT_EQ(r.depth()(10, 20), 0.0f);
  }
}

TEST(RasterizerTest, ClipsTriangleCrossingTheCameraPlane) {
  const PinholeCamera cam = Cam();
  Rasterizer r(cam);
  // A floor triangle 0.5 m below the camera (y down) reaching 1 m behind it.
  const Eigen::Vector3d t0(-1.0, 0.5, 2.0), t1(1.0, 0.5, 2.0), t2(0.0, 0.5, -1.0);
  const int n = r.DrawTriangle(t0.cast<float>(), t1.cast<float>(), t2.cast<float>(), 4);
  ASSERT_GT(n, 100);
  // Barycentric coordinates of a floor point in the triangle (in the x-z plane).
  auto min_barycentric = [&](const Eigen::Vector3d& q) {
    auto cross2 = [](const Eigen::Vector3d& a, const Eigen::Vector3d& b, const Eigen::Vector3d& p) {
      return (b.x() - a.x()) * (p.z() - a.z()) - (b.z() - a.z()) * (p.x() - a.x());
    };
    const double area = cross2(t0, t1, t2);
    return std::min({cross2(t1, t2, q) / area, cross2(t2, t0, q) / area, cross2(t0, t1, q) / area});
  };
  int checked = 0;
  for (int y = 0; y < cam.height; ++y) {
    for (int x = 0; x < cam.width; ++x) {
      const Eigen::Vector3d ray = Ray(cam, x, y);
      const bool hits_floor = ray.y() > 0;
      const Eigen::Vector3d hit = ray * (hits_floor ? 0.5 / ray.y() : 0.0);
      const double b = hits_floor ? min_barycentric(hit) : -1.0;
      const bool drawn = r.ids()(x, y) == 4;
      if (std::abs(b) < 1e-3) continue;  // on the boundary: either is fine
      EXPECT_EQ(drawn, b > 0) << x << "," << y;
      if (drawn) {
        EXPECT_NEAR(r.depth()(x, y), hit.z(), 1e-4);
        ++checked;
      }
    }
  }
  EXPECT_GT(checked, 100);
  // Nothing above the horizon (an inverted projection of the vertex behind would put it there).
  for (int y = 0; y <= 29; ++y) {
    for (int x = 0; x < cam.width; ++x) EXPECT_EQ(r.ids()(x, y), -1);
  }
}

TEST(RasterizerTest, TriangleWhollyBehindDrawsNothing) {
  Rasterizer r(Cam());
  EXPECT_EQ(r.DrawTriangle({-1, -1, -1}, {1, -1, -1}, {0, 1, -2}, 0), 0);
  EXPECT_EQ(CountValid(r.depth()), 0u);
}

TEST(RasterizerTest, BackFaceCulling) {
  const PinholeCamera cam = Cam();
  // Counter-clockwise seen from the camera: (p1 - p0) x (p2 - p0) points towards it (-z).
  const Eigen::Vector3f p0(-1, -1, 2), p1(0, 1, 2), p2(1, -1, 2);
  ASSERT_LT((p1 - p0).cross(p2 - p0).z(), 0);
  RasterizerOptions options;
  options.cull_back_faces = true;
  Rasterizer r(cam, options);
  EXPECT_GT(r.DrawTriangle(p0, p1, p2, 0), 0);
  r.Clear();
  EXPECT_EQ(r.DrawTriangle(p0, p2, p1, 0), 0);
  r.set_cull_back_faces(false);
  EXPECT_GT(r.DrawTriangle(p0, p2, p1, 0), 0);
}

}  // namespace
}  // namespace hybridmap
