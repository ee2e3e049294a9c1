#include "hybridmap/io/octree_io.h"

#include <gtest/gtest.h>

#include "hybridmap/io/io_test_util.h"

namespace hybridmap {
namespace {

using testing::ReadFile;
using testing::TempDir;
using testing::WriteFile;

octomap::OcTree TestTree() {
  octomap::OcTree tree(0.05);
  for (int i = 0; i < 20; ++i) {
    tree.updateNode(octomap::point3d(0.05f * i, 0.1f, -0.2f), true);
    tree.updateNode(octomap::point3d(0.05f * i, 0.3f, 0.25f), false);
  }
  tree.updateNode(octomap::point3d(1.0f, 1.0f, 1.0f), true);
  tree.updateNode(octomap::point3d(1.0f, 1.0f, 1.0f), true);  // higher log-odds
  return tree;
}

TEST(OctreeIo, OtRoundTripKeepsLogOdds) {
  TempDir dir;
  const octomap::OcTree tree = TestTree();
  ASSERT_TRUE(WriteOctreeOt(dir / "t.ot", tree).ok());
  const StatusOr<std::unique_ptr<octomap::OcTree>> read = ReadOctree(dir / "t.ot");
  ASSERT_TRUE(read.ok()) << read.status().ToString();
  const octomap::OcTree& back = **read;
  EXPECT_DOUBLE_EQ(back.getResolution(), 0.05);
  EXPECT_EQ(back.size(), tree.size());
  EXPECT_EQ(back.getNumLeafNodes(), tree.getNumLeafNodes());
  for (auto it = tree.begin_leafs(); it != tree.end_leafs(); ++it) {
    const octomap::OcTreeNode* node = back.search(it.getKey(), it.getDepth());
    ASSERT_NE(node, nullptr);
    EXPECT_FLOAT_EQ(node->getLogOdds(), it->getLogOdds());
  }
}

TEST(OctreeIo, BtRoundTripKeepsOccupancy) {
  TempDir dir;
  const octomap::OcTree tree = TestTree();
  ASSERT_TRUE(WriteOctreeBt(dir / "t.bt", tree).ok());
  const StatusOr<std::unique_ptr<octomap::OcTree>> read = ReadOctree(dir / "t.bt");
  ASSERT_TRUE(read.ok()) << read.status().ToString();
  const octomap::OcTree& back = **read;
  EXPECT_DOUBLE_EQ(back.getResolution(), 0.05);
  EXPECT_EQ(back.getNumLeafNodes(), tree.getNumLeafNodes());
  for (auto it = tree.begin_leafs(); it != tree.end_leafs(); ++it) {
    const octomap::OcTreeNode* node = back.search(it.getKey(), it.getDepth());
    ASSERT_NE(node, nullptr);
    EXPECT_EQ(back.isNodeOccupied(node), tree.isNodeOccupied(*it));
  }
}

TEST(OctreeIo, EmptyTreeRoundTrips) {
  TempDir dir;
  const octomap::OcTree empty(0.1);
  ASSERT_TRUE(WriteOctreeBt(dir / "e.bt", empty).ok());
  ASSERT_TRUE(WriteOctreeOt(dir / "e.ot", empty).ok());
  for (const char* name : {"e.bt", "e.ot"}) {
    const auto read = ReadOctree(dir / name);
    ASSERT_TRUE(read.ok()) << read.status().ToString();
    EXPECT_EQ((*read)->size(), 0u);
  }
}

TEST(OctreeIo, MissingAndCorruptFilesNameTheFile) {
  TempDir dir;
  const auto missing = ReadOctree(dir / "none.bt");
  EXPECT_EQ(missing.status().code(), StatusCode::kNotFound);
  HM_EXPECT_ERROR_CONTAINS(missing.status(), "none.bt");

  WriteFile(dir / "junk.ot", "this is not an octree\n");
  const auto junk = ReadOctree(dir / "junk.ot");
  EXPECT_EQ(junk.status().code(), StatusCode::kDataLoss);
  HM_EXPECT_ERROR_CONTAINS(junk.status(), "junk.ot");

  const octomap::OcTree tree = TestTree();
  ASSERT_TRUE(WriteOctreeBt(dir / "t.bt", tree).ok());
  ASSERT_TRUE(WriteOctreeOt(dir / "t.ot", tree).ok());
  for (const char* name : {"t.bt", "t.ot"}) {
    const std::string good = ReadFile(dir / name);
    const std::string truncated_name = std::string("trunc_") + name;
    WriteFile(dir / truncated_name, good.substr(0, good.size() - 7));
    const auto truncated = ReadOctree(dir / truncated_name);
    EXPECT_EQ(truncated.status().code(), StatusCode::kDataLoss) << name;
    HM_EXPECT_ERROR_CONTAINS(truncated.status(), truncated_name);
    const std::string header_name = std::string("header_") + name;
    WriteFile(dir / header_name, good.substr(0, 40));
    HM_EXPECT_ERROR_CONTAINS(ReadOctree(dir / header_name).status(), header_name);
  }
  // A ColorOcTree .ot is not an OcTree.
  std::string color = ReadFile(dir / "t.ot");
  const size_t id = color.find("id OcTree");
  ASSERT_NE(id, std::string::npos);
  color.replace(id, 9, "id ColorOcTree");
  WriteFile(dir / "color.ot", color);
  const auto wrong_type = ReadOctree(dir / "color.ot");
  EXPECT_EQ(wrong_type.status().code(), StatusCode::kInvalidArgument);
  HM_EXPECT_ERROR_CONTAINS(wrong_type.status(), "ColorOcTree");
}

}  // namespace
}  // namespace hybridmap
