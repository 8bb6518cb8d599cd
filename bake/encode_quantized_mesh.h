// Stage helper "encode_quantized_mesh": one triangle mesh as a GLB of one node and one primitive
// with KHR_mesh_quantization positions (16-bit normalised integers over the mesh's bounding box,
// the node's matrix undoing the quantisation) and EXT_meshopt_compression on every bufferView
// (meshoptimizer's vertex, index and index-sequence codecs), plus CESIUM_tile_edges. This is what
// CesiumJS 1.140's Cesium3DTilesTerrainProvider decodes: it reads quantised positions only
// through meshopt (without it, it takes POSITION as 32-bit floats whatever the accessor says),
// and it reads the node's matrix as the whole transform. Each compressed bufferView keeps its
// uncompressed data in the same buffer as the extension's fallback, so the file is also a plain
// glTF that any reader (and the Khronos validator) can check. docs/design/cesium-terrain.md.
// Pure; thread-safe.
#pragma once

#include <clearroute/geodesy.h>

#include <array>
#include <cstdint>
#include <span>
#include <string>
#include <vector>

namespace clearroute::bake {

struct QuantizedMeshInput {
  /// xyz per vertex, metres, in a Cartesian frame with z up (any: the matrix below places it).
  std::span<const double> positions;
  std::span<const std::uint32_t> indices;  ///< three per triangle, counter-clockwise seen from above
  /// CESIUM_tile_edges left, bottom, right, top: vertex indices, in the order the reader wants.
  std::array<std::span<const std::uint32_t>, 4> edges;
  ColumnMajor4 frameToEcef{};  ///< the positions' frame to ECEF (z up, metres)
  /// One step for all three axes (a cube): for boxes of thousands of kilometres, whose
  /// per-axis scales fail the Khronos validator's TRS decomposition check.
  bool uniformScale = false;
  std::string extrasJson = "{}";  ///< asset.extras, a JSON object
};

struct QuantizedGlb {
  std::vector<std::uint8_t> glb;
  /// Largest distance between an input position and its decoded (quantised) point, metres.
  double maxQuantizationErrorM = 0;
};

/// Throws BakeError(Internal) on a mesh it cannot encode (no vertex, an index out of range, a
/// meshopt failure).
QuantizedGlb encodeQuantizedMesh(const QuantizedMeshInput& mesh);

}  // namespace clearroute::bake
