#pragma once
/// Procedural solid textures for the synthetic rooms: deterministic hash noise and a few
/// materials (painted walls, wallpaper, brick, wooden floors, tiles, carpet, wood, fabric,
/// cardboard, posters), evaluated at a world point (metres) on a face with a given normal.
/// Everything here is a pure function of its arguments (no state, thread-safe).

#include <Eigen/Core>
#include <cstdint>
#include <string>

#include "hybridmap/core/image.h"

namespace hybridmap::sim {

/// A well-mixed 32-bit hash of three integers and a seed.
std::uint32_t Hash3(std::int32_t x, std::int32_t y, std::int32_t z, std::uint32_t seed);
/// A hash mapped to [0, 1).
float HashUnit(std::int32_t x, std::int32_t y, std::int32_t z, std::uint32_t seed);
/// Smooth value noise in [0, 1] at `p` (lattice spacing 1).
float ValueNoise(const Eigen::Vector3f& p, std::uint32_t seed);
/// Fractal sum of `octaves` value-noise octaves (each at twice the frequency, half the
/// amplitude), normalised to [0, 1].
float Fbm(const Eigen::Vector3f& p, int octaves, std::uint32_t seed);

enum class MaterialKind {
  kPaint,      // nearly uniform (a low-texture area, as real rooms have)
  kWallpaper,  // stripes and a repeated motif
  kBrick,      // bricks with mortar
  kWoodFloor,  // planks with grain
  kTiles,      // square tiles with grout and speckle
  kCarpet,     // fine noise
  kWood,       // furniture wood grain
  kFabric,     // woven fabric (sofa)
  kCardboard,  // boxes
  kPoster,     // coloured blocks and noise (pictures on walls)
  kMetal,      // brushed grey
};

std::string MaterialKindName(MaterialKind kind);

/// One surface material: a kind, two colours and a seed for its pattern.
struct Material {
  MaterialKind kind = MaterialKind::kPaint;
  Rgb8 base{200, 200, 200};
  Rgb8 accent{120, 120, 120};
  /// Pattern size in metres (plank width, brick height, tile side, stripe width...).
  float scale_m = 0.2f;
  std::uint32_t seed = 0;
};

/// Albedo (linear 0..1 per channel, RGB) of `material` at world point `p_world` on a face whose
/// normal is `normal_world` (unit; picks the face's 2D pattern axes).
Eigen::Vector3f EvaluateAlbedo(const Material& material, const Eigen::Vector3f& p_world,
                               const Eigen::Vector3f& normal_world);

}  // namespace hybridmap::sim
