// clearroute runtime: the tileset description (tileset.json, 3D Tiles 1.1) and our extras.
// The JSON Schema of the extras is schemas/tileset-extras.schema.json.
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
  TileBox box{};    ///< 3D Tiles oriented box in the ENU frame (metres); plausible (TilesetLimits)
  // Integrity of the tile file (content.extras.clearroute, schemas/tile-format.md "Integrity").
  // Tilesets baked before these were recorded leave them empty (and 0): they still load.
  std::string bakeId;       ///< the bake_id the tile must carry; empty: TilesetInfo::bakeId
  std::string sha256;       ///< lower-case hex SHA-256 of the file's bytes; empty: not recorded
  std::uint64_t bytes = 0;  ///< size of the file, bytes; 0: not recorded
};

/// What parseTileset accepts. The defaults are documented limits of the runtime, far above any
/// bake (Andorra: depth 1, 64 nodes, 60 KB; a 10,000 x 10,000-cell DEM: 1,522 nodes).
struct TilesetLimits {
  std::size_t maxBytes = std::size_t{256} << 20;  ///< tileset.json size, bytes (also TileStream's fetch limit)
  int maxDepth = 64;                              ///< levels of the tile tree below the root (the root is level 0)
  std::size_t maxTiles = 1'000'000;  ///< nodes of the tile tree, and tiles of the grid (tiles[0] * tiles[1])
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
  LocalFrame frame;                      ///< the ENU frame tile positions are stored in
  std::array<double, 16> rootTransform{};  ///< ENU -> ECEF, column-major
  std::string crsWkt;                    ///< the projected CRS of the bake grid
  std::string crsName;                   ///< for example "EPSG:32631"
  std::string bakeId;                    ///< extras.clearroute.bake_id: the bake every tile comes from
  double gridSpacingM = 0;               ///< grid step in the CRS, metres
  int tileCells = 0;                     ///< cells per tile side
  std::array<double, 2> gridOriginM{};   ///< CRS easting/northing of grid vertex (0, 0)
  std::array<int, 2> gridVertices{};     ///< vertices along east and north
  std::array<int, 2> tileCount{};        ///< tiles along east and north
  /// The bake's sampled view directions (unit ENU vectors along which a camera looks): bit k of a
  /// terrain landmark's view mask (tile.h) is direction k. Empty for tilesets baked without them.
  std::vector<std::array<double, 3>> viewDirections;
  std::vector<TilesetTile> tiles;  ///< content tiles in document order, each address once
  /// `tiles` by address and plan position; parseTileset builds it. Code that builds or changes
  /// `tiles` itself calls indexTiles() afterwards.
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
/// then decodeTile() within the entry's box, then its address and bake_id (the entry's, or else
/// `tilesetBakeId`; empty: not checked). Errors do not name the tile: callers do.
CLEARROUTE_FORMAT_EXPORT Result<TileMesh> decodeTilesetTile(std::span<const std::uint8_t> bytes,
                                                            const TilesetTile& entry, const std::string& tilesetBakeId);

}  // namespace clearroute
