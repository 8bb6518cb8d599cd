// The WGS84 geographic double-headed quadtree of CesiumJS's Cesium3DTilesTerrainProvider: two
// roots of 180 x 180 degrees (root 0 west of the prime meridian, root 1 east of it), each tile
// quartered per level, addressed as 3D Tiles 1.1 implicit tiling addresses them (x eastward,
// y NORTHWARD from the root's south-west corner), and the subtree availability bit order
// (Morton order within each level of a subtree). CesiumJS's own GeographicTilingScheme counts
// y southward over both roots; cesiumTileXY converts. docs/design/cesium-terrain.md.
// Degrees throughout. Pure functions; thread-safe.
#pragma once

#include <array>
#include <cstdint>
#include <string>

namespace clearroute::bake {

/// A tile of the quadtree: root 0 or 1, level >= 0, 0 <= x, y < 2^level within its root.
struct GeoTile {
  int root = 0, level = 0, x = 0, y = 0;
  friend bool operator==(const GeoTile&, const GeoTile&) = default;
  friend auto operator<=>(const GeoTile&, const GeoTile&) = default;
};

/// A longitude/latitude rectangle, degrees (west < east, south < north).
struct LonLatRect {
  double west = 0, south = 0, east = 0, north = 0;
};

/// Deepest level the addressing supports (2^30 tiles per root side).
inline constexpr int kMaxGeoLevel = 30;

/// The tile's rectangle, exact in binary floating point (a power-of-two fraction of 180 degrees).
LonLatRect tileRectangle(GeoTile tile);

/// The tile of `level` holding (lonDeg, latDeg); points on a shared edge go to the east / north
/// tile, except on the east and north edges of the world.
GeoTile tileAt(int level, double lonDeg, double latDeg);

GeoTile parentTile(GeoTile tile);
/// Child k of 4: k = 0 south-west, 1 south-east, 2 north-west, 3 north-east.
GeoTile childTile(GeoTile tile, int k);
/// Whether `ancestor` is `tile` or one of its ancestors.
bool isAncestorOrSelf(GeoTile ancestor, GeoTile tile);

/// CesiumJS GeographicTilingScheme coordinates (x over both roots, y southward from the north).
std::array<int, 2> cesiumTileXY(GeoTile tile);

/// Interleaves x (even bits) and y (odd bits): the 3D Tiles Morton index of a quadtree tile.
std::uint64_t mortonIndex(std::uint32_t x, std::uint32_t y);

/// Tiles in a full quadtree of `levels` levels: (4^levels - 1) / 3.
std::uint64_t quadtreeTileCount(int levels);

/// Bit of `tile` in the tile-availability bitstream of the subtree rooted at `subtreeRoot`
/// (which must be an ancestor or the tile itself, within the subtree's levels).
std::uint64_t subtreeTileBit(GeoTile subtreeRoot, GeoTile tile);

/// Bit of the child subtree rooted at `childRoot` (subtreeLevels below `subtreeRoot`) in the
/// child-subtree-availability bitstream of `subtreeRoot`: its Morton index at that level.
std::uint64_t childSubtreeBit(GeoTile subtreeRoot, GeoTile childRoot);

/// The level whose tiles are about as tall as `targetM` metres north-south: the smallest level
/// whose tile height is at most targetM (WGS84 mean meridian degree, 111.1 km).
int levelForTileHeight(double targetM);

/// "root/level/x/y" for messages.
std::string geoTileName(GeoTile tile);

}  // namespace clearroute::bake
