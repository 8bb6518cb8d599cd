// Stage "build_pyramid": the coarser levels of the tile pyramid. Level L + 1 covers 2 x 2 tiles of
// level L at half their resolution, up to the level whose one tile covers every baked tile
// (schemas/tile-format.md, "The pyramid"; docs/design/lod.md for the choices and measurements).
//
// Every tile hands its parent a patch: its own grid points with even indices (which are the
// parent's grid points there), moved onto the parent's lattice, their normals, its texture
// filtered to the parent's resolution, and a bound of the error the parent's regular grid makes
// against level 0 over the tile. The parent assembles its regular grid from its children's
// patches, simplifies it within a stated vertical error (simplify_mesh.h), and hands a patch up in
// turn. The grid of level L is therefore a subsample of level 0 (its points are level-0 vertices,
// re-rounded on the coarser lattice), each a pure function of its place, so neighbouring tiles of
// a level share their border points to the bit.
//
// Errors (vertical, metres, along the tile's ENU up), measured: each level-0 tile measures, on
// every one of its vertices, how far the regular grid of every coarser level (up to level 8,
// whose cells still nest in level-0 tiles of 256 cells) lies from it, and the coarse tiles take
// the largest of their descendants'. Above level 8 a grid's error is its children's plus the
// largest distance of their grid points from it (plus the re-rounding on the coarser lattice). A
// tile's geometric error is its grid's plus what simplification added, measured on the grid's
// points (the triangle inequality; test_bake_andorra checks it against level 0).
#pragma once

#include "build_mesh.h"
#include "plan_grid.h"
#include "simplify_mesh.h"

#include <cstdint>
#include <span>
#include <string>
#include <vector>

namespace clearroute::bake {

/// One level's regular grid over a tile (or a child's share of it): points row-major from the
/// south-west corner of `range` (the level's vertex indices).
struct LevelGrid {
  TileAddress address;
  VertexRange range;
  Ecef origin;                     ///< the lattice origin the positions are offsets from
  std::vector<float> positions;    ///< 3 per point, ECEF-axis offsets from origin, on the lattice
  std::vector<float> normals;      ///< 3 per point, unit, ECEF axes
  std::vector<std::uint8_t> rgb;   ///< the texture: range.width() x range.height() RGB8, row 0 north
  std::vector<std::uint8_t> valid;  ///< 1 per point: the point has terrain
  double gridErrorM = 0;           ///< measured vertical distance of this grid from level 0 (see above)
  /// levelErrorsM[L]: the same for the regular grid of level L over this grid's area, for the
  /// levels above this one that level 0 measured (0 where not measured).
  std::vector<double> levelErrorsM;
  bool partial = false;            ///< not every point of the tile's range has terrain, or a child is partial
  /// The terrain fingerprint of the tile this grid or share was made from (fingerprint_tile.h);
  /// a coarse tile's fingerprint is made of its children's.
  std::string fingerprint;
  [[nodiscard]] std::size_t index(int i, int j) const {
    return static_cast<std::size_t>(j - range.j0) * static_cast<std::size_t>(range.width()) +
           static_cast<std::size_t>(i - range.i0);
  }
};

/// Levels up to this one have their grid errors measured on level 0's vertices.
inline constexpr int kMeasuredLevels = 8;

/// A level-0 tile's grid, from its mesh (whose vertices are its regular grid) and texture, with
/// the errors of the coarser levels' grids up to `topLevel` measured on it.
LevelGrid levelZeroGrid(const TileGeometry& geometry, std::span<const std::uint8_t> rgb, const TileLattice& lattice,
                        TileAddress address, bool partial, int topLevel);

/// The share of `parent`'s grid that `child` (one of its four children) holds, on the parent's
/// lattice, with its error. Pure.
LevelGrid makePatch(const LevelGrid& child, TileAddress parent, const TileLattice& parentLattice);

/// `parent`'s regular grid assembled from its children's patches (missing points invalid; the
/// tile is partial when a point is missing or a patch is partial). Pure.
LevelGrid assembleGrid(const GridPlan& plan, TileAddress parent, const TileLattice& lattice,
                       std::span<const LevelGrid> patches);

/// The regular triangles of a grid over its valid points (two per cell, counter-clockwise seen
/// from above, split as build_mesh splits cells), and the GridMesh view of it. Pure.
std::vector<std::uint32_t> gridTriangles(const LevelGrid& grid);
GridMesh gridMeshOf(const LevelGrid& grid, std::span<const std::uint32_t> triangles, const LocalFrame& enu);

/// A coarse tile: the grid's simplified mesh, compacted to the points it uses, in grid order.
struct CoarseTile {
  TileGeometry geometry;     ///< positions, normals, texcoords, indices (heightM and normalEnu empty)
  double geometricErrorM = 0;  ///< grid error plus the simplification's measured error
};

/// Simplifies `grid` with `method` within `maxErrorM` (metres, vertical) and compacts it. Pure.
CoarseTile simplifyLevel(const LevelGrid& grid, const LocalFrame& enu, SimplifyMethod method, double maxErrorM);

/// The level-0 tiles' ancestor at `level`: (x >> level, y >> level).
TileAddress ancestor(TileAddress tile, int level);

}  // namespace clearroute::bake
