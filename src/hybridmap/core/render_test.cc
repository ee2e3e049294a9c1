#include "hybridmap/core/render.h"

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

namespace hybridmap {
namespace {

PinholeCamera Cam() { return {160, 120, 150.0, 150.0, 79.5, 59.5}; }

// An axis-aligned box as 12 triangles, counter-clockwise seen from outside.
TriangleMesh Box(const Eigen::Vector3f& lo, const Eigen::Vector3f& hi) {
  TriangleMesh m;
  for (int i = 0; i < 8; ++i) {
    m.vertices.emplace_back((i & 1) ? hi.x() : lo.x(), (i & 2) ? hi.y() : lo.y(),
                            (i & 4) ? hi.z() : lo.z());
  }
  m.triangles = {{0, 2, 1}, {1, 2, 3}, {4, 5, 6}, {5, 7, 6}, {0, 1, 4}, {1, 5, 4},
                 {2, 6, 3}, {3, 6, 7}, {0, 4, 2}, {2, 4, 6}, {1, 3, 5}, {3, 7, 5}};
  return m;
}

void ExpectCornersInside(const Eigen::Vector3f& lo, const Eigen::Vector3f& hi,
                         const PinholeCamera& cam, const Eigen::Vector3d& up) {
  const Rigid3d world_from_camera = OverviewPose(lo, hi, cam, up);
  const Rigid3d camera_from_world = world_from_camera.Inverse();
  const double margin = 0.05 * std::min(cam.width, cam.height) - 1e-3;
  for (int i = 0; i < 8; ++i) {
    const Eigen::Vector3d q((i & 1) ? hi.x() : lo.x(), (i & 2) ? hi.y() : lo.y(),
                            (i & 4) ? hi.z() : lo.z());
    const Eigen::Vector3d p = camera_from_world * q;
    ASSERT_GT(p.z(), 0);
    const Eigen::Vector2d uv = cam.Project(p);
    EXPECT_GE(uv.x(), -0.5 + margin) << i;
    EXPECT_LE(uv.x(), cam.width - 0.5 - margin) << i;
    EXPECT_GE(uv.y(), -0.5 + margin) << i;
    EXPECT_LE(uv.y(), cam.height - 0.5 - margin) << i;
  }
  const Eigen::Vector3d centre = 0.5 * (lo + hi).cast<double>();
  const Eigen::Vector3d position = world_from_camera.translation();
  // Outside the box, looking at its centre, 35 degrees above the horizontal.
  EXPECT_FALSE((position.array() >= lo.cast<double>().array()).all() &&
               (position.array() <= hi.cast<double>().array()).all());
  const Eigen::Vector2d c = cam.Project(camera_from_world * centre);
  EXPECT_NEAR(c.x(), cam.cx, 1e-4);
  EXPECT_NEAR(c.y(), cam.cy, 1e-4);
  const Eigen::Vector3d offset = (position - centre).normalized();
  EXPECT_NEAR(std::asin(offset.dot(up.normalized())) * 180 / std::numbers::pi, 35.0, 1e-6);
  // Up in the world is up in the image.
  const Eigen::Vector2d above = cam.Project(camera_from_world * (centre + 0.1 * up.normalized()));
  EXPECT_LT(above.y(), c.y());
  EXPECT_NEAR(above.x(), c.x(), 1e-4);
}

TEST(OverviewPoseTest, AllCornersProjectInside) {
  const PinholeCamera cam = Cam();
  ExpectCornersInside({-1, -2, 0}, {3, 1, 2.5}, cam, {0, 0, 1});
  ExpectCornersInside({-1, -2, 0}, {3, 1, 2.5}, cam, {0, -1, 0});
  ExpectCornersInside({10, 10, 10}, {10.5, 30, 10.2}, cam, Eigen::Vector3d(0.2, -1, 0.1));
  // A wide camera with an off-centre principal point.
  ExpectCornersInside({0, 0, 0}, {5, 5, 1}, {640, 240, 300, 310, 400.0, 100.0}, {0, 0, 1});
  // Degenerate: a single point.
  ExpectCornersInside({1, 1, 1}, {1, 1, 1}, cam, {0, 0, 1});
}

TEST(RenderMeshTest, UnshadedQuadKeepsItsColourAndDepth) {
  const PinholeCamera cam = Cam();
  TriangleMesh m;
  // A quad at z = 2 in world, camera at the origin looking along +z.
  m.vertices = {{-0.5f, -0.5f, 2}, {0.5f, -0.5f, 2}, {0.5f, 0.5f, 2}, {-0.5f, 0.5f, 2}};
  m.colors.assign(4, Rgb8{200, 10, 30});
  m.triangles = {{0, 1, 2}, {0, 2, 3}};
  RenderOptions options;
  options.shade = false;
  options.background = {1, 2, 3};
  const MeshRender out = RenderMeshWithDepth(m, cam, Rigid3d::Identity(), options);
  EXPECT_EQ(out.color(80, 60), (Rgb8{200, 10, 30}));
  EXPECT_EQ(out.depth(80, 60), 2.0f);
  EXPECT_GE(out.triangle_ids(80, 60), 0);
  EXPECT_EQ(out.color(2, 2), (Rgb8{1, 2, 3}));
  EXPECT_EQ(out.depth(2, 2), 0.0f);
  EXPECT_EQ(out.triangle_ids(2, 2), -1);
  // The quad spans +-0.25 of the focal length: 37.5 px each side of the centre.
  EXPECT_EQ(CountValid(out.depth), 75u * 75u);
}

TEST(RenderMeshTest, ShadingIsTwoSidedLambertPlusAmbient) {
  const PinholeCamera cam = Cam();
  TriangleMesh m;
  m.vertices = {{-0.5f, -0.5f, 2}, {0.5f, -0.5f, 2}, {0.5f, 0.5f, 2}, {-0.5f, 0.5f, 2}};
  m.triangles = {{0, 1, 2}, {0, 2, 3}};
  RenderOptions options;
  options.light_dir_camera = {0, 0, -1};
  options.ambient = 0.5f;
  const ColorImage front = RenderMesh(m, cam, Rigid3d::Identity(), options);
  EXPECT_EQ(front(80, 60), (Rgb8{200, 200, 200}));  // facing the light: full brightness
  options.light_dir_camera = {1, 0, -1};            // 45 degrees
  const ColorImage oblique = RenderMesh(m, cam, Rigid3d::Identity(), options);
  const int expected = static_cast<int>(std::lround(200 * (0.5 + 0.5 * std::sqrt(0.5))));
  EXPECT_NEAR(oblique(80, 60).r, expected, 1);
  // Seen from the back it is lit the same.
  for (auto& t : m.triangles) std::swap(t[1], t[2]);
  const ColorImage back = RenderMesh(m, cam, Rigid3d::Identity(), options);
  EXPECT_EQ(back(80, 60), oblique(80, 60));
}

TEST(RenderMeshTest, OverviewOfABoxShowsTheBoxInTheMiddle) {
  const PinholeCamera cam = Cam();
  const Eigen::Vector3f lo(0, 0, 0), hi(2, 1, 1);
  const TriangleMesh box = Box(lo, hi);
  const Rigid3d pose = OverviewPose(lo, hi, cam, {0, 0, 1});
  const MeshRender out = RenderMeshWithDepth(box, cam, pose);
  const Rgb8 white{255, 255, 255};
  EXPECT_NE(out.color(80, 60), white);
  EXPECT_EQ(out.color(0, 0), white);
  EXPECT_EQ(out.color(159, 119), white);
  // The visible faces are shaded differently, so the shape reads.
  const Eigen::Vector2d top_centre = cam.Project(pose.Inverse() * Eigen::Vector3d(1, 0.5, 1));
  const int tx = static_cast<int>(std::lround(top_centre.x()));
  const int ty = static_cast<int>(std::lround(top_centre.y()));
  const int top = out.triangle_ids(tx, ty);
  EXPECT_TRUE(top == 2 || top == 3) << top;  // the two triangles of the top face
  bool found_other_shade = false;
  for (int y = 0; y < cam.height; ++y) {
    for (int x = 0; x < cam.width; ++x) {
      if (out.triangle_ids(x, y) >= 0 && !(out.color(x, y) == out.color(tx, ty))) {
        found_other_shade = true;
      }
    }
  }
  EXPECT_TRUE(found_other_shade);
  // With back faces culled the picture of a closed box is the same.
  RenderOptions culled;
  culled.cull_back_faces = true;
  const ColorImage culled_color = RenderMesh(box, cam, pose, culled);
  int differing = 0;
  for (int y = 0; y < cam.height; ++y) {
    for (int x = 0; x < cam.width; ++x) differing += !(culled_color(x, y) == out.color(x, y));
  }
  // Only silhouette pixels where front and back faces tie may differ.
  EXPECT_LE(differing, cam.width * cam.height / 200);
}

TEST(DrawPolyline3dTest, WideLineWithDepthTest) {
  const PinholeCamera cam = Cam();
  ColorImage image(cam.width, cam.height, Rgb8{0, 0, 0});
  DepthImage depth(cam.width, cam.height, 0.0f);
  // An occluder at 1 m over the left half, a far wall at 5 m over the right quarter.
  for (int y = 0; y < cam.height; ++y) {
    for (int x = 0; x < 80; ++x) depth(x, y) = 1.0f;
    for (int x = 120; x < cam.width; ++x) depth(x, y) = 5.0f;
  }
  const Rgb8 red{255, 0, 0};
  // A horizontal line through the principal point at 2 m, across the image.
  DrawPolyline3d({{-3, 0, 2}, {0, 0, 2}, {3, 0, 2}}, cam, red, 3, &depth, &image);
  for (int x = 0; x < cam.width; ++x) {
    for (int y = 55; y <= 64; ++y) {
      const bool line_row = y >= 59 && y <= 61;  // v = 59.5 rounds to 60, +-1 px
      EXPECT_EQ(image(x, y) == red, line_row && x >= 80) << x << "," << y;
    }
  }
  // Without a depth buffer everything is painted; behind the camera nothing.
  ColorImage plain(cam.width, cam.height, Rgb8{0, 0, 0});
  DrawPolyline3d({{-3, 0, 2}, {3, 0, 2}}, cam, red, 1, nullptr, &plain);
  for (int x = 0; x < cam.width; ++x) EXPECT_EQ(plain(x, 60), red) << x;
  ColorImage behind(cam.width, cam.height, Rgb8{0, 0, 0});
  DrawPolyline3d({{-3, 0, -2}, {3, 0, -2}}, cam, red, 3, nullptr, &behind);
  DrawPoint3d({0, 0, -1}, cam, red, 3, nullptr, &behind);
  EXPECT_EQ(behind, ColorImage(cam.width, cam.height, Rgb8{0, 0, 0}));
  // A segment crossing the camera plane keeps its front part.
  ColorImage crossing(cam.width, cam.height, Rgb8{0, 0, 0});
  DrawPolyline3d({{0, 0.5f, -1}, {0, 0.5f, 3}}, cam, red, 1, nullptr, &crossing);
  EXPECT_EQ(crossing(80, 85), red);  // v = 59.5 + 150 * 0.5 / 3 = 84.5
  EXPECT_EQ(crossing(80, 30), (Rgb8{0, 0, 0}));
}

TEST(DrawPoint3dTest, DiscWithDepthTest) {
  const PinholeCamera cam = Cam();
  ColorImage image(cam.width, cam.height, Rgb8{0, 0, 0});
  DepthImage depth(cam.width, cam.height, 3.0f);
  const Rgb8 green{0, 255, 0};
  DrawPoint3d({0, 0, 2}, cam, green, 2, &depth, &image);
  EXPECT_EQ(image(80, 60), green);
  EXPECT_EQ(image(82, 60), green);
  EXPECT_EQ(image(82, 62), (Rgb8{0, 0, 0}));                 // outside the disc
  DrawPoint3d({0.5f, 0, 4}, cam, green, 2, &depth, &image);  // hidden
  EXPECT_EQ(image(99, 60), (Rgb8{0, 0, 0}));
}

}  // namespace
}  // namespace hybridmap
