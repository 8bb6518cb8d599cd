#include "drive_scene.h"

#include <clearroute/routing_graph.h>

namespace clearroute::tools {

std::vector<RenderLine> driveLines(std::span<const std::shared_ptr<const TileMesh>> tiles, const Route& route,
                                   double carDistanceM, const VisibilityOptions& visibility, const PointMap& map) {
  const double depthBiasM = visibility.depthBiasM, slope = visibility.depthSlopeBiasPx;
  std::vector<RenderLine> lines;
  for (const auto& tile : tiles)
    for (const auto& road : tile->roads) {
      std::vector<Enu> pts;
      pts.reserve(road.points.size());
      for (const auto& p : road.points) {
        const Enu e{p[0], p[1], p[2]};
        pts.push_back(map ? map(e, (road.flags & kEdgeTunnel) != 0) : e);
      }
      lines.push_back({std::move(pts), kRoadLine.rgb, kRoadLine.widthPx, true, depthBiasM, slope});
    }
  lines.push_back(
      {routeSlice(route, 0, carDistanceM), kPastRouteLine.rgb, kPastRouteLine.widthPx, true, depthBiasM, slope});
  lines.push_back({routeSlice(route, carDistanceM, route.lengthM), kRouteAheadLine.rgb, kRouteAheadLine.widthPx, true,
                   depthBiasM, slope});
  return lines;
}

}  // namespace clearroute::tools
