// clearroute runtime: a tileset's tiles indexed by address and by plan position, so that a frame's
// lookups and culling cost what the view holds, not what the tileset holds (tile_cache.h's
// tilesAround and tilesAlong; measured in tests/bench/bench_cull.cpp).
//
// Positions are plan (east, north) metres in the tileset's ENU frame (geodesy.h). The index is a
// plain value built once from the tileset (tileset.h builds it in parseTileset); it is immutable
// afterwards, so it may be read from any thread. Never throws on data: rectangles that are not
// finite are left out of the plan grid (they can be near nothing).
#pragma once

#include <clearroute/format_export.h>
#include <clearroute/tile.h>

#include <array>
#include <cstdint>
#include <span>
#include <vector>

namespace clearroute {

/// An axis-aligned plan rectangle, ENU metres (e0 <= e1, n0 <= n1 when valid).
struct PlanRect {
  double e0 = 0, n0 = 0, e1 = 0, n1 = 0;
};

/// The plan rectangle enclosing an oriented box (its projection on east-north).
CLEARROUTE_FORMAT_EXPORT PlanRect planRectOfBox(const TileBox& box);

/// A tile whose rectangle covers more grid cells than this is kept in a short list that every
/// query visits, instead of being copied into each cell (plausible tilesets have none or few).
inline constexpr int kMaxCellsPerIndexedTile = 64;

/// Tiles by address (a dense table over the tile grid) and by plan position (a uniform grid of
/// cells about one tile wide, each listing the tiles whose rectangle overlaps it).
struct CLEARROUTE_FORMAT_EXPORT TileIndex {
  std::array<int, 2> firstTile{};        ///< address table origin (level 0 addresses)
  std::array<int, 2> tileCount{};        ///< address table size: x in [firstTile[0], firstTile[0] + tileCount[0])
  std::vector<std::int32_t> byAddress;   ///< (y - firstTile[1]) * tileCount[0] + x - firstTile[0] -> tile index, -1 for none
  std::vector<PlanRect> rects;           ///< per tile, in tileset order
  double originE = 0, originN = 0;       ///< south-west corner of cell (0, 0), ENU metres
  double cellM = 1;                      ///< cell side, metres
  int cellsE = 0, cellsN = 0;            ///< cells along east and north
  std::vector<std::uint32_t> cellStart;  ///< cellsE * cellsN + 1 offsets into cellTiles
  std::vector<std::uint32_t> cellTiles;  ///< tile indices, cell by cell (row-major, north rows last)
  std::vector<std::uint32_t> spanning;   ///< tiles over kMaxCellsPerIndexedTile cells

  /// The index (into the tiles it was built from) of the level-0 tile at `a`, or -1.
  [[nodiscard]] std::int32_t find(TileAddress a) const;

  /// Appends the indices of every tile whose rectangle may overlap `area`: those of the cells
  /// `area` touches plus the spanning tiles. An index may appear several times; callers test
  /// the rectangles exactly. An invalid (NaN or inverted) area appends nothing.
  void appendCandidates(const PlanRect& area, std::vector<std::uint32_t>& out) const;
};

/// Builds the index of level-0 tiles with these addresses and rectangles (same length), over an
/// address grid of `tileCount` tiles from `firstTile`. Addresses outside it, other levels and
/// later duplicates are left out of the address table. Cost: O(tiles) time and memory (at most kMaxCellsPerIndexedTile entries per
/// tile, and about four cells per tile).
CLEARROUTE_FORMAT_EXPORT TileIndex buildTileIndex(std::span<const TileAddress> addresses, std::span<const PlanRect> rects,
                                                  std::array<int, 2> firstTile, std::array<int, 2> tileCount);

}  // namespace clearroute
