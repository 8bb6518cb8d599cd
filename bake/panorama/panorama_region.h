// clearroute-panorama: the terrain region a panorama deforms, as one regular grid of vertices
// (what the solver of runtime/include/clearroute/panorama.h takes), from a baked tileset or
// straight from a DEM through the bake's own stages.
//
// Frames: positions and normals in the tileset ENU frame (geodesy.h; for a DEM, the frame the
// bake would use), metres, z up. The region's vertex (i, j) (i east, j north) is vertex
// (i0 + i, j0 + j) of the bake grid, whose vertex (I, J) sits at CRS easting originE + I * spacing,
// northing originN + J * spacing (bake/plan_grid.h).
#pragma once

#include "coordinate_transform.h"
#include "panorama_features.h"

#include <clearroute/geodesy.h>
#include <clearroute/render.h>
#include <clearroute/result.h>
#include <clearroute/terrain_grid.h>
#include <clearroute/tile.h>

#include <array>
#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

namespace clearroute::panorama {

/// Maps WGS84 and ENU points to fractional bake-grid coordinates. Holds an OGR transformation,
/// so one instance must not be used by two threads at once.
class GridGeoref {
 public:
  /// Errors: a CRS definition OGR cannot read or transform to.
  static Result<GridGeoref> make(const LocalFrame& frame, const std::string& crsWkt, double originE, double originN,
                                 double spacingM);
  /// Fractional bake-grid (I, J) of a WGS84 point; NaN when it cannot be projected.
  [[nodiscard]] std::array<double, 2> geodeticToGrid(double latDeg, double lonDeg) const;
  /// Fractional bake-grid (I, J) of an ENU point (its plan position; the height is ignored).
  [[nodiscard]] std::array<double, 2> enuToGrid(const Enu& p) const;
  [[nodiscard]] const LocalFrame& frame() const { return frame_; }

 private:
  LocalFrame frame_;
  bake::TransformPtr toCrs_;
  double originE_ = 0, originN_ = 0, spacingM_ = 0;
};

/// The region. Plain value.
struct Region {
  int nx = 0, ny = 0;           ///< vertices east, north
  double spacingM = 0;          ///< grid spacing, metres
  int i0 = 0, j0 = 0;           ///< bake-grid index of region vertex (0, 0)
  std::vector<float> positions;  ///< xyz per vertex, row-major (j * nx + i), ENU metres
  std::vector<float> normals;    ///< unit, ENU, of the undeformed terrain
  std::vector<float> texcoords;  ///< uv per vertex (glTF, v down): texel centres of `texture`
  std::vector<std::uint32_t> indices;  ///< two triangles per cell, diagonal (i,j)-(i+1,j+1), CCW from above
  Image texture;                 ///< one texel per vertex, row 0 north
};

/// Region of nx x ny vertices of the full-detail grid around a centre point (the look-at point by
/// default), placed so it stays inside the source grid. From a tileset with a pyramid, a region
/// larger than maxVertices on a side is taken from the coarsest level that still gives it
/// maxVertices or more (level L has a 2^L times coarser grid), so a region 4 x 4 times larger
/// costs the solver about the same.
struct RegionRequest {
  double centreLatDeg = 0, centreLonDeg = 0;
  int nx = 256, ny = 256;
  int maxVertices = 256;  ///< per side, before a coarser level is used (tiles only)
  /// The pyramid level to take it from (tiles only), nx and ny still counted in full-detail
  /// vertices; -1: the one regionLevel picks.
  int level = -1;
};

/// The pyramid level a region of nx x ny full-detail vertices is taken from: the largest L <
/// levels with max(nx, ny) / 2^L >= maxVertices (0 when the region is that small already). Pure.
int regionLevel(int nx, int ny, int maxVertices, int levels);

/// What extraction returns: the region and how to place features on it.
struct ExtractedRegion {
  Region region;
  LocalFrame frame;
  std::string crsWkt;
  double originE = 0, originN = 0;  ///< CRS metres of bake-grid vertex (0, 0)
  std::array<int, 2> gridVertices{};  ///< the whole source grid (tileset or DEM) at the region's level, vertices east, north
  int level = 0;                      ///< the pyramid level the region comes from (0 from a DEM)
  std::vector<TileRoad> tileRoads;    ///< with tiles: the baked roads of the region's tiles (ENU, draped)
  std::vector<std::string> warnings;
};

/// Stitches the decoded tiles (TileStream over a FileFetcher, decodeTile) of a baked tileset
/// into the region, from the level regionLevel picks (the region's indices and spacing are that
/// level's; the roads come from the level-0 tiles under it); the region texture takes each
/// vertex's texel of its tile's baked texture.
/// Errors (naming the tileset): unreadable tileset, look-at point outside its terrain, tiles
/// missing or failing to decode.
Result<ExtractedRegion> extractRegionFromTiles(const std::filesystem::path& tilesetDir, const RegionRequest& request);

/// Samples the region from a DEM with the bake's stages (open_dem, plan_grid, sample_dem,
/// fill_voids, build_mesh, paint_texture) at `gridSpacingM`. Errors name the DEM.
Result<ExtractedRegion> extractRegionFromDem(const std::filesystem::path& dem, double gridSpacingM,
                                             const RegionRequest& request);

// The grid helpers live in the runtime (terrain_grid.h), shared with clearroute-drive's
// variational frames.
using clearroute::gridIndices;
using clearroute::SurfacePoint;
using clearroute::surfacePoint;

/// Projects WGS84 features into region grid coordinates and clips them to the region. Pure
/// apart from the georef's transformation.
std::vector<GridFeature> toRegionGrid(std::span<const GeoFeature> features, const GridGeoref& georef,
                                      const Region& region);

}  // namespace clearroute::panorama
