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
// Frames: the camera and the boxes in the same ENU frame (TilesetInfo::frame; a TileStream's
// tileset() is in the stream's frame). Pure, thread-safe.
#pragma once

#include <clearroute/projection.h>
#include <clearroute/stream_export.h>
#include <clearroute/tileset.h>

#include <cstddef>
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
};

/// The tiles to draw and what the budgets allowed.
struct LevelSelection {
  std::vector<TileAddress> tiles;  ///< no tile and its ancestor both; by level (coarse first), then y, x
  std::size_t triangles = 0;       ///< their TilesetTile::triangles
  double largestPixelError = 0;    ///< the largest screen-space error among them
  std::size_t culled = 0;          ///< tiles visited and found outside the frustum
};

/// Selects the tiles of `tileset` (all levels) for `camera`. A tile is refined only when all of
/// its children that hold terrain are in the tileset, so the drawn tiles never leave a hole.
CLEARROUTE_STREAM_EXPORT LevelSelection selectLevels(const TilesetInfo& tileset, const CameraView& camera, const LevelSelectionOptions& options = {});

/// Screen-space error of a geometric error `errorM` at distance `distanceM` for `camera`, pixels
/// (infinite at distance 0 unless the error is 0). Pure.
CLEARROUTE_STREAM_EXPORT double screenSpaceError(const CameraView& camera, double errorM, double distanceM);

}  // namespace clearroute
