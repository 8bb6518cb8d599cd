// Stage "write_cesium_terrain": the `--layout cesium-terrain` output, what CesiumJS 1.140's
// Cesium3DTilesTerrainProvider loads as globe terrain (docs/design/cesium-terrain.md):
//   tileset.json    3D Tiles 1.1: a root over the globe whose two children are the quadtree's
//                   roots (geographic_quadtree.h), each an implicit QUADTREE with region bounding
//                   volumes, and the metadata schema of the tiles' properties;
//   subtrees/R/L/X/Y.subtree   binary subtrees: tile, content and child-subtree availability
//                   (bitstreams) and a property table per subtree with, per available tile,
//                   TILE_MINIMUM_HEIGHT, TILE_MAXIMUM_HEIGHT (metres above the ellipsoid),
//                   TILE_BOUNDING_SPHERE (ECEF centre and radius, metres),
//                   TILE_HORIZON_OCCLUSION_POINT (ellipsoid-scaled ECEF; CesiumJS cannot read a
//                   noData VEC3, so every tile has one) and TILE_GEOMETRIC_ERROR (measured, metres);
//   tiles/R/L/X/Y.glb   one primitive per tile (encode_quantized_mesh.h).
// Every available tile has content, and every ancestor of an available tile is available (the
// provider upsamples a parent for an unavailable child and never looks below it). Files are
// written atomically, tileset.json last.
#pragma once

#include "cut_terrain.h"
#include "geographic_quadtree.h"

#include <array>
#include <cstdint>
#include <filesystem>
#include <map>
#include <string>
#include <vector>

namespace clearroute::bake {

/// What the subtree metadata says about one tile.
struct TerrainTileMetadata {
  double minimumHeightM = 0, maximumHeightM = 0;
  std::array<double, 4> boundingSphere{};         ///< ECEF centre x, y, z and radius, metres
  std::array<double, 3> horizonOcclusionPoint{};  ///< ellipsoid-scaled ECEF
  double geometricErrorM = 0;
};

/// A tile to write: its surface and its measured error.
struct TerrainTile {
  TerrainSurface surface;
  double geometricErrorM = 0;
};

/// The tile's metadata from its surface. CesiumJS's EllipsoidalOccluder algorithm for the
/// horizon occlusion point (directed at the bounding sphere's centre; a far point along it for
/// tiles too wide for that construction, write_cesium_terrain.cpp). Pure.
TerrainTileMetadata terrainTileMetadata(const TerrainSurface& surface, double geometricErrorM);

/// The bytes of a binary subtree (3D Tiles 1.1 implicit tiling, "subt" version 1) holding the
/// availability of `tiles` within `subtreeLevels` levels below `root`, child subtrees at level
/// root.level + subtreeLevels, and each available tile's metadata row (rows in bit order).
/// `tiles` may hold tiles outside the subtree: they are ignored. Pure.
std::vector<std::uint8_t> makeSubtree(GeoTile root, int subtreeLevels,
                                      const std::map<GeoTile, TerrainTileMetadata>& tiles);

/// Levels per subtree for a quadtree of `availableLevels` levels: at most two subtrees deep.
int subtreeLevelsFor(int availableLevels);

struct TerrainWriteReport {
  int tiles = 0, subtrees = 0;
  std::map<int, int> tilesByLevel;
  std::map<int, double> geometricErrorByLevel;     ///< the largest measured, metres
  std::map<int, double> quantizationErrorByLevel;  ///< the largest position error, metres
  std::uint64_t bytes = 0;
};

/// Writes every tile, subtree and tileset.json under `outDir` (tileset.json last).
/// `extrasJson` is the tileset's extras.clearroute object. Throws BakeError(OutputUnwritable).
TerrainWriteReport writeCesiumTerrain(const std::filesystem::path& outDir, const std::map<GeoTile, TerrainTile>& tiles,
                                      int availableLevels, const std::string& extrasJson);

}  // namespace clearroute::bake
