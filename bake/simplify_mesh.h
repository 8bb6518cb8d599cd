// Stage "simplify_mesh": a coarse level's regular grid (build_pyramid.h) thinned to the triangles
// it needs within a stated maximum vertical error, border vertices locked so that neighbouring
// tiles of a level still share their borders exactly. Three methods, compared by measured error
// per byte in docs/design/lod.md (which records why meshoptimizer is the default):
//  - meshoptimizer's simplifier (meshopt_simplify, meshopt_SimplifyLockBorder; Garland and
//    Heckbert 1997 quadrics, edge collapses to existing vertices);
//  - OpenMesh's decimater with its quadric module (Garland and Heckbert 1997), border vertices
//    locked, collapses whose (area-weighted) quadric error passes the bound refused;
//  - grid decimation: the regular grid as it is (no simplification).
// Both simplifiers bound a 3D quadric distance; they are asked for a quarter of the stated error,
// the vertical error is then measured on the grid points (maxVerticalError) and the bound halved
// until it holds (simplify_mesh.cpp).
#pragma once

#include <array>
#include <cstdint>
#include <span>
#include <vector>

namespace clearroute::bake {

enum class SimplifyMethod {
  Meshopt,   ///< meshoptimizer's simplifier (default)
  OpenMesh,  ///< OpenMesh decimater, quadric module
  Grid,      ///< no simplification: the level's regular grid
};

/// A level's grid: width x height points, row-major from the south-west, each with a position
/// (metres, any Cartesian frame: the tile's ECEF offsets) and a validity flag, and the regular
/// triangles over the valid points (two per cell, counter-clockwise seen from above).
struct GridMesh {
  int width = 0, height = 0;
  std::span<const float> positions;     ///< 3 per point
  std::span<const std::uint8_t> valid;  ///< 1 per point
  std::span<const std::uint32_t> indices;
  std::array<double, 3> up{0, 0, 1};    ///< unit vector of the vertical, in the positions' frame
};

/// Largest vertical distance (along `up`) between the grid's points and the surface of
/// `triangles` (indices of grid points) over them, interpolated on each triangle in grid
/// coordinates (the triangles are triangles of grid points); points no triangle covers are
/// skipped. Pure.
double maxVerticalError(const GridMesh& grid, std::span<const std::uint32_t> triangles);

/// simplifyGrid's triangles and their measured maxVerticalError (the check that accepted them).
struct SimplifiedGrid {
  std::vector<std::uint32_t> triangles;
  double maxVerticalErrorM = 0;  ///< maxVerticalError(grid, triangles), metres
};

/// The triangles of `grid` simplified by `method` so that maxVerticalError stays within
/// `maxErrorM` (metres): a subset of the grid's points, every vertex on the border of the valid
/// area kept. Deterministic. Pure (no I/O).
SimplifiedGrid simplifyGrid(const GridMesh& grid, SimplifyMethod method, double maxErrorM);

}  // namespace clearroute::bake
