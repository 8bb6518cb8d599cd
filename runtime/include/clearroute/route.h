// clearroute runtime: shortest routes on a routing graph (routing_graph.h).
//
// Cost: the 3D length of the road (GraphEdge::lengthM, ENU metres). Search: A* with the straight
// 3D distance to the goal as the heuristic (admissible: no polyline is shorter than its chord),
// so the route is a shortest one. One-way roads are honoured because the graph holds only the
// permitted directed edges.
#pragma once

#include <clearroute/geodesy.h>
#include <clearroute/result.h>
#include <clearroute/routing_graph.h>

#include <cstdint>
#include <optional>
#include <vector>

namespace clearroute {

struct Route {
  std::vector<std::int64_t> nodeIds;    ///< graph nodes passed; the start and end ids are first and last
  std::vector<std::uint32_t> edges;     ///< directed edge indices, in travel order
  std::vector<Enu> points;              ///< the polyline in ENU metres (shared edge ends once)
  /// Per point: its source node id (OSM id, or synthetic < 0); 0 for a point the bake added where
  /// the road crosses a mesh triangle edge (schemas/routing-graph.md).
  std::vector<std::int64_t> pointIds;
  std::vector<double> distanceM;        ///< per point: 3D distance from the start along the polyline, metres
  std::vector<std::uint8_t> tunnel;     ///< per point: 1 when the point lies on a tunnel edge (portals included)
  /// per edge: index into `points` of its first point (its last is edgeFirstPoint[k + 1], or the
  /// final point); so segment s belongs to the edge k with edgeFirstPoint[k] <= s < its last point.
  std::vector<std::uint32_t> edgeFirstPoint;
  double lengthM = 0;                   ///< total 3D length, metres (== distanceM.back())
};

/// The shortest route between two nodes given by id (OSM node id, or synthetic). Either may be a
/// graph node or any point of an edge's polyline (a degree-2 OSM node inside an edge: found by a
/// linear scan of the points); routes then start or end part-way along that edge. Errors: an
/// unknown node id, or no route (one-way roads or disconnected parts). From == to gives a route of
/// one point and length 0. Never throws.
Result<Route> findRoute(const RoutingGraph& graph, std::int64_t fromNodeId, std::int64_t toNodeId);

/// The node nearest to `p` in horizontal (east, north) distance; empty for an empty graph.
/// Linear scan: O(nodes).
std::optional<std::uint32_t> nearestNode(const RoutingGraph& graph, const Enu& p);

}  // namespace clearroute
