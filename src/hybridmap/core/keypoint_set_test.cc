#include "hybridmap/core/keypoint_set.h"

#include <gtest/gtest.h>

#include <functional>
#include <set>

namespace hybridmap::people {
namespace {

TEST(KeypointSetTest, SizesNamesAndBonesAreConsistent) {
  const struct {
    KeypointSetId id;
    int keypoints;
    int bones;
  } expected[] = {{KeypointSetId::kCoco17, 17, 19},
                  {KeypointSetId::kBlazePose33, 33, 35},
                  {KeypointSetId::kSmpl24, 24, 23},
                  {KeypointSetId::kLcrNet15, 15, 14},
                  {KeypointSetId::kXNect19, 19, 17}};
  for (const auto& e : expected) {
    const KeypointSet& set = GetKeypointSet(e.id);
    SCOPED_TRACE(std::string(set.name));
    EXPECT_EQ(set.id, e.id);
    EXPECT_EQ(set.size(), e.keypoints);
    EXPECT_EQ(static_cast<int>(set.bones.size()), e.bones);
    std::set<std::string_view> names(set.names.begin(), set.names.end());
    EXPECT_EQ(static_cast<int>(names.size()), set.size()) << "duplicate names";
    std::set<std::pair<int, int>> bones;
    for (const Bone& b : set.bones) {
      EXPECT_GE(b.first, 0);
      EXPECT_LT(b.first, set.size());
      EXPECT_GE(b.second, 0);
      EXPECT_LT(b.second, set.size());
      EXPECT_NE(b.first, b.second);
      EXPECT_TRUE(bones.insert(std::minmax(b.first, b.second)).second) << "duplicate bone";
    }
    auto parsed = ParseKeypointSet(set.name);
    ASSERT_TRUE(parsed.ok());
    EXPECT_EQ(*parsed, e.id);
  }
}

TEST(KeypointSetTest, TreesAreConnected) {
  // SMPL, LCR-Net and XNect skeletons are trees joining their keypoints; the original XNect
  // bone list leaves "Spine" out (it is kept as the original system has it).
  for (KeypointSetId id :
       {KeypointSetId::kSmpl24, KeypointSetId::kLcrNet15, KeypointSetId::kXNect19}) {
    const KeypointSet& set = GetKeypointSet(id);
    std::vector<int> parent(set.size());
    for (int i = 0; i < set.size(); ++i) parent[i] = i;
    std::function<int(int)> root = [&](int i) { return parent[i] == i ? i : root(parent[i]); };
    for (const Bone& b : set.bones) parent[root(b.first)] = root(b.second);
    const int spine = id == KeypointSetId::kXNect19 ? set.Find("Spine") : -1;
    for (int i = 1; i < set.size(); ++i) {
      if (i != spine) {
        EXPECT_EQ(root(i), root(0)) << set.name << " " << set.names[i];
      }
    }
    if (spine >= 0) {
      EXPECT_NE(root(spine), root(0));
    }
  }
}

TEST(KeypointSetTest, OriginalSystemNamesAndBones) {
  const KeypointSet& lcr = GetKeypointSet(KeypointSetId::kLcrNet15);
  EXPECT_EQ(lcr.Find("Neck"), 13);
  EXPECT_EQ(lcr.Find("MidHip"), 14);
  EXPECT_EQ(lcr.Find("Nose"), 12);
  const KeypointSet& xnect = GetKeypointSet(KeypointSetId::kXNect19);
  EXPECT_EQ(xnect.Find("Head Top"), 0);
  EXPECT_EQ(xnect.Find("LHand"), 18);
  EXPECT_EQ(xnect.bones[0], Bone(0, 16));
  EXPECT_EQ(GetKeypointSet(KeypointSetId::kCoco17).Find("right_ankle"), coco17::kRightAnkle);
  EXPECT_EQ(lcr.Find("nope"), -1);
}

TEST(KeypointSetTest, BlazePoseContainsCoco) {
  const KeypointSet& coco = GetKeypointSet(KeypointSetId::kCoco17);
  const KeypointSet& blaze = GetKeypointSet(KeypointSetId::kBlazePose33);
  const auto map = BlazePose33FromCoco17();
  ASSERT_EQ(static_cast<int>(map.size()), coco.size());
  for (int k = 0; k < coco.size(); ++k) EXPECT_EQ(blaze.names[map[k]], coco.names[k]);
}

TEST(KeypointSetTest, UnknownNameIsAnError) {
  auto parsed = ParseKeypointSet("coco18");
  ASSERT_FALSE(parsed.ok());
  EXPECT_EQ(parsed.status().code(), StatusCode::kInvalidArgument);
  EXPECT_NE(parsed.status().message().find("coco17"), std::string::npos);
}

}  // namespace
}  // namespace hybridmap::people
