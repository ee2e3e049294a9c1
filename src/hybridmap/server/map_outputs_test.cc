#include "hybridmap/server/map_outputs.h"

#include <gtest/gtest.h>

#include "hybridmap/core/keypoint_set.h"
#include "hybridmap/server/skeleton_output.h"

namespace hybridmap {
namespace {

/// A 4 m x 4 m grey floor at z = 0 (world z up).
TriangleMesh Floor() {
  TriangleMesh m;
  m.vertices = {{-2, -2, 0}, {2, -2, 0}, {2, 2, 0}, {-2, 2, 0}};
  m.colors.assign(4, Rgb8{128, 128, 128});
  m.triangles = {{0, 1, 2}, {0, 2, 3}};
  return m;
}

/// A standing COCO-17 person at (x, y): a stick figure 1.7 m tall.
people::Skeleton Person(double x, double y, int track) {
  people::Skeleton s;
  s.track_id = track;
  const double heights[17] = {1.65, 1.68, 1.68, 1.66, 1.66, 1.45, 1.45, 1.15, 1.15,
                              0.9,  0.9,  0.95, 0.95, 0.5,  0.5,  0.08, 0.08};
  for (int k = 0; k < 17; ++k) {
    const double side = (k == 0) ? 0.0 : ((k % 2) ? 0.15 : -0.15);
    s.points_world.emplace_back(x, y + side, heights[k]);
    s.scores.push_back(0.9f);
  }
  return s;
}

int CountColour(const ColorImage& image, Rgb8 c) {
  int n = 0;
  for (size_t i = 0; i < image.size(); ++i) n += image.data()[i] == c;
  return n;
}

// A skeletons.jsonl line: each person's 3D keypoints and the 2D detection it was placed
// from; the people seen but not placed under "unplaced", the mask-only ones nowhere.
TEST(MapOutputsTest, SkeletonsLineHasImageKeypointsAndTheUnplacedPeople) {
  people::Skeleton2d seen;
  seen.points_px.assign(17, Eigen::Vector2d(320.5, 100.25));
  seen.scores.assign(17, 0.5f);
  seen.box_px = {300, 90, 340, 400};
  seen.score = 0.75f;
  people::Skeleton placed = Person(1, 2, 4);
  placed.placement = people::Placement::kDepth;
  placed.image = seen;
  people::DetectedPerson unplaced, mask_only;
  unplaced.image = seen;
  unplaced.image.points_px.assign(17, Eigen::Vector2d(10, 20));
  mask_only.image = seen;
  mask_only.mask_only = true;
  Frame frame;
  frame.index = 7;
  frame.timestamp_s = 0.25;
  const nlohmann::json line = SkeletonsLine(frame, {placed}, {}, {unplaced, mask_only});
  EXPECT_EQ(line["frame"], 7);
  ASSERT_EQ(line["people"].size(), 1u);
  const nlohmann::json& p = line["people"][0];
  EXPECT_EQ(p["track_id"], 4);
  EXPECT_EQ(p["placement"], "depth");
  EXPECT_EQ(p["keypoints"].size(), 17u);
  EXPECT_EQ(p["image"]["keypoint_set"], "coco17");
  ASSERT_EQ(p["image"]["keypoints"].size(), 17u);
  EXPECT_EQ(p["image"]["keypoints"][3][0], 320.5);
  EXPECT_EQ(p["image"]["keypoints"][3][1], 100.25);
  EXPECT_EQ(p["image"]["keypoints"][3][2], 0.5);
  EXPECT_EQ(p["image"]["box"][3], 400.0);
  EXPECT_EQ(p["image"]["score"], 0.75);
  ASSERT_EQ(line["unplaced"].size(), 1u);
  EXPECT_EQ(line["unplaced"][0]["keypoints"][0][0], 10.0);
  // Nobody unplaced: no "unplaced" key; a person without a detection: no "image".
  const nlohmann::json plain = SkeletonsLine(frame, {Person(0, 0, 1)}, {});
  EXPECT_FALSE(plain.contains("unplaced"));
  EXPECT_FALSE(plain["people"][0].contains("image"));
}

TEST(MapOutputsTest, PeopleHistoryKeepsPathsPerTrackAndSource) {
  PeopleHistory h;
  for (int f = 0; f < 20; ++f) {
    h.Add(0.1 * f, {Person(-1 + 0.1 * f, 0, 0), Person(1, 0, 1)});
    h.Add(0.1 * f, {Person(0, 1, 0)}, /*source=*/7);  // another session's track 0
  }
  h.Add(2.0, {Person(0, 0, -1)});  // untracked: not drawn
  const PeopleOverlay& o = h.overlay();
  ASSERT_EQ(o.tracks.size(), 3u);
  EXPECT_DOUBLE_EQ(o.latest_s, 2.0);
  // The walker moved 1.9 m in 10 cm steps: a point per step (over 5 cm apart); the others stood.
  EXPECT_EQ(o.tracks[0].path.size(), 20u);
  EXPECT_NEAR(o.tracks[0].path.back().x(), 0.9, 1e-9);
  EXPECT_NEAR(o.tracks[0].path.back().z(), 0.95, 1e-9);  // the mid-hip
  EXPECT_EQ(o.tracks[1].path.size(), 1u);
  EXPECT_EQ(o.tracks[2].path.size(), 1u);
  EXPECT_NEAR(o.tracks[2].last.points_world[0].y(), 1.0, 1e-9);
}

TEST(MapOutputsTest, PeopleHistoryDrawsTheLastSkeletonWithABody) {
  PeopleHistory h;
  people::BodyPose pose;
  h.Add(0.0, {Person(0, 0, 0)}, 0, {std::nullopt});  // refused a body: not drawn
  EXPECT_TRUE(h.overlay().tracks[0].last.points_world.empty());
  EXPECT_EQ(h.overlay().tracks[0].path.size(), 1u) << "but its path is";
  h.Add(0.1, {Person(0.1, 0, 0)}, 0, {pose});
  h.Add(0.2, {Person(3.0, 0, 0)}, 0, {std::nullopt});  // refused a body: not drawn
  const PeopleOverlay::Track& t = h.overlay().tracks[0];
  EXPECT_NEAR(t.last.points_world[0].x(), 0.1, 1e-9);
  EXPECT_TRUE(t.body.has_value());
  EXPECT_DOUBLE_EQ(t.last_seen_s, 0.2);
  EXPECT_NEAR(t.path.back().x(), 3.0, 1e-9) << "the path goes on";
  // Without bodies (fit_bodies off) every skeleton is drawn.
  PeopleHistory plain;
  plain.Add(0.0, {Person(0, 0, 0)});
  plain.Add(0.1, {Person(3.0, 0, 0)});
  EXPECT_NEAR(plain.overlay().tracks[0].last.points_world[0].x(), 3.0, 1e-9);
}

TEST(MapOutputsTest, PictureShowsRecentSkeletonsAndEveryPath) {
  PictureOptions options;
  options.width_px = 320;
  options.height_px = 240;
  const std::vector<Rigid3d> poses = {
      Rigid3d(Eigen::Quaterniond(Eigen::AngleAxisd(-2.0, Eigen::Vector3d::UnitX())),
              Eigen::Vector3d(0, -3, 1.5))};
  const ColorImage plain = RenderMapPicture(Floor(), poses, options);
  const Rgb8 first{230, 25, 75}, second{60, 180, 75};
  EXPECT_EQ(CountColour(plain, first), 0);
  PeopleHistory h;
  for (int f = 0; f < 20; ++f) h.Add(0.1 * f, {Person(-1 + 0.05 * f, -0.5, 0)});
  h.Add(5.0, {Person(1, 1, 1)});  // the first track was lost 3 s before the end
  const ColorImage drawn = RenderMapPicture(Floor(), poses, options, &h.overlay());
  const int first_pixels = CountColour(drawn, first), second_pixels = CountColour(drawn, second);
  EXPECT_GT(first_pixels, 5) << "the lost track's path is drawn";
  EXPECT_GT(second_pixels, 50) << "the recent track's skeleton is drawn";
  // The lost track shows only its path (a thin line), the recent one its whole skeleton.
  EXPECT_LT(first_pixels, second_pixels);
  // A body mesh is rendered with the map.
  PeopleOverlay with_body = h.overlay();
  TriangleMesh body;
  body.vertices = {{0.5, -1, 0.01}, {1.0, -1, 0.01}, {0.75, -1, 1.8}};
  body.colors.assign(3, Rgb8{0, 0, 255});
  body.triangles = {{0, 1, 2}};
  with_body.bodies.push_back(body);
  const ColorImage bodies = RenderMapPicture(Floor(), poses, options, &with_body);
  int blue = 0;
  for (size_t i = 0; i < bodies.size(); ++i)
    blue += bodies.data()[i].b > 60 && bodies.data()[i].r < 20 && bodies.data()[i].g < 20;
  EXPECT_GT(blue, 20);
}

}  // namespace
}  // namespace hybridmap
