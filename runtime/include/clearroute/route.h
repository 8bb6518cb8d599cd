// clearroute runtime: shortest routes on a routing graph (routing_graph.h).
//
// Cost: the 3D length of the road (GraphEdge::lengthM, ENU metres). Search: A* with the straight
// 3D distance to the goal as the heuristic (admissible: no polyline is shorter than its chord),
// so the route is a shortest one. One-way roads are honoured because the graph holds only the
// permitted directed edges.
#pragma once

#include <clearroute/nav_export.h>
#include <clearroute/geodesy.h>
#include <clearroute/result.h>
#include <clearroute/routing_graph.h>

#include <cstdint>
#include <optional>
#include <vector>

namespace clearroute {

struct Route {
  /// Graph nodes passed, in order; the start and end ids are first and last (for a matched route,
  /// route_match.h, the ids of its first and last points: 0 where it starts or ends off a node).
  std::vector<std::int64_t> nodeIds;
  std::vector<std::uint32_t> edges;  ///< directed edge indices, in travel order
  std::vector<Enu> points;           ///< the polyline in ENU metres (shared edge ends once)
  /// Per point: its source node id (OSM id, or synthetic < 0); 0 for a point that stands for no
  /// node: one the bake added where the road crosses a mesh triangle edge
  /// (schemas/routing-graph.md), or one a matched route added (route_match.h: where it joins or
  /// leaves a road part-way along a segment, and its points off the roads).
  std::vector<std::int64_t> pointIds;
  std::vector<double> distanceM;     ///< per point: 3D distance from the start along the polyline, metres
  std::vector<std::uint8_t> tunnel;  ///< per point: 1 when the point lies on a tunnel edge (portals included)
  /// per edge: index into `points` of its first point (its last is edgeFirstPoint[k + 1], or the
  /// final point); so segment s belongs to the edge k with edgeFirstPoint[k] <= s < its last point.
  /// A matched route's stretches off the roads (route_match.h, MatchedRoute::unmatched) belong
  /// to no edge.
  std::vector<std::uint32_t> edgeFirstPoint;
  double lengthM = 0;  ///< total 3D length, metres (== distanceM.back())
};

/// The shortest route between two nodes given by id (OSM node id, or synthetic). Either may be a
/// graph node or any point of an edge's polyline (a degree-2 OSM node inside an edge: found by a
/// linear scan of the points); routes then start or end part-way along that edge. Errors: an
/// unknown node id, or no route (one-way roads or disconnected parts). From == to gives a route of
/// one point and length 0. Never throws.
CLEARROUTE_NAV_EXPORT Result<Route> findRoute(const RoutingGraph& graph, std::int64_t fromNodeId, std::int64_t toNodeId);

/// A position on a directed edge: on its travel-order segment k (from point k towards k + 1) at
/// the fraction t in [0, 1) of the segment; t == 0 is point k itself (k == pointCount - 1, t == 0:
/// the edge's end).
struct EdgePosition {
  std::uint32_t k = 0;
  double t = 0;
};

/// The ENU point (metres) at `at` on directed edge `edge`, interpolated linearly in 3D on its
/// segment. Precondition: edge < graph.edges.size(), `at` on the edge.
CLEARROUTE_NAV_EXPORT Enu pointAt(const RoutingGraph& graph, std::uint32_t edge, EdgePosition at);

/// Assembles a Route piece by piece: travel along directed edges, and points off the graph.
/// findRoute and matchRoute (route_match.h) both build their routes with it, so the two agree on
/// every field. Not thread-safe (one builder per route); the graph must outlive it.
class CLEARROUTE_NAV_EXPORT RouteBuilder {
 public:
  explicit RouteBuilder(const RoutingGraph& graph) : graph_(graph) {}

  /// Travel along `edge` from `from` to `to` (not before `from`; equal positions add nothing).
  /// The point at `from` is appended first unless the route is already there (the previous leg
  /// ended at this edge's start node). Points take the graph's ids at points, 0 part-way along a
  /// segment; a tunnel edge flags all its points, its first (the portal) included. Reaching the
  /// edge's end appends its end node's id to nodeIds.
  void addLeg(std::uint32_t edge, EdgePosition from, EdgePosition to);
  /// A point off the graph (a matched route's stretch away from the roads): id 0, not a tunnel.
  void addFreePoint(const Enu& p);
  [[nodiscard]] bool empty() const { return route_.points.empty(); }
  [[nodiscard]] std::size_t pointCount() const { return route_.points.size(); }
  [[nodiscard]] const Enu& lastPoint() const { return route_.points.back(); }
  /// The route: distances (3D, from the first point), length, and nodeIds closed with the last
  /// point's id. The builder is left empty.
  [[nodiscard]] Route finish();

 private:
  void addPoint(const Enu& p, std::int64_t id, bool tunnel);
  const RoutingGraph& graph_;
  Route route_;
  std::optional<std::uint32_t> atNode_;  // the graph node the route's last point is, if it is one
};

/// The route's points from `fromM` to `toM` metres along it (Route::distanceM, both ends included),
/// ENU metres; empty when fewer than 2 (a slice to draw or to prefetch tiles along). Pure.
CLEARROUTE_NAV_EXPORT std::vector<Enu> routeSlice(const Route& route, double fromM, double toM);

/// The node nearest to `p` in horizontal (east, north) distance; empty for an empty graph.
/// Linear scan: O(nodes).
CLEARROUTE_NAV_EXPORT std::optional<std::uint32_t> nearestNode(const RoutingGraph& graph, const Enu& p);

}  // namespace clearroute
