// Stage "plan_grid": choose the bake CRS and the regular grid, cut it into tiles, and fix the
// one quantisation grid shared by every tile.
//
// The grid: vertex (i, j) sits at CRS easting originE + i * spacing and northing originN +
// j * spacing; i counts eastwards, j northwards. The grid is the largest spacing-aligned rectangle
// inside the DEM's post-centre footprint (and inside --bbox), so every vertex has DEM data around
// it. Tile (tx, ty) owns vertices i in [tx * cells, tx * cells + cells] (and j likewise), clipped
// to the grid: neighbouring tiles share their border vertices.
#pragma once

#include "bake.h"
#include "open_dem.h"

#include <clearroute/geodesy.h>
#include <clearroute/tile.h>

#include <array>
#include <string>

namespace clearroute::bake {

/// An inclusive range of grid vertex indices.
struct VertexRange {
  int i0 = 0, j0 = 0;  ///< first vertex (west, south)
  int i1 = 0, j1 = 0;  ///< last vertex (east, north), inclusive
  [[nodiscard]] int width() const { return i1 - i0 + 1; }
  [[nodiscard]] int height() const { return j1 - j0 + 1; }
  [[nodiscard]] bool contains(int i, int j) const { return i >= i0 && i <= i1 && j >= j0 && j <= j1; }
};

/// Draco's explicit position quantisation, in glTF y-up tileset coordinates. Shared by all tiles
/// so that a border vertex quantises to the same integers in both of its tiles.
struct Quantization {
  double stepM = 0.25;
  int bits = 0;
  std::array<double, 3> origin{};  ///< glTF (x, y, z) of quantised value 0, metres
  double rangeM = 0;               ///< stepM * (2^bits - 1)
};

struct GridPlan {
  std::string crsName;   ///< "EPSG:n"
  std::string crsWkt;
  double spacingM = 0;
  double originE = 0, originN = 0;  ///< CRS metres of vertex (0, 0)
  int verticesX = 0, verticesY = 0;
  int tileCells = 0;
  int tilesX = 0, tilesY = 0;
  LocalFrame frame;        ///< the tileset ENU frame, at the grid centre on the ellipsoid
  Quantization quantization;
};

/// Plans the grid. Throws BakeError (Usage for a bad --crs, EmptyIntersection).
GridPlan planGrid(const DemSource& dem, const DemStats& stats, const BakeSettings& settings);

/// Vertices owned by tile (tx, ty), borders included. Pure.
VertexRange tileVertices(const GridPlan& plan, TileAddress tile);

/// What a tile owns, for everything that must have exactly one tile: the half-open vertex range
/// [i0, i1) x [j0, j1) of tileVertices, closed on the grid's east and north edges (i1 and j1 then
/// equal the grid size). Fractional grid coordinates use the same rule. Pure.
struct OwnedRange {
  int i0 = 0, j0 = 0, i1 = 0, j1 = 0;
  [[nodiscard]] bool contains(double i, double j) const { return i >= i0 && i < i1 && j >= j0 && j < j1; }
};
OwnedRange ownedRange(const GridPlan& plan, TileAddress tile);

/// The tile that owns a bake-CRS point (metres); points off the grid go to the nearest edge tile.
TileAddress owningTile(const GridPlan& plan, double easting, double northing);

/// `range` grown by `margin` vertices on every side, clipped to the grid. Pure.
VertexRange grownRange(const GridPlan& plan, const VertexRange& range, int margin);

/// Smallest number of bits b with step * (2^b - 1) >= extent. Pure.
int quantizationBits(double extentM, double stepM);

/// The EPSG code of the UTM (or UPS) zone that contains a WGS84 point.
int utmEpsgFor(double latDeg, double lonDeg);

}  // namespace clearroute::bake
