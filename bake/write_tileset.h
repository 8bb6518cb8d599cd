// Stage "write_tileset": tileset.json, 3D Tiles 1.1. Every tile carries its own transform, the
// ENU -> ECEF matrix of its frame (plan_grid.h, TileLattice), written relative to its parent's as
// 3D Tiles nests them; the tile's glTF root node turns its ECEF-offset positions into that ENU
// frame (y up), which 3D Tiles turns z-up, so a vertex lands on its ECEF point (no projection
// approximation anywhere). The tree is the level-of-detail pyramid, refine REPLACE (a
// content-less root over the level-0 tiles when there is no pyramid). Our own metadata goes in
// extras.clearroute (schemas/tileset-extras.schema.json, schemas/tile-format.md).
#pragma once

#include "bake.h"
#include "encode_tile.h"
#include "open_dem.h"
#include "plan_grid.h"

#include <clearroute/tile.h>

#include <array>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

namespace clearroute::bake {

struct TileRecord {
  TileAddress address;
  Ecef origin;                      ///< the tile's lattice origin (TileLattice::origin)
  TileBounds bounds;                ///< decoded bounds in the tile's ENU frame, metres
  double geometricErrorM = 0;       ///< largest vertical distance from the level-0 surface
  std::int64_t triangles = 0;       ///< terrain triangles (skirts not counted)
  bool partial = false;             ///< reads beyond the data range (plan_grid.h)
  std::int64_t filledVertices = 0;  ///< owned vertices that were filled
  std::int64_t terrainLandmarks = 0;
  std::uint64_t bytes = 0;         ///< size of the GLB file
  std::string sha256;              ///< of the GLB file's bytes, lower-case hex
  /// What the tile read (fingerprint_tile.h): its GLB's bake_id, and tileset.json's for it.
  std::string fingerprint;
  std::uint64_t decodedBytes = 0;  ///< what the runtime's cache counts for it (tileByteSize)
};

struct InputRecord {
  std::string path;
  std::uint64_t bytes = 0;
  std::string sha256;
};

/// Everything tileset.json states, gathered by the driver.
struct TilesetContent {
  const GridPlan* plan = nullptr;
  const DemSource* dem = nullptr;
  const BakeSettings* settings = nullptr;
  std::string bakeId;
  std::vector<InputRecord> inputs;
  std::vector<TileRecord> tiles;  ///< every level, level 0 first, each level sorted by address (y, then x)
  BakeReport report;
  std::string bakeParametersJson;  ///< the "bake" object, as made by bakeParameters()
  std::optional<InputRecord> routingGraph;  ///< path relative to tileset.json, when roads were baked
  std::int64_t routingGraphEdges = 0;
};

/// The settings that shape the tiles, as JSON text. It feeds the bake id and the extras, so
/// options that do not change a byte of any tile (threads, --resume, --out, --bbox, which only
/// selects tiles, and how --crs was asked for) are left out.
std::string bakeParameters(const BakeSettings& settings, const GridPlan& plan);

/// The road and terrain landmark options as JSON objects (text), as bakeParameters states them
/// and a bake plan records them (plan_shards.h). Pure.
std::string roadLandmarkParametersJson(const RoadLandmarkOptions& options);
std::string terrainLandmarkParametersJson(const SilhouetteOptions& options);

/// The tileset.json text. Pure (deterministic for equal content).
std::string makeTilesetJson(const TilesetContent& content);

}  // namespace clearroute::bake
