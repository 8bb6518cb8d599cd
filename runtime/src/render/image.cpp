// PNG decoding (tile textures, held in memory) and writing (debug frames) via OpenImageIO.
// Decoding reads through an in-memory ioproxy so textures never touch the file system.
#include <clearroute/image.h>

#include <OpenImageIO/filesystem.h>
#include <OpenImageIO/imageio.h>

#include <exception>
#include <string>
#include <utility>
#include <vector>

namespace clearroute {

Result<Image> decodePng(std::span<const std::uint8_t> png) {
  // OIIO may throw (std::bad_alloc, fmt errors) on hostile input; the runtime never throws.
  try {
    if (png.empty()) return Result<Image>::failure("PNG: no bytes");
    OIIO::Filesystem::IOMemReader proxy(png.data(), png.size());
    auto in = OIIO::ImageInput::open("texture.png", nullptr, &proxy);
    if (!in) return Result<Image>::failure("PNG: cannot decode: " + OIIO::geterror());
    const OIIO::ImageSpec& spec = in->spec();
    if (spec.width <= 0 || spec.height <= 0 || spec.nchannels <= 0 || spec.width > kMaxImageSidePx || spec.height > kMaxImageSidePx)
      return Result<Image>::failure("PNG: bad size (sides 1 to kMaxImageSidePx)");
    const int channels = spec.nchannels;
    std::vector<std::uint8_t> all(static_cast<std::size_t>(spec.width) * static_cast<std::size_t>(spec.height) *
                                  static_cast<std::size_t>(channels));
    if (!in->read_image(0, 0, 0, channels, OIIO::TypeDesc::UINT8, all.data()))
      return Result<Image>::failure("PNG: cannot read pixels: " + in->geterror());
    in->close();
    Image img;
    img.width = spec.width;
    img.height = spec.height;
    const std::size_t n = static_cast<std::size_t>(img.width) * static_cast<std::size_t>(img.height);
    img.rgb.resize(n * 3);
    const std::size_t c = static_cast<std::size_t>(channels);
    for (std::size_t i = 0; i < n; ++i)
      for (std::size_t k = 0; k < 3; ++k)
        // Grey (+alpha) images repeat their one colour channel.
        img.rgb[i * 3 + k] = all[i * c + (c >= 3 ? k : 0)];
    Result<Image> r;
    r.value = std::move(img);
    return r;
  } catch (const std::exception& e) {
    return Result<Image>::failure(std::string("PNG: ") + e.what());
  }
}

bool writePng(const std::string& path, const Image& image) {
  try {
    if (image.width <= 0 || image.height <= 0 ||
        image.rgb.size() != static_cast<std::size_t>(image.width) * static_cast<std::size_t>(image.height) * 3)
      return false;
    auto out = OIIO::ImageOutput::create(path);
    if (!out) return false;
    OIIO::ImageSpec spec(image.width, image.height, 3, OIIO::TypeDesc::UINT8);
    // zlib level 1: a drive writes a frame every 100 ms of simulated time; the default level 6
    // took ~50 ms per 640 x 480 frame, level 1 a third of that for slightly larger files.
    spec.attribute("png:compressionLevel", 1);
    if (!out->open(path, spec)) return false;
    const bool ok = out->write_image(OIIO::TypeDesc::UINT8, image.rgb.data());
    return out->close() && ok;
  } catch (const std::exception&) {
    return false;
  }
}

}  // namespace clearroute
