// Stage "build_mesh": the tile's regular-grid triangle mesh (as in Takahashi et al. 2006, Sec. 3:
// the terrain is a height field triangulated on its regular grid), with vertex normals from the
// DEM neighbours across tile borders so that normals agree at seams.
//
// Positions are ECEF points on the tile's lattice (plan_grid.h, TileLattice), stored as offsets
// from its origin; normals are along the ECEF axes, computed from the ECEF points of the
// neighbours. Both are pure functions of the grid vertex, never of the tile that asks, so a border
// vertex gets the same bits in both of its tiles.
#pragma once

#include "plan_grid.h"
#include "sample_dem.h"

#include <clearroute/geodesy.h>

#include <array>
#include <cstdint>
#include <vector>

namespace clearroute::bake {

/// A tile's mesh, vertices row-major from the south-west corner of `range`.
struct TileGeometry {
  VertexRange range;
  std::vector<float> positions;      ///< xyz per vertex: ECEF-axis offsets from the tile's lattice origin, metres
  std::vector<float> normals;        ///< unit, ECEF axes
  std::vector<float> texcoords;      ///< uv per vertex, texel centres of a range-sized image, v down
  std::vector<std::uint32_t> indices;  ///< two triangles per cell, counter-clockwise seen from above
  std::vector<double> heightM;       ///< per vertex, for the texture
  std::vector<double> normalEnu;     ///< per vertex unit normal in the ENU frame at the vertex itself, for the texture
  /// Vertices on the west, south, east and north edge of `range` (CESIUM_tile_edges, skirts):
  /// west and east by increasing j, south and north by increasing i.
  std::array<std::vector<std::uint32_t>, 4> edges;
};

/// ECEF points of a rectangle of grid vertices, row-major from its south-west corner.
struct EcefGrid {
  VertexRange range;
  std::vector<Ecef> points;
  [[nodiscard]] const Ecef& at(int i, int j) const {
    return points[static_cast<std::size_t>(j - range.j0) * static_cast<std::size_t>(range.width()) +
                  static_cast<std::size_t>(i - range.i0)];
  }
};

/// The ECEF point of every vertex of `range` (inside `window`), from its geodetic position and
/// height. Pure, thread-safe.
EcefGrid toEcefGrid(const VertexWindow& window, const VertexRange& range);

/// The same points in the ENU frame `frame`, in the same order. Pure.
std::vector<Enu> toEnuPoints(const EcefGrid& grid, const LocalFrame& frame);

/// Unit normal at a grid vertex from its four neighbours (central differences, which are exact
/// for quadratic surfaces): normalise((east - west) x (north - south)), in the frame of the
/// points. Pure.
std::array<double, 3> vertexNormal(const std::array<double, 3>& west, const std::array<double, 3>& east,
                                   const std::array<double, 3>& south, const std::array<double, 3>& north);
std::array<double, 3> vertexNormal(const Enu& west, const Enu& east, const Enu& south, const Enu& north);

/// Builds the mesh of `tile` from a filled window and the ECEF grid of at least the tile grown
/// by one vertex (within the data range), on `lattice`. Vertex normals are the normalised cross
/// product of central differences (one-sided at the data range's edge). Pure, thread-safe.
TileGeometry buildMesh(const VertexWindow& window, const EcefGrid& ecef, const VertexRange& tile, const GridPlan& plan,
                       const TileLattice& lattice);

}  // namespace clearroute::bake
