// clearroute runtime: the tileset description (tileset.json, 3D Tiles 1.1) and our extras.
// The JSON Schema of the extras is schemas/tileset-extras.schema.json.
#pragma once

#include <clearroute/format_export.h>
#include <clearroute/geodesy.h>
#include <clearroute/result.h>
#include <clearroute/tile.h>

#include <array>
#include <string>
#include <string_view>
#include <vector>

namespace clearroute {

/// One tile entry of the tileset.
struct TilesetTile {
  TileAddress address;
  std::string uri;             ///< relative to tileset.json
  std::array<double, 12> box{};  ///< 3D Tiles oriented box in the ENU frame (metres)
};

/// What the runtime needs from tileset.json. Plain value.
struct TilesetInfo {
  int formatVersion = 0;
  LocalFrame frame;                      ///< the ENU frame tile positions are stored in
  std::array<double, 16> rootTransform{};  ///< ENU -> ECEF, column-major
  std::string crsWkt;                    ///< the projected CRS of the bake grid
  std::string crsName;                   ///< for example "EPSG:32631"
  double gridSpacingM = 0;               ///< grid step in the CRS, metres
  int tileCells = 0;                     ///< cells per tile side
  std::array<double, 2> gridOriginM{};   ///< CRS easting/northing of grid vertex (0, 0)
  std::array<int, 2> gridVertices{};     ///< vertices along east and north
  std::array<int, 2> tileCount{};        ///< tiles along east and north
  /// The bake's sampled view directions (unit ENU vectors along which a camera looks): bit k of a
  /// terrain landmark's view mask (tile.h) is direction k. Empty for tilesets baked without them.
  std::vector<std::array<double, 3>> viewDirections;
  std::vector<TilesetTile> tiles;
};

/// Parses tileset.json text. Never throws; malformed input gives errors.
CLEARROUTE_FORMAT_EXPORT Result<TilesetInfo> parseTileset(std::string_view json);

}  // namespace clearroute
