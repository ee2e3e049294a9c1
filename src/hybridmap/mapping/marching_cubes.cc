#include "hybridmap/mapping/marching_cubes.h"

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>

#include "hybridmap/core/check.h"

namespace hybridmap::mc {

const std::array<std::array<int, 2>, 12> kEdgeCorners = {{
    {0, 1},
    {2, 3},
    {4, 5},
    {6, 7},  // along x
    {0, 2},
    {1, 3},
    {4, 6},
    {5, 7},  // along y
    {0, 4},
    {1, 5},
    {2, 6},
    {3, 7},  // along z
}};

namespace {

Eigen::Vector3d CornerPosition(int c) {
  return {double(c & 1), double((c >> 1) & 1), double((c >> 2) & 1)};
}

int EdgeBetween(int a, int b) {
  for (int e = 0; e < 12; ++e) {
    if ((kEdgeCorners[e][0] == a && kEdgeCorners[e][1] == b) ||
        (kEdgeCorners[e][0] == b && kEdgeCorners[e][1] == a)) {
      return e;
    }
  }
  HM_CHECK(false) << "corners " << a << " and " << b << " share no edge";
  return -1;
}

/// The 4 corners of each face, counter-clockwise seen from outside the cube.
std::array<std::array<int, 4>, 6> FaceCorners() {
  std::array<std::array<int, 4>, 6> faces{};
  for (int f = 0; f < 6; ++f) {
    const int axis = f / 2, side = f % 2;
    Eigen::Vector3d n = Eigen::Vector3d::Zero();
    n[axis] = side ? 1.0 : -1.0;
    std::vector<int> corners;
    for (int c = 0; c < 8; ++c) {
      if (((c >> axis) & 1) == side) corners.push_back(c);
    }
    const Eigen::Vector3d centre = Eigen::Vector3d::Constant(0.5) + 0.5 * n;
    // Basis (u, v) of the face plane with u x v = n, so increasing angle is counter-clockwise
    // seen from outside (looking against n).
    Eigen::Vector3d u = Eigen::Vector3d::Zero();
    u[(axis + 1) % 3] = 1.0;
    const Eigen::Vector3d v = n.cross(u);
    std::sort(corners.begin(), corners.end(), [&](int a, int b) {
      const Eigen::Vector3d da = CornerPosition(a) - centre, db = CornerPosition(b) - centre;
      return std::atan2(da.dot(v), da.dot(u)) < std::atan2(db.dot(v), db.dot(u));
    });
    std::copy(corners.begin(), corners.end(), faces[f].begin());
  }
  return faces;
}

std::array<std::vector<std::array<int, 3>>, 256> BuildTable() {
  std::array<std::vector<std::array<int, 3>>, 256> table;
  const auto faces = FaceCorners();
  for (int cas = 0; cas < 256; ++cas) {
    auto inside = [&](int c) { return ((cas >> c) & 1) != 0; };
    std::array<int, 12> next_edge;  // segment from edge e continues to next_edge[e]
    next_edge.fill(-1);
    for (const auto& face : faces) {
      // Crossing k is on the face edge from corner k to corner k+1.
      std::array<int, 4> kind{};  // +1: outside->inside, -1: inside->outside, 0: none
      for (int k = 0; k < 4; ++k) {
        const bool a = inside(face[k]), b = inside(face[(k + 1) % 4]);
        kind[k] = a == b ? 0 : (b ? 1 : -1);
      }
      for (int k = 0; k < 4; ++k) {
        if (kind[k] != 1) continue;
        // Pair with the next inside->outside crossing going counter-clockwise.
        for (int step = 1; step < 4; ++step) {
          const int j = (k + step) % 4;
          if (kind[j] == -1) {
            const int from = EdgeBetween(face[k], face[(k + 1) % 4]);
            const int to = EdgeBetween(face[j], face[(j + 1) % 4]);
            HM_CHECK(next_edge[from] == -1) << "case " << cas;
            next_edge[from] = to;
            break;
          }
        }
      }
    }
    std::array<bool, 12> used{};
    for (int start = 0; start < 12; ++start) {
      if (next_edge[start] < 0 || used[start]) continue;
      std::vector<int> loop;
      for (int e = start; !used[e]; e = next_edge[e]) {
        HM_CHECK(next_edge[e] >= 0) << "open loop in case " << cas;
        used[e] = true;
        loop.push_back(e);
      }
      HM_CHECK(loop.size() >= 3) << "degenerate loop in case " << cas;
      // Seen from outside (positive side) the chain runs counter-clockwise; fan it in order.
      for (size_t i = 1; i + 1 < loop.size(); ++i) {
        table[cas].push_back({loop[0], loop[i], loop[i + 1]});
      }
    }
  }
  return table;
}

}  // namespace

const std::vector<std::array<int, 3>>& CaseTriangles(int case_index) {
  static const std::array<std::vector<std::array<int, 3>>, 256> kTable = BuildTable();
  return kTable[case_index];
}

}  // namespace hybridmap::mc
