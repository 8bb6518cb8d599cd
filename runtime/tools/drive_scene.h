// What clearroute-drive draws over the terrain, shared by its views (perspective, landmark
// deformation, variational): the route and roads as lines, in the paper's colours (Takahashi et
// al. 2006, Sec. 3.1: the route thick red, other roads grey, past positions light blue).
#pragma once

#include <clearroute/render.h>
#include <clearroute/route.h>
#include <clearroute/tile.h>
#include <clearroute/visibility.h>

#include <functional>
#include <memory>
#include <span>
#include <vector>

namespace clearroute::tools {

/// Maps a point drawn on the terrain to where the view shows it (a deformation); `tunnel` is true
/// for road points in tunnels. Empty: the identity.
using PointMap = std::function<Enu(const Enu& point, bool tunnel)>;

/// How a kind of line is drawn: its colour and width (pixels).
struct DriveLineStyle {
  Rgb8 rgb;
  double widthPx = 1;
};
inline constexpr DriveLineStyle kRoadLine{{150, 150, 150}, 1.5};       ///< the tiles' other roads
inline constexpr DriveLineStyle kPastRouteLine{{150, 200, 255}, 4.0};  ///< the route behind the car
inline constexpr DriveLineStyle kRouteAheadLine{{220, 0, 0}, 6.0};     ///< the route ahead

/// The lines of a view: the tiles' roads (kRoadLine), the route behind the car (kPastRouteLine),
/// the route ahead (kRouteAheadLine), all depth-tested as the visibility metric tests (its
/// depthBiasM and depthSlopeBiasPx, visibility.h). The route is drawn as
/// given (map it before); the roads' points go through `map`.
std::vector<RenderLine> driveLines(std::span<const std::shared_ptr<const TileMesh>> tiles, const Route& route,
                                   double carDistanceM, const VisibilityOptions& visibility, const PointMap& map = {});

}  // namespace clearroute::tools
