// Tests of the synthetic people (they load the body model and BVH clips from data/).
#include "hybridmap/sim/body.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>

#include "hybridmap/sim/bvh.h"
#include "hybridmap/sim/simulator.h"

namespace hybridmap::sim {
namespace {

const std::filesystem::path kData = std::filesystem::path(HYBRIDMAP_SOURCE_DIR) / "data";

SimOptions PeopleOptions(int seed) {
  SimOptions o;
  o.seed = seed;
  o.people = 3;
  o.frames = 40;
  o.width = 160;
  o.height = 120;
  o.trajectory = "orbit";
  o.body_model_dir = (kData / "body-model").string();
  o.mocap_dir = (kData / "cmu-mocap").string();
  return o;
}

TEST(BodyTest, LoadsSkinsAndStandsOnTheFloor) {
  auto model = LoadMpfb2BodyModel(kData / "body-model");
  ASSERT_TRUE(model.ok()) << model.status().ToString();
  EXPECT_EQ(model->joints.size(), 31u);
  EXPECT_GT(model->triangles.size(), 20000u);
  auto clip = ReadBvh(kData / "cmu-mocap" / "scaled_131_01.bvh");
  ASSERT_TRUE(clip.ok()) << clip.status().ToString();
  EXPECT_EQ(clip->joints.size(), 31u);
  auto walk = FindWalkCycle(*clip);
  ASSERT_TRUE(walk.ok());
  EXPECT_GT(walk->speed_mps, 0.6);
  EXPECT_LT(walk->speed_mps, 2.0);
  EXPECT_GT(walk->last - walk->first, 120);
  Person person(*model, BodyShape{}, Appearance{}, *walk);
  EXPECT_GT(person.height_m(), 1.5);
  EXPECT_LT(person.height_m(), 1.95);
  PosedBody pose;
  for (double t : {0.0, 0.4, 1.1}) {
    person.Pose(t, Eigen::Vector2d(2.0, 3.0), 0.5 * M_PI, &pose);  // facing +y
    float min_z = 1e9f, max_z = -1e9f;
    for (const auto& v : pose.vertices) {
      min_z = std::min(min_z, v.z());
      max_z = std::max(max_z, v.z());
    }
    EXPECT_NEAR(min_z, 0.0, 1e-5);
    EXPECT_GT(max_z, 1.4);
    const auto& s = pose.smpl24;
    const auto& c = pose.coco17;
    EXPECT_GT(s[15].z(), s[12].z());  // head above neck
    EXPECT_GT(s[12].z(), s[0].z());   // neck above pelvis
    EXPECT_GT(s[0].z(), s[4].z());    // pelvis above knee
    EXPECT_NEAR((s[0].head<2>() - Eigen::Vector2d(2.0, 3.0)).norm(), 0.0, 0.25);
    EXPECT_GT(c[0].y() - s[15].y(), 0.03);  // nose in front of the head (facing +y)
    EXPECT_LT(c[1].x(), c[2].x());          // left of a person facing +y is -x
    EXPECT_GT(c[11].z(), s[1].z());         // COCO hips above the femoral heads
  }
}

TEST(BodyTest, KeypointsInTheirMasksAndStaticDepthOutsidePeople) {
  auto sim = Simulator::Create(PeopleOptions(4));
  ASSERT_TRUE(sim.ok()) << sim.status().ToString();
  int visible = 0, people_seen = 0;
  for (int i = 0; i < (*sim)->frame_count(); i += 13) {
    SimFrame f;
    ASSERT_TRUE((*sim)->Render(i, &f).ok());
    ASSERT_EQ(f.people.size(), 3u);
    for (size_t p = 0; p < f.depth.size(); ++p) {
      if (f.instances.data()[p] == 0) {
        ASSERT_EQ(f.depth.data()[p], f.static_depth.data()[p]);
      } else {
        ASSERT_LE(f.depth.data()[p], f.static_depth.data()[p]);
        ASSERT_EQ(f.people_mask.data()[p], kMaskOn);
      }
    }
    for (const PersonTruth& t : f.people) {
      people_seen += t.mask_pixels > 50;
      for (int j = 0; j < kCoco17Count; ++j) {
        if (!t.coco17_visible[j]) continue;
        ++visible;
        const int u = static_cast<int>(std::lround(t.coco17_px[j].x()));
        const int v = static_cast<int>(std::lround(t.coco17_px[j].y()));
        ASSERT_TRUE(f.instances.Contains(u, v));
        EXPECT_EQ(f.instances(u, v), t.id + 1);
      }
      for (int j = 0; j < kSmpl24Count; ++j) {
        if (!t.smpl24_visible[j]) continue;
        const int u = static_cast<int>(std::lround(t.smpl24_px[j].x()));
        const int v = static_cast<int>(std::lround(t.smpl24_px[j].y()));
        EXPECT_EQ(f.instances(u, v), t.id + 1);
      }
    }
  }
  EXPECT_GT(people_seen, 0);
  EXPECT_GT(visible, 10);
}

TEST(BodyTest, PeopleAreDeterministicAndVary) {
  auto a = Simulator::Create(PeopleOptions(9));
  auto b = Simulator::Create(PeopleOptions(9));
  ASSERT_TRUE(a.ok() && b.ok()) << a.status().ToString();
  SimFrame fa, fb;
  ASSERT_TRUE((*a)->Render(20, &fa).ok());
  ASSERT_TRUE((*b)->Render(20, &fb).ok());
  EXPECT_EQ(fa.color, fb.color);
  EXPECT_EQ(fa.instances, fb.instances);
  const auto scene = (*a)->SceneJson();
  ASSERT_EQ(scene["people"].size(), 3u);
  EXPECT_NE(scene["people"][0]["appearance"]["shirt"], scene["people"][1]["appearance"]["shirt"]);
  // The people move: positions differ a second apart.
  const auto p0 = (*a)->PeopleAt(0.0), p1 = (*a)->PeopleAt(1.0);
  EXPECT_GT((p0[0] - p1[0]).norm(), 0.5);
}

}  // namespace
}  // namespace hybridmap::sim
