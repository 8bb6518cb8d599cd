// `clearroute-bake inspect DIR [--json]`: per-tile and total counts of a baked tileset, read
// through the runtime's tile reader (the same code a head unit uses).
#pragma once

#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

namespace clearroute::bake {

struct TileCounts {
  std::string name;  ///< "x_y", or "total"
  std::uint64_t bytes = 0;
  std::uint64_t vertices = 0, triangles = 0;
  std::uint64_t terrainLandmarks = 0;
  std::uint64_t roadLandmarks[5] = {0, 0, 0, 0, 0};  ///< owned, by RoadLandmarkKind
  std::uint64_t landmarkLinks = 0;
  double roadLengthM = 0;  ///< 3D length of the road pieces stored in the tile
  std::string error;       ///< why the tile could not be read (counts are then zero)
};

struct InspectReport {
  std::vector<TileCounts> tiles;
  TileCounts total;
  std::uint64_t routingGraphBytes = 0;
  std::int64_t routingGraphNodes = 0, routingGraphEdges = 0;
  int unreadableTiles = 0;
};

/// Reads every tile of DIR/tileset.json. Throws BakeError(InputMissing) when there is no
/// readable tileset; tiles that fail to decode are reported in their TileCounts::error.
InspectReport inspectTileset(const std::filesystem::path& dir);

/// The report as an aligned text table, or as JSON.
std::string formatInspectText(const InspectReport& report);
std::string formatInspectJson(const InspectReport& report);

}  // namespace clearroute::bake
