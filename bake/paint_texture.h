// Stage "paint_texture": the tile's base-colour image, a height-tinted multi-tone palette
// modulated by a hillshade computed from the original (undeformed) geometry's normals. One texel
// per vertex, so both tiles of a border paint the same colour on it.
#pragma once

#include <cstdint>
#include <span>
#include <vector>

namespace clearroute::bake {

struct TextureStyle {
  double sunAzimuthDeg = 315.0;   ///< compass degrees the light comes from (north-west, the cartographic convention)
  double sunElevationDeg = 45.0;  ///< degrees above the horizon
  double ambient = 0.35;          ///< share of light a slope facing away from the sun still gets
};

/// RGB8 image, `width` x `height`, row 0 north. heights[v] and normals[3v..] are per vertex,
/// row-major from the south-west corner (vertex rows run northwards). Pure, thread-safe.
std::vector<std::uint8_t> paintTexture(std::span<const double> heightsM, std::span<const double> normalsEnu,
                                       int width, int height, const TextureStyle& style = {});

/// Encodes an RGB8 image as PNG bytes (OpenImageIO, deterministic output).
std::vector<std::uint8_t> encodePng(std::span<const std::uint8_t> rgb, int width, int height);

}  // namespace clearroute::bake
