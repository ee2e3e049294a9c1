#include "hybridmap/sim/scene_renderer.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>

namespace hybridmap::sim {

SceneRenderer::SceneRenderer(const Room& room, const PinholeCamera& camera, ThreadPool* pool)
    : room_(&room), pool_(pool), rasterizer_(camera) {
  light_world_ = Eigen::Vector3f(static_cast<float>(room.width_m * 0.45),
                                 static_cast<float>(room.depth_m * 0.55),
                                 static_cast<float>(room.height_m - 0.1));
}

void SceneRenderer::Render(const Rigid3d& world_from_camera,
                           const std::vector<PersonInstance>& people, SceneView* view) {
  const Rigid3d camera_from_world = world_from_camera.Inverse();
  const Eigen::Matrix3f r = camera_from_world.RotationMatrix().cast<float>();
  const Eigen::Vector3f t = camera_from_world.translation().cast<float>();
  const Eigen::Vector3f eye_world = world_from_camera.translation().cast<float>();
  rasterizer_.Clear();
  const TriangleMesh& mesh = room_->mesh;
  const int static_triangles = static_cast<int>(mesh.triangles.size());
  std::vector<Eigen::Vector3f> cam(mesh.vertices.size());
  for (size_t i = 0; i < mesh.vertices.size(); ++i) cam[i] = r * mesh.vertices[i] + t;
  for (int k = 0; k < static_triangles; ++k) {
    const Eigen::Vector3i& tri = mesh.triangles[static_cast<size_t>(k)];
    rasterizer_.DrawTriangle(cam[tri[0]], cam[tri[1]], cam[tri[2]], mesh.vertices[tri[0]],
                             mesh.vertices[tri[1]], mesh.vertices[tri[2]], k);
  }
  view->static_depth = rasterizer_.depth();
  // People: ids after the static triangles, person by person; attributes are world normals.
  std::vector<int> person_first_id;
  int next_id = static_triangles;
  for (const PersonInstance& p : people) {
    person_first_id.push_back(next_id);
    const PosedBody& pose = *p.pose;
    cam.resize(pose.vertices.size());
    for (size_t i = 0; i < pose.vertices.size(); ++i) cam[i] = r * pose.vertices[i] + t;
    const auto& tris = p.person->model().triangles;
    for (size_t k = 0; k < tris.size(); ++k) {
      const Eigen::Vector3i& tri = tris[k];
      rasterizer_.DrawTriangle(cam[tri[0]], cam[tri[1]], cam[tri[2]], pose.normals[tri[0]],
                               pose.normals[tri[1]], pose.normals[tri[2]],
                               next_id + static_cast<int>(k));
    }
    next_id += static_cast<int>(tris.size());
  }
  person_first_id.push_back(next_id);

  const PinholeCamera& camera = rasterizer_.camera();
  view->depth = rasterizer_.depth();
  view->radiance = Image<Eigen::Vector3f>(camera.width, camera.height, Eigen::Vector3f::Zero());
  view->instances = Image<std::uint8_t>(camera.width, camera.height, 0);
  const Eigen::Matrix3f world_from_camera_r = world_from_camera.RotationMatrix().cast<float>();
  auto shade_rows = [&](int y_begin, int y_end) {
    for (int y = y_begin; y < y_end; ++y) {
      for (int x = 0; x < camera.width; ++x) {
        const int id = rasterizer_.ids()(x, y);
        if (id < 0) {
          view->radiance(x, y) = Eigen::Vector3f::Zero();
          continue;
        }
        const float z = rasterizer_.depth()(x, y);
        const Eigen::Vector3f ray_cam(static_cast<float>((x - camera.cx) / camera.fx) * z,
                                      static_cast<float>((y - camera.cy) / camera.fy) * z, z);
        const Eigen::Vector3f p_world = world_from_camera_r * ray_cam + eye_world;
        Eigen::Vector3f albedo, n;
        if (id < static_triangles) {
          n = room_->triangle_normal[static_cast<size_t>(id)];
          const Material& m = room_->materials[static_cast<size_t>(
              room_->triangle_material[static_cast<size_t>(id)])];
          albedo = EvaluateAlbedo(m, rasterizer_.attributes()(x, y), n);
        } else {
          size_t k = 0;
          while (id >= person_first_id[k + 1]) ++k;
          view->instances(x, y) = static_cast<std::uint8_t>(std::min<size_t>(k + 1, 255));
          n = rasterizer_.attributes()(x, y);
          const float len = n.norm();
          n = len > 0 ? Eigen::Vector3f(n / len) : Eigen::Vector3f::UnitZ();
          albedo =
              people[k].person->triangle_albedo()[static_cast<size_t>(id - person_first_id[k])];
        }
        const Eigen::Vector3f to_eye = (eye_world - p_world).normalized();
        if (n.dot(to_eye) < 0) n = -n;  // two-sided
        const Eigen::Vector3f to_light = light_world_ - p_world;
        const float d2 = to_light.squaredNorm();
        const float diffuse =
            std::max(0.0f, n.dot(to_light) / std::sqrt(d2)) * (6.0f / (3.0f + d2));
        const float fill = 0.2f * std::max(0.0f, n.dot(to_eye));
        const float up = 0.1f * (0.5f + 0.5f * n.z());
        view->radiance(x, y) = albedo * (0.3f + 0.55f * diffuse + fill + up);
      }
    }
  };
  if (pool_ != nullptr) {
    pool_->ParallelFor(camera.height, shade_rows);
  } else {
    shade_rows(0, camera.height);
  }
}

}  // namespace hybridmap::sim
