// clearroute runtime: which tiles of the level-of-detail pyramid to draw for a camera.
//
// The 3D Tiles rule (refine REPLACE, screen-space error): a tile seen from a distance d (metres,
// from the eye to its box) with geometric error e (metres, TilesetTile::geometricError) appears
// off by e * height / (2 d tan(fovy / 2)) pixels; while that passes the budget and its children
// exist, the tile is replaced by its children. The largest error is refined first, and a
// refinement that would pass the triangle bound is not made, so the result never holds more
// triangles than allowed (beyond the coarsest tiles themselves) and the pixels it gives up go
// where they matter least. Tiles outside the view frustum are neither drawn nor refined.
//
// A navigation view to the horizon (frameTiles in tile_cache.h) adds two plan areas around the
// car: within levelZeroRadiusM every tile is refined to level 0 whatever its error and the
// triangle bound (the deformation and the route-visibility metric work on level 0 there), and
// beyond maxDistanceM nothing is drawn. Why and what it costs: docs/design/lod.md, "The
// navigation view to the horizon".
//
// Frames: the camera, the centre and the boxes in the same ENU frame (TilesetInfo::frame; a
// TileStream's tileset() is in the stream's frame), metres. Pure, thread-safe.
#pragma once

#include <clearroute/geodesy.h>
#include <clearroute/projection.h>
#include <clearroute/stream_export.h>
#include <clearroute/tileset.h>

#include <cstddef>
#include <limits>
#include <vector>

namespace clearroute {

struct LevelSelectionOptions {
  /// Screen-space error budget, pixels. 2 px: at the navigation view's 640 x 480 a 50 m cell is
  /// 20 x 30 px near the car, so the level change is invisible there; CesiumJS's default (16 px)
  /// suits globe views, not a car's.
  double maxPixelError = 2.0;
  /// Most triangles the selection may hold (the coarsest visible tiles are always drawn). One
  /// million: about 8 level-0 tiles of 257 x 257 vertices, what the renderer draws in a frame.
  std::size_t maxTriangles = 1'000'000;
  /// Plan (east, north) centre of the two areas below, ENU metres: the car.
  Enu centre{};
  /// Tiles whose box comes within this plan distance of `centre` (metres) are refined down to
  /// level 0 whatever their error and the triangle bound, and are refined first, so the bound
  /// applies to what the rest of the view adds. 0: no such area.
  double levelZeroRadiusM = 0;
  /// Tiles whose box lies farther than this plan distance from `centre` (metres) are neither
  /// drawn nor refined (counted in LevelSelection::culled). Infinite: no limit.
  double maxDistanceM = std::numeric_limits<double>::infinity();
};

/// The tiles to draw and what the budgets allowed.
struct LevelSelection {
  std::vector<TileAddress> tiles;  ///< no tile and its ancestor both; by level (coarse first), then y, x
  std::size_t triangles = 0;       ///< their TilesetTile::triangles
  double largestPixelError = 0;    ///< the largest screen-space error among them
  std::size_t culled = 0;          ///< tiles visited and found outside the frustum or beyond maxDistanceM
  /// The triangles once the level-0 area is refined (its level-0 tiles and the tiles the
  /// refinements brought in beside them); the selection holds at most the larger of this and
  /// maxTriangles. 0 without a level-0 area.
  std::size_t levelZeroAreaTriangles = 0;
};

/// Selects the tiles of `tileset` (all levels) for `camera`. A tile is refined only when all of
/// its children that hold terrain are in the tileset, so the drawn tiles never leave a hole.
/// Within levelZeroRadiusM a tile is visited even outside the frustum (a coarse box can miss a
/// peak of its children), and only level-0 tiles in the frustum are drawn there.
CLEARROUTE_STREAM_EXPORT LevelSelection selectLevels(const TilesetInfo& tileset, const CameraView& camera, const LevelSelectionOptions& options = {});

/// Screen-space error of a geometric error `errorM` at distance `distanceM` for `camera`, pixels
/// (infinite at distance 0 unless the error is 0). Pure.
CLEARROUTE_STREAM_EXPORT double screenSpaceError(const CameraView& camera, double errorM, double distanceM);

}  // namespace clearroute
