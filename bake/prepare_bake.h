// Stage "prepare_bake": what every tile of a bake depends on, made the same way by every command
// that bakes (the single-process bake, `plan`, `tiles`, `merge`; bake_shard.h): the grid planned
// over the scanned DEM posts, the road network read, projected and clipped (and, when asked,
// draped, with its landmarks and each tile's share), and the bake's identity (inputs, settings,
// bake id). Every part is a pure function of the inputs and the settings, so separate processes,
// on separate machines, make the same bytes.
#pragma once

#include "bake.h"
#include "build_road_network.h"
#include "encode_tile.h"
#include "open_dem.h"
#include "plan_grid.h"
#include "write_tileset.h"

#include <optional>
#include <string>
#include <vector>

namespace clearroute::bake {

struct PreparedBake {
  BakeSettings settings;
  DemSource dem;
  DemStats stats;  ///< the posts under the baked tiles (open_dem.h), with their land bins
  GridPlan plan;
  int topLevel = 0;  ///< the pyramid's top level (topLevelOf)
  /// The road network; empty without --roads, when the road file cannot be used
  /// (report.roadsError) or when no road lies inside the DEM.
  std::optional<RoadNetwork> network;
  /// Each level-0 tile's roads and road landmarks, by tileSlot; empty overlays unless the roads
  /// were placed.
  std::vector<TileOverlay> overlays;
  std::vector<InputRecord> inputs;  ///< the DEMs, then the road file when its roads are baked
  std::string bakeParametersJson;   ///< bakeParameters()
  std::string bakeId;
  /// What every tile's fingerprint starts from: the tile format and bakeParametersJson
  /// (settingsFingerprint, fingerprint_tile.h).
  std::string settingsId;
  /// What the report and tileset.json say about the DEM and the roads: DEM statistics, warnings,
  /// the road read's statistics and the network's counts (the tiles' sums come later).
  BakeReport report;
};

/// GDAL's process-wide settings for a bake: drivers registered, a fixed block cache (unless the
/// user set GDAL_CACHEMAX), messages silenced (they reach the user through BakeError).
void setUpGdal();

/// Prepares the bake of `settings` over `dem` (checked and opened by the caller, who may lock
/// the output in between). `placeRoads`: also drape the roads, find their landmarks and cut them
/// into the tiles' overlays (the tiles need them; the plan does not). Throws BakeError.
PreparedBake prepareBake(const BakeSettings& settings, DemSource dem, bool placeRoads);

/// The level whose one tile holds every tile given: the smallest L with one ancestor (x >> L,
/// y >> L) for them all, capped by BakeSettings::levels.
int topLevelOf(const std::vector<TileAddress>& tiles, int levels);

}  // namespace clearroute::bake
