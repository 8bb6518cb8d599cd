// clearroute runtime: the tileset description (tileset.json, 3D Tiles 1.1) and our extras.
// The JSON Schema of the extras is schemas/tileset-extras.schema.json; the layout of the tile tree
// is in schemas/tile-format.md ("The tileset").
//
// tileset.json is untrusted data: parseTileset walks the tile tree iteratively (no recursion),
// caps its depth, node count and size (TilesetLimits), and refuses implausible numbers (a
// non-finite or absurdly large bounding box would make every tile wanted every frame). The limits
// and their reasons: docs/design/untrusted-input.md.
#pragma once

#include <clearroute/format_export.h>
#include <clearroute/geodesy.h>
#include <clearroute/result.h>
#include <clearroute/tile.h>
#include <clearroute/tile_index.h>

#include <array>
#include <cstdint>
#include <span>
#include <string>
#include <string_view>
#include <vector>

namespace clearroute {

/// One tile entry of the tileset.
struct TilesetTile {
  TileAddress address;
  std::string uri;  ///< relative to tileset.json
  /// Axis-aligned box of the tile's terrain in the tileset's ENU frame (TilesetInfo::frame),
  /// metres, as a 3D Tiles box (centre, then three half-axis vectors); plausible (TilesetLimits).
  TileBox box{};
  /// The tile's own 3D Tiles box in its own frame, and that frame to ECEF (column-major): the
  /// tile's ENU frame for format 4, the tileset's for formats 1 to 3.
  TileBox localBox{};
  std::array<double, 16> transform{};
  /// Largest vertical distance of the tile's surface from the full-detail terrain, metres
  /// (0 for level 0); 3D Tiles' geometricError.
  double geometricError = 0;
  std::int64_t triangles = 0;  ///< terrain triangles of the tile (0 when the tileset does not say)
  bool partial = false;        ///< on the bake's outer edge: not all of its area has data
  // Integrity of the tile file (content.extras.clearroute, schemas/tile-format.md "Integrity").
  // Tilesets baked before these were recorded leave them empty (and 0): they still load.
  std::string bakeId;       ///< the bake_id the tile must carry; empty: TilesetInfo::bakeId
  std::string sha256;       ///< lower-case hex SHA-256 of the file's bytes; empty: not recorded
  std::uint64_t bytes = 0;  ///< size of the file, bytes; 0: not recorded
};

/// What parseTileset accepts. The defaults are documented limits of the runtime, far above any
/// bake (Andorra: depth 7, 104 nodes, 90 KB; a 10,000 x 10,000-cell DEM: about 2,000 nodes).
struct TilesetLimits {
  std::size_t maxBytes = std::size_t{256} << 20;  ///< tileset.json size, bytes (also TileStream's fetch limit)
  int maxDepth = 64;                              ///< levels of the tile tree below the root (the root is level 0)
  std::size_t maxTiles = 1'000'000;  ///< nodes of the tile tree, and tiles of the grid (tileCount[0] * tileCount[1])
  /// A bounding box half-axis longer than this (metres) is implausible: 1,000 km, several times
  /// the largest region a bake in one projected CRS covers.
  double maxHalfAxisM = 1.0e6;
  /// A bounding box centre farther than this (metres) from the ENU frame origin (the grid centre)
  /// is implausible.
  double maxCentreDistanceM = 1.0e6;
};

/// What the runtime needs from tileset.json. Plain value.
struct TilesetInfo {
  int formatVersion = 0;
  LocalFrame frame;                      ///< the tileset's ENU frame (routing graph, default runtime frame)
  std::string crsWkt;                    ///< the projected CRS of the bake grid
  std::string crsName;                   ///< for example "EPSG:32631"
  std::string bakeId;                    ///< extras.clearroute.bake_id: the bake every tile comes from
  double gridSpacingM = 0;               ///< level-0 grid step in the CRS, metres
  int tileCells = 0;                     ///< cells per tile side, every level
  /// CRS easting and northing of grid vertex (0, 0): the CRS origin for format 4 (global
  /// addresses), the bake's south-west vertex for formats 1 to 3. Level-0 vertex (i, j) is at
  /// gridOriginM + (i, j) * gridSpacingM; level-L vertex (i, j) is level-0 vertex (i, j) * 2^L.
  std::array<double, 2> gridOriginM{};
  /// Level-0 vertices that have terrain, inclusive {i0, j0, i1, j1}.
  std::array<int, 4> gridRange{};
  /// Level-0 tiles the grid range touches: addresses x in [firstTile[0], firstTile[0] +
  /// tileCount[0]) and y likewise (firstTile is {0, 0} for formats 1 to 3).
  std::array<int, 2> firstTile{};
  std::array<int, 2> tileCount{};
  int levels = 1;                        ///< levels of the pyramid; level levels - 1 is one tile
  /// The bake's sampled view directions (unit ENU vectors along which a camera looks): bit k of a
  /// terrain landmark's view mask (tile.h) is direction k. Empty for tilesets baked without them.
  std::vector<std::array<double, 3>> viewDirections;
  /// Level 0, full detail: the tiles with landmarks and roads, in document order, each address once.
  std::vector<TilesetTile> tiles;
  std::vector<TilesetTile> coarseTiles;  ///< levels 1 and up of the pyramid (format 4)
  /// `tiles` by address and plan position; parseTileset (and inFrame) build it. Code that builds
  /// or changes `tiles` itself calls indexTiles() afterwards.
  TileIndex index;
};

/// Parses tileset.json text. Never throws; malformed or implausible input gives errors (one
/// line each, naming the tile where there is one; callers prefix the file name).
CLEARROUTE_FORMAT_EXPORT Result<TilesetInfo> parseTileset(std::string_view json, const TilesetLimits& limits = {});

/// Tile file size limit when the tileset records no sizes, bytes (a 257 x 257 Andorra tile: 0.9 MB).
inline constexpr std::size_t kDefaultMaxTileBytes = std::size_t{32} << 20;

/// The largest tile file worth fetching, bytes: twice the largest size the tileset records, or
/// kDefaultMaxTileBytes when it records none (tilesets baked before sizes were recorded).
CLEARROUTE_FORMAT_EXPORT std::size_t maxTileFileBytes(const TilesetInfo& tileset);

/// (Re)builds `tileset.index` from `tileset.tiles` and `tileset.tileCount`.
CLEARROUTE_FORMAT_EXPORT void indexTiles(TilesetInfo& tileset);

/// The one check of a tile file against its tileset entry, used by TileStream and by
/// `clearroute-bake inspect`: its size and SHA-256 against the entry's record (when recorded),
/// then decodeTile() within the entry's box (localBox in its transform's frame), then its address and bake_id (the entry's, or else
/// `tilesetBakeId`; empty: not checked). Errors do not name the tile: callers do.
/// `workspace`, when given, is decodeTile's (tile.h): buffers reused from tile to tile.
CLEARROUTE_FORMAT_EXPORT Result<TileMesh> decodeTilesetTile(std::span<const std::uint8_t> bytes,
                                                            const TilesetTile& entry, const std::string& tilesetBakeId,
                                                            TileDecodeWorkspace* workspace = nullptr);

/// The same tileset described in another ENU frame: `frame` replaced and every tile's `box`
/// recomputed in it (from localBox and transform). What a TileStream opened with its own frame
/// hands out, so that boxes and tiles agree. Pure.
CLEARROUTE_FORMAT_EXPORT TilesetInfo inFrame(const TilesetInfo& tileset, const LocalFrame& frame);

/// The vertices tile `a` covers in its level's indices, inclusive {i0, j0, i1, j1}: its nominal
/// square [x * tileCells, (x + 1) * tileCells] (and y likewise) clipped to the level's part of
/// gridRange. Empty (i1 < i0 or j1 < j0) when the tile has no terrain, one row or
/// column (i1 == i0 or j1 == j0) when it has no cell of it (the bake writes no such tile). Pure.
CLEARROUTE_FORMAT_EXPORT std::array<int, 4> tileGridRange(const TilesetInfo& tileset, TileAddress a);

/// gridRange in the vertex indices of `level`: the level-L vertices (multiples of 2^L of level
/// 0) inside it. Pure.
CLEARROUTE_FORMAT_EXPORT std::array<int, 4> levelGridRange(const TilesetInfo& tileset, int level);

}  // namespace clearroute
