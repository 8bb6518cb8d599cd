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
#pragma once

#include <clearroute/camera.h>
#include <clearroute/route.h>
#include <clearroute/tile.h>

#include <array>
#include <cstdint>
#include <span>
#include <vector>

namespace clearroute {

/// The double-sized screen of Sec. 4.4, as a factor on the viewport's NDC extent.
inline constexpr double kDefaultRegionScreenScale = 2.0;
/// Radius of the deformation area around the car, metres. The paper leaves it open. Why 5 km: the
/// route is measured 3 km ahead of the car (visibility.h) and the camera is ~0.7 km behind it, so
/// every occluder of a measured route point lies within ~3.5 km of the car; the last 1.5 km are
/// the fade band, far enough from the eye that incoming landmarks are not perceived (Sec. 6.2).
inline constexpr double kDefaultRegionRadiusM = 5000;

/// Where the deformation acts and how its boundary fades.
struct RegionOptions {
  double radiusM = kDefaultRegionRadiusM;          ///< horizontal distance from the car, metres, > 0
  double screenScale = kDefaultRegionScreenScale;  ///< NDC half-extent of the region's screen, >= 1
  double radialFadeM = 1500;  ///< width of the fade band inside the radius, metres (0 < fade <= radius)
  double screenFadeNdc = 0.5; ///< width of the fade band inside the screen edge, NDC units (> 0)
};

/// Weight in [0, 1] of the world point `p` (ENU metres) in the deformation area of the camera with
/// the car at `car`: 1 well inside, a smoothstep down to 0 across the fade bands, 0 outside or
/// behind the eye. Continuous in p, the camera and the car, so faded landmarks enter smoothly.
double regionWeight(const RegionOptions& options, const CameraView& camera, const Enu& car, const Enu& p);

/// Which landmarks are selected (Sec. 4.4), with defaults and reasons.
struct SelectionOptions {
  RegionOptions region;
  /// Keep only terrain landmarks that lie on a silhouette for a sampled view direction within
  /// silhouetteAngleDeg of the direction from the eye to the landmark (their view mask, tile.h).
  /// A landmark that is not a silhouette from here cannot hide anything behind it, and dropping it
  /// halves the landmark count. 18 deg: 1.4 times the mean spacing of the bake's 128 directions
  /// on the hemisphere (13 deg), so at least one sampled direction is always in reach.
  bool silhouettesForView = true;
  double silhouetteAngleDeg = 18;
  /// Road landmarks on other roads within this distance (metres, horizontal) of a junction on the
  /// route are kept too, so the shapes of the roads leaving the route survive (Sec. 4.4, Fig. 5b).
  double junctionRadiusM = 300;
  /// Where we add to the paper: points of the route itself every routeSampleSpacingM metres
  /// (route distance) become road landmarks too (0 = off, the paper's road landmarks only). The
  /// paper's road landmarks sit at curvature extrema, inflections, junctions and dead ends; on a
  /// long straight or gently bending stretch behind a ridge they are too sparse for the side test
  /// (Sec. 5.2) to keep the ridge's landmarks off the route between them.
  double routeSampleSpacingM = 100;
};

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
SelectedLandmarks selectLandmarks(const SelectionOptions& options, const CameraView& camera, const Enu& car,
                                  std::span<const TileMesh* const> tiles,
                                  std::span<const std::array<double, 3>> viewDirections, const Route& route,
                                  double carDistanceM);

}  // namespace clearroute
