// clearroute runtime: route files, read into WGS84 points for route matching (route_match.h).
//
// Formats:
//   GeoJSON (RFC 7946): a LineString, as a bare geometry, a Feature, a FeatureCollection or a
//     GeometryCollection holding exactly one line geometry (Points and Polygons beside it are
//     ignored); a MultiLineString is joined into one line when each part starts where the one
//     before it ends (within kRoutePartJoinM). Positions are [lon, lat] or [lon, lat, height]
//     (height above the WGS84 ellipsoid; further numbers are ignored).
//   GPX 1.0/1.1: one track (trk/trkseg/trkpt, its segments joined as a MultiLineString's parts)
//     or one route (rte/rtept); lat and lon attributes, an optional <ele> (metres). Waypoints are
//     ignored. A DOCTYPE is refused (no entity expansion on untrusted input).
// The format is told by the content (a '{' opens GeoJSON, a '<' GPX), not by the file name.
//
// Output: points in file order, WGS84 degrees; heightM is NaN where the file gives none.
// Heights are taken as they come: GPX <ele> is usually above the geoid, not the ellipsoid;
// route matching uses them only off the baked roads, where a height function should win anyway.
// Errors (never throws): one line naming the file and the problem: too large, not JSON or not
// XML (with the byte or line), no line geometry, several, a part that does not connect, a
// coordinate that is not a number, latitude outside [-90, 90] or longitude outside [-180, 180],
// fewer than two points, more than maxPoints. Thread-safety: pure functions.
#pragma once

#include <clearroute/nav_export.h>
#include <clearroute/geodesy.h>
#include <clearroute/result.h>
#include <clearroute/route_match.h>

#include <cstddef>
#include <filesystem>
#include <string_view>
#include <vector>

namespace clearroute {

/// Consecutive parts (MultiLineString lines, GPX track segments) connect when one's last point and
/// the next one's first lie within this distance (metres, straight line in ECEF).
inline constexpr double kRoutePartJoinM = 1.0;

/// Caps on untrusted route files.
struct RouteFileLimits {
  std::size_t maxBytes = std::size_t{16} << 20;  ///< 16 MiB: about 300,000 GeoJSON positions
  std::size_t maxPoints = kMaxRoutePoints;
};

/// Parses GeoJSON text; `name` (the file name) starts every message.
CLEARROUTE_NAV_EXPORT Result<std::vector<Geodetic>> parseGeoJsonRoute(std::string_view text, std::string_view name,
                                                const RouteFileLimits& limits = {});
/// Parses GPX text; `name` starts every message.
CLEARROUTE_NAV_EXPORT Result<std::vector<Geodetic>> parseGpxRoute(std::string_view text, std::string_view name,
                                            const RouteFileLimits& limits = {});
/// Reads a GeoJSON or GPX file (told apart by its first non-blank character).
CLEARROUTE_NAV_EXPORT Result<std::vector<Geodetic>> readRouteFile(const std::filesystem::path& path, const RouteFileLimits& limits = {});

}  // namespace clearroute
