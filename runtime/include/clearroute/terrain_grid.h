// clearroute runtime: decoded tiles stitched back into one regular grid of terrain vertices, the
// region the variational panorama solver (panorama.h) deforms, and the feature map on it.
//
// Grid facts (schemas/tile-format.md, "Tile addressing"): level-L vertex (i, j) is level-0
// vertex (i * 2^L, j * 2^L), level 0 vertex (i, j) at TilesetInfo::gridOriginM + (i, j) *
// gridSpacingM in the bake's CRS; a tile holds the vertices of tileGridRange (tileset.h), and
// neighbouring tiles share their border row or column. Codecs may reorder a tile's vertices, so
// a vertex's grid index is not its position in the arrays. We recover it from its TEXCOORD_0,
// which the bake writes as the texel centre of the vertex in the tile's one-texel-per-vertex
// texture, ((i - i0 + 0.5) / w, (j1 - j + 0.5) / h): exact up to the texcoord quantisation
// (0.002 texel; format 1, 12 bits: 0.03 texel), and it needs no map projection, which the
// runtime does not have (the grid is regular in the bake's CRS, not in ENU). Tiles of levels 1
// and up are simplified: they keep a subset of their grid's vertices, and the grid points in
// between are interpolated on the tile's triangles.
//
// Region coordinates: a region is a window of one level's grid; its vertex (i, j) (i east, j
// north) is grid vertex (i0 + i, j0 + j) of that level, stored row-major at index j * nx + i, as
// panorama.h's PanoramaRegion wants. Fractional region coordinates (fi, fj) are in vertex units.
//
// Frames and units: positions and normals in the ENU frame of the tiles (TileStream's frame,
// geodesy.h), metres, z up; texcoords in the glTF convention (u right, v DOWN the image).
//
// Thread-safety: every function is pure (no hidden state, no I/O); call from any thread.
#pragma once

#include <clearroute/panorama_export.h>
#include <clearroute/geodesy.h>
#include <clearroute/render.h>
#include <clearroute/result.h>
#include <clearroute/tile.h>
#include <clearroute/tileset.h>

#include <array>
#include <cstdint>
#include <memory>
#include <optional>
#include <span>
#include <vector>

namespace clearroute {

/// A window of one level's grid: grid vertex (i0, j0) of `level` is its vertex (0, 0); nx x ny
/// vertices.
struct GridWindow {
  int i0 = 0, j0 = 0;
  int nx = 0, ny = 0;
  int level = 0;
  friend bool operator==(const GridWindow&, const GridWindow&) = default;
};

/// Grid index (i, j) of every vertex of `tile` in its level's indices, from its texcoord and
/// TileMesh::gridRange (see the header comment); {-1, -1} for a vertex whose texcoord is not
/// within 0.1 texel of a grid vertex of the tile (or a tile without texcoords).
CLEARROUTE_PANORAMA_EXPORT std::vector<std::array<int, 2>> tileVertexGridIndices(const TileMesh& tile);

/// The stitched region. Plain value.
struct TerrainGrid {
  GridWindow window;
  double spacingM = 0;               ///< the level's grid spacing, metres (gridSpacingM * 2^level)
  std::vector<float> positions;      ///< xyz per vertex, row-major (j * nx + i), ENU metres
  std::vector<float> normals;        ///< unit, ENU, of the undeformed terrain (the tile's normals)
  std::vector<float> texcoords;      ///< uv per vertex in its source tile's texture (glTF, v down)
  std::vector<std::uint32_t> sourceTile;  ///< per vertex: index into the `tiles` it was stitched from
};

/// Stitches the decoded tiles of the window's level into its regular grid: a grid point that is
/// a tile vertex takes that vertex (a border vertex two tiles share is taken once, from the
/// first of them in `tiles`: their decoded positions are bit-identical, tile-format.md); one
/// that a simplified tile left out is interpolated on the tile triangle over it (position,
/// normal renormalised, texcoord). Tiles of other levels are ignored. Errors: an empty or
/// inverted window, a window outside the level's grid range, or window vertices that are in
/// none of the tiles (the message says how many).
CLEARROUTE_PANORAMA_EXPORT Result<TerrainGrid> stitchTerrainGrid(std::span<const std::shared_ptr<const TileMesh>> tiles,
                                      const TilesetInfo& tileset, const GridWindow& window);

/// The grid's texture, one texel per vertex, row 0 north (so gridTexcoords address it): each
/// vertex takes the texel of its source tile's texture (textures[k] is the decoded texture of
/// tiles[k] of stitchTerrainGrid) at its texcoord. A vertex whose texture is missing or
/// empty stays black.
CLEARROUTE_PANORAMA_EXPORT Image stitchTexture(const TerrainGrid& grid, std::span<const Image* const> textures);

/// Texel-centre uv of an nx x ny one-texel-per-vertex image for the vertices of an nx x ny grid,
/// row 0 north (v down), two floats per vertex.
CLEARROUTE_PANORAMA_EXPORT std::vector<float> gridTexcoords(int nx, int ny);

/// The grid's triangles: two per cell split along (i, j)-(i+1, j+1), counter-clockwise seen
/// from above, as panorama.h discretises them and as the tiles are meshed.
CLEARROUTE_PANORAMA_EXPORT std::vector<std::uint32_t> gridIndices(int nx, int ny);

/// The window of nx x ny vertices of `level` whose centre vertex is nearest the grid coordinate
/// (ci, cj) of that level, shifted to lie inside `range` (inclusive {i0, j0, i1, j1}, that
/// level's indices, levelGridRange of tileset.h) and shrunk to it when the range is smaller.
CLEARROUTE_PANORAMA_EXPORT GridWindow centredWindow(double ci, double cj, int nx, int ny, std::array<int, 4> range, int level = 0);

/// Of the windows of `wanted`'s size and level whose every vertex is in one of the tiles of
/// that level (by TileMesh::gridRange), the one nearest `wanted` (smallest |di| + |dj|; ties:
/// smaller dj, then di); empty when there is none. O(area of the tiles' bounding range).
CLEARROUTE_PANORAMA_EXPORT std::optional<GridWindow> coveredWindow(std::span<const std::shared_ptr<const TileMesh>> tiles,
                                        const TilesetInfo& tileset, const GridWindow& wanted);

/// Grid index (in its level's indices) of the tile vertex nearest `p` in plan (east, north);
/// empty when the tiles have no grid vertex. O(vertices of the tiles).
CLEARROUTE_PANORAMA_EXPORT std::optional<std::array<int, 2>> nearestGridVertex(std::span<const std::shared_ptr<const TileMesh>> tiles,
                                                    const TilesetInfo& tileset, const Enu& p);

/// The point of the triangulated surface `positions` (xyz per vertex of an nx x ny grid, nx,
/// ny >= 2) at fractional region coordinates (fi, fj), clamped to the grid: linear on the
/// triangle of gridIndices containing it. Also that triangle's unit normal (ENU, up-facing when
/// the triangle is not folded over).
struct SurfacePoint {
  Enu position;
  std::array<double, 3> normal{};
};
CLEARROUTE_PANORAMA_EXPORT SurfacePoint surfacePoint(std::span<const float> positions, int nx, int ny, double fi, double fj);

/// Fractional region coordinates (fi, fj) of the plan point (p.e, p.n) on the grid `positions`
/// (xyz per vertex, nx x ny, nx, ny >= 2): the inverse of the bilinear interpolation of the
/// vertices' plan positions, by Newton's method from the grid's corner-affine guess, on the cell
/// containing the point. Points outside the grid get coordinates outside [0, nx-1] x [0, ny-1]
/// (extrapolated with the nearest border cell). Empty for a degenerate grid or non-finite p.
CLEARROUTE_PANORAMA_EXPORT std::optional<std::array<double, 2>> gridCoordinates(std::span<const float> positions, int nx, int ny, const Enu& p);

/// A polyline in fractional region coordinates with an importance weight in [0, 1].
struct WeightedPolyline {
  double weight = 1;
  std::vector<std::array<double, 2>> ij;
};

/// Falloff of the feature map around a line, grid cells (Degener & Klein 2009, Sec. 3, the
/// feature map f): f = weight * (1 - d / falloff) within `falloff` cells of the line (weight on
/// it, 0 at two cells), max-combined over lines. Two cells: the screen-size term then sees the
/// feature's cells and their neighbours, so a 1-cell-wide road cannot hide between two
/// triangles, yet f stays local.
inline constexpr double kDefaultFalloffCells = 2.0;

/// The feature map on an nx x ny grid (row-major, index j * nx + i), in [0, 1]: per vertex the
/// maximum over the lines' segments of weight * (1 - d / falloffCells), d the distance in cells
/// to the segment. Lines outside the grid contribute only where they come within falloffCells of
/// a vertex. Weights are clamped to [0, 1]; falloffCells <= 0 gives all zeros.
CLEARROUTE_PANORAMA_EXPORT std::vector<float> rasterizePolylines(int nx, int ny, std::span<const WeightedPolyline> lines,
                                      double falloffCells = kDefaultFalloffCells);

}  // namespace clearroute
