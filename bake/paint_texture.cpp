#include "paint_texture.h"

#include "bake_error.h"

#include <OpenImageIO/filesystem.h>
#include <OpenImageIO/imageio.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <numbers>

namespace clearroute::bake {
namespace {

// Hypsometric palette: height (m) and colour. Greens of the valleys, the browns of the alpine
// meadows and scree, rock grey and the snow white of the highest summits.
struct Stop {
  double heightM;
  std::array<double, 3> rgb;
};
constexpr std::array<Stop, 7> kPalette = {{
    {0.0, {86, 130, 74}},
    {800.0, {110, 150, 84}},
    {1300.0, {150, 170, 100}},
    {1800.0, {190, 178, 124}},
    {2300.0, {168, 140, 108}},
    {2700.0, {176, 170, 164}},
    {3100.0, {246, 246, 246}},
}};

std::array<double, 3> tint(double h) {
  if (h <= kPalette.front().heightM) return kPalette.front().rgb;
  for (std::size_t k = 1; k < kPalette.size(); ++k)
    if (h < kPalette[k].heightM) {
      const double t = (h - kPalette[k - 1].heightM) / (kPalette[k].heightM - kPalette[k - 1].heightM);
      std::array<double, 3> c{};
      for (int a = 0; a < 3; ++a) c[a] = kPalette[k - 1].rgb[a] * (1 - t) + kPalette[k].rgb[a] * t;
      return c;
    }
  return kPalette.back().rgb;
}

}  // namespace

std::vector<std::uint8_t> paintTexture(std::span<const double> heightsM, std::span<const double> normalsEnu,
                                       int width, int height, const TextureStyle& style) {
  const double az = style.sunAzimuthDeg * std::numbers::pi / 180.0;
  const double el = style.sunElevationDeg * std::numbers::pi / 180.0;
  // Direction towards the sun in ENU (azimuth clockwise from north).
  const double sun[3] = {std::sin(az) * std::cos(el), std::cos(az) * std::cos(el), std::sin(el)};
  std::vector<std::uint8_t> rgb(static_cast<std::size_t>(width) * static_cast<std::size_t>(height) * 3);
  for (int row = 0; row < height; ++row)
    for (int col = 0; col < width; ++col) {
      const std::size_t v = static_cast<std::size_t>(height - 1 - row) * width + col;  // row 0 = north
      const double* n = normalsEnu.data() + v * 3;
      const double lambert = std::max(0.0, n[0] * sun[0] + n[1] * sun[1] + n[2] * sun[2]);
      // Normalised so that flat ground keeps its palette colour.
      const double shade = (style.ambient + (1 - style.ambient) * lambert) /
                           (style.ambient + (1 - style.ambient) * sun[2]);
      const auto c = tint(heightsM[v]);
      std::uint8_t* out = rgb.data() + (static_cast<std::size_t>(row) * width + col) * 3;
      for (int a = 0; a < 3; ++a) out[a] = static_cast<std::uint8_t>(std::clamp(std::lround(c[a] * shade), 0L, 255L));
    }
  return rgb;
}

std::vector<std::uint8_t> encodePng(std::span<const std::uint8_t> rgb, int width, int height) {
  std::vector<unsigned char> bytes;
  OIIO::Filesystem::IOVecOutput proxy(bytes);
  auto out = OIIO::ImageOutput::create("png");
  if (!out) throw BakeError(ExitCode::Internal, "paint_texture", "", "OpenImageIO has no PNG writer");
  OIIO::ImageSpec spec(width, height, 3, OIIO::TypeDesc::UINT8);
  // zlib level 1: a third faster than the default 6 for 2 % larger textures.
  spec.attribute("png:compressionLevel", 1);
  void* proxyPtr = &proxy;
  spec.attribute("oiio:ioproxy", OIIO::TypeDesc::PTR, &proxyPtr);
  if (!out->open("tile.png", spec) || !out->write_image(OIIO::TypeDesc::UINT8, rgb.data()) || !out->close())
    throw BakeError(ExitCode::Internal, "paint_texture", "", "PNG encoding failed: " + out->geterror());
  return {bytes.begin(), bytes.end()};
}

}  // namespace clearroute::bake
