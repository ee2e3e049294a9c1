#include "hybridmap/server/map_outputs.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <optional>

#include "hybridmap/core/keypoint_set.h"
#include "hybridmap/core/render.h"
#include "hybridmap/io/image_io.h"

namespace hybridmap {

Status PictureOptions::Validate() const { return config::CheckDeclared(*this, "picture."); }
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

Rgb8 TrackColour(int id) {
  static constexpr Rgb8 kPalette[] = {{230, 25, 75},  {60, 180, 75},  {0, 130, 200},
                                      {245, 130, 48}, {145, 30, 180}, {70, 240, 240},
                                      {240, 50, 230}, {128, 128, 0}};
  return kPalette[static_cast<unsigned>(id) % (sizeof(kPalette) / sizeof(kPalette[0]))];
}

/// The point that stands for a skeleton on its path: the mid-hip when both hips are known, else
/// the mean of the observed keypoints.
std::optional<Eigen::Vector3d> Anchor(const people::Skeleton& s) {
  const people::KeypointSet& set = people::GetKeypointSet(s.keypoint_set);
  const int l = set.Find("left_hip"), r = set.Find("right_hip");
  auto seen = [&](int k) {
    return k >= 0 && k < static_cast<int>(s.points_world.size()) &&
           (k >= static_cast<int>(s.scores.size()) || s.scores[k] > 0.0f);
  };
  if (seen(l) && seen(r)) return (s.points_world[l] + s.points_world[r]) / 2;
  Eigen::Vector3d sum = Eigen::Vector3d::Zero();
  int n = 0;
  for (int k = 0; k < static_cast<int>(s.points_world.size()); ++k) {
    if (seen(k)) {
      sum += s.points_world[k];
      ++n;
    }
  }
  if (n == 0) return std::nullopt;
  return sum / n;
}

}  // namespace

void PeopleHistory::Add(double timestamp_s, const std::vector<people::Skeleton>& skeletons,
                        int source, const std::vector<std::optional<people::BodyPose>>& bodies) {
  overlay_.latest_s = std::max(overlay_.latest_s, timestamp_s);
  for (size_t i = 0; i < skeletons.size(); ++i) {
    const people::Skeleton& s = skeletons[i];
    if (s.track_id < 0) continue;
    auto [it, fresh] = index_.try_emplace({source, s.track_id}, overlay_.tracks.size());
    if (fresh) {
      overlay_.tracks.emplace_back();
      overlay_.tracks.back().id = static_cast<int>(overlay_.tracks.size()) - 1;
    }
    PeopleOverlay::Track& t = overlay_.tracks[it->second];
    // With bodies fitted, only skeletons that got a body are drawn (one refused a body, say an
    // implausible one, is not): the last that got one, with its body of the same moment.
    if (bodies.empty()) {
      t.last = s;
    } else if (i < bodies.size() && bodies[i].has_value()) {
      t.last = s;
      t.body = bodies[i];
    }
    t.last_seen_s = timestamp_s;
    if (std::optional<Eigen::Vector3d> a = Anchor(s)) {
      // A point every 5 cm is enough for a path.
      if (t.path.empty() || (t.path.back() - *a).norm() > 0.05) t.path.push_back(*a);
    }
  }
}

void AddRecentBodies(const people::BodyFitter& fitter, PeopleOverlay* overlay) {
  for (const PeopleOverlay::Track& t : overlay->tracks) {
    if (!t.body || t.last_seen_s < overlay->latest_s - 1.0) continue;
    TriangleMesh mesh = fitter.Pose(*t.body).Mesh();
    const Rgb8 c = TrackColour(t.id);
    // Light clothes of the track's colour.
    const Rgb8 tint{static_cast<std::uint8_t>(128 + c.r / 2),
                    static_cast<std::uint8_t>(128 + c.g / 2),
                    static_cast<std::uint8_t>(128 + c.b / 2)};
    mesh.colors.assign(mesh.vertices.size(), tint);
    overlay->bodies.push_back(std::move(mesh));
  }
}

ColorImage RenderMapPicture(const TriangleMesh& mesh, const std::vector<Rigid3d>& poses,
                            const PictureOptions& options, const PeopleOverlay* people) {
  PinholeCamera camera;
  camera.width = options.width_px;
  camera.height = options.height_px;
  camera.fx = camera.fy = 0.5 * options.width_px / std::tan(0.5 * options.fov_deg * M_PI / 180.0);
  camera.cx = 0.5 * options.width_px - 0.5;
  camera.cy = 0.5 * options.height_px - 0.5;
  if (mesh.empty()) return ColorImage(camera.width, camera.height, Rgb8{255, 255, 255});
  Eigen::Vector3f lo, hi;
  RobustBounds(mesh, &lo, &hi);
  const Rigid3d pose =
      OverviewPose(lo, hi, camera, MeanCameraAxis(poses, 1, -1.0), MeanCameraAxis(poses, 2, 1.0));
  if (people == nullptr || people->empty()) return RenderMesh(mesh, camera, pose, RenderOptions());
  // The bodies are rendered with the map (they occlude and are occluded); the skeletons and
  // paths are drawn over it, hidden where the map is in front of them.
  TriangleMesh scene = mesh;
  for (const TriangleMesh& body : people->bodies) {
    const int offset = static_cast<int>(scene.vertices.size());
    scene.vertices.insert(scene.vertices.end(), body.vertices.begin(), body.vertices.end());
    if (!scene.colors.empty() || !body.colors.empty()) {
      scene.colors.resize(offset, Rgb8{200, 200, 200});
      if (body.colors.size() == body.vertices.size()) {
        scene.colors.insert(scene.colors.end(), body.colors.begin(), body.colors.end());
      } else {
        scene.colors.resize(scene.vertices.size(), Rgb8{200, 200, 200});
      }
    }
    for (const Eigen::Vector3i& t : body.triangles)
      scene.triangles.push_back(t + Eigen::Vector3i::Constant(offset));
  }
  if (!people->bodies.empty() && !mesh.normals.empty()) scene.ComputeVertexNormals();
  MeshRender render = RenderMeshWithDepth(scene, camera, pose, RenderOptions());
  // The skeletons are drawn over the bodies (inside them), hidden only by the static map.
  DepthImage static_depth;
  if (!people->bodies.empty()) {
    static_depth = RenderMeshWithDepth(mesh, camera, pose, RenderOptions()).depth;
  }
  const DepthImage* occluders = people->bodies.empty() ? &render.depth : &static_depth;
  const Rigid3d camera_from_world = pose.Inverse();
  auto to_camera = [&](const Eigen::Vector3d& p) {
    return (camera_from_world * p).cast<float>().eval();
  };
  const int width = std::max(2, options.width_px / 320);
  for (const PeopleOverlay::Track& t : people->tracks) {
    const Rgb8 colour = TrackColour(t.id);
    std::vector<Eigen::Vector3f> path;
    for (const Eigen::Vector3d& p : t.path) path.push_back(to_camera(p));
    if (path.size() >= 2)
      DrawPolyline3d(path, camera, colour, std::max(1, width / 2), occluders, &render.color, 0.1f);
    if (t.last_seen_s < people->latest_s - 1.0) continue;  // a track lost before the end
    const people::KeypointSet& set = people::GetKeypointSet(t.last.keypoint_set);
    const int n = static_cast<int>(t.last.points_world.size());
    for (const people::Bone& b : set.bones) {
      if (b.first >= n || b.second >= n) continue;
      DrawPolyline3d(
          {to_camera(t.last.points_world[b.first]), to_camera(t.last.points_world[b.second])},
          camera, colour, width, &render.depth, &render.color, 0.1f);
    }
  }
  return std::move(render.color);
}

Status WriteMapPicture(const TriangleMesh& mesh, const std::vector<Rigid3d>& poses,
                       const PictureOptions& options, const std::filesystem::path& path,
                       const PeopleOverlay* people) {
  return WriteColorPng(path, RenderMapPicture(mesh, poses, options, people));
}

Status WriteMapOutputs(MapSet& maps, const std::vector<Rigid3d>& poses,
                       const PictureOptions& picture, const std::filesystem::path& directory,
                       std::vector<std::string>* outputs, const PeopleOverlay* people) {
  HM_RETURN_IF_ERROR(maps.Save(directory));
  if (maps.tsdf() != nullptr) outputs->insert(outputs->end(), {"mesh.ply", "mesh.glb"});
  if (maps.octree() != nullptr) outputs->insert(outputs->end(), {"octree.bt", "octree.ot"});
  if (maps.tsdf() != nullptr) {
    HM_RETURN_IF_ERROR(
        WriteMapPicture(maps.tsdf()->ExtractMesh(), poses, picture, directory / "map.png", people));
    outputs->emplace_back("map.png");
  }
  return Status::Ok();
}

}  // namespace hybridmap
