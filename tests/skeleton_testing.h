#pragma once
/// Helpers shared by the end-to-end tests of people on the simulator's walkers.

#include <Eigen/Core>
#include <array>
#include <cstddef>

#include "hybridmap/people/skeleton.h"

namespace hybridmap::testing {

/// A world skeleton of keypoint set `set` from the simulator's true points, every score 1.
template <size_t N>
people::Skeleton ToSkeleton(people::KeypointSetId set, const std::array<Eigen::Vector3d, N>& p) {
  people::Skeleton s;
  s.keypoint_set = set;
  s.points_world.assign(p.begin(), p.end());
  s.scores.assign(N, 1.0f);
  return s;
}

}  // namespace hybridmap::testing
