#include "hybridmap/sim/room.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <limits>
#include <queue>

namespace hybridmap::sim {
namespace {

double Uniform(std::mt19937_64& rng, double lo, double hi) {
  return std::uniform_real_distribution<double>(lo, hi)(rng);
}
int UniformInt(std::mt19937_64& rng, int lo, int hi) {
  return std::uniform_int_distribution<int>(lo, hi)(rng);
}
Rgb8 RandomColor(std::mt19937_64& rng, int lo, int hi) {
  return Rgb8{static_cast<std::uint8_t>(UniformInt(rng, lo, hi)),
              static_cast<std::uint8_t>(UniformInt(rng, lo, hi)),
              static_cast<std::uint8_t>(UniformInt(rng, lo, hi))};
}
Rgb8 Pick(std::mt19937_64& rng, const std::vector<Rgb8>& palette) {
  return palette[static_cast<size_t>(UniformInt(rng, 0, static_cast<int>(palette.size()) - 1))];
}

int AddMaterial(Room* room, MaterialKind kind, Rgb8 base, Rgb8 accent, float scale,
                std::mt19937_64& rng) {
  Material m;
  m.kind = kind;
  m.base = base;
  m.accent = accent;
  m.scale_m = scale;
  m.seed = static_cast<std::uint32_t>(rng());
  room->materials.push_back(m);
  return static_cast<int>(room->materials.size()) - 1;
}

Rgb8 ToRgb8(const Eigen::Vector3f& c) {
  auto q = [](float v) {
    return static_cast<std::uint8_t>(std::lround(std::clamp(v, 0.f, 1.f) * 255.f));
  };
  return Rgb8{q(c.x()), q(c.y()), q(c.z())};
}

// Appends the quad a-b-c-d (counter-clockwise seen from the side `normal` points to).
void AddQuad(const Eigen::Vector3f& a, const Eigen::Vector3f& b, const Eigen::Vector3f& c,
             const Eigen::Vector3f& d, int material, Room* room) {
  TriangleMesh& mesh = room->mesh;
  const int i0 = static_cast<int>(mesh.vertices.size());
  const Eigen::Vector3f normal = (b - a).cross(c - a).normalized();
  for (const Eigen::Vector3f& p : {a, b, c, d}) {
    mesh.vertices.push_back(p);
    mesh.normals.push_back(normal);
    mesh.colors.push_back(ToRgb8(EvaluateAlbedo(room->materials[material], p, normal)));
  }
  mesh.triangles.emplace_back(i0, i0 + 1, i0 + 2);
  mesh.triangles.emplace_back(i0, i0 + 2, i0 + 3);
  for (int k = 0; k < 2; ++k) {
    room->triangle_material.push_back(material);
    room->triangle_normal.push_back(normal);
  }
}

bool Overlaps(const Footprint& a, const Footprint& b, double margin) {
  return a.min.x() < b.max.x() + margin && b.min.x() < a.max.x() + margin &&
         a.min.y() < b.max.y() + margin && b.min.y() < a.max.y() + margin;
}

}  // namespace

Status RoomOptions::Validate() const {
  auto check = [](const char* name, double v, double lo, double hi) -> Status {
    if (v != 0.0 && (v < lo || v > hi)) {
      return InvalidArgumentError(std::string("room.") + name + " is " + std::to_string(v) +
                                  "; it must be 0 (random) or in [" + std::to_string(lo) + ", " +
                                  std::to_string(hi) + "]");
    }
    return Status::Ok();
  };
  HM_RETURN_IF_ERROR(check("width_m", width_m, 2.5, 30.0));
  HM_RETURN_IF_ERROR(check("depth_m", depth_m, 2.5, 30.0));
  HM_RETURN_IF_ERROR(check("height_m", height_m, 2.0, 6.0));
  if (furniture_count < 0 || furniture_count > 100) {
    return InvalidArgumentError("room.furniture_count is " + std::to_string(furniture_count) +
                                "; it must be in [0, 100]");
  }
  return Status::Ok();
}

void AddBox(const Eigen::Vector3f& lo, const Eigen::Vector3f& hi, int material, bool skip_bottom,
            Room* room) {
  using V = Eigen::Vector3f;
  const V p000(lo.x(), lo.y(), lo.z()), p100(hi.x(), lo.y(), lo.z()), p010(lo.x(), hi.y(), lo.z()),
      p110(hi.x(), hi.y(), lo.z()), p001(lo.x(), lo.y(), hi.z()), p101(hi.x(), lo.y(), hi.z()),
      p011(lo.x(), hi.y(), hi.z()), p111(hi.x(), hi.y(), hi.z());
  AddQuad(p001, p101, p111, p011, material, room);                    // top (+z)
  if (!skip_bottom) AddQuad(p000, p010, p110, p100, material, room);  // bottom (-z)
  AddQuad(p000, p100, p101, p001, material, room);                    // -y
  AddQuad(p110, p010, p011, p111, material, room);                    // +y
  AddQuad(p010, p000, p001, p011, material, room);                    // -x
  AddQuad(p100, p110, p111, p101, material, room);                    // +x
}

Room GenerateRoom(const RoomOptions& options, std::mt19937_64& rng) {
  Room room;
  room.width_m = options.width_m > 0 ? options.width_m : Uniform(rng, 4.0, 7.0);
  room.depth_m = options.depth_m > 0 ? options.depth_m : Uniform(rng, 4.0, 7.0);
  room.height_m = options.height_m > 0 ? options.height_m : Uniform(rng, 2.5, 3.0);
  const float w = static_cast<float>(room.width_m), d = static_cast<float>(room.depth_m),
              h = static_cast<float>(room.height_m);

  const std::vector<Rgb8> wall_palette = {{232, 226, 212}, {210, 222, 230}, {236, 220, 200},
                                          {205, 215, 195}, {240, 240, 236}, {225, 205, 205}};
  const std::vector<Rgb8> wood_palette = {
      {150, 105, 65}, {185, 140, 90}, {120, 80, 50}, {200, 170, 120}, {95, 65, 45}};

  // Floor.
  int floor_material;
  switch (UniformInt(rng, 0, 2)) {
    case 0:
      floor_material =
          AddMaterial(&room, MaterialKind::kWoodFloor, Pick(rng, wood_palette),
                      Pick(rng, wood_palette), static_cast<float>(Uniform(rng, 0.12, 0.2)), rng);
      break;
    case 1:
      floor_material =
          AddMaterial(&room, MaterialKind::kTiles, RandomColor(rng, 150, 230),
                      RandomColor(rng, 80, 160), static_cast<float>(Uniform(rng, 0.3, 0.6)), rng);
      break;
    default:
      floor_material = AddMaterial(&room, MaterialKind::kCarpet, RandomColor(rng, 60, 170),
                                   RandomColor(rng, 40, 200), 0.5f, rng);
  }
  AddQuad({0, 0, 0}, {w, 0, 0}, {w, d, 0}, {0, d, 0}, floor_material, &room);
  // Ceiling: low texture.
  const int ceiling_material =
      AddMaterial(&room, MaterialKind::kPaint, {238, 238, 234}, {238, 238, 234}, 1.0f, rng);
  AddQuad({0, 0, h}, {0, d, h}, {w, d, h}, {w, 0, h}, ceiling_material, &room);

  // Walls (normals inward): y = 0, x = w, y = d, x = 0. One accent wall (wallpaper or brick),
  // the others painted (low texture) with pictures.
  const int accent_wall = UniformInt(rng, 0, 3);
  const Rgb8 paint = Pick(rng, wall_palette);
  std::vector<int> wall_materials(4);
  for (int i = 0; i < 4; ++i) {
    if (i == accent_wall) {
      wall_materials[i] =
          UniformInt(rng, 0, 1) == 0
              ? AddMaterial(&room, MaterialKind::kWallpaper, RandomColor(rng, 150, 240),
                            RandomColor(rng, 40, 160), static_cast<float>(Uniform(rng, 0.08, 0.2)),
                            rng)
              : AddMaterial(&room, MaterialKind::kBrick, {160, 75, 55}, {120, 60, 45},
                            static_cast<float>(Uniform(rng, 0.06, 0.09)), rng);
    } else {
      wall_materials[i] = AddMaterial(&room, MaterialKind::kPaint, paint, paint, 1.0f, rng);
    }
  }
  AddQuad({0, 0, 0}, {0, 0, h}, {w, 0, h}, {w, 0, 0}, wall_materials[0], &room);
  AddQuad({w, 0, 0}, {w, 0, h}, {w, d, h}, {w, d, 0}, wall_materials[1], &room);
  AddQuad({w, d, 0}, {w, d, h}, {0, d, h}, {0, d, 0}, wall_materials[2], &room);
  AddQuad({0, d, 0}, {0, d, h}, {0, 0, h}, {0, 0, 0}, wall_materials[3], &room);

  // Wall decorations: thin boxes (pictures, posters, a door, skirting) 1-2 cm off the wall.
  auto wall_box = [&](int wall, float along0, float along1, float z0, float z1, float depth,
                      int material) {
    switch (wall) {
      case 0:
        AddBox({along0, 0.0f, z0}, {along1, depth, z1}, material, false, &room);
        break;
      case 1:
        AddBox({w - depth, along0, z0}, {w, along1, z1}, material, false, &room);
        break;
      case 2:
        AddBox({along0, d - depth, z0}, {along1, d, z1}, material, false, &room);
        break;
      default:
        AddBox({0.0f, along0, z0}, {depth, along1, z1}, material, false, &room);
        break;
    }
  };
  const int door_wall = UniformInt(rng, 0, 3);
  for (int wall = 0; wall < 4; ++wall) {
    const float length = (wall % 2 == 0) ? w : d;
    const int skirting =
        AddMaterial(&room, MaterialKind::kWood, {235, 235, 230}, {215, 215, 210}, 0.5f, rng);
    wall_box(wall, 0.0f, length, 0.0f, 0.08f, 0.015f, skirting);
    if (wall == door_wall) {
      const float x0 = static_cast<float>(Uniform(rng, 0.3, length - 1.3));
      const int door = AddMaterial(&room, MaterialKind::kWood, Pick(rng, wood_palette),
                                   Pick(rng, wood_palette), 0.3f, rng);
      wall_box(wall, x0, x0 + 0.9f, 0.08f, 2.05f, 0.03f, door);
    }
    if (wall == accent_wall) continue;
    const int pictures = UniformInt(rng, 1, 3);
    for (int k = 0; k < pictures; ++k) {
      const float pw = static_cast<float>(Uniform(rng, 0.4, 1.2)),
                  ph = static_cast<float>(Uniform(rng, 0.3, 0.9));
      const float x0 = static_cast<float>(Uniform(rng, 0.2, std::max(0.3, length - pw - 0.2)));
      const float z0 = static_cast<float>(Uniform(rng, 1.0, std::max(1.05, h - ph - 0.3)));
      const int poster = AddMaterial(&room, MaterialKind::kPoster, RandomColor(rng, 30, 230),
                                     RandomColor(rng, 30, 230), pw, rng);
      wall_box(wall, x0, x0 + pw, z0, z0 + ph, 0.02f, poster);
    }
  }
  // A rug.
  if (UniformInt(rng, 0, 1) == 1) {
    const float rw = static_cast<float>(Uniform(rng, 1.2, 2.2)),
                rd = static_cast<float>(Uniform(rng, 0.8, 1.6));
    const float x0 = static_cast<float>(Uniform(rng, 0.5, w - rw - 0.5)),
                y0 = static_cast<float>(Uniform(rng, 0.5, d - rd - 0.5));
    const int rug = AddMaterial(&room, MaterialKind::kCarpet, RandomColor(rng, 60, 200),
                                RandomColor(rng, 60, 200), 0.3f, rng);
    AddBox({x0, y0, 0.0f}, {x0 + rw, y0 + rd, 0.01f}, rug, true, &room);
  }

  // Furniture, placed by rejection sampling with 0.15 m gaps.
  for (int item = 0, attempts = 0; item < options.furniture_count && attempts < 400; ++attempts) {
    const int kind = item < 4 ? item : UniformInt(rng, 0, 3);
    Footprint f;
    double sx, sy, height;
    bool against_wall = false;
    switch (kind) {
      case 0:
        f.kind = "table";
        sx = Uniform(rng, 0.8, 1.6);
        sy = Uniform(rng, 0.6, 0.9);
        height = Uniform(rng, 0.7, 0.78);
        break;
      case 1:
        f.kind = "shelf";
        sx = Uniform(rng, 0.8, 1.4);
        sy = Uniform(rng, 0.3, 0.4);
        height = Uniform(rng, 1.4, 2.0);
        against_wall = true;
        break;
      case 2:
        f.kind = "box";
        sx = Uniform(rng, 0.3, 0.6);
        sy = Uniform(rng, 0.3, 0.6);
        height = Uniform(rng, 0.25, 0.6);
        break;
      default:
        f.kind = "sofa";
        sx = Uniform(rng, 1.6, 2.2);
        sy = Uniform(rng, 0.8, 0.95);
        height = 0.85;
        against_wall = true;
        break;
    }
    const bool rotate = UniformInt(rng, 0, 1) == 1;
    if (rotate) std::swap(sx, sy);
    double x0 = Uniform(rng, 0.1, room.width_m - sx - 0.1),
           y0 = Uniform(rng, 0.1, room.depth_m - sy - 0.1);
    int back_side = -1;  // which side faces the wall: 0 -y, 1 +x, 2 +y, 3 -x
    if (against_wall) {
      if (!rotate) {
        back_side = UniformInt(rng, 0, 1) == 0 ? 0 : 2;
        y0 = back_side == 0 ? 0.02 : room.depth_m - sy - 0.02;
      } else {
        back_side = UniformInt(rng, 0, 1) == 0 ? 3 : 1;
        x0 = back_side == 3 ? 0.02 : room.width_m - sx - 0.02;
      }
    }
    if (x0 < 0.0 || y0 < 0.0) continue;
    f.min = {x0, y0};
    f.max = {x0 + sx, y0 + sy};
    f.height_m = height;
    bool clash = false;
    for (const Footprint& other : room.furniture) clash = clash || Overlaps(f, other, 0.15);
    if (clash) continue;
    room.furniture.push_back(f);
    ++item;

    const Eigen::Vector3f lo(static_cast<float>(x0), static_cast<float>(y0), 0.0f),
        hi(static_cast<float>(x0 + sx), static_cast<float>(y0 + sy), static_cast<float>(height));
    const Eigen::Vector3f ext = hi - lo;
    if (f.kind == "table") {
      const int wood = AddMaterial(&room, MaterialKind::kWood, Pick(rng, wood_palette),
                                   Pick(rng, wood_palette), 0.4f, rng);
      const int legs =
          AddMaterial(&room, MaterialKind::kMetal, RandomColor(rng, 40, 120), {0, 0, 0}, 0.1f, rng);
      AddBox({lo.x(), lo.y(), hi.z() - 0.04f}, hi, wood, false, &room);
      const float l = 0.05f;
      for (int c = 0; c < 4; ++c) {
        const float lx = (c & 1) ? hi.x() - l - 0.03f : lo.x() + 0.03f;
        const float ly = (c & 2) ? hi.y() - l - 0.03f : lo.y() + 0.03f;
        AddBox({lx, ly, 0.0f}, {lx + l, ly + l, hi.z() - 0.04f}, legs, true, &room);
      }
      if (UniformInt(rng, 0, 1) == 1) {  // something on the table
        const int thing = AddMaterial(&room, MaterialKind::kCardboard, RandomColor(rng, 60, 230),
                                      RandomColor(rng, 20, 120), 0.15f, rng);
        const Eigen::Vector3f c = 0.5f * (lo + hi);
        AddBox({c.x() - 0.12f, c.y() - 0.1f, hi.z()}, {c.x() + 0.1f, c.y() + 0.12f, hi.z() + 0.15f},
               thing, true, &room);
      }
    } else if (f.kind == "shelf") {
      const int wood = AddMaterial(&room, MaterialKind::kWood, Pick(rng, wood_palette),
                                   Pick(rng, wood_palette), 0.4f, rng);
      const float t = 0.02f;
      const bool along_x = !rotate;
      // Sides, top and bottom boards, intermediate shelves, a back panel.
      if (along_x) {
        AddBox(lo, {lo.x() + t, hi.y(), hi.z()}, wood, true, &room);
        AddBox({hi.x() - t, lo.y(), lo.z()}, hi, wood, true, &room);
      } else {
        AddBox(lo, {hi.x(), lo.y() + t, hi.z()}, wood, true, &room);
        AddBox({lo.x(), hi.y() - t, lo.z()}, hi, wood, true, &room);
      }
      switch (back_side) {
        case 0:
          AddBox(lo, {hi.x(), lo.y() + t, hi.z()}, wood, true, &room);
          break;
        case 2:
          AddBox({lo.x(), hi.y() - t, lo.z()}, hi, wood, true, &room);
          break;
        case 3:
          AddBox(lo, {lo.x() + t, hi.y(), hi.z()}, wood, true, &room);
          break;
        default:
          AddBox({hi.x() - t, lo.y(), lo.z()}, hi, wood, true, &room);
          break;
      }
      const int boards = std::max(3, static_cast<int>(ext.z() / 0.38f));
      for (int b = 0; b <= boards; ++b) {
        const float z = std::min(hi.z() - t, b * (ext.z() - t) / boards);
        AddBox({lo.x(), lo.y(), z}, {hi.x(), hi.y(), z + t}, wood, b == 0, &room);
        if (b == boards) break;
        // Books: a row of thin boxes.
        const float span = along_x ? ext.x() : ext.y();
        float pos = 0.03f + static_cast<float>(Uniform(rng, 0.0, 0.1));
        while (pos < span - 0.08f) {
          const float bw = static_cast<float>(Uniform(rng, 0.025, 0.06));
          const float bh =
              std::min(static_cast<float>(Uniform(rng, 0.18, 0.3)), ext.z() / boards - 0.05f);
          const float bd =
              (along_x ? ext.y() : ext.x()) * static_cast<float>(Uniform(rng, 0.6, 0.85));
          if (pos + bw > span - 0.03f) break;
          const int book = AddMaterial(&room, MaterialKind::kCardboard, RandomColor(rng, 20, 220),
                                       RandomColor(rng, 20, 220), 0.05f, rng);
          Eigen::Vector3f blo, bhi;
          if (along_x) {
            const float y_front = back_side == 0 ? lo.y() + t : hi.y() - t - bd;
            blo = {lo.x() + pos, y_front, z + t};
            bhi = {lo.x() + pos + bw, y_front + bd, z + t + bh};
          } else {
            const float x_front = back_side == 3 ? lo.x() + t : hi.x() - t - bd;
            blo = {x_front, lo.y() + pos, z + t};
            bhi = {x_front + bd, lo.y() + pos + bw, z + t + bh};
          }
          AddBox(blo, bhi, book, true, &room);
          pos += bw + static_cast<float>(Uniform(rng, 0.0, 0.02)) +
                 (UniformInt(rng, 0, 9) == 0 ? 0.1f : 0.0f);
        }
      }
    } else if (f.kind == "box") {
      const int card = AddMaterial(&room, MaterialKind::kCardboard, {190, 150, 100},
                                   {200, 190, 160}, 0.25f, rng);
      AddBox(lo, hi, card, true, &room);
      if (UniformInt(rng, 0, 1) == 1 && ext.z() < 0.5f) {  // a smaller box on top
        const Eigen::Vector3f c = 0.5f * (lo + hi);
        AddBox({c.x() - 0.12f, c.y() - 0.12f, hi.z()},
               {c.x() + 0.12f, c.y() + 0.12f, hi.z() + 0.2f}, card, true, &room);
      } else if (ext.z() >= 0.35f && ext.z() <= 0.55f) {
        room.furniture.back().seat_height_m = ext.z();  // a box to sit on
      }
    } else {  // sofa: seat, back, two arms
      const int fabric = AddMaterial(&room, MaterialKind::kFabric, RandomColor(rng, 40, 200),
                                     RandomColor(rng, 40, 200), 0.25f, rng);
      const float back = kSofaBack_m, arm = kSofaArm_m, seat = 0.45f;
      room.furniture.back().seat_height_m = seat;
      room.furniture.back().seat_front = back_side == 0   ? Eigen::Vector2d(0, 1)
                                         : back_side == 2 ? Eigen::Vector2d(0, -1)
                                         : back_side == 3 ? Eigen::Vector2d(1, 0)
                                                          : Eigen::Vector2d(-1, 0);
      AddBox(lo, {hi.x(), hi.y(), seat}, fabric, true, &room);
      switch (back_side) {
        case 0:
          AddBox({lo.x(), lo.y(), seat}, {hi.x(), lo.y() + back, hi.z()}, fabric, true, &room);
          break;
        case 2:
          AddBox({lo.x(), hi.y() - back, seat}, {hi.x(), hi.y(), hi.z()}, fabric, true, &room);
          break;
        case 3:
          AddBox({lo.x(), lo.y(), seat}, {lo.x() + back, hi.y(), hi.z()}, fabric, true, &room);
          break;
        default:
          AddBox({hi.x() - back, lo.y(), seat}, {hi.x(), hi.y(), hi.z()}, fabric, true, &room);
          break;
      }
      if (back_side == 0 || back_side == 2) {
        AddBox({lo.x(), lo.y(), seat}, {lo.x() + arm, hi.y(), 0.65f}, fabric, true, &room);
        AddBox({hi.x() - arm, lo.y(), seat}, {hi.x(), hi.y(), 0.65f}, fabric, true, &room);
      } else {
        AddBox({lo.x(), lo.y(), seat}, {hi.x(), lo.y() + arm, 0.65f}, fabric, true, &room);
        AddBox({lo.x(), hi.y() - arm, seat}, {hi.x(), hi.y(), 0.65f}, fabric, true, &room);
      }
    }
  }
  return room;
}

FloorGrid::FloorGrid(const Room& room, double cell_m, double clearance_m) : cell_m_(cell_m) {
  nx_ = std::max(1, static_cast<int>(std::floor(room.width_m / cell_m)));
  ny_ = std::max(1, static_cast<int>(std::floor(room.depth_m / cell_m)));
  free_.assign(static_cast<size_t>(nx_) * ny_, 1);
  for (int iy = 0; iy < ny_; ++iy) {
    for (int ix = 0; ix < nx_; ++ix) {
      const double x = (ix + 0.5) * cell_m, y = (iy + 0.5) * cell_m;
      bool ok = x > clearance_m && y > clearance_m && x < room.width_m - clearance_m &&
                y < room.depth_m - clearance_m;
      for (const Footprint& f : room.furniture) {
        if (!ok) break;
        const double dx = std::max({f.min.x() - x, 0.0, x - f.max.x()});
        const double dy = std::max({f.min.y() - y, 0.0, y - f.max.y()});
        ok = dx * dx + dy * dy > clearance_m * clearance_m;
      }
      free_[Index(ix, iy)] = ok ? 1 : 0;
    }
  }
}

bool FloorGrid::Free(const Eigen::Vector2d& p) const {
  return CellFree(static_cast<int>(std::floor(p.x() / cell_m_)),
                  static_cast<int>(std::floor(p.y() / cell_m_)));
}

bool FloorGrid::RandomFree(std::mt19937_64& rng, Eigen::Vector2d* p) const {
  std::vector<int> cells;
  for (int i = 0; i < nx_ * ny_; ++i) {
    if (free_[i] != 0) cells.push_back(i);
  }
  if (cells.empty()) return false;
  const int c = cells[std::uniform_int_distribution<size_t>(0, cells.size() - 1)(rng)];
  *p = {((c % nx_) + 0.5) * cell_m_, ((c / nx_) + 0.5) * cell_m_};
  return true;
}

bool FloorGrid::SegmentFree(const Eigen::Vector2d& a, const Eigen::Vector2d& b) const {
  const int steps = std::max(1, static_cast<int>(std::ceil((b - a).norm() / (0.25 * cell_m_))));
  for (int i = 0; i <= steps; ++i) {
    if (!Free(a + (b - a) * (static_cast<double>(i) / steps))) return false;
  }
  return true;
}

std::vector<Eigen::Vector2d> FloorGrid::Path(const Eigen::Vector2d& from,
                                             const Eigen::Vector2d& to) const {
  const int sx = static_cast<int>(std::floor(from.x() / cell_m_)),
            sy = static_cast<int>(std::floor(from.y() / cell_m_));
  const int gx = static_cast<int>(std::floor(to.x() / cell_m_)),
            gy = static_cast<int>(std::floor(to.y() / cell_m_));
  if (!CellFree(sx, sy) || !CellFree(gx, gy)) return {};
  std::vector<double> dist(free_.size(), std::numeric_limits<double>::infinity());
  std::vector<int> parent(free_.size(), -1);
  using Item = std::pair<double, int>;
  std::priority_queue<Item, std::vector<Item>, std::greater<>> open;
  dist[Index(sx, sy)] = 0.0;
  open.push({0.0, Index(sx, sy)});
  const int goal = Index(gx, gy);
  while (!open.empty()) {
    const auto [d, c] = open.top();
    open.pop();
    if (d > dist[c]) continue;
    if (c == goal) break;
    const int cx = c % nx_, cy = c / nx_;
    for (int dy = -1; dy <= 1; ++dy) {
      for (int dx = -1; dx <= 1; ++dx) {
        if ((dx == 0 && dy == 0) || !CellFree(cx + dx, cy + dy)) continue;
        if (dx != 0 && dy != 0 && (!CellFree(cx + dx, cy) || !CellFree(cx, cy + dy))) continue;
        const int n = Index(cx + dx, cy + dy);
        const double nd = d + ((dx != 0 && dy != 0) ? 1.41421356 : 1.0);
        if (nd < dist[n]) {
          dist[n] = nd;
          parent[n] = c;
          open.push({nd, n});
        }
      }
    }
  }
  if (parent[goal] < 0 && goal != Index(sx, sy)) return {};
  std::vector<Eigen::Vector2d> cells;
  for (int c = goal; c >= 0; c = parent[c]) {
    cells.emplace_back(((c % nx_) + 0.5) * cell_m_, ((c / nx_) + 0.5) * cell_m_);
  }
  std::reverse(cells.begin(), cells.end());
  // Line-of-sight shortening.
  std::vector<Eigen::Vector2d> path = {cells.front()};
  size_t i = 0;
  while (i + 1 < cells.size()) {
    size_t j = cells.size() - 1;
    while (j > i + 1 && !SegmentFree(cells[i], cells[j])) --j;
    path.push_back(cells[j]);
    i = j;
  }
  return path;
}

}  // namespace hybridmap::sim
