// A small analytic bake shared by the tile stream, tileset reader and HTTP tests: a tilted plane
// with a 600 m hill in UTM 31N, widthPx x heightPx pixels of 30 m from (west, north), baked at
// 50 m with tileCells-cell tiles on one thread (the defaults: 3.6 x 3.0 km from (380,000 m,
// 4,703,000 m), 5 x 4 tiles of 16 cells).
#pragma once

#include "bake.h"

#include <clearroute/tileset.h>

#include <filesystem>
#include <vector>

namespace clearroute::test {

/// Writes dir/dem.tif and returns the settings that bake it into dir/out (no progress output).
bake::BakeSettings smallRegionSettings(const std::filesystem::path& dir, int tileCells = 16, int widthPx = 120,
                                       int heightPx = 100, double west = 380000, double north = 4703000);

/// Bakes smallRegionSettings(dir, ...) and returns dir/out; expects every tile written.
std::filesystem::path bakeSmallRegion(const std::filesystem::path& dir, int tileCells = 16, int widthPx = 120,
                                      int heightPx = 100, double west = 380000, double north = 4703000);

/// The level-0 tile `dx` tiles east and `dy` north of the default small region's south-west tile,
/// for tiles of `tileCells` cells (addresses count from the CRS origin: tile-format.md).
TileAddress smallRegionTile(int dx, int dy, int tileCells = 16);

/// Every tile's address, in tileset order.
std::vector<TileAddress> tileAddresses(const TilesetInfo& tileset);

}  // namespace clearroute::test
