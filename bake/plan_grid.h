// Stage "plan_grid": choose the bake CRS and the regular grid, decide which tiles to bake, and
// fix the frame every tile is stored in.
//
// The grid is anchored to the CRS origin (schemas/tile-format.md, "Tile addressing"): level-0
// vertex (i, j) sits at CRS easting i * spacing and northing j * spacing, i counting eastwards and
// j northwards, whatever the DEM or --bbox. Level-0 tile (x, y) holds vertices i in
// [x * cells, x * cells + cells] (and j likewise): neighbouring tiles share their border
// vertices. A tile's name and bytes therefore depend only on the CRS, the settings and its place
// in this fixed grid, and bakes of different extents give the same tiles where they overlap.
//
// The data range is the largest grid-aligned rectangle inside the DEM's post-centre footprint:
// every vertex there has DEM data around it. It is the DEM's, not --bbox's: --bbox only selects
// which tiles are baked, so a tile's heights, void fills, normals, landmarks and roads never
// depend on the box. A tile whose read margin is not wholly inside the data range is partial:
// its bytes would change with more DEM around it.
#pragma once

#include "bake.h"
#include "coordinate_transform.h"
#include "open_dem.h"

#include <clearroute/geodesy.h>
#include <clearroute/tile.h>

#include <array>
#include <memory>
#include <string>
#include <vector>

namespace clearroute::bake {

/// An inclusive range of grid vertex indices (of one level).
struct VertexRange {
  int i0 = 0, j0 = 0;  ///< first vertex (west, south)
  int i1 = 0, j1 = 0;  ///< last vertex (east, north), inclusive
  [[nodiscard]] int width() const { return i1 - i0 + 1; }
  [[nodiscard]] int height() const { return j1 - j0 + 1; }
  [[nodiscard]] bool empty() const { return i1 < i0 || j1 < j0; }
  [[nodiscard]] bool contains(int i, int j) const { return i >= i0 && i <= i1 && j >= j0 && j <= j1; }
  [[nodiscard]] bool contains(const VertexRange& r) const { return r.i0 >= i0 && r.i1 <= i1 && r.j0 >= j0 && r.j1 <= j1; }
};

/// An inclusive range of tile addresses of one level.
struct TileRange {
  int x0 = 0, y0 = 0, x1 = -1, y1 = -1;
  [[nodiscard]] int width() const { return x1 - x0 + 1; }
  [[nodiscard]] int height() const { return y1 - y0 + 1; }
  [[nodiscard]] bool contains(int x, int y) const { return x >= x0 && x <= x1 && y >= y0 && y <= y1; }
};

struct GridPlan {
  std::string crsName;   ///< "EPSG:n"
  std::string crsWkt;
  double spacingM = 0;   ///< level-0 grid step, CRS metres
  int tileCells = 0;
  VertexRange data;      ///< level-0 vertices with DEM data around them (global indices)
  /// The data range in CRS metres and vertices: originE = data.i0 * spacingM, verticesX =
  /// data.width(), and likewise north (kept for the stages that clip to the data rectangle).
  double originE = 0, originN = 0;
  int verticesX = 0, verticesY = 0;
  TileRange tileRange;   ///< every level-0 tile that holds data vertices
  /// The level-0 tiles to bake: those of tileRange whose square meets --bbox (all without one),
  /// row by row from the south-west.
  std::vector<TileAddress> tiles;
  LocalFrame frame;      ///< the tileset ENU frame, at the data range's centre on the ellipsoid
  double positionStepM = 0;  ///< the level-0 position lattice, metres (a power of two)
};

/// Plans the grid (the DEM's statistics are not needed since tiles quantise on their own
/// lattices; the parameter stays for the callers). Throws BakeError (Usage for a bad --crs or
/// --position-step, EmptyIntersection).
GridPlan planGrid(const DemSource& dem, const DemStats& stats, const BakeSettings& settings);

/// floor(a / b) and the index of the slot of a tile in tileRange-sized arrays (row-major).
int floorDiv(int a, int b);
std::size_t tileSlot(const GridPlan& plan, TileAddress tile);

/// The data range in the vertex indices of `level` (level-L vertex i is level-0 vertex i * 2^L).
VertexRange levelData(const GridPlan& plan, int level);

/// Vertices of tile `tile` in its level's indices, borders included, clipped to the level's data
/// range (empty when the tile holds none). Pure.
VertexRange tileVertices(const GridPlan& plan, TileAddress tile);

/// What a level-0 tile owns, for everything that must have exactly one tile: the half-open
/// vertex range [i0, i1) x [j0, j1) of its nominal square, clipped to the data range and closed
/// on its east and north edges (i1 and j1 then pass data.i1 and data.j1). Fractional grid
/// coordinates use the same rule. Pure.
struct OwnedRange {
  int i0 = 0, j0 = 0, i1 = 0, j1 = 0;
  [[nodiscard]] bool contains(double i, double j) const { return i >= i0 && i < i1 && j >= j0 && j < j1; }
};
OwnedRange ownedRange(const GridPlan& plan, TileAddress tile);

/// The level-0 tile that owns a bake-CRS point (metres); points off the data go to the nearest
/// tile of tileRange.
TileAddress owningTile(const GridPlan& plan, double easting, double northing);

/// `range` grown by `margin` vertices on every side, clipped to the data range of `level`. Pure.
VertexRange grownRange(const GridPlan& plan, const VertexRange& range, int margin, int level = 0);

/// True when tile `tile`'s nominal square grown by `margin` level-0 vertices is not wholly
/// inside the data range: some of what it reads lies beyond the DEM. Pure.
bool isPartial(const GridPlan& plan, TileAddress tile, int margin);

/// Smallest number of bits b with step * (2^b - 1) >= extent. Pure.
int quantizationBits(double extentM, double stepM);

/// The EPSG code of the UTM (or UPS) zone that contains a WGS84 point.
int utmEpsgFor(double latDeg, double lonDeg);

/// Bake-CRS metres and a height to WGS84, ECEF or the tileset ENU frame. Owns a PROJ
/// transformation, so one instance per thread.
class GridProjection {
 public:
  explicit GridProjection(const GridPlan& plan);
  [[nodiscard]] Geodetic geodetic(double easting, double northing, double heightM) const;
  [[nodiscard]] Ecef ecef(double easting, double northing, double heightM) const;
  [[nodiscard]] Enu enu(double easting, double northing, double heightM) const;

 private:
  TransformPtr toGeo_;
  const GridPlan& plan_;
};

/// A tile's frame (schemas/tile-format.md, "Frames"): positions are offsets along the ECEF axes
/// from `origin`, on the lattice of `stepM` (a power of two, 2^level times the level-0 step), so
/// a border vertex lands on the same lattice point, to the bit, in both of its tiles; `enu` is
/// the ENU frame at the origin, the tile's upright frame for viewers, boxes, landmarks and its
/// texture's shading.
struct TileLattice {
  Ecef origin;           ///< whole metres (multiples of stepM above level 7), |origin| < 2^23 m
  double stepM = 0;
  LocalFrame enu;
};

/// The frame of `tile`: its origin is the ECEF point of the centre of its nominal square on the
/// ellipsoid, rounded to whole metres (a pure function of the address, the CRS and the settings).
TileLattice tileLattice(const GridPlan& plan, TileAddress tile, const GridProjection& projection);

/// The lattice point nearest `p`, as an offset from the tile's origin: exact in float for
/// offsets under 2^24 steps (131 km at level 0), and origin + offset is the same double in every
/// tile of the level. Pure.
std::array<float, 3> latticeOffset(const TileLattice& lattice, const Ecef& p);

}  // namespace clearroute::bake
