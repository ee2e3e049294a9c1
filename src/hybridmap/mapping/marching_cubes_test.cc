#include "hybridmap/mapping/marching_cubes.h"

#include <gtest/gtest.h>

#include <map>
#include <set>

namespace hybridmap::mc {
namespace {

TEST(MarchingCubesTableTest, EveryCaseUsesExactlyTheCrossedEdgesAndIsClosed) {
  EXPECT_TRUE(CaseTriangles(0).empty());
  EXPECT_TRUE(CaseTriangles(255).empty());
  for (int cas = 0; cas < 256; ++cas) {
    std::set<int> crossed;
    for (int e = 0; e < 12; ++e) {
      const bool a = (cas >> kEdgeCorners[e][0]) & 1, b = (cas >> kEdgeCorners[e][1]) & 1;
      if (a != b) crossed.insert(e);
    }
    std::set<int> used;
    // Inside the cube, each directed edge between two crossing points appears once per triangle
    // fan; an edge of the polygon on a cube face appears once, internal fan edges twice
    // (opposite directions).
    std::map<std::pair<int, int>, int> directed;
    for (const auto& t : CaseTriangles(cas)) {
      for (int k = 0; k < 3; ++k) {
        used.insert(t[k]);
        directed[{t[k], t[(k + 1) % 3]}]++;
      }
    }
    EXPECT_EQ(used, crossed) << "case " << cas;
    for (const auto& [edge, count] : directed) {
      EXPECT_EQ(count, 1) << "case " << cas
                          << ": a directed edge is repeated (inconsistent winding)";
    }
    EXPECT_LE(CaseTriangles(cas).size(), 12u);
  }
  // One inside corner: a single triangle cutting it off.
  EXPECT_EQ(CaseTriangles(1).size(), 1u);
  // Half the cube inside (z = 0 face): a quad, two triangles.
  EXPECT_EQ(CaseTriangles(0x0f).size(), 2u);
}

}  // namespace
}  // namespace hybridmap::mc
