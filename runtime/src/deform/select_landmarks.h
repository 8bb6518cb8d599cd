// clearroute runtime: which landmarks constrain one frame's deformation, and where the deformation
// may act (Takahashi et al. 2006, Sec. 4.4 "Restricting the area for landmark extraction" and
// Sec. 6.2 "Restricting the area for deformation").
//
// The deformation area of a frame is the part of the terrain inside the view frustum of the
// double-sized screen (NDC |x|, |y| <= screenScale, in front of the eye) and within radiusM of
// the car (horizontal distance). The paper restricts both landmark extraction and the
// deformation to it. Where we depart: instead of a hard edge, regionWeight() falls smoothly to
// zero over a band inside the boundary, and every landmark's constraint is scaled by it, so
// landmarks entering and leaving the area fade in and out (Sec. 7.1 asks for their influence to be
// suppressed) and the displacement is continuous across the boundary.
//
// Frames: world = the tileset ENU frame (metres, z up); screen = pixels, x right, y down.
// Thread-safety: pure functions of their arguments; safe to call concurrently.
// Private to runtime/src/deform (not installed); exported from the library only so the tests can
// call it when the runtime is built as shared libraries.
#pragma once

#include <clearroute/deform_export.h>
#include <clearroute/deform.h>
#include <clearroute/projection.h>
#include <clearroute/route.h>
#include <clearroute/tile.h>

#include <array>
#include <cstdint>
#include <span>
#include <vector>

namespace clearroute::detail {

/// Weight in [0, 1] of the world point `p` (ENU metres) in the deformation area of the camera with
/// the car at `car`: 1 well inside, a smoothstep down to 0 across the fade bands, 0 outside or
/// behind the eye. Continuous in p, the camera and the car, so faded landmarks enter smoothly.
CLEARROUTE_DEFORM_EXPORT double regionWeight(const RegionOptions& options, const CameraView& camera, const Enu& car, const Enu& p);

/// Where a selected landmark comes from. Ids are unique within a source only.
///   Terrain, Road: the baked landmarks of the tiles (Sec. 4.2, 4.3).
///   RouteSample:   points of the route (SelectionOptions::routeSampleSpacingM).
enum class LandmarkSource : std::uint8_t { Terrain, Road, RouteSample };

/// A landmark chosen for the frame.
struct SelectedLandmark {
  LandmarkSource source = LandmarkSource::Terrain;
  /// Stable across frames: the tile's landmark id (tile.h), or for a route sample its index k
  /// along the route (at k * routeSampleSpacingM metres).
  std::uint64_t id = 0;
  Enu position;              ///< s_i: ENU metres, on the terrain or the draped road
  bool road = false;         ///< road landmark or route sample (constraint edges), else terrain
  bool onRoute = false;      ///< a road landmark or sample on the route
  double weight = 1;         ///< regionWeight at the landmark, in (0, 1]
};

struct SelectedLandmarks {
  std::vector<SelectedLandmark> landmarks;
  /// Road-landmark connectivity kept as constraint edges (Sec. 5.2): index pairs into landmarks,
  /// each pair once, smaller index first. The route's landmarks are chained in route order.
  std::vector<std::array<std::uint32_t, 2>> edges;
  int terrainCount = 0, roadCount = 0;
};

/// Selects the frame's landmarks from the given tiles (each landmark once, by id, whatever tiles
/// repeat it). `viewDirections` are the tileset's (TilesetInfo::viewDirections); when empty the
/// silhouette filter is off. `route` and carDistanceM (metres along it) give the route; route
/// points in tunnels give no landmarks (tunnels are meant to be hidden).
CLEARROUTE_DEFORM_EXPORT SelectedLandmarks selectLandmarks(const SelectionOptions& options, const CameraView& camera, const Enu& car,
                                  std::span<const TileMesh* const> tiles,
                                  std::span<const std::array<double, 3>> viewDirections, const Route& route,
                                  double carDistanceM);

}  // namespace clearroute::detail
