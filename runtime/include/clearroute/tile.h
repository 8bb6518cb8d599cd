// clearroute runtime: one baked terrain tile, decoded.
//
// Tile format (version kTileFormatVersion; full spec in schemas/tile-format.md): one GLB per
// tile with a single triangle primitive compressed with KHR_draco_mesh_compression (POSITION,
// NORMAL, TEXCOORD_0, indices) and an embedded PNG base-colour texture. glTF positions are in the
// tileset's ENU frame (see geodesy.h) in glTF's y-up convention: glTF (x, y, z) = (east, up,
// -north). decodeTile converts them back to ENU (z up), which is what the runtime works in.
#pragma once

#include <clearroute/result.h>

#include <cstdint>
#include <span>
#include <string>
#include <vector>

namespace clearroute {

/// Version of the tile format this code writes. Readers accept every version up to this one.
inline constexpr int kTileFormatVersion = 1;

/// A tile's place in the tileset's tile grid: x counts eastwards, y northwards, from 0.
struct TileAddress {
  int x = 0;
  int y = 0;
  friend bool operator==(const TileAddress&, const TileAddress&) = default;
};

/// "x_y", the file stem used for a tile ("tiles/3_4.glb").
std::string tileName(TileAddress a);

/// A decoded terrain tile. Plain value; not synchronised.
struct TileMesh {
  TileAddress address;
  int formatVersion = 0;
  std::vector<float> positions;      ///< xyz per vertex, ENU metres (z up)
  std::vector<float> normals;        ///< xyz per vertex, unit, ENU
  std::vector<float> texcoords;      ///< uv per vertex, glTF convention (v down the image)
  std::vector<std::uint32_t> indices;  ///< three per triangle, counter-clockwise seen from above
  std::vector<std::uint8_t> texturePng;  ///< the embedded base-colour image, PNG bytes
  std::string bakeId;                ///< identifies the bake settings and inputs that made it

  [[nodiscard]] std::size_t vertexCount() const { return positions.size() / 3; }
  [[nodiscard]] std::size_t triangleCount() const { return indices.size() / 3; }
};

/// Decodes a tile GLB. Never throws; bad bytes give errors. Thread-safe (no shared state).
Result<TileMesh> decodeTile(std::span<const std::uint8_t> glb);

}  // namespace clearroute
