#include "hybridmap/server/map_outputs.h"

#include <algorithm>
#include <cmath>

#include "hybridmap/core/render.h"
#include "hybridmap/io/image_io.h"

namespace hybridmap {
namespace {

/// The mean of one camera axis (0 = x, 1 = y, 2 = z) in world coordinates, times `sign`.
Eigen::Vector3d MeanCameraAxis(const std::vector<Rigid3d>& poses, int axis, double sign) {
  Eigen::Vector3d sum = Eigen::Vector3d::Zero();
  for (const Rigid3d& p : poses) sum += sign * p.RotationMatrix().col(axis);
  return sum.norm() > 1e-6 ? sum.normalized() : Eigen::Vector3d::Zero();
}

/// Bounds of the central 98 % of the vertices along each axis, so that a few stray vertices do
/// not shrink the picture.
void RobustBounds(const TriangleMesh& mesh, Eigen::Vector3f* lo, Eigen::Vector3f* hi) {
  std::vector<float> values(mesh.vertices.size());
  for (int a = 0; a < 3; ++a) {
    for (size_t i = 0; i < values.size(); ++i) values[i] = mesh.vertices[i][a];
    const size_t k_lo = values.size() / 100, k_hi = values.size() - 1 - values.size() / 100;
    std::nth_element(values.begin(), values.begin() + k_lo, values.end());
    (*lo)[a] = values[k_lo];
    std::nth_element(values.begin(), values.begin() + k_hi, values.end());
    (*hi)[a] = values[k_hi];
  }
}

}  // namespace

Status WriteMapPicture(const TriangleMesh& mesh, const std::vector<Rigid3d>& poses,
                       const PictureOptions& options, const std::filesystem::path& path) {
  PinholeCamera camera;
  camera.width = options.width_px;
  camera.height = options.height_px;
  camera.fx = camera.fy = 0.5 * options.width_px / std::tan(0.5 * options.fov_deg * M_PI / 180.0);
  camera.cx = 0.5 * options.width_px - 0.5;
  camera.cy = 0.5 * options.height_px - 0.5;
  ColorImage image;
  if (!mesh.empty()) {
    Eigen::Vector3f lo, hi;
    RobustBounds(mesh, &lo, &hi);
    const Rigid3d pose =
        OverviewPose(lo, hi, camera, MeanCameraAxis(poses, 1, -1.0), MeanCameraAxis(poses, 2, 1.0));
    image = RenderMesh(mesh, camera, pose, RenderOptions());
  } else {
    image = ColorImage(camera.width, camera.height, Rgb8{255, 255, 255});
  }
  return WriteColorPng(path, image);
}

Status WriteMapOutputs(MapSet& maps, const std::vector<Rigid3d>& poses,
                       const PictureOptions& picture, const std::filesystem::path& directory,
                       std::vector<std::string>* outputs) {
  HM_RETURN_IF_ERROR(maps.Save(directory));
  if (maps.tsdf() != nullptr) outputs->insert(outputs->end(), {"mesh.ply", "mesh.glb"});
  if (maps.octree() != nullptr) outputs->insert(outputs->end(), {"octree.bt", "octree.ot"});
  if (maps.tsdf() != nullptr) {
    HM_RETURN_IF_ERROR(
        WriteMapPicture(maps.tsdf()->ExtractMesh(), poses, picture, directory / "map.png"));
    outputs->emplace_back("map.png");
  }
  return Status::Ok();
}

}  // namespace hybridmap
