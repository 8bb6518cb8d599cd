// clearroute runtime: a route given as a polyline (a head unit's own router), matched to the baked
// roads of a routing graph (routing_graph.h), and single points snapped to road nodes.
//
// Why: the deformation uses the road landmarks along the route and at its junctions, found
// through Route::pointIds, so a polyline must become a Route on the graph's own edges and points.
// Method, tolerance, gaps and heights are argued, with measurements, in docs/design/route-matching.md.
//
// Method (a hidden Markov model, Viterbi): the polyline is sampled every sampleSpacingM metres
// (its own vertices included). Each sample's candidates are its perpendicular projections on
// the directed edges within toleranceM (horizontal), found in a grid index over the graph's
// segments built once. A candidate costs 0.5 (d / noiseSigmaM)^2 for its distance d; a step from
// one sample's candidate to the next one's costs |g - p| / lengthBetaM, where g is the
// horizontal length of the shortest graph path between them (one-way roads honoured) and p the
// polyline's length between the samples, plus uTurnPenaltyM / lengthBetaM where the step turns
// back on the road it came by. A step is possible only when |g - p| <= 2 toleranceM:
// the graph path must be about as long as the polyline, so a polyline never "jumps" to a
// parallel road. The cheapest chain of candidates wins; consecutive steps are joined by their
// shortest graph paths, so a route given by graph nodes and handed back as its points matches
// to exactly its edges and points.
//
// Gaps: where no road lies within toleranceM (or no step is possible), the route takes the
// polyline's own points between the last matched position and the next one, with point id 0 and
// no tunnel, and the result carries a warning naming the stretch (from/to km along the route and
// its length; MatchedRoute::unmatched lists them). A matched run shorter than toleranceM of
// polyline, or whose road length differs from its polyline length by more than
// max(2 noiseSigmaM, 25 %), is taken as a gap too (a polyline crossing a road is not on it).
// Heights there: `heights` (the caller's terrain, e.g. sampled from the tiles) where it gives a
// finite value, the gap is then resampled every gapPointSpacingM metres so the route follows the
// terrain; else the polyline's own heights; else interpolated along the gap between the road
// heights at its ends. A gap has no road landmarks; the deformation's route samples
// (SelectionOptions::routeSampleSpacingM) hold the route there.
//
// Frames: ENU = the tileset frame (geodesy.h), metres, z up; distances along the route are 3D
// (Route::distanceM), tolerances and the matching's lengths horizontal (east, north).
// Errors (never throws): fewer than two distinct points, a non-finite coordinate, a height
// beyond kMaxRouteHeightM, more than maxPoints points or a route longer than maxLengthM
// (horizontal; twice that in 3D, along the matched route's heights), latitude
// or longitude out of range, any
// point outside the tileset's extent (grown by toleranceM: a head unit clips its route to the
// baked area first), and a graph without roads. Thread-safety: a RouteMatcher is immutable after
// construction; any number of threads may call match() at once. Snapping functions are pure.
#pragma once

#include <clearroute/nav_export.h>
#include <clearroute/geodesy.h>
#include <clearroute/result.h>
#include <clearroute/route.h>
#include <clearroute/routing_graph.h>
#include <clearroute/tileset.h>

#include <cstddef>
#include <cstdint>
#include <functional>
#include <span>
#include <vector>

namespace clearroute {

/// Largest number of points a route polyline may have (route files, matching). A 1,000 km route
/// with a point every 10 m has 100,000; beyond 200,000 the input is taken as absurd.
inline constexpr std::size_t kMaxRoutePoints = 200000;

/// Largest height a route point may have, metres, either sign (ENU u, or WGS84 height above the
/// ellipsoid): 1,000 km, far beyond any road and any tileset's curvature drop, yet small enough
/// that a route's 3D length stays within what its distances (double, sample indices) can count.
inline constexpr double kMaxRouteHeightM = 1.0e6;

/// The horizontal extent of a tileset in its ENU frame, metres.
struct EnuRect {
  double minE = 0, minN = 0, maxE = 0, maxN = 0;
};

/// The union of the tileset's tile bounding boxes (east, north), ENU metres. Pure.
CLEARROUTE_NAV_EXPORT EnuRect tilesetExtent(const TilesetInfo& tileset);

/// How a polyline is matched. Defaults and their reasons: docs/design/route-matching.md.
struct MatchOptions {
  /// A road farther than this (horizontal, metres) from the polyline is not a candidate. 25 m: a
  /// head unit's map and OSM differ by a few metres, GNSS tracks by 5-10 m, and two parallel roads
  /// 40 m apart stay out of each other's reach.
  double toleranceM = 25;
  double sampleSpacingM = 10;  ///< largest spacing of the samples along the polyline, metres (> 0)
  double noiseSigmaM = 5;      ///< the polyline's expected distance from its road, metres (> 0)
  double lengthBetaM = 5;      ///< scale of the path-length mismatch cost, metres (> 0)
  /// A U-turn (a road driven back the way it came, at a node) costs as much as this much path
  /// length mismatch (metres, >= 0): head units route none but at dead ends, and without it a
  /// noisy polyline is drawn into every short dead-end spur beside the road.
  double uTurnPenaltyM = 100;
  /// A projection closer than this to a graph point (metres) is that point, so a route's ends
  /// given as the graph's points come back as those points (with their ids).
  double vertexSnapM = 0.5;
  double gapPointSpacingM = 25;  ///< resampling of gaps when `heights` is given, metres (> 0)
  std::size_t maxPoints = kMaxRoutePoints;
  double maxLengthM = 1.0e6;  ///< the longest route accepted (horizontal), metres: 1,000 km
};

/// Terrain height (ENU up, metres) at (east, north), or NaN where unknown. Called from match()'s
/// thread only.
using HeightFunction = std::function<double(double e, double n)>;

/// A stretch of a matched route with no baked road within the tolerance.
struct UnmatchedStretch {
  std::uint32_t firstPoint = 0, lastPoint = 0;  ///< Route point indices bounding it
  double fromM = 0, toM = 0;                    ///< Route::distanceM at both ends, metres (3D)
  double lengthM = 0;                           ///< toM - fromM
};

struct MatchedRoute {
  Route route;
  std::vector<UnmatchedStretch> unmatched;  ///< in route order; each also a warning of the Result
};

/// A graph's segments in a grid index, built once, and the matching on it.
class CLEARROUTE_NAV_EXPORT RouteMatcher {
 public:
  /// Indexes `graph` (kept by reference: it must outlive the matcher). `extent`: the tileset's
  /// (tilesetExtent); points outside it, grown by the tolerance, are errors. O(segments).
  RouteMatcher(const RoutingGraph& graph, const EnuRect& extent);

  /// Matches an ENU polyline (metres; u may be NaN where the height is unknown). `heights` may be
  /// empty. Errors as in the header comment; warnings name the unmatched stretches.
  [[nodiscard]] Result<MatchedRoute> match(std::span<const Enu> polyline, const MatchOptions& options = {},
                                           const HeightFunction& heights = {}) const;
  /// The same for WGS84 points (heightM NaN where unknown), through the tileset's frame. A point
  /// without a height is placed at the height of `heights`, else of the nearest road within the
  /// tolerance, else of the frame origin, so its east/north do not lean with the frame's tilt.
  [[nodiscard]] Result<MatchedRoute> match(std::span<const Geodetic> polyline, const LocalFrame& frame,
                                           const MatchOptions& options = {}, const HeightFunction& heights = {}) const;

  [[nodiscard]] const RoutingGraph& graph() const { return graph_; }

 private:
  class Run;  // one call of match(): workspaces, candidates, Viterbi, assembly (route_match.cpp)
  struct Segment {
    std::uint32_t geometry;  // index into geometries_
    std::uint32_t index;     // stored segment: points (first + index, first + index + 1)
  };
  struct Geometry {
    std::uint32_t firstPoint = 0, pointCount = 0;
    std::uint32_t edges[2] = {0, 0};  // the directed edges over these points (1 or 2)
    std::uint32_t edgeCount = 0;
  };

  const RoutingGraph& graph_;
  EnuRect extent_;
  std::vector<Geometry> geometries_;
  std::vector<double> cumulativeM_;  // per graph point: horizontal length from its geometry's first point
  std::vector<double> edgeLengthM_;  // per directed edge: horizontal length
  std::vector<std::uint32_t> twin_;  // per directed edge: the other direction of its road, or none
  std::vector<Segment> segments_;
  double cellM_ = 100, originE_ = 0, originN_ = 0;
  int cellsE_ = 0, cellsN_ = 0;
  std::vector<std::uint32_t> cellFirst_;     // CSR: cell c holds cellSegments_[cellFirst_[c] .. cellFirst_[c + 1])
  std::vector<std::uint32_t> cellSegments_;  // segment indices
};

/// How a single point (e.g. --from/--to) is snapped.
struct SnapOptions {
  /// A point farther than this (horizontal, metres) from every road node is an error. 500 m: a
  /// head unit's destination may be a building off the road, but not another valley.
  double maxDistanceM = 500;
};

struct SnappedPoint {
  std::int64_t nodeId = 0;  ///< a graph node or an OSM node inside an edge: findRoute accepts both
  Enu position;             ///< the node's position, ENU metres
  double distanceM = 0;     ///< horizontal distance from the given point, metres
};

/// The road node (any graph point with an id, not a mesh crossing) nearest to `p` in horizontal
/// distance. Errors: a non-finite point, a graph without points, or the nearest farther than
/// maxDistanceM (the message gives the distance). Linear scan: O(points).
CLEARROUTE_NAV_EXPORT Result<SnappedPoint> snapToRoadNode(const RoutingGraph& graph, const Enu& p, const SnapOptions& options = {});
/// The same for a WGS84 point (lat/lon checked; heightM NaN allowed) through the tileset's frame.
CLEARROUTE_NAV_EXPORT Result<SnappedPoint> snapToRoadNode(const RoutingGraph& graph, const LocalFrame& frame, const Geodetic& p,
                                    const SnapOptions& options = {});

}  // namespace clearroute
