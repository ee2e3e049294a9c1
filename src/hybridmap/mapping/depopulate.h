#pragma once
/// Depopulation: removing people from a depth image with a people mask before fusion.

#include "hybridmap/core/image.h"
#include "hybridmap/core/status.h"

namespace hybridmap {

/// Zeroes (invalidates) the depth wherever `mask` is on (non-zero). The mask may have another
/// size than the depth (a mask of the colour image, say); it is then sampled at the nearest pixel
/// centre. Returns the number of valid depth pixels removed.
StatusOr<size_t> DepopulateDepth(const Mask& mask, DepthImage* depth);

}  // namespace hybridmap
