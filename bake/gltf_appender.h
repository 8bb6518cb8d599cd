// Appends glTF bufferViews, accessors, materials and nodes to a GLB under construction: the JSON
// document and its binary chunk (buffer 0). Used by encode_tile (the overlay primitives, the
// plain texture coordinates, CESIUM_tile_edges) and encode_meshopt (compressed views, whose
// uncompressed layout lives in a fallback buffer without data). Not thread-safe: one per GLB.
#pragma once

#include <nlohmann/json.hpp>

#include <array>
#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

namespace clearroute::bake {

/// glTF componentType and bufferView target codes.
inline constexpr int kGltfFloat = 5126, kGltfUint32 = 5125, kGltfUint16 = 5123, kGltfInt16 = 5122, kGltfUint8 = 5121,
                     kGltfInt8 = 5120;
inline constexpr int kGltfArrayBuffer = 34962, kGltfElementArrayBuffer = 34963;

/// The tile's two scenes (schemas/tile-format.md, "What viewers draw"): the default one, which
/// viewers show (terrain and roads), and the landmarks, data for the runtime.
inline constexpr std::size_t kViewScene = 0, kDataScene = 1;

class GltfAppender {
 public:
  /// `doc` receives "bufferViews", "accessors", "materials", "meshes" and "nodes" entries; `bin`
  /// is buffer 0, the GLB's binary chunk.
  GltfAppender(nlohmann::json& doc, std::vector<std::uint8_t>& bin) : doc_(doc), bin_(bin) {}

  /// Appends `bytes` to buffer 0 at the next 8-byte boundary (fits every component type) and
  /// returns their offset.
  std::size_t append(const void* data, std::size_t bytes);

  /// A bufferView over newly appended bytes of buffer 0; target 0: none (a Draco bitstream, an
  /// image, CESIUM_tile_edges' indices).
  int view(const void* data, std::size_t bytes, int target);
  int rawView(const void* data, std::size_t bytes) { return view(data, bytes, 0); }

  /// A bufferView of `byteLength` bytes in the fallback buffer (index kFallbackBuffer, which holds
  /// no data: see encode_meshopt.h), with `extensions` as its "extensions" object. byteStride 0:
  /// none; target 0: none.
  int fallbackView(std::size_t byteLength, std::size_t byteStride, int target, nlohmann::json extensions);
  /// Bytes of the fallback buffer the views so far need.
  [[nodiscard]] std::size_t fallbackBytes() const { return fallbackBytes_; }
  static constexpr int kFallbackBuffer = 1;

  /// The document under construction (to add properties to what the calls above made).
  nlohmann::json& document() { return doc_; }

  int accessor(int viewIndex, int componentType, std::size_t count, const char* type);

  /// Points in the tile's frame (ECEF offsets), with the min/max POSITION requires.
  int positions(const std::vector<std::array<float, 3>>& points);
  /// 64-bit values as four little-endian 16-bit limbs (a VEC4 of UNSIGNED_SHORT), since glTF
  /// vertex attributes have no 64-bit (or 32-bit integer) component type.
  int limbs64(const std::vector<std::uint64_t>& values);
  /// The limbs limbs64 stores, four per value.
  static std::vector<std::uint16_t> toLimbs(const std::vector<std::uint64_t>& values);
  int bytes4(const std::vector<std::array<std::uint8_t, 4>>& values);
  int indices(const std::vector<std::uint32_t>& values);
  int unlitMaterial(const std::string& name, std::array<double, 3> rgb);
  /// A node with one mesh of one primitive in `scene` (kViewScene or kDataScene), raised by
  /// `liftM` metres along the tile's up when that is not 0. Its parent is the scene's root, whose
  /// matrix turns the tile's frame upright: node 0 for the view scene, for the data scene a second
  /// root with the same matrix, made on first use.
  void node(const std::string& name, nlohmann::json primitive, std::size_t scene, double liftM = 0);

 private:
  nlohmann::json& doc_;
  std::vector<std::uint8_t>& bin_;
  std::size_t fallbackBytes_ = 0;
};

}  // namespace clearroute::bake
