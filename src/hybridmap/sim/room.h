#pragma once
/// Procedural rooms: a box-shaped room (floor, four walls, ceiling) with textured surfaces,
/// pictures, a door, a rug and furniture (tables, shelves with books, boxes, sofas), generated
/// from a seed. World frame: z up, z = 0 the floor, the room spans [0, width] x [0, depth] x
/// [0, height] (metres). Also a 2D occupancy grid of the floor for collision-free paths.

#include <Eigen/Core>
#include <cstdint>
#include <random>
#include <string>
#include <vector>

#include "hybridmap/core/mesh.h"
#include "hybridmap/core/status.h"
#include "hybridmap/sim/texture.h"

namespace hybridmap::sim {

struct RoomOptions {
  /// Room extent (m); 0 = drawn from [4, 7] (width, depth) and [2.5, 3.0] (height).
  double width_m = 0.0;
  double depth_m = 0.0;
  double height_m = 0.0;
  /// Number of furniture items (tables, shelves, boxes, sofas); fewer when they do not fit.
  int furniture_count = 6;

  template <typename V>
  void Visit(V& v) {
    v("width_m", width_m, "room extent along x (m); 0 = random in [4, 7]");
    v("depth_m", depth_m, "room extent along y (m); 0 = random in [4, 7]");
    v("height_m", height_m, "room height (m); 0 = random in [2.5, 3]");
    v("furniture_count", furniture_count, "number of furniture items");
  }
  Status Validate() const;
};

/// A sofa's backrest depth and armrest width (m); its seat is the rest of the footprint.
inline constexpr float kSofaBack_m = 0.2f;
inline constexpr float kSofaArm_m = 0.18f;

/// An axis-aligned box footprint on the floor (world x, y; metres) with its height.
struct Footprint {
  Eigen::Vector2d min, max;
  double height_m = 0.0;
  std::string kind;
  /// Height of the top a person can sit on (m; a sofa's seat, a box of seat height); 0 = none.
  double seat_height_m = 0.0;
  /// The unit direction (x, y) a seated person faces (a sofa's front); zero = any side.
  Eigen::Vector2d seat_front = Eigen::Vector2d::Zero();
};

/// The static scene. `mesh` has per-vertex colours (the materials' mean look, for the PLY
/// reference) and one entry of `triangle_material` per triangle (an index into `materials`);
/// `triangle_normal` is each triangle's unit normal (world frame).
struct Room {
  double width_m = 0, depth_m = 0, height_m = 0;
  TriangleMesh mesh;
  std::vector<Material> materials;
  std::vector<int> triangle_material;
  std::vector<Eigen::Vector3f> triangle_normal;
  std::vector<Footprint> furniture;
};

/// Builds a room from `options` (validated) with `rng`.
Room GenerateRoom(const RoomOptions& options, std::mt19937_64& rng);

/// Appends an axis-aligned box [min, max] (world, metres) to `room` with outward normals, each
/// face with its own vertices. `skip_bottom` leaves out the face at z = min.z.
void AddBox(const Eigen::Vector3f& min, const Eigen::Vector3f& max, int material, bool skip_bottom,
            Room* room);

/// A grid over the floor (cell size `cell_m`) marking cells within `clearance_m` of a wall or
/// of furniture as blocked.
class FloorGrid {
 public:
  FloorGrid(const Room& room, double cell_m, double clearance_m);
  bool Free(const Eigen::Vector2d& p_world) const;
  /// A uniformly random free cell centre; false when there is none.
  bool RandomFree(std::mt19937_64& rng, Eigen::Vector2d* p) const;
  /// The shortest 8-connected path of free cells from `from` to `to` (both free), shortened by
  /// line-of-sight; empty when unreachable. Deterministic.
  std::vector<Eigen::Vector2d> Path(const Eigen::Vector2d& from, const Eigen::Vector2d& to) const;
  /// Whether every point on the segment (sampled at a quarter cell) is free.
  bool SegmentFree(const Eigen::Vector2d& a, const Eigen::Vector2d& b) const;

 private:
  int Index(int ix, int iy) const { return iy * nx_ + ix; }
  bool CellFree(int ix, int iy) const {
    return ix >= 0 && iy >= 0 && ix < nx_ && iy < ny_ && free_[Index(ix, iy)] != 0;
  }
  double cell_m_;
  int nx_ = 0, ny_ = 0;
  std::vector<std::uint8_t> free_;
};

}  // namespace hybridmap::sim
