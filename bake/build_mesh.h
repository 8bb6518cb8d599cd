// Stage "build_mesh": the tile's regular-grid triangle mesh (as in Takahashi et al. 2006, Sec. 3:
// the terrain is a height field triangulated on its regular grid), with vertex normals from the
// DEM neighbours across tile borders so that normals agree at seams.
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
  std::vector<float> positionsGltf;  ///< xyz per vertex: tileset ENU in glTF y-up, (e, u, -n), metres
  std::vector<float> normalsGltf;    ///< unit, same axes
  std::vector<float> texcoords;      ///< uv per vertex, texel centres of a range-sized image, v down
  std::vector<std::uint32_t> indices;  ///< two triangles per cell, counter-clockwise seen from above
  std::vector<double> heightM;       ///< per vertex, for the texture
  std::vector<double> normalEnu;     ///< per vertex unit normal, ENU, for the texture
};

/// ENU positions of a rectangle of grid vertices, row-major from its south-west corner.
struct EnuGrid {
  VertexRange range;
  std::vector<Enu> points;
  [[nodiscard]] const Enu& at(int i, int j) const {
    return points[static_cast<std::size_t>(j - range.j0) * static_cast<std::size_t>(range.width()) +
                  static_cast<std::size_t>(i - range.i0)];
  }
};

/// The ENU position of every vertex of `range` (inside `window`), from its geodetic position
/// and height. Pure, thread-safe.
EnuGrid toEnuGrid(const VertexWindow& window, const VertexRange& range, const GridPlan& plan);

/// Unit normal at a grid vertex from its four neighbours (central differences, which are exact
/// for quadratic surfaces): normalise((east - west) x (north - south)). Pure.
std::array<double, 3> vertexNormal(const Enu& west, const Enu& east, const Enu& south, const Enu& north);

/// Builds the mesh of `tile` from a filled window and the ENU grid of at least the tile grown by
/// one vertex (within the grid). Vertex normals are the normalised cross product of central
/// differences (one-sided at the grid's outer edge). Pure, thread-safe.
TileGeometry buildMesh(const VertexWindow& window, const EnuGrid& enu, const VertexRange& tile, const GridPlan& plan);

}  // namespace clearroute::bake
