#include <clearroute/route.h>

#include <algorithm>
#include <cmath>
#include <exception>
#include <functional>
#include <limits>
#include <queue>
#include <string>

namespace clearroute {
namespace {

double distance3(const Enu& a, const Enu& b) {
  const double dx = b.e - a.e, dy = b.n - a.n, dz = b.u - a.u;
  return std::sqrt(dx * dx + dy * dy + dz * dz);
}

constexpr std::uint32_t kNone = std::numeric_limits<std::uint32_t>::max();

/// Length along an edge between travel-order points k0 <= k1.
double along(const RoutingGraph& g, const GraphEdge& e, std::uint32_t k0, std::uint32_t k1) {
  double s = 0;
  for (std::uint32_t k = k0 + 1; k <= k1; ++k) s += distance3(g.edgePoint(e, k - 1), g.edgePoint(e, k));
  return s;
}

/// Where a route may start or end: a graph node, or an interior point of some directed edges.
struct Place {
  std::optional<std::uint32_t> node;
  std::vector<std::pair<std::uint32_t, std::uint32_t>> onEdges;  // (directed edge, travel-order point index)
  Enu position;
};

std::optional<Place> locate(const RoutingGraph& g, std::int64_t id) {
  Place place;
  if (const auto n = g.findNode(id)) {
    place.node = *n;
    place.position = g.nodes[*n].position;
    return place;
  }
  // An interior point (a degree-2 source node): a linear scan of the points, then of the edges.
  // Id 0 marks the points the bake inserted where a road crosses the terrain mesh: no node.
  if (id == 0) return std::nullopt;
  std::size_t at = g.pointIds.size();
  for (std::size_t k = 0; k < g.pointIds.size(); ++k)
    if (g.pointIds[k] == id) {
      at = k;
      break;
    }
  if (at == g.pointIds.size()) return std::nullopt;
  place.position = g.points[at];
  for (std::uint32_t e = 0; e < g.edges.size(); ++e) {
    const GraphEdge& edge = g.edges[e];
    if (at <= edge.pointOffset || at >= static_cast<std::size_t>(edge.pointOffset) + edge.pointCount - 1) continue;
    const auto i = static_cast<std::uint32_t>(at - edge.pointOffset);
    place.onEdges.push_back({e, edge.reversed() ? edge.pointCount - 1 - i : i});
  }
  if (place.onEdges.empty()) return std::nullopt;
  return place;
}

/// One piece of the route: travel-order points k0..k1 of a directed edge.
struct Leg {
  std::uint32_t edge;
  std::uint32_t k0, k1;
};

void search(const RoutingGraph& g, std::int64_t fromId, std::int64_t toId, Result<Route>& result) {
  const std::size_t n = g.nodes.size();
  if (g.outOffsets.size() != n + 1 || g.pointIds.size() != g.points.size()) {
    result.errors.addError("route: the graph has no indexes (it did not come from parseRoutingGraph)");
    return;
  }
  const auto start = locate(g, fromId);
  const auto goal = locate(g, toId);
  if (!start) result.errors.addError("route: unknown start node " + std::to_string(fromId));
  if (!goal) result.errors.addError("route: unknown end node " + std::to_string(toId));
  if (!start || !goal) return;

  Route route;
  if (fromId == toId) {
    route.nodeIds = {fromId};
    route.points = {start->position};
    route.pointIds = {fromId};
    route.distanceM = {0};
    route.tunnel = {0};
    if (start->onEdges.size() > 0) route.tunnel[0] = g.edges[start->onEdges[0].first].tunnel() ? 1 : 0;
    result.value = std::move(route);
    return;
  }

  // A*: the heuristic is the straight 3D distance to the goal (admissible and consistent).
  std::vector<double> dist(n, std::numeric_limits<double>::infinity());
  std::vector<std::uint32_t> via(n, kNone);  // the edge that reached the node (kNone: the start)
  std::vector<std::uint32_t> startLeg(n, kNone);  // for nodes reached from an interior start: its index in onEdges
  std::vector<std::uint8_t> done(n, 0);
  using Item = std::pair<double, std::uint32_t>;
  std::priority_queue<Item, std::vector<Item>, std::greater<>> open;
  auto h = [&](std::uint32_t v) { return distance3(g.nodes[v].position, goal->position); };
  auto relax = [&](std::uint32_t v, double d, std::uint32_t edge, std::uint32_t leg) {
    if (d < dist[v]) {
      dist[v] = d;
      via[v] = edge;
      startLeg[v] = leg;
      open.push({d + h(v), v});
    }
  };

  double best = std::numeric_limits<double>::infinity();
  std::vector<Leg> bestTail;     // the goal's partial leg, or the direct leg
  std::uint32_t bestNode = kNone;  // the graph node the tail starts from (kNone: direct)

  if (start->node) {
    relax(*start->node, 0, kNone, kNone);
  } else {
    for (std::uint32_t i = 0; i < start->onEdges.size(); ++i) {
      const auto [e, k] = start->onEdges[i];
      const GraphEdge& edge = g.edges[e];
      relax(edge.to, along(g, edge, k, edge.pointCount - 1), kNone, i);
      // Start and goal inside the same edge, the goal further on.
      for (const auto& [ge, gk] : goal->onEdges)
        if (ge == e && gk > k) {
          const double d = along(g, edge, k, gk);
          if (d < best) {
            best = d;
            bestTail = {Leg{e, k, gk}};
            bestNode = kNone;
          }
        }
    }
  }
  // Goal candidates: the goal node itself, or for an interior goal the start of each edge holding it.
  auto offerGoal = [&](std::uint32_t v) {
    if (goal->node) {
      if (v == *goal->node && dist[v] < best) {
        best = dist[v];
        bestTail.clear();
        bestNode = v;
      }
      return;
    }
    for (const auto& [e, k] : goal->onEdges) {
      const GraphEdge& edge = g.edges[e];
      if (edge.from != v) continue;
      const double d = dist[v] + along(g, edge, 0, k);
      if (d < best) {
        best = d;
        bestTail = {Leg{e, 0, k}};
        bestNode = v;
      }
    }
  };

  while (!open.empty()) {
    const auto [key, v] = open.top();
    if (key >= best) break;
    open.pop();
    if (done[v]) continue;
    done[v] = 1;
    offerGoal(v);
    for (const std::uint32_t e : g.outgoing(v)) {
      const GraphEdge& edge = g.edges[e];
      relax(edge.to, dist[v] + edge.lengthM, e, kNone);
    }
  }
  if (!std::isfinite(best)) {
    result.errors.addError("route: no route from node " + std::to_string(fromId) + " to node " + std::to_string(toId));
    return;
  }

  // Legs in travel order.
  std::vector<Leg> legs;
  if (bestNode != kNone) {
    for (std::uint32_t v = bestNode;;) {
      if (via[v] == kNone) {
        if (startLeg[v] != kNone) {
          const auto [e, k] = start->onEdges[startLeg[v]];
          legs.push_back({e, k, g.edges[e].pointCount - 1});
        }
        break;
      }
      const GraphEdge& edge = g.edges[via[v]];
      legs.push_back({via[v], 0, edge.pointCount - 1});
      v = edge.from;
    }
    std::reverse(legs.begin(), legs.end());
  }
  legs.insert(legs.end(), bestTail.begin(), bestTail.end());

  RouteBuilder builder(g);
  for (const Leg& leg : legs) builder.addLeg(leg.edge, EdgePosition{leg.k0, 0}, EdgePosition{leg.k1, 0});
  route = builder.finish();
  result.value = std::move(route);
}

}  // namespace

Enu pointAt(const RoutingGraph& graph, std::uint32_t edge, EdgePosition at) {
  const GraphEdge& e = graph.edges[edge];
  const Enu& a = graph.edgePoint(e, at.k);
  if (at.t == 0 || at.k + 1 >= e.pointCount) return a;
  const Enu& b = graph.edgePoint(e, at.k + 1);
  return {a.e + at.t * (b.e - a.e), a.n + at.t * (b.n - a.n), a.u + at.t * (b.u - a.u)};
}

void RouteBuilder::addPoint(const Enu& p, std::int64_t id, bool tunnel) {
  if (route_.points.empty()) route_.nodeIds.push_back(id);
  route_.points.push_back(p);
  route_.pointIds.push_back(id);
  route_.tunnel.push_back(tunnel ? 1 : 0);
}

void RouteBuilder::addLeg(std::uint32_t edgeIndex, EdgePosition from, EdgePosition to) {
  if (to.k < from.k || (to.k == from.k && to.t <= from.t)) return;  // nothing to travel
  const GraphEdge& edge = graph_.edges[edgeIndex];
  const bool tunnel = edge.tunnel();
  auto idAt = [&](EdgePosition at) { return at.t == 0 ? graph_.pointIds[graph_.edgePointIndex(edge, at.k)] : 0; };
  const bool atStartNode = from.k == 0 && from.t == 0 && atNode_ == edge.from;
  if (!atStartNode) addPoint(pointAt(graph_, edgeIndex, from), idAt(from), tunnel);
  if (tunnel) route_.tunnel.back() = 1;  // the portal
  route_.edges.push_back(edgeIndex);
  route_.edgeFirstPoint.push_back(static_cast<std::uint32_t>(route_.points.size() - 1));
  for (std::uint32_t k = from.k + 1; k <= to.k; ++k)
    addPoint(graph_.edgePoint(edge, k), graph_.pointIds[graph_.edgePointIndex(edge, k)], tunnel);
  if (to.t > 0) addPoint(pointAt(graph_, edgeIndex, to), 0, tunnel);
  atNode_.reset();
  if (to.k == edge.pointCount - 1 && to.t == 0) {
    route_.nodeIds.push_back(graph_.nodes[edge.to].id);
    atNode_ = edge.to;
  }
}

void RouteBuilder::addFreePoint(const Enu& p) {
  addPoint(p, 0, false);
  atNode_.reset();
}

Route RouteBuilder::finish() {
  Route route = std::move(route_);
  route_ = Route{};
  atNode_.reset();
  if (route.points.empty()) return route;
  if (route.nodeIds.size() == 1 || route.nodeIds.back() != route.pointIds.back())
    route.nodeIds.push_back(route.pointIds.back());
  route.distanceM.resize(route.points.size());
  route.distanceM[0] = 0;
  for (std::size_t k = 1; k < route.points.size(); ++k)
    route.distanceM[k] = route.distanceM[k - 1] + distance3(route.points[k - 1], route.points[k]);
  route.lengthM = route.distanceM.back();
  return route;
}

Result<Route> findRoute(const RoutingGraph& graph, std::int64_t fromNodeId, std::int64_t toNodeId) {
  Result<Route> result;
  try {
    search(graph, fromNodeId, toNodeId, result);
  } catch (const std::exception& e) {
    result.value.reset();
    result.errors.addError(std::string("route: ") + e.what());
  }
  return result;
}

std::optional<std::uint32_t> nearestNode(const RoutingGraph& graph, const Enu& p) {
  std::optional<std::uint32_t> best;
  double bestD = std::numeric_limits<double>::infinity();
  for (std::uint32_t k = 0; k < graph.nodes.size(); ++k) {
    const Enu& q = graph.nodes[k].position;
    const double d = (q.e - p.e) * (q.e - p.e) + (q.n - p.n) * (q.n - p.n);
    if (d < bestD) {
      bestD = d;
      best = k;
    }
  }
  return best;
}

std::vector<Enu> routeSlice(const Route& route, double fromM, double toM) {
  std::vector<Enu> out;
  for (std::size_t k = 0; k < route.points.size() && k < route.distanceM.size(); ++k) {
    const double d = route.distanceM[k];
    if (d >= fromM && d <= toM) out.push_back(route.points[k]);
  }
  if (out.size() < 2) out.clear();
  return out;
}

}  // namespace clearroute
