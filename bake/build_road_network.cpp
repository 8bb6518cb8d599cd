#include "coordinate_transform.h"
#include "build_road_network.h"

#include "bake_error.h"

#include <ogr_spatialref.h>

#include <algorithm>
#include <cmath>
#include <map>
#include <memory>
#include <tuple>

namespace clearroute::bake {
namespace {

constexpr const char* kStage = "build_road_network";

struct Vertex {
  std::int64_t id = 0;
  double e = 0, n = 0;
  bool valid = true;
  bool boundary = false;
};

/// Liang–Barsky: the parameter range [t0, t1] of P + t (Q - P) inside the rectangle.
bool clipSegment(const Vertex& p, const Vertex& q, const ClipRect& r, double& t0, double& t1) {
  t0 = 0;
  t1 = 1;
  const double dx = q.e - p.e, dy = q.n - p.n;
  const double ps[4] = {-dx, dx, -dy, dy};
  const double qs[4] = {p.e - r.minE, r.maxE - p.e, p.n - r.minN, r.maxN - p.n};
  for (int k = 0; k < 4; ++k) {
    if (ps[k] == 0) {
      if (qs[k] < 0) return false;
      continue;
    }
    const double t = qs[k] / ps[k];
    if (ps[k] < 0) {
      t0 = std::max(t0, t);
    } else {
      t1 = std::min(t1, t);
    }
    if (t0 > t1) return false;
  }
  return true;
}

struct Piece {
  std::uint32_t way = 0;
  std::vector<std::uint32_t> v;  // vertex indices
};

RoadNetwork buildFromProjected(const RoadSet& roads, std::vector<Vertex> verts, const ClipRect& rect) {
  RoadNetwork net;
  NetworkCounts& c = net.counts;
  c.waysIn = static_cast<std::int64_t>(roads.ways.size());
  for (const auto& v : verts)
    if (!v.valid) ++c.unprojectedNodes;

  std::int64_t nextSynthetic = -1;
  for (const auto& v : verts) nextSynthetic = std::min(nextSynthetic, v.id - 1);

  // Crossing points, keyed by (lower vertex, higher vertex, 0: at t0 / 1: at t1 of lower -> higher).
  std::map<std::tuple<std::uint32_t, std::uint32_t, int>, std::uint32_t> crossings;
  auto crossing = [&](std::uint32_t lo, std::uint32_t hi, int side, double t) {
    const auto key = std::make_tuple(lo, hi, side);
    if (const auto it = crossings.find(key); it != crossings.end()) return it->second;
    const Vertex& p = verts[lo];
    const Vertex& q = verts[hi];
    Vertex x;
    x.id = nextSynthetic--;
    x.e = std::clamp(p.e + t * (q.e - p.e), rect.minE, rect.maxE);
    x.n = std::clamp(p.n + t * (q.n - p.n), rect.minN, rect.maxN);
    x.boundary = true;
    verts.push_back(x);
    ++c.boundaryPoints;
    const auto index = static_cast<std::uint32_t>(verts.size() - 1);
    crossings.emplace(key, index);
    return index;
  };

  std::vector<Piece> pieces;
  for (std::uint32_t w = 0; w < roads.ways.size(); ++w) {
    const RoadWay& way = roads.ways[w];
    bool open = false, clipped = false, any = false;
    Piece cur;
    cur.way = w;
    auto close = [&](bool cutHere) {
      if (!open) return;
      if (cutHere) verts[cur.v.back()].boundary = true;
      pieces.push_back(std::move(cur));
      cur = Piece{};
      cur.way = w;
      open = false;
    };
    for (std::size_t k = 0; k + 1 < way.nodes.size(); ++k) {
      const std::uint32_t a = way.nodes[k], b = way.nodes[k + 1];
      if (!verts[a].valid || !verts[b].valid) {
        close(true);
        clipped = true;
        continue;
      }
      const double len = std::hypot(verts[b].e - verts[a].e, verts[b].n - verts[a].n);
      c.kmIn += len / 1000.0;
      const std::uint32_t lo = std::min(a, b), hi = std::max(a, b);
      double t0c = 0, t1c = 0;
      const bool hit = clipSegment(verts[lo], verts[hi], rect, t0c, t1c);
      const bool forward = a == lo;
      const double t0 = forward ? t0c : 1 - t1c, t1 = forward ? t1c : 1 - t0c;
      const bool zeroLength = len == 0;
      if (!hit || (!(t1 > t0) && !zeroLength)) {
        close(true);
        clipped = true;
        continue;
      }
      c.kmKept += len * (t1 - t0) / 1000.0;
      if (t0 > 0 || t1 < 1) clipped = true;
      std::uint32_t start = a;
      if (t0 > 0) {
        close(true);  // cannot happen in exact arithmetic: an open piece ends inside
        start = forward ? crossing(lo, hi, 0, t0c) : crossing(lo, hi, 1, t1c);
      }
      if (!open) {
        if (k > 0 && start == a) verts[a].boundary = true;  // the way re-enters at a vertex on the boundary
        cur.v.push_back(start);
        open = true;
      }
      any = true;
      if (t1 < 1) {
        cur.v.push_back(forward ? crossing(lo, hi, 1, t1c) : crossing(lo, hi, 0, t0c));
        close(false);
      } else {
        cur.v.push_back(b);
      }
    }
    close(false);
    if (any) {
      ++c.waysKept;
      if (clipped) ++c.waysClipped;
    } else {
      ++c.waysOutside;
    }
  }
  c.kmClipped = std::max(0.0, c.kmIn - c.kmKept);

  // Degrees and topology nodes.
  std::vector<int> degree(verts.size(), 0);
  std::vector<std::uint8_t> topo(verts.size(), 0);
  for (const auto& p : pieces) {
    const std::size_t m = p.v.size();
    for (std::size_t k = 0; k < m; ++k) degree[p.v[k]] += (k == 0 || k + 1 == m) ? 1 : 2;
    topo[p.v.front()] = topo[p.v.back()] = 1;
  }
  for (std::size_t k = 0; k < verts.size(); ++k)
    if ((degree[k] != 0 && degree[k] != 2) || (degree[k] != 0 && verts[k].boundary)) topo[k] = 1;

  std::vector<std::int64_t> nodeOf(verts.size(), -1);
  auto nodeIndex = [&](std::uint32_t v) {
    if (nodeOf[v] < 0) {
      nodeOf[v] = static_cast<std::int64_t>(net.nodes.size());
      NetworkNode node;
      node.id = verts[v].id;
      node.easting = verts[v].e;
      node.northing = verts[v].n;
      node.degree = degree[v];
      if (degree[v] >= 3) {
        node.kind = NodeKind::Junction;
      } else if (verts[v].boundary) {
        node.kind = NodeKind::Boundary;
      } else if (degree[v] == 1) {
        node.kind = NodeKind::DeadEnd;
      } else {
        node.kind = NodeKind::Joint;
      }
      net.nodes.push_back(node);
    }
    return static_cast<std::uint32_t>(nodeOf[v]);
  };

  for (const auto& p : pieces) {
    const RoadWay& way = roads.ways[p.way];
    NetworkEdge edge;
    auto startEdge = [&](std::uint32_t v) {
      edge = NetworkEdge{};
      edge.from = nodeIndex(v);
      edge.wayId = way.id;
      edge.roadClass = way.roadClass;
      edge.highway = way.highway;
      edge.name = way.name;
      edge.ref = way.ref;
      edge.oneway = way.oneway;
      edge.tunnel = way.tunnel;
      edge.bridge = way.bridge;
      edge.points.push_back({verts[v].e, verts[v].n, kNoHeight, verts[v].id});
    };
    startEdge(p.v.front());
    for (std::size_t k = 1; k < p.v.size(); ++k) {
      const std::uint32_t v = p.v[k];
      edge.points.push_back({verts[v].e, verts[v].n, kNoHeight, verts[v].id});
      if (topo[v]) {
        edge.to = nodeIndex(v);
        net.edges.push_back(std::move(edge));
        if (k + 1 < p.v.size()) startEdge(v);
      }
    }
  }

  c.nodes = static_cast<std::int64_t>(net.nodes.size());
  for (const auto& n : net.nodes) {
    c.junctions += n.kind == NodeKind::Junction;
    c.deadEnds += n.kind == NodeKind::DeadEnd;
    c.joints += n.kind == NodeKind::Joint;
    c.boundaryNodes += n.kind == NodeKind::Boundary;
  }
  // The cap on parallel edges: one way running back and forth between two nodes makes an edge
  // per pass.
  std::map<std::pair<std::uint32_t, std::uint32_t>, int> perPair;
  for (const auto& e : net.edges) {
    const int n = ++perPair[{std::min(e.from, e.to), std::max(e.from, e.to)}];
    if (n > kMaxEdgesPerNodePair)
      throw BakeError(ExitCode::RoadsUnreadable, kStage, roads.source,
                      "more than " + std::to_string(kMaxEdgesPerNodePair) + " edges join nodes " +
                          std::to_string(net.nodes[e.from].id) + " and " + std::to_string(net.nodes[e.to].id) +
                          " (way " + std::to_string(e.wayId) + " runs back and forth between them); the road file is broken there");
  }
  c.edges = static_cast<std::int64_t>(net.edges.size());
  for (const auto& e : net.edges) {
    c.onewayEdges += e.oneway;
    c.tunnelEdges += e.tunnel;
    c.bridgeEdges += e.bridge;
  }
  return net;
}

std::vector<Vertex> baseVertices(const RoadSet& roads) {
  std::vector<Vertex> verts(roads.nodes.size());
  for (std::size_t k = 0; k < verts.size(); ++k) verts[k].id = roads.nodes[k].id;
  return verts;
}


}  // namespace

ClipRect gridRect(const GridPlan& plan) {
  return {plan.originE, plan.originN, plan.originE + (plan.verticesX - 1) * plan.spacingM,
          plan.originN + (plan.verticesY - 1) * plan.spacingM};
}

RoadNetwork buildRoadNetwork(const RoadSet& roads, const ProjectFn& project, const ClipRect& rect) {
  std::vector<Vertex> verts = baseVertices(roads);
  for (std::size_t k = 0; k < verts.size(); ++k) {
    double e = 0, n = 0;
    verts[k].valid = project(roads.nodes[k].lonDeg, roads.nodes[k].latDeg, e, n) && std::isfinite(e) && std::isfinite(n);
    verts[k].e = e;
    verts[k].n = n;
  }
  return buildFromProjected(roads, std::move(verts), rect);
}

RoadNetwork buildRoadNetwork(const RoadSet& roads, const std::string& crsWkt, const ClipRect& rect) {
  OGRSpatialReference geo, target;
  geo.importFromEPSG(4326);
  if (target.SetFromUserInput(crsWkt.c_str()) != OGRERR_NONE)
    throw BakeError(ExitCode::Internal, kStage, roads.source, "the bake CRS is not a valid CRS definition");
  geo.SetAxisMappingStrategy(OAMS_TRADITIONAL_GIS_ORDER);
  target.SetAxisMappingStrategy(OAMS_TRADITIONAL_GIS_ORDER);
  TransformPtr ct(OGRCreateCoordinateTransformation(&geo, &target));
  if (!ct) throw BakeError(ExitCode::Internal, kStage, roads.source, "cannot transform WGS84 into the bake CRS");

  std::vector<Vertex> verts = baseVertices(roads);
  const std::size_t n = verts.size();
  std::vector<double> xs(n), ys(n);
  std::vector<int> ok(n, 0);
  for (std::size_t k = 0; k < n; ++k) {
    xs[k] = roads.nodes[k].lonDeg;
    ys[k] = roads.nodes[k].latDeg;
  }
  constexpr std::size_t kChunk = 1 << 20;  // GDAL 3.6 takes an int count
  for (std::size_t k = 0; k < n; k += kChunk) {
    const std::size_t m = std::min(kChunk, n - k);
    ct->Transform(static_cast<int>(m), xs.data() + k, ys.data() + k, nullptr, ok.data() + k);
  }
  for (std::size_t k = 0; k < n; ++k) {
    verts[k].e = xs[k];
    verts[k].n = ys[k];
    verts[k].valid = ok[k] != 0 && std::isfinite(xs[k]) && std::isfinite(ys[k]);
  }
  RoadNetwork net = buildFromProjected(roads, std::move(verts), rect);
  net.crsWkt = crsWkt;
  return net;
}

RoadNetwork buildRoadNetwork(const RoadSet& roads, const GridPlan& plan) {
  return buildRoadNetwork(roads, plan.crsWkt, gridRect(plan));
}

std::int64_t drapeRoadNetwork(RoadNetwork& network, const std::function<double(double e, double n)>& heightAt) {
  std::int64_t missing = 0;
  auto set = [&](double e, double n, double& h) {
    const double v = heightAt(e, n);
    h = std::isfinite(v) ? v : kNoHeight;
    if (!std::isfinite(v)) ++missing;
  };
  for (auto& node : network.nodes) set(node.easting, node.northing, node.heightM);
  for (auto& edge : network.edges)
    for (auto& p : edge.points) set(p.easting, p.northing, p.heightM);
  return missing;
}

double length2d(const NetworkEdge& edge) {
  double s = 0;
  for (std::size_t k = 1; k < edge.points.size(); ++k)
    s += std::hypot(edge.points[k].easting - edge.points[k - 1].easting,
                    edge.points[k].northing - edge.points[k - 1].northing);
  return s;
}

double length3d(const NetworkEdge& edge) {
  double s = 0;
  for (std::size_t k = 1; k < edge.points.size(); ++k) {
    const auto& a = edge.points[k - 1];
    const auto& b = edge.points[k];
    const double dh = std::isfinite(a.heightM) && std::isfinite(b.heightM) ? b.heightM - a.heightM : 0.0;
    const double dx = b.easting - a.easting, dy = b.northing - a.northing;
    s += std::sqrt(dx * dx + dy * dy + dh * dh);
  }
  return s;
}

void interpolateTunnelHeights(RoadNetwork& network) {
  auto& nodes = network.nodes;
  auto& edges = network.edges;
  const std::size_t n = nodes.size();
  std::vector<std::vector<std::uint32_t>> incident(n);
  for (std::uint32_t e = 0; e < edges.size(); ++e) {
    incident[edges[e].from].push_back(e);
    if (edges[e].to != edges[e].from) incident[edges[e].to].push_back(e);
  }

  // Known heights: the node's, else an incident edge's end point.
  std::vector<double> h(n, kNoHeight);
  for (std::size_t v = 0; v < n; ++v) {
    h[v] = nodes[v].heightM;
    for (std::uint32_t e : incident[v]) {
      if (std::isfinite(h[v])) break;
      const auto& pts = edges[e].points;
      h[v] = edges[e].from == v ? pts.front().heightM : pts.back().heightM;
    }
  }
  // Inside nodes: every incident edge is a tunnel, and not a dead end or boundary point.
  std::vector<std::uint8_t> inside(n, 0);
  for (std::size_t v = 0; v < n; ++v) {
    if (incident[v].empty() || nodes[v].kind == NodeKind::DeadEnd || nodes[v].kind == NodeKind::Boundary) continue;
    inside[v] = std::all_of(incident[v].begin(), incident[v].end(), [&](std::uint32_t e) { return edges[e].tunnel; });
  }

  // Solve each connected group of inside nodes: weighted Laplacian, conjugate gradients.
  std::vector<std::int64_t> local(n, -1);
  for (std::size_t seed = 0; seed < n; ++seed) {
    if (!inside[seed] || local[seed] >= 0) continue;
    std::vector<std::uint32_t> group{static_cast<std::uint32_t>(seed)};
    local[seed] = 0;
    for (std::size_t q = 0; q < group.size(); ++q)
      for (std::uint32_t e : incident[group[q]]) {
        const std::uint32_t o = edges[e].from == group[q] ? edges[e].to : edges[e].from;
        if (inside[o] && local[o] < 0) {
          local[o] = static_cast<std::int64_t>(group.size());
          group.push_back(o);
        }
      }
    const std::size_t m = group.size();
    std::vector<double> diag(m, 0), b(m, 0);
    std::vector<std::vector<std::pair<std::size_t, double>>> off(m);
    bool anchored = false, usable = true;
    for (std::size_t i = 0; i < m && usable; ++i)
      for (std::uint32_t e : incident[group[i]]) {
        if (edges[e].from == edges[e].to) continue;
        const std::uint32_t o = edges[e].from == group[i] ? edges[e].to : edges[e].from;
        const double w = 1.0 / std::max(length2d(edges[e]), 1e-3);
        diag[i] += w;
        if (inside[o]) {
          off[i].push_back({static_cast<std::size_t>(local[o]), w});
        } else if (std::isfinite(h[o])) {
          b[i] += w * h[o];
          anchored = true;
        } else {
          usable = false;  // a portal of unknown height: leave the group as it is
          break;
        }
      }
    if (!anchored || !usable) continue;
    auto apply = [&](const std::vector<double>& x, std::vector<double>& y) {
      for (std::size_t i = 0; i < m; ++i) {
        double s = diag[i] * x[i];
        for (const auto& [j, w] : off[i]) s -= w * x[j];
        y[i] = s;
      }
    };
    std::vector<double> x(m, 0), r = b, p = b, ap(m);
    double rr = 0;
    for (std::size_t i = 0; i < m; ++i) rr += r[i] * r[i];
    const double bb = rr;
    for (std::size_t it = 0; it < 10 * m + 10 && rr > 1e-28 * bb; ++it) {
      apply(p, ap);
      double pap = 0;
      for (std::size_t i = 0; i < m; ++i) pap += p[i] * ap[i];
      if (!(pap > 0)) break;
      const double alpha = rr / pap;
      double rrNew = 0;
      for (std::size_t i = 0; i < m; ++i) {
        x[i] += alpha * p[i];
        r[i] -= alpha * ap[i];
        rrNew += r[i] * r[i];
      }
      const double beta = rrNew / rr;
      rr = rrNew;
      for (std::size_t i = 0; i < m; ++i) p[i] = r[i] + beta * p[i];
    }
    for (std::size_t i = 0; i < m; ++i) h[group[i]] = x[i];
  }

  for (std::size_t v = 0; v < n; ++v)
    if (inside[v] || (!std::isfinite(nodes[v].heightM) && std::isfinite(h[v]))) nodes[v].heightM = h[v];

  for (auto& edge : edges) {
    if (!edge.tunnel) continue;
    const double h0 = nodes[edge.from].heightM, h1 = nodes[edge.to].heightM;
    if (!std::isfinite(h0) || !std::isfinite(h1)) continue;
    const double total = length2d(edge);
    double s = 0;
    auto& pts = edge.points;
    for (std::size_t k = 0; k < pts.size(); ++k) {
      if (k > 0) s += std::hypot(pts[k].easting - pts[k - 1].easting, pts[k].northing - pts[k - 1].northing);
      const double t = total > 0 ? s / total : 0.0;
      pts[k].heightM = h0 + (h1 - h0) * t;
    }
    pts.front().heightM = h0;
    pts.back().heightM = h1;
  }
}

}  // namespace clearroute::bake
