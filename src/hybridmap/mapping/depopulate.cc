#include "hybridmap/mapping/depopulate.h"

#include <fmt/format.h>

namespace hybridmap {

StatusOr<size_t> DepopulateDepth(const Mask& mask, DepthImage* depth) {
  if (mask.empty()) return InvalidArgumentError("depopulation: the people mask is empty (0x0)");
  if (depth == nullptr || depth->empty())
    return InvalidArgumentError("depopulation: no depth image");
  const bool same = mask.width() == depth->width() && mask.height() == depth->height();
  size_t removed = 0;
  for (int y = 0; y < depth->height(); ++y) {
    const int my = same ? y : NearestIndex(y, depth->height(), mask.height());
    float* row = depth->Row(y);
    const std::uint8_t* mrow = mask.Row(my);
    for (int x = 0; x < depth->width(); ++x) {
      const int mx = same ? x : NearestIndex(x, depth->width(), mask.width());
      if (mrow[mx] != 0 && row[x] > 0.0f) {
        row[x] = 0.0f;
        ++removed;
      }
    }
  }
  return removed;
}

}  // namespace hybridmap
