// Stage "encode_tile": Draco-compress the tile mesh and wrap it, with its texture, in a GLB
// (schemas/tile-format.md). Positions are quantised on the tileset-wide grid of GridPlan, so a
// border vertex decodes to the same floats in both of its tiles.
#pragma once

#include "build_mesh.h"
#include "plan_grid.h"

#include <clearroute/tile.h>

#include <array>
#include <cstdint>
#include <span>
#include <string>
#include <vector>

namespace clearroute::bake {

struct TileEncoding {
  int normalBits = 12;
  /// Only format 1 tiles quantised TEXCOORD_0 in Draco; format 2 writes it as a 16-bit plain
  /// accessor and ignores this (the tileset still records the setting).
  int texcoordBits = 12;
  /// 0 (smallest) .. 10 (fastest). Measured on Andorra: 7 is 25 % faster than 5 at the same size;
  /// 9 and 10 switch off prediction schemes and grow tiles by 25 %.
  int dracoEncodingSpeed = 7;
};

/// What a tile records about itself, so that --resume can rebuild the tileset from the tiles.
struct TileMetadata {
  TileAddress address;
  std::string bakeId;
  std::int64_t filledVertices = 0;  ///< vertices of this tile whose height was interpolated into a void
};

/// Everything a tile carries besides its terrain mesh, positions in ENU metres (runtime tile.h
/// types, so the writer and the reader share one definition).
struct TileOverlay {
  std::vector<TerrainLandmarkPoint> terrainLandmarks;
  std::vector<RoadLandmarkPoint> roadLandmarks;
  std::vector<std::array<std::uint32_t, 2>> landmarkLinks;
  std::vector<TileRoad> roads;
};

struct EncodedTile {
  std::vector<std::uint8_t> glb;
  std::array<double, 3> minEnu{}, maxEnu{};  ///< bounds of the decoded positions, ENU metres
  std::size_t vertices = 0, triangles = 0;
};

/// Builds the tile's GLB. Throws BakeError(Internal) if Draco fails.
EncodedTile encodeTile(const TileGeometry& geometry, std::span<const std::uint8_t> png, const Quantization& q,
                       const TileEncoding& encoding, const TileMetadata& meta, const TileOverlay& overlay = {});

}  // namespace clearroute::bake
