#include "hybridmap/sim/texture.h"

#include <algorithm>
#include <cmath>

namespace hybridmap::sim {
namespace {

Eigen::Vector3f ToVec(Rgb8 c) { return Eigen::Vector3f(c.r, c.g, c.b) / 255.0f; }

float SmoothStep(float t) { return t * t * (3.0f - 2.0f * t); }

float Fract(float x) { return x - std::floor(x); }

// Maps a world point on a face to 2D pattern coordinates (u along the face, v upwards on
// vertical faces) by the dominant axis of the normal.
Eigen::Vector2f FaceCoords(const Eigen::Vector3f& p, const Eigen::Vector3f& n) {
  const Eigen::Vector3f a = n.cwiseAbs();
  if (a.z() >= a.x() && a.z() >= a.y()) return {p.x(), p.y()};
  if (a.x() >= a.y()) return {p.y(), p.z()};
  return {p.x(), p.z()};
}

}  // namespace

std::uint32_t Hash3(std::int32_t x, std::int32_t y, std::int32_t z, std::uint32_t seed) {
  std::uint32_t h = seed * 0x9E3779B1u;
  h ^= static_cast<std::uint32_t>(x) * 0x85EBCA77u;
  h = (h << 13) | (h >> 19);
  h ^= static_cast<std::uint32_t>(y) * 0xC2B2AE3Du;
  h = (h << 17) | (h >> 15);
  h ^= static_cast<std::uint32_t>(z) * 0x27D4EB2Fu;
  h ^= h >> 16;
  h *= 0x7FEB352Du;
  h ^= h >> 15;
  h *= 0x846CA68Bu;
  h ^= h >> 16;
  return h;
}

float HashUnit(std::int32_t x, std::int32_t y, std::int32_t z, std::uint32_t seed) {
  return static_cast<float>(Hash3(x, y, z, seed) >> 8) * (1.0f / 16777216.0f);
}

float ValueNoise(const Eigen::Vector3f& p, std::uint32_t seed) {
  const float fx = std::floor(p.x()), fy = std::floor(p.y()), fz = std::floor(p.z());
  const int ix = static_cast<int>(fx), iy = static_cast<int>(fy), iz = static_cast<int>(fz);
  const float tx = SmoothStep(p.x() - fx), ty = SmoothStep(p.y() - fy), tz = SmoothStep(p.z() - fz);
  float c[2][2][2];
  for (int dz = 0; dz < 2; ++dz) {
    for (int dy = 0; dy < 2; ++dy) {
      for (int dx = 0; dx < 2; ++dx) c[dz][dy][dx] = HashUnit(ix + dx, iy + dy, iz + dz, seed);
    }
  }
  auto lerp = [](float a, float b, float t) { return a + (b - a) * t; };
  const float x00 = lerp(c[0][0][0], c[0][0][1], tx), x01 = lerp(c[0][1][0], c[0][1][1], tx);
  const float x10 = lerp(c[1][0][0], c[1][0][1], tx), x11 = lerp(c[1][1][0], c[1][1][1], tx);
  return lerp(lerp(x00, x01, ty), lerp(x10, x11, ty), tz);
}

float Fbm(const Eigen::Vector3f& p, int octaves, std::uint32_t seed) {
  float sum = 0.0f, amplitude = 1.0f, norm = 0.0f;
  Eigen::Vector3f q = p;
  for (int i = 0; i < octaves; ++i) {
    sum += amplitude * ValueNoise(q, seed + static_cast<std::uint32_t>(i) * 7919u);
    norm += amplitude;
    amplitude *= 0.5f;
    q *= 2.0f;
  }
  return sum / norm;
}

std::string MaterialKindName(MaterialKind kind) {
  switch (kind) {
    case MaterialKind::kPaint:
      return "paint";
    case MaterialKind::kWallpaper:
      return "wallpaper";
    case MaterialKind::kBrick:
      return "brick";
    case MaterialKind::kWoodFloor:
      return "wood_floor";
    case MaterialKind::kTiles:
      return "tiles";
    case MaterialKind::kCarpet:
      return "carpet";
    case MaterialKind::kWood:
      return "wood";
    case MaterialKind::kFabric:
      return "fabric";
    case MaterialKind::kCardboard:
      return "cardboard";
    case MaterialKind::kPoster:
      return "poster";
    case MaterialKind::kMetal:
      return "metal";
  }
  return "unknown";
}

Eigen::Vector3f EvaluateAlbedo(const Material& m, const Eigen::Vector3f& p,
                               const Eigen::Vector3f& n) {
  const Eigen::Vector3f base = ToVec(m.base), accent = ToVec(m.accent);
  const float s = std::max(m.scale_m, 1e-3f);
  const Eigen::Vector2f uv = FaceCoords(p, n) / s;
  const std::uint32_t seed = m.seed;
  Eigen::Vector3f c = base;
  switch (m.kind) {
    case MaterialKind::kPaint: {
      // Very faint large-scale variation: a low-texture surface.
      const float f = Fbm(p / 0.7f, 2, seed);
      c = base * (0.97f + 0.06f * f);
      break;
    }
    case MaterialKind::kWallpaper: {
      const float stripe = Fract(uv.x()) < 0.5f ? 1.0f : 0.0f;
      const Eigen::Vector2f cell(Fract(uv.x() * 2.0f) - 0.5f, Fract(uv.y() * 2.0f) - 0.5f);
      const float motif = cell.norm() < 0.22f ? 1.0f : 0.0f;
      const float f = Fbm(p / 0.05f, 3, seed);
      const float t = std::clamp(0.25f * stripe + 0.6f * motif, 0.0f, 1.0f);
      c = (base * (1.0f - t) + accent * t) * (0.85f + 0.3f * f);
      break;
    }
    case MaterialKind::kBrick: {
      const float brick_w = 2.0f;  // bricks are two scale units wide, one high
      const float row = std::floor(uv.y());
      const float x = uv.x() / brick_w + (static_cast<int>(row) % 2 != 0 ? 0.5f : 0.0f);
      const float col = std::floor(x);
      const bool mortar = Fract(uv.y()) < 0.1f || Fract(x) < 0.05f;
      if (mortar) {
        c = Eigen::Vector3f(0.75f, 0.73f, 0.7f) * (0.8f + 0.3f * Fbm(p / 0.01f, 2, seed));
      } else {
        const float tone = HashUnit(static_cast<int>(col), static_cast<int>(row), 0, seed);
        c = (base * (1.0f - tone) + accent * tone) * (0.8f + 0.35f * Fbm(p / 0.02f, 3, seed + 1));
      }
      break;
    }
    case MaterialKind::kWoodFloor: {
      const float plank = std::floor(uv.x());
      const float along = uv.y() * s / 1.2f + HashUnit(static_cast<int>(plank), 0, 0, seed);
      const float board = std::floor(along);
      const bool gap = Fract(uv.x()) < 0.03f || Fract(along) < 0.004f;
      const float tone = HashUnit(static_cast<int>(plank), static_cast<int>(board), 1, seed);
      const float grain =
          0.5f + 0.5f * std::sin(uv.x() * 40.0f + 6.0f * Fbm(p / 0.1f, 3, seed + 2));
      c = (base * (1.0f - 0.5f * tone) + accent * 0.5f * tone) * (0.8f + 0.25f * grain);
      if (gap) c *= 0.45f;
      break;
    }
    case MaterialKind::kTiles: {
      const bool grout = Fract(uv.x()) < 0.05f || Fract(uv.y()) < 0.05f;
      const float tone = HashUnit(static_cast<int>(std::floor(uv.x())),
                                  static_cast<int>(std::floor(uv.y())), 2, seed);
      if (grout) {
        c = Eigen::Vector3f(0.55f, 0.55f, 0.52f);
      } else {
        const float speck = Fbm(p / 0.008f, 2, seed) > 0.7f ? 0.8f : 1.0f;
        c = (base * (0.85f + 0.3f * tone)) * speck;
      }
      break;
    }
    case MaterialKind::kCarpet: {
      const float f = Fbm(p / 0.006f, 3, seed), g = Fbm(p / 0.15f, 3, seed + 3);
      c = (base * (1.0f - 0.4f * g) + accent * 0.4f * g) * (0.75f + 0.5f * f);
      break;
    }
    case MaterialKind::kWood: {
      const float ring = Fract(6.0f * Fbm(p / 0.25f, 3, seed) + uv.y() * 3.0f);
      const float fine = Fbm(p / 0.01f, 2, seed + 4);
      c = (base * (1.0f - 0.5f * ring) + accent * 0.5f * ring) * (0.85f + 0.25f * fine);
      break;
    }
    case MaterialKind::kFabric: {
      const float weave = 0.5f + 0.25f * (std::sin(uv.x() * 60.0f) + std::sin(uv.y() * 60.0f));
      const float f = Fbm(p / 0.08f, 3, seed);
      const bool pattern = Fract(uv.x() + 0.5f * std::floor(uv.y())) < 0.15f;
      c = (pattern ? accent : base) * (0.8f + 0.15f * weave + 0.2f * f);
      break;
    }
    case MaterialKind::kCardboard: {
      const float f = Fbm(p / 0.03f, 3, seed);
      const bool tape = std::abs(Fract(uv.x()) - 0.5f) < 0.06f;
      c = (tape ? accent : base) * (0.85f + 0.3f * f);
      break;
    }
    case MaterialKind::kPoster: {
      const int bx = static_cast<int>(std::floor(uv.x() * 3.0f)),
                by = static_cast<int>(std::floor(uv.y() * 3.0f));
      const float h = HashUnit(bx, by, 3, seed);
      const Eigen::Vector3f block(HashUnit(bx, by, 4, seed), HashUnit(bx, by, 5, seed),
                                  HashUnit(bx, by, 6, seed));
      const float f = Fbm(p / 0.02f, 4, seed);
      c = (h < 0.5f ? block : base * (1.0f - f) + accent * f) * (0.75f + 0.4f * f);
      break;
    }
    case MaterialKind::kMetal: {
      const float f = Fbm(Eigen::Vector3f(p.x() / 0.2f, p.y() / 0.002f, p.z() / 0.2f), 2, seed);
      c = base * (0.85f + 0.2f * f);
      break;
    }
  }
  return c.cwiseMax(0.0f).cwiseMin(1.0f);
}

}  // namespace hybridmap::sim
