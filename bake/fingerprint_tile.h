// Stage "fingerprint_tile": each tile's fingerprint, a SHA-256 of exactly what the tile reads, so
// that a re-bake (--resume) after an edit of one DEM file or one road rewrites only the tiles the
// edit reaches, and every other tile stays byte-identical.
//  * A level-0 tile reads the bake's settings, its place in the grid, its DEM window with its
//    margin (filled heights and cell states) and its share of the roads (road pieces, road
//    landmarks and their links). Its terrain landmarks come from the window.
//  * A coarse tile reads the settings, its place, the pyramid's top level and its children's
//    terrain (their shares of its grid), never the roads (roads stay at level 0).
// The fingerprint is what the tile's GLB carries as its bake_id and what tileset.json records
// for it (schemas/tile-format.md); the tileset's own bake_id names the whole bake. Pure,
// thread-safe. Design: docs/design/bake-output.md, "Incremental re-bakes".
#pragma once

#include "encode_tile.h"
#include "sample_dem.h"

#include <clearroute/tile.h>

#include <span>
#include <string>

namespace clearroute::bake {

/// What every tile of a bake shares: the tile format and the bake parameters (bakeParameters in
/// write_tileset.h), the inputs excluded.
std::string settingsFingerprint(int formatVersion, const std::string& bakeParametersJson);

/// A level-0 tile's terrain: the settings, its address, whether it is partial, and its DEM
/// window (range, filled heights and states) after void filling.
std::string terrainFingerprint(const std::string& settings, TileAddress address, bool partial,
                               const VertexWindow& window);

/// The whole level-0 tile: its terrain and the road part of its overlay (road landmarks, their
/// links, road pieces; the terrain landmarks follow from the terrain).
std::string levelZeroFingerprint(const std::string& terrain, const TileOverlay& overlay);

/// A coarse tile: the settings, its address, the top level (which sets the levels whose errors
/// level 0 measures) and its children's fingerprints, in any order.
std::string coarseFingerprint(const std::string& settings, TileAddress address, int topLevel,
                              std::span<const std::string> children);

}  // namespace clearroute::bake
