#pragma once
/// Marching-cubes case table, derived at start-up from the cube's faces instead of typed in:
/// on each face the sign changes are joined into segments (an ambiguous face keeps its two
/// inside corners apart, a rule that depends on the face alone, so neighbouring cubes agree and
/// the surface is watertight); the segments chain into closed loops that are fan-triangulated.
///
/// Corner i of a cube sits at offset (i & 1, (i >> 1) & 1, (i >> 2) & 1). A corner is "inside"
/// when its signed distance is negative; the case index has bit i set for inside corners.
/// Triangles are counter-clockwise seen from outside (their normal points towards positive
/// distance, i.e. towards the camera that observed the surface).

#include <array>
#include <vector>

namespace hybridmap::mc {

/// The two corners of each of the 12 edges, lower corner first.
extern const std::array<std::array<int, 2>, 12> kEdgeCorners;

/// Triangles (as triples of edge indices) for a case index in [0, 256).
const std::vector<std::array<int, 3>>& CaseTriangles(int case_index);

}  // namespace hybridmap::mc
