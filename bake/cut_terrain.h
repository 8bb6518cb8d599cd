// Stage "cut_terrain": the bake's level-0 surface re-cut along the geographic quadtree's tile
// boundaries, so that the finest level of the CesiumJS terrain (write_cesium_terrain.h) is the
// bake's own surface: every level-0 triangle, its vertices converted to WGS84 longitude,
// latitude and ellipsoidal height, is clipped against the tile's rectangle in longitude/latitude
// (Sutherland and Hodgman 1974), heights interpolated linearly along the cut edges; the clipped
// polygons are fanned into triangles and their vertices welded. On each 50 m triangle the
// lon/lat-linear interpolation departs from the planar ECEF triangle by well under a millimetre
// (the sagitta of a 70 m chord is 0.1 mm; docs/design/cesium-terrain.md). Degrees and metres throughout.
#pragma once

#include "geographic_quadtree.h"

#include <array>
#include <cstdint>
#include <filesystem>
#include <span>
#include <vector>

namespace clearroute::bake {

struct GeoPoint {
  double lonDeg = 0, latDeg = 0, heightM = 0;  ///< WGS84 degrees; metres above the ellipsoid
};

/// One level-0 tile's surface in WGS84 coordinates: triangles counter-clockwise seen from above.
struct GeoMesh {
  std::vector<GeoPoint> points;
  std::vector<std::uint32_t> indices;
  LonLatRect bounds;  ///< of the points
};

/// A terrain tile's surface: its vertices, triangles counter-clockwise seen from above, and the
/// vertices on each edge of its rectangle in CesiumJS's order (TerrainMesh): west south to north,
/// south east to west, east north to south, north west to east (CESIUM_tile_edges left, bottom,
/// right, top).
struct TerrainSurface {
  std::vector<GeoPoint> points;
  std::vector<std::uint32_t> indices;
  std::array<std::vector<std::uint32_t>, 4> edges;
  double coveredFraction = 0;  ///< area of the triangles over the rectangle's area (lon/lat degrees^2)
};

/// Clips the triangle (a, b, c) to `rect`: the polygon's points (at most 9), in order, written to
/// `out`; returns how many (0 when they do not meet, or 1-2 when they touch only). A cut point is
/// computed from the edge's endpoints in a fixed order, so the two triangles of an edge get the
/// same point to the bit; its cut coordinate is the rectangle's exactly. Pure.
int clipTriangleToRectangle(const GeoPoint& a, const GeoPoint& b, const GeoPoint& c, const LonLatRect& rect,
                            std::array<GeoPoint, 9>& out);

/// The vertices of `points` on the edges of `rect` (equal to its coordinates), in CesiumJS's
/// order (TerrainSurface::edges). Pure.
std::array<std::vector<std::uint32_t>, 4> edgeVertices(std::span<const GeoPoint> points, const LonLatRect& rect);

/// The part of `meshes` inside `rect`, welded (equal points become one vertex). Pure.
TerrainSurface cutTerrainTile(std::span<const GeoMesh> meshes, const LonLatRect& rect);

/// Whether the cut covers its whole rectangle (the area of its triangles within 1e-9 of it).
bool coversRectangle(const TerrainSurface& surface);

/// Reads the level-0 tiles `paths` of a bake (through the runtime's tile reader) as WGS84
/// meshes: the terrain surface only (no skirts). Throws BakeError(BadData) for a tile that does
/// not decode.
std::vector<GeoMesh> readLevelZeroSurface(std::span<const std::filesystem::path> paths);

}  // namespace clearroute::bake
