// Stage "build_terrain_levels": the coarse levels of the CesiumJS terrain (write_cesium_terrain.h),
// from the quadtree's two roots down to the parents of the finest level. Each tile is a regular
// longitude/latitude grid of `gridCells` x `gridCells` cells whose heights are the bake's level-0
// surface where it has one and the ellipsoid (height 0) elsewhere, simplified with the pyramid's
// simplifier (simplify_mesh.h, border vertices locked so neighbours share their edges) within the
// pyramid's stated error, half a cell of the tile's grid. docs/design/cesium-terrain.md.
#pragma once

#include "cut_terrain.h"
#include "geographic_quadtree.h"
#include "simplify_mesh.h"

#include <optional>
#include <span>
#include <vector>

namespace clearroute::bake {

/// Heights of the bake's level-0 surface at any longitude/latitude: a bucket index over its
/// triangles, heights interpolated linearly in longitude/latitude on the triangle that holds the
/// point. Immutable after construction (any number of threads may query it); borrows `meshes`.
class SurfaceSampler {
 public:
  explicit SurfaceSampler(std::span<const GeoMesh> meshes);
  /// The height (metres) at (lonDeg, latDeg), or nothing outside the surface.
  [[nodiscard]] std::optional<double> heightAt(double lonDeg, double latDeg) const;
  [[nodiscard]] std::span<const GeoMesh> meshes() const { return meshes_; }

 private:
  static constexpr int kBuckets = 64;  ///< per side and mesh: ~16 triangles per bucket on a 256-cell tile
  std::span<const GeoMesh> meshes_;
  std::vector<std::vector<std::vector<std::uint32_t>>> buckets_;  ///< [mesh][bucket] -> first index of triangles
};

struct TerrainLevelOptions {
  int gridCells = 128;  ///< cells per side of a coarse tile's grid
  /// From this level down, tiles are simplified; above it (tiles wider than 2.8 degrees) the
  /// grid is kept as it is, since the simplifier's single vertical no longer holds over the tile.
  int simplifyFromLevel = 6;
  double maxErrorCells = 0.5;  ///< the pyramid's stated error (BakeSettings::lodMaxErrorCells)
  SimplifyMethod method = SimplifyMethod::Meshopt;
};

struct CoarseTerrainTile {
  TerrainSurface surface;
  /// Measured: the largest vertical distance between a level-0 vertex in the tile and the
  /// simplified grid over it, in cells whose four corners lie on the level-0 surface (metres).
  double geometricErrorM = 0;
};

/// One coarse tile. Pure (reads the sampler only).
CoarseTerrainTile buildCoarseTerrainTile(const SurfaceSampler& sampler, GeoTile tile,
                                         const TerrainLevelOptions& options);

}  // namespace clearroute::bake
