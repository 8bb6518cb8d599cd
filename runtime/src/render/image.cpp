// PNG decoding (tile textures, held in memory) and writing (frames) with libpng (image.h).
//
// libpng reports errors by longjmp to a setjmp point. C++ objects must not be skipped by that jump,
// so every libpng call that can fail runs in a small helper whose frame holds nothing with a
// destructor (readHeader, readRows, writeRows); the C++ buffers live in their callers. No message
// is printed: errors come back in the Result (or as false) like everywhere in the runtime.
#include <clearroute/image.h>

#include <png.h>

#include <csetjmp>
#include <cstdio>
#include <cstring>
#include <string>
#include <vector>

namespace clearroute {
namespace {

// What the error callback leaves for the caller: libpng's message (a C string it owns only
// during the callback, so it is copied).
struct PngError {
  char message[160] = "";
};

void onError(png_structp png, png_const_charp message) {
  auto* e = static_cast<PngError*>(png_get_error_ptr(png));
  std::snprintf(e->message, sizeof e->message, "%s", message != nullptr ? message : "unknown error");
  png_longjmp(png, 1);
}

void onWarning(png_structp, png_const_charp) {}

// The PNG bytes being decoded, read front to back by libpng.
struct MemoryReader {
  const std::uint8_t* data = nullptr;
  std::size_t size = 0, offset = 0;
};

void readFromMemory(png_structp png, png_bytep out, png_size_t n) {
  auto* r = static_cast<MemoryReader*>(png_get_io_ptr(png));
  if (n > r->size - r->offset) png_error(png, "truncated");
  std::memcpy(out, r->data + r->offset, n);
  r->offset += n;
}

// Reads the header and sets the transforms that turn any PNG into 8-bit RGB: palette to RGB, grey
// below 8 bits expanded, 16-bit samples scaled (rounded) to 8, alpha stripped, grey repeated.
// No gamma correction: the stored values are the pixels, as the bake wrote them.
bool readHeader(png_structp png, png_infop info, png_uint_32& width, png_uint_32& height) {
  if (setjmp(png_jmpbuf(png))) return false;
  png_read_info(png, info);
  width = png_get_image_width(png, info);
  height = png_get_image_height(png, info);
  const int colorType = png_get_color_type(png, info);
  const int depth = png_get_bit_depth(png, info);
  if (colorType == PNG_COLOR_TYPE_PALETTE) png_set_palette_to_rgb(png);
  if (colorType == PNG_COLOR_TYPE_GRAY && depth < 8) png_set_expand_gray_1_2_4_to_8(png);
  if (depth == 16) png_set_scale_16(png);
  if ((colorType & PNG_COLOR_MASK_ALPHA) != 0) png_set_strip_alpha(png);
  if (colorType == PNG_COLOR_TYPE_GRAY || colorType == PNG_COLOR_TYPE_GRAY_ALPHA) png_set_gray_to_rgb(png);
  png_set_interlace_handling(png);
  png_read_update_info(png, info);
  return png_get_rowbytes(png, info) == static_cast<png_size_t>(width) * 3;
}

bool readRows(png_structp png, png_infop info, png_bytepp rows) {
  if (setjmp(png_jmpbuf(png))) return false;
  png_read_image(png, rows);
  png_read_end(png, info);
  return true;
}

bool writeRows(png_structp png, png_infop info, std::FILE* file, int width, int height, png_bytepp rows) {
  if (setjmp(png_jmpbuf(png))) return false;
  png_init_io(png, file);
  png_set_IHDR(png, info, static_cast<png_uint_32>(width), static_cast<png_uint_32>(height), 8, PNG_COLOR_TYPE_RGB,
               PNG_INTERLACE_NONE, PNG_COMPRESSION_TYPE_DEFAULT, PNG_FILTER_TYPE_DEFAULT);
  // zlib level 1: a drive writes a frame every 100 ms of simulated time; level 6 took about
  // three times as long per 640 x 480 frame, for files a little smaller.
  png_set_compression_level(png, 1);
  png_write_info(png, info);
  png_write_image(png, rows);
  png_write_end(png, info);
  return true;
}

}  // namespace

Result<Image> decodePng(std::span<const std::uint8_t> bytes) {
  if (bytes.size() < 8 || png_sig_cmp(bytes.data(), 0, 8) != 0)
    return Result<Image>::failure(bytes.empty() ? "PNG: no bytes" : "PNG: not a PNG (bad signature)");
  PngError error;
  png_structp png = png_create_read_struct(PNG_LIBPNG_VER_STRING, &error, onError, onWarning);
  png_infop info = png != nullptr ? png_create_info_struct(png) : nullptr;
  if (info == nullptr) {
    png_destroy_read_struct(&png, nullptr, nullptr);
    return Result<Image>::failure("PNG: out of memory");
  }
  MemoryReader reader{bytes.data(), bytes.size(), 0};
  png_set_read_fn(png, &reader, readFromMemory);
  png_set_user_limits(png, kMaxImageSidePx, kMaxImageSidePx);

  Result<Image> result;
  png_uint_32 width = 0, height = 0;
  if (!readHeader(png, info, width, height)) {
    result.errors.addError(std::string("PNG: cannot decode: ") + (error.message[0] != '\0' ? error.message : "bad header"));
  } else if (width == 0 || height == 0 || width > static_cast<png_uint_32>(kMaxImageSidePx) || height > static_cast<png_uint_32>(kMaxImageSidePx)) {
    result.errors.addError("PNG: bad size (sides 1 to " + std::to_string(kMaxImageSidePx) + ")");
  } else {
    Image image;
    image.width = static_cast<int>(width);
    image.height = static_cast<int>(height);
    image.rgb.resize(static_cast<std::size_t>(width) * height * 3);
    std::vector<png_bytep> rows(height);
    for (png_uint_32 y = 0; y < height; ++y) rows[y] = image.rgb.data() + static_cast<std::size_t>(y) * width * 3;
    if (readRows(png, info, rows.data()))
      result.value = std::move(image);
    else
      result.errors.addError(std::string("PNG: cannot read pixels: ") + error.message);
  }
  png_destroy_read_struct(&png, &info, nullptr);
  return result;
}

bool writePng(const std::string& path, const Image& image) {
  if (image.width <= 0 || image.height <= 0 ||
      image.rgb.size() != static_cast<std::size_t>(image.width) * static_cast<std::size_t>(image.height) * 3)
    return false;
  std::FILE* file = std::fopen(path.c_str(), "wb");
  if (file == nullptr) return false;
  PngError error;
  png_structp png = png_create_write_struct(PNG_LIBPNG_VER_STRING, &error, onError, onWarning);
  png_infop info = png != nullptr ? png_create_info_struct(png) : nullptr;
  std::vector<png_bytep> rows(static_cast<std::size_t>(image.height));
  for (std::size_t y = 0; y < rows.size(); ++y)
    rows[y] = const_cast<png_bytep>(image.rgb.data() + y * static_cast<std::size_t>(image.width) * 3);
  const bool ok = info != nullptr && writeRows(png, info, file, image.width, image.height, rows.data());
  png_destroy_write_struct(&png, &info);
  const bool closed = std::fclose(file) == 0;
  if (!ok || !closed) std::remove(path.c_str());
  return ok && closed;
}

}  // namespace clearroute
