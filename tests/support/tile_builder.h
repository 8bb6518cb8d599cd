// Crafted tiles and tilesets for the readers' tests and the fuzzers' seeds. Tiles: a GLB in the
// tile format (schemas/tile-format.md) whose Draco positions and normals are raw floats (no
// quantisation), so any value, NaN, infinities and 1e30 included, reaches decodeTile exactly as
// written.
#pragma once

#include <clearroute/tile.h>

#include <array>
#include <cstdint>
#include <string>
#include <vector>

namespace clearroute::test {

/// The format crafted tiles and tilesets are written in: 3, the last whose positions are plain
/// ENU of the tileset's frame (format 4's ECEF offsets are tested on real bakes).
inline constexpr int kCraftedFormatVersion = 3;

struct CraftedTile {
  TileAddress address;
  int formatVersion = kCraftedFormatVersion;  ///< 1: TEXCOORD_0 inside the Draco data (raw floats too)
  std::string bakeId = std::string(64, 'a');
  std::vector<float> positions;                        ///< ENU metres, 3 per vertex
  bool positionsAsBytes = false;                       ///< POSITION as Draco UINT8 values (not a glTF position type)
  std::vector<float> normals;                          ///< 3 per vertex
  std::vector<float> texcoords;                        ///< 2 per vertex, in [0, 1] for format 2
  std::vector<std::uint32_t> indices;                  ///< 3 per triangle
  std::vector<std::array<float, 3>> terrainLandmarks;  ///< ENU positions; a terrain_landmarks node when not empty
};

/// An n x n grid of vertices `spacingM` apart around (e, n) at height `heightM`, normals up.
CraftedTile flatGridTile(int n, double spacingM, double e, double north, double heightM);

/// The tile as GLB bytes.
std::vector<std::uint8_t> craftTileGlb(const CraftedTile& tile);

/// The smallest tileset.json parseTileset accepts: a tilesX x tilesY grid of tiles (100 m x 100 m
/// unless given) around the frame origin, every tile a child of the root (uris tiles/X_Y.glb, no
/// integrity records).
std::string minimalTilesetJson(int tilesX, int tilesY, double tileEastM = 100, double tileNorthM = 100);

/// minimalTilesetJson(1, 1) with tile 0_0 nested `levels` deep below the root (one child each).
std::string nestedTilesetJson(int levels);

}  // namespace clearroute::test
