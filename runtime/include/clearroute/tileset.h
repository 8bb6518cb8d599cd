// clearroute runtime: the tileset description (tileset.json, 3D Tiles 1.1) and our extras.
// The JSON Schema of the extras is schemas/tileset-extras.schema.json; the layout of the tile tree
// is in schemas/tile-format.md ("The tileset").
#pragma once

#include <clearroute/geodesy.h>
#include <clearroute/result.h>
#include <clearroute/tile.h>

#include <array>
#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

namespace clearroute {

/// One tile entry of the tileset.
struct TilesetTile {
  TileAddress address;
  std::string uri;               ///< relative to tileset.json
  /// Axis-aligned box of the tile's terrain in the tileset's ENU frame (TilesetInfo::frame),
  /// metres, as a 3D Tiles box (centre, then three half-axis vectors).
  std::array<double, 12> box{};
  /// The tile's own 3D Tiles box in its own frame, and that frame to ECEF (column-major): the
  /// tile's ENU frame for format 3, the tileset's for formats 1 and 2.
  std::array<double, 12> localBox{};
  std::array<double, 16> transform{};
  /// Largest vertical distance of the tile's surface from the full-detail terrain, metres
  /// (0 for level 0); 3D Tiles' geometricError.
  double geometricError = 0;
  std::int64_t triangles = 0;    ///< terrain triangles of the tile (0 when the tileset does not say)
  bool partial = false;          ///< on the bake's outer edge: not all of its area has data
};

/// What the runtime needs from tileset.json. Plain value.
struct TilesetInfo {
  int formatVersion = 0;
  LocalFrame frame;                      ///< the tileset's ENU frame (routing graph, default runtime frame)
  std::string crsWkt;                    ///< the projected CRS of the bake grid
  std::string crsName;                   ///< for example "EPSG:32631"
  double gridSpacingM = 0;               ///< level-0 grid step in the CRS, metres
  int tileCells = 0;                     ///< cells per tile side, every level
  /// CRS easting and northing of grid vertex (0, 0): the CRS origin for format 3 (global
  /// addresses), the bake's south-west vertex for formats 1 and 2. Level-0 vertex (i, j) is at
  /// gridOriginM + (i, j) * gridSpacingM; level-L vertex (i, j) is level-0 vertex (i, j) * 2^L.
  std::array<double, 2> gridOriginM{};
  /// Level-0 vertices that have terrain, inclusive {i0, j0, i1, j1}.
  std::array<int, 4> gridRange{};
  int levels = 1;                        ///< levels of the pyramid; level levels - 1 is one tile
  /// The bake's sampled view directions (unit ENU vectors along which a camera looks): bit k of a
  /// terrain landmark's view mask (tile.h) is direction k. Empty for tilesets baked without them.
  std::vector<std::array<double, 3>> viewDirections;
  std::vector<TilesetTile> tiles;        ///< level 0, full detail: the tiles with landmarks and roads
  std::vector<TilesetTile> coarseTiles;  ///< levels 1 and up of the pyramid (format 3)
};

/// Parses tileset.json text. Never throws; malformed input gives errors.
Result<TilesetInfo> parseTileset(std::string_view json);

/// The same tileset described in another ENU frame: `frame` replaced and every tile's `box`
/// recomputed in it (from localBox and transform). What a TileStream opened with its own frame
/// hands out, so that boxes and tiles agree. Pure.
TilesetInfo inFrame(const TilesetInfo& tileset, const LocalFrame& frame);

/// The vertices tile `a` covers in its level's indices, inclusive {i0, j0, i1, j1}: its nominal
/// square [x * tileCells, (x + 1) * tileCells] (and y likewise) clipped to the level's part of
/// gridRange. Empty (i1 < i0 or j1 < j0) when the tile has no terrain. Pure.
std::array<int, 4> tileGridRange(const TilesetInfo& tileset, TileAddress a);

/// gridRange in the vertex indices of `level`: the level-L vertices (multiples of 2^L of level
/// 0) inside it. Pure.
std::array<int, 4> levelGridRange(const TilesetInfo& tileset, int level);

}  // namespace clearroute
