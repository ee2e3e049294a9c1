#include "hybridmap/mapping/free_space.h"

#include <gtest/gtest.h>

#include <cstdio>
#include <memory>

#include "hybridmap/mapping/analytic_scene_testing.h"

namespace hybridmap {
namespace {

const PinholeCamera kCamera{160, 120, 140.0, 140.0, 79.5, 59.5};

/// Fuses `depth`, seen by kCamera at `pose`, into `map`.
bool Fuse(const DepthImage& depth, const Rigid3d& pose, OctreeMap* map) {
  MapInput in;
  in.depth = &depth;
  in.depth_camera = kCamera;
  in.world_from_camera = pose;
  return map->Integrate(in).ok();
}

/// A 4 x 3 x 2.45 m room (walls in the middle of 5 cm leaves), the static `scene`, fused into an
/// octree from the middle (8 headings) and from two corners.
std::unique_ptr<OctreeMap> FuseRoom(const testing::AnalyticScene& scene) {
  auto map = std::make_unique<OctreeMap>(OctreeOptions{});
  const std::vector<Eigen::Vector3d> eyes = {
      {0.0, 0.0, 1.2}, {-1.2, -0.8, 1.0}, {-1.2, 0.8, 1.4}, {0.5, 0.9, 1.1}};
  for (const Eigen::Vector3d& eye : eyes) {
    for (int i = 0; i < 8; ++i) {
      const double yaw = 2 * M_PI * i / 8;
      const Rigid3d pose =
          testing::LookAt(eye, eye + Eigen::Vector3d(std::cos(yaw), std::sin(yaw), -0.3 * (i % 2)));
      EXPECT_TRUE(Fuse(scene.Render(kCamera, pose), pose, map.get()));
    }
  }
  return map;
}

testing::AnalyticScene Room() {
  testing::AnalyticScene scene;
  scene.has_room = true;
  scene.room = {Eigen::Vector3d(-1.975, -1.475, 0.025), Eigen::Vector3d(2.025, 1.525, 2.475)};
  return scene;
}

/// The room seen from (-0.6, -0.2, 1.3) without and with someone (a 0.3 m sphere) who walked
/// into its middle at (1.0, 0.3, 0.9).
struct PersonView {
  Rigid3d pose = testing::LookAt(Eigen::Vector3d(-0.6, -0.2, 1.3), Eigen::Vector3d(1.0, 0.3, 0.9));
  DepthImage empty, populated;
  explicit PersonView(testing::AnalyticScene scene) {
    empty = scene.Render(kCamera, pose);
    scene.spheres.push_back({Eigen::Vector3d(1.0, 0.3, 0.9), 0.3});
    populated = scene.Render(kCamera, pose);
  }
};

struct Scored {
  int person = 0, found = 0, wrong = 0;
  double coverage() const { return person > 0 ? static_cast<double>(found) / person : 0.0; }
};

/// The mask against the pixels where `populated` is nearer than `empty` (the person's).
Scored Score(const Mask& mask, const DepthImage& populated, const DepthImage& empty) {
  Scored s;
  for (int y = 0; y < mask.height(); ++y) {
    for (int x = 0; x < mask.width(); ++x) {
      const int dx = NearestIndex(x, mask.width(), populated.width());
      const int dy = NearestIndex(y, mask.height(), populated.height());
      const bool person = populated(dx, dy) + 1e-3f < empty(dx, dy);
      s.person += person;
      s.found += person && mask(x, y) != 0;
      s.wrong += !person && mask(x, y) != 0;
    }
  }
  return s;
}

TEST(FreeSpaceTest, APersonInSpaceSeenFreeIsFoundTheRoomIsNot) {
  testing::AnalyticScene scene = Room();
  const std::unique_ptr<OctreeMap> map = FuseRoom(scene);
  const PersonView view(scene);
  const Rigid3d& pose = view.pose;
  const DepthImage &empty = view.empty, &populated = view.populated;
  FreeSpaceOptions options;
  // The room alone, from a new viewpoint: walls, floor (seen obliquely) and ceiling.
  const Mask none = FreeSpaceMask(*map, empty, kCamera, pose, options, 160, 120);
  EXPECT_EQ(Score(none, empty, empty).wrong, 0);
  // Someone walked in.
  const Scored s =
      Score(FreeSpaceMask(*map, populated, kCamera, pose, options, 160, 120), populated, empty);
  ASSERT_GT(s.person, 1000);
  EXPECT_GE(s.coverage(), 0.95);
  EXPECT_LE(s.wrong, s.person / 100);
  // OctoMap clamps at -2: no space is that free.
  options.max_log_odds = -2.5;
  EXPECT_EQ(
      Score(FreeSpaceMask(*map, populated, kCamera, pose, options, 160, 120), populated, empty)
          .found,
      0);
}

TEST(FreeSpaceTest, StaticThingsSeenFromTheStartAreNotFree) {
  testing::AnalyticScene scene = Room();
  scene.boxes.push_back({Eigen::Vector3d(0.8, -0.3, 0.025), Eigen::Vector3d(1.3, 0.3, 0.75)});
  scene.spheres.push_back({Eigen::Vector3d(-0.8, 0.7, 1.6), 0.25});
  const std::unique_ptr<OctreeMap> map = FuseRoom(scene);
  for (const Eigen::Vector3d& target :
       {Eigen::Vector3d(1.0, 0.0, 0.5), Eigen::Vector3d(-0.8, 0.7, 1.6)}) {
    const Rigid3d pose = testing::LookAt(Eigen::Vector3d(0.1, -0.9, 1.5), target);
    const DepthImage depth = scene.Render(kCamera, pose);
    const Mask mask = FreeSpaceMask(*map, depth, kCamera, pose, FreeSpaceOptions{}, 160, 120);
    EXPECT_EQ(Score(mask, depth, depth).wrong, 0) << target.transpose();
  }
}

// A first pass's octree holds the frame's own depth: where its masks missed the person, one
// hit in the person's leaves. own_hits = 1 discounts it; the room stays out of the mask.
TEST(FreeSpaceTest, TheFramesOwnHitIsDiscounted) {
  const PersonView view(Room());
  // The room seen empty once from here (one miss: -0.41), then the person, unmasked, as a
  // first pass fused them (one hit: +0.85).
  auto map = std::make_unique<OctreeMap>(OctreeOptions{});
  for (const DepthImage* depth : {&view.empty, &view.populated}) {
    ASSERT_TRUE(Fuse(*depth, view.pose, map.get()));
  }
  FreeSpaceOptions options;
  const Scored hit =
      Score(FreeSpaceMask(*map, view.populated, kCamera, view.pose, options, 160, 120),
            view.populated, view.empty);
  options.own_hits = 1;
  const Scored discounted =
      Score(FreeSpaceMask(*map, view.populated, kCamera, view.pose, options, 160, 120),
            view.populated, view.empty);
  std::printf("own hit: coverage %.3f, discounted %.3f (%d wrong of %d)\n", hit.coverage(),
              discounted.coverage(), discounted.wrong, discounted.person);
  EXPECT_LT(hit.coverage(), 0.5) << "the person's own hit makes their leaves look occupied";
  EXPECT_GE(discounted.coverage(), 0.95);
  EXPECT_LE(discounted.wrong, discounted.person / 100);
  EXPECT_EQ(Score(FreeSpaceMask(*map, view.empty, kCamera, view.pose, options, 160, 120),
                  view.empty, view.empty)
                .wrong,
            0)
      << "the room, seen twice, is still not free";
}

// A map made before and the live octree are independent evidence: their log-odds add.
TEST(FreeSpaceTest, ASecondMapsEvidenceAdds) {
  const PersonView view(Room());
  const auto seen_once = [&view] {  // the empty room seen once from here: one miss, -0.41
    auto map = std::make_unique<OctreeMap>(OctreeOptions{});
    EXPECT_TRUE(Fuse(view.empty, view.pose, map.get()));
    return map;
  };
  const std::unique_ptr<OctreeMap> before = seen_once(), live = seen_once();
  FreeSpaceOptions options;
  options.max_log_odds = -0.6;  // more than one miss
  const auto coverage = [&](const OctreeMap& map, const OctreeMap* also) {
    return Score(FreeSpaceMask(map, view.populated, kCamera, view.pose, options, 160, 120, also),
                 view.populated, view.empty);
  };
  EXPECT_EQ(coverage(*live, nullptr).found, 0) << "one map: seen free once";
  const Scored both = coverage(*live, before.get());
  EXPECT_GE(both.coverage(), 0.95) << "two maps: twice";
  EXPECT_LE(both.wrong, both.person / 100);
  const OctreeMap unseen{OctreeOptions{}};
  EXPECT_EQ(coverage(unseen, before.get()).found, 0) << "a leaf unseen in one has the other's";
  FreeSpaceOptions once;
  EXPECT_GE(
      Score(FreeSpaceMask(unseen, view.populated, kCamera, view.pose, once, 160, 120, before.get()),
            view.populated, view.empty)
          .coverage(),
      0.95)
      << "the map made before alone, where the live one has seen nothing";
}

TEST(FreeSpaceTest, UnseenSpaceIsNotFree) {
  const OctreeMap empty_map{OctreeOptions{}};  // nothing fused yet
  const PersonView view(Room());
  const Mask mask =
      FreeSpaceMask(empty_map, view.populated, kCamera, view.pose, FreeSpaceOptions{}, 160, 120);
  EXPECT_EQ(Score(mask, view.populated, view.populated).wrong, 0);
}

TEST(FreeSpaceTest, GrowthReachesThePartsWhereTheMapHasNotLooked) {
  testing::AnalyticScene scene = Room();
  // Fused from one view only (looking along +x, 60 degrees wide): the rest is unknown.
  OctreeMap map{OctreeOptions{}};
  const Eigen::Vector3d eye(-1.5, 0.0, 1.2);
  const Rigid3d fused = testing::LookAt(eye, eye + Eigen::Vector3d::UnitX());
  const DepthImage fused_depth = scene.Render(kCamera, fused);
  MapInput in;
  in.depth = &fused_depth;
  in.depth_camera = kCamera;
  in.world_from_camera = fused;
  for (int i = 0; i < 3; ++i) ASSERT_TRUE(map.Integrate(in).ok());
  // Someone on the lower edge of that view (2 m ahead it sees down to z = 0.35), seen from
  // another place.
  const Eigen::Vector3d centre(0.5, 0.0, 0.45);
  const Rigid3d pose = testing::LookAt(Eigen::Vector3d(-0.5, -1.0, 0.9), centre);
  const DepthImage empty = scene.Render(kCamera, pose);
  scene.spheres.push_back({centre, 0.3});
  const DepthImage populated = scene.Render(kCamera, pose);
  FreeSpaceOptions options;
  options.grow_m = 0.0;
  const Scored alone =
      Score(FreeSpaceMask(map, populated, kCamera, pose, options, 160, 120), populated, empty);
  options.grow_m = 1.0;
  const Scored grown =
      Score(FreeSpaceMask(map, populated, kCamera, pose, options, 160, 120), populated, empty);
  EXPECT_GT(alone.found, alone.person / 10) << "the part in the space seen free";
  EXPECT_LT(alone.coverage(), 0.8);
  EXPECT_GE(grown.coverage(), 0.95);
  EXPECT_LE(grown.wrong, grown.person / 50) << "the growth stays on the person";
}

TEST(FreeSpaceTest, TheMaskHasTheColourImageSize) {
  testing::AnalyticScene scene = Room();
  const std::unique_ptr<OctreeMap> map = FuseRoom(scene);
  const PersonView view(scene);
  const Rigid3d& pose = view.pose;
  const DepthImage &empty = view.empty, &populated = view.populated;
  Mask mask(320, 240, 0);
  FreeSpaceOptions options;
  EXPECT_EQ(AddFreeSpace(map.get(), populated, kCamera, pose, options, &mask).added, 0u) << "off";
  options.enabled = true;
  EXPECT_EQ(AddFreeSpace(nullptr, populated, kCamera, pose, options, &mask).added, 0u) << "no map";
  const size_t added = AddFreeSpace(map.get(), populated, kCamera, pose, options, &mask).added;
  const Scored s = Score(mask, populated, empty);
  EXPECT_EQ(added, static_cast<size_t>(s.found + s.wrong));
  EXPECT_GE(s.coverage(), 0.95);
  EXPECT_EQ(AddFreeSpace(map.get(), populated, kCamera, pose, options, &mask).added, 0u)
      << "already on";
}

TEST(FreeSpaceTest, TheVetoTakesTheStaticRoomOffTheMaskButWhatItKeeps) {
  testing::AnalyticScene scene = Room();
  const std::unique_ptr<OctreeMap> map = FuseRoom(scene);
  const PersonView view(scene);
  const Rigid3d& pose = view.pose;
  const DepthImage &empty = view.empty, &populated = view.populated;
  // A loose mask: the sphere's box, grown, over the walls behind it.
  Mask loose(160, 120, 0), keep(160, 120, 0);
  int box = 0;
  for (int y = 10; y < 110; ++y) {
    for (int x = 20; x < 140; ++x) {
      loose(x, y) = kMaskOn;
      ++box;
    }
  }
  for (int y = 10; y < 20; ++y)
    for (int x = 20; x < 140; ++x) keep(x, y) = kMaskOn;  // a strip the veto must spare
  FreeSpaceOptions options;
  options.enabled = true;
  Mask mask = loose;
  const FreeSpaceChange change =
      AddFreeSpace(map.get(), populated, kCamera, pose, options, &mask, &keep);
  const Scored s = Score(mask, populated, empty);
  EXPECT_GE(s.coverage(), 0.95) << "the sphere stays";
  EXPECT_GT(change.removed, static_cast<size_t>(box - s.person) / 2) << "the walls go";
  int kept = 0;
  for (int y = 10; y < 20; ++y)
    for (int x = 20; x < 140; ++x) kept += mask(x, y) != 0;
  EXPECT_EQ(kept, 10 * 120) << "but not what keep holds";
  mask = loose;
  AddFreeSpace(map.get(), populated, kCamera, pose, options, &mask);  // nothing kept
  kept = 0;
  for (int y = 10; y < 20; ++y)
    for (int x = 20; x < 140; ++x) kept += mask(x, y) != 0;
  EXPECT_LT(kept, 10 * 120 / 2) << "the strip is the room";
  options.veto_log_odds = 0.0;
  mask = loose;
  EXPECT_EQ(AddFreeSpace(map.get(), populated, kCamera, pose, options, &mask).removed, 0u);
}

TEST(FreeSpaceTest, APieceMostlyOnTheRoomGoesWhole) {
  testing::AnalyticScene scene = Room();
  const std::unique_ptr<OctreeMap> map = FuseRoom(scene);
  const PersonView view(scene);
  // Two pieces: a blob on the wall left of the person, with a hole in the depth (the pixel veto
  // cannot tell what lies there), and a box on the person.
  DepthImage depth = view.populated;
  Mask mask(160, 120, 0);
  for (int y = 45; y < 75; ++y) {
    for (int x = 0; x < 12; ++x) {
      mask(x, y) = kMaskOn;
      if (y >= 55 && y < 60) depth(x, y) = 0.0f;
    }
  }
  for (int y = 30; y < 90; ++y)
    for (int x = 50; x < 110; ++x) mask(x, y) = kMaskOn;
  const auto blob_left = [](const Mask& m) {
    int n = 0;
    for (int y = 45; y < 75; ++y)
      for (int x = 0; x < 12; ++x) n += m(x, y) != 0;
    return n;
  };
  FreeSpaceOptions options;
  options.enabled = true;
  options.veto_piece_share = 0.0;
  Mask pixels = mask;
  AddFreeSpace(map.get(), depth, kCamera, view.pose, options, &pixels);
  EXPECT_EQ(blob_left(pixels), 5 * 12) << "the pixel veto leaves the hole";
  options.veto_piece_share = 0.8;
  Mask pieces = mask;
  AddFreeSpace(map.get(), depth, kCamera, view.pose, options, &pieces);
  EXPECT_EQ(blob_left(pieces), 0) << "the piece goes whole";
  const Scored s = Score(pieces, depth, view.empty);
  EXPECT_GE(s.coverage(), 0.95) << "the person's piece stays";
}

TEST(FreeSpaceTest, InvalidOptionsNameTheKey) {
  const auto message = [](auto change) {
    FreeSpaceOptions o;
    change(o);
    return o.Validate().message();
  };
  EXPECT_TRUE(FreeSpaceOptions{}.Validate().ok());
  EXPECT_NE(message([](auto& o) { o.max_log_odds = 0.5; }).find("max_log_odds"), std::string::npos);
  EXPECT_NE(message([](auto& o) { o.cell_neighbours = 8; }).find("cell_neighbours"),
            std::string::npos);
  EXPECT_NE(message([](auto& o) { o.stride_px = 0; }).find("stride_px"), std::string::npos);
  EXPECT_NE(message([](auto& o) { o.min_neighbours = 9; }).find("min_neighbours"),
            std::string::npos);
  EXPECT_NE(message([](auto& o) { o.grow_m = -1; }).find("grow_m"), std::string::npos);
  EXPECT_NE(message([](auto& o) { o.grow_step = 0; }).find("grow_step"), std::string::npos);
  EXPECT_NE(message([](auto& o) { o.max_incidence_deg = 0; }).find("max_incidence_deg"),
            std::string::npos);
  EXPECT_NE(message([](auto& o) { o.max_edge_spread = 0; }).find("max_edge_spread"),
            std::string::npos);
  EXPECT_NE(message([](auto& o) { o.behind_m = -0.1; }).find("behind_m"), std::string::npos);
  EXPECT_NE(message([](auto& o) { o.veto_log_odds = -1; }).find("veto_log_odds"),
            std::string::npos);
  EXPECT_NE(message([](auto& o) { o.veto_piece_share = 1.5; }).find("veto_piece_share"),
            std::string::npos);
  EXPECT_NE(message([](auto& o) { o.own_hits = 4; }).find("own_hits"), std::string::npos);
}

}  // namespace
}  // namespace hybridmap
