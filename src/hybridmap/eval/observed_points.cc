#include "hybridmap/eval/observed_points.h"

#include <fmt/format.h>

#include <cmath>
#include <vector>

namespace hybridmap {

StatusOr<PointCloud> ObservedPoints(const PointCloud& cloud, const FrameSource& source,
                                    const ObservedPointsOptions& options) {
  if (!(options.tolerance_m > 0) || !(options.max_depth_m > options.min_depth_m) ||
      options.frame_stride < 1) {
    return InvalidArgumentError(fmt::format(
        "observed points: tolerance {} m must be > 0, depth range [{}, {}] m not empty, frame "
        "stride {} >= 1",
        options.tolerance_m, options.min_depth_m, options.max_depth_m, options.frame_stride));
  }
  if (!source.has_depth()) {
    return FailedPreconditionError("sequence '" + source.name() +
                                   "' has no depth images to tell what it saw");
  }
  std::vector<bool> seen(cloud.size(), false);
  for (int i = 0; i < source.size(); i += options.frame_stride) {
    HM_ASSIGN_OR_RETURN(const Frame frame, source.Read(i));
    if (!frame.depth.has_value()) continue;
    const DepthImage& depth = *frame.depth;
    const PinholeCamera& camera = frame.depth_camera;
    const Rigid3d camera_from_world = frame.world_from_camera.Inverse();
    for (size_t k = 0; k < cloud.size(); ++k) {
      if (seen[k]) continue;
      const Eigen::Vector3d p = camera_from_world * cloud.points[k].cast<double>();
      if (p.z() < options.min_depth_m || p.z() > options.max_depth_m + options.tolerance_m)
        continue;
      const Eigen::Vector2d uv = camera.Project(p);
      // The nearest pixel, as the TSDF samples depth (pixel (x, y) is at integer coordinates).
      const int u = static_cast<int>(std::lround(uv.x())),
                v = static_cast<int>(std::lround(uv.y()));
      if (u < 0 || v < 0 || u >= depth.width() || v >= depth.height()) continue;
      const double d = depth(u, v);
      if (d < options.min_depth_m || d > options.max_depth_m) continue;
      if (std::abs(p.z() - d) <= options.tolerance_m) seen[k] = true;
    }
  }
  PointCloud out;
  for (size_t k = 0; k < cloud.size(); ++k) {
    if (!seen[k]) continue;
    out.points.push_back(cloud.points[k]);
    if (!cloud.colors.empty()) out.colors.push_back(cloud.colors[k]);
    if (!cloud.normals.empty()) out.normals.push_back(cloud.normals[k]);
  }
  return out;
}

}  // namespace hybridmap
