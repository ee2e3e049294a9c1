#pragma once
/// CPU rendering of a synthetic room with people, with the core Rasterizer: shaded colour
/// (procedural textures, Lambert shading from a ceiling light plus ambient and a camera-side
/// fill), depth, the depth of the static scene alone, and per-pixel person instances.
/// Deterministic; one renderer per thread (it keeps its buffers).

#include <Eigen/Core>
#include <vector>

#include "hybridmap/core/camera.h"
#include "hybridmap/core/image.h"
#include "hybridmap/core/rasterizer.h"
#include "hybridmap/core/thread_pool.h"
#include "hybridmap/core/transform.h"
#include "hybridmap/sim/body.h"
#include "hybridmap/sim/room.h"

namespace hybridmap::sim {

/// One rendered view. Depth is camera z (metres, 0 = nothing); `instances` is 0 where no person
/// is seen and k + 1 where person k is; `radiance` is the linear colour before exposure, noise
/// and quantisation.
struct SceneView {
  Image<Eigen::Vector3f> radiance;
  DepthImage depth;
  DepthImage static_depth;
  Image<std::uint8_t> instances;
};

/// A person to draw: its body (for the triangle albedo) and its pose.
struct PersonInstance {
  const Person* person = nullptr;
  const PosedBody* pose = nullptr;
};

class SceneRenderer {
 public:
  /// `room` and `pool` (may be null: single-threaded; shading is spread over its threads, with
  /// the same result) must outlive the renderer; `camera` must be valid.
  SceneRenderer(const Room& room, const PinholeCamera& camera, ThreadPool* pool = nullptr);

  void Render(const Rigid3d& world_from_camera, const std::vector<PersonInstance>& people,
              SceneView* view);

  const PinholeCamera& camera() const { return rasterizer_.camera(); }

 private:
  const Room* room_;
  ThreadPool* pool_;
  Rasterizer rasterizer_;
  Eigen::Vector3f light_world_;
};

}  // namespace hybridmap::sim
