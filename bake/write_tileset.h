// Stage "write_tileset": tileset.json, 3D Tiles 1.1. The root transform is the ENU -> ECEF
// matrix of the tileset frame; tile content is glTF y-up, which 3D Tiles turns z-up, so a tile
// vertex goes glTF -> ENU -> ECEF exactly (no projection approximation anywhere). Our own
// metadata goes in extras.clearroute (schemas/tileset-extras.schema.json).
#pragma once

#include "bake.h"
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
  std::array<double, 3> minEnu{}, maxEnu{};  ///< decoded bounds, ENU metres
  std::int64_t filledVertices = 0;           ///< owned vertices that were filled
  std::int64_t terrainLandmarks = 0;
  std::uint64_t bytes = 0;         ///< size of the GLB file
  std::string sha256;              ///< of the GLB file's bytes, lower-case hex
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
  std::vector<TileRecord> tiles;  ///< sorted by address (y, then x)
  BakeReport report;
  std::string bakeParametersJson;  ///< the "bake" object, as made by bakeParameters()
  std::optional<InputRecord> routingGraph;  ///< path relative to tileset.json, when roads were baked
  std::int64_t routingGraphEdges = 0;
};

/// The settings that shape the output, as JSON text. It feeds the bake id and the extras, so
/// options that do not change a byte of output (threads, --resume, --out) are left out.
std::string bakeParameters(const BakeSettings& settings, const GridPlan& plan);

/// The tileset.json text. Pure (deterministic for equal content).
std::string makeTilesetJson(const TilesetContent& content);

}  // namespace clearroute::bake
