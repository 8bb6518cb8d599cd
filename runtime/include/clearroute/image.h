// clearroute runtime: 8-bit RGB images and their PNG codec (libpng): tile textures decoded from
// the tiles' embedded PNG bytes, frames written for inspection.
// Thread-safety: pure functions (writePng writes only its file). Errors: decodePng returns them,
// writePng returns false; neither throws, also on hostile bytes.
#pragma once

#include <clearroute/render_export.h>
#include <clearroute/result.h>

#include <array>
#include <cstdint>
#include <span>
#include <string>
#include <vector>

namespace clearroute {

using Rgb8 = std::array<std::uint8_t, 3>;

/// An 8-bit RGB image, rows top to bottom, 3 bytes per pixel. Valid when
/// rgb.size() == width * height * 3; functions treat anything else as "no image".
struct Image {
  int width = 0, height = 0;
  std::vector<std::uint8_t> rgb;
};

/// Largest image side decodePng accepts, pixels (a tile texture is 256 or 512).
inline constexpr int kMaxImageSidePx = 8192;

/// Decodes PNG bytes (any bit depth, grey, grey + alpha, palette, RGB or RGBA; 16-bit samples
/// rounded to 8 bits, alpha dropped, grey repeated in the three channels) to RGB8. Errors: no
/// bytes, not a PNG, a corrupt or truncated stream, a side of 0 or above kMaxImageSidePx. Never
/// throws.
CLEARROUTE_RENDER_EXPORT Result<Image> decodePng(std::span<const std::uint8_t> png);

/// Writes an RGB8 image as a PNG file (8-bit RGB, zlib level 1: a drive writes a frame every
/// 100 ms of simulated time). False (and nothing thrown) on failure: an invalid image, a file
/// that cannot be written.
CLEARROUTE_RENDER_EXPORT bool writePng(const std::string& path, const Image& image);

}  // namespace clearroute
