#include "place_roads.h"

#include "bake_error.h"
#include "coordinate_transform.h"
#include "fill_voids.h"
#include "sample_dem.h"

#include <ogr_spatialref.h>
#include <tbb/enumerable_thread_specific.h>
#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>

#include <algorithm>
#include <cmath>
#include <map>
#include <numbers>
#include <thread>

namespace clearroute::bake {

namespace {

// Fractional grid coordinates of a bake-CRS point.
std::array<double, 2> gridCoordinates(const GridPlan& plan, double e, double n) {
  return {e / plan.spacingM, n / plan.spacingM};
}

// Height on the terrain mesh: linear on the cell's triangle (the bake splits cell (c, r) into
// (v00, v10, v01) and (v10, v11, v01)), from heights that are final in `window`.
double meshHeight(const VertexWindow& window, const GridPlan& plan, double fi, double fj) {
  const int c = std::clamp(static_cast<int>(std::floor(fi)), plan.data.i0, plan.data.i1 - 1);
  const int r = std::clamp(static_cast<int>(std::floor(fj)), plan.data.j0, plan.data.j1 - 1);
  const double tx = std::clamp(fi - c, 0.0, 1.0), ty = std::clamp(fj - r, 0.0, 1.0);
  const double h00 = window.heightM[window.index(c, r)], h10 = window.heightM[window.index(c + 1, r)];
  const double h01 = window.heightM[window.index(c, r + 1)], h11 = window.heightM[window.index(c + 1, r + 1)];
  if (tx + ty <= 1.0) return h00 + tx * (h10 - h00) + ty * (h01 - h00);
  return h11 + (1 - tx) * (h01 - h11) + (1 - ty) * (h10 - h11);
}

std::uint64_t splitmix64(std::uint64_t x) {
  x += 0x9e3779b97f4a7c15ULL;
  x = (x ^ (x >> 30)) * 0xbf58476d1ce4e5b9ULL;
  x = (x ^ (x >> 27)) * 0x94d049bb133111ebULL;
  return x ^ (x >> 31);
}

// Stable 64-bit ids from OSM ids: each value goes through the splitmix64 finaliser before it is
// combined, so nearby inputs (consecutive node ids) do not collide.
std::uint64_t mix(std::uint64_t h, std::uint64_t v) { return splitmix64(splitmix64(h) ^ splitmix64(v + 0x632be59bd9b4e019ULL)); }


}  // namespace

void insertMeshCrossings(NetworkEdge& edge, const GridPlan& plan) {
  if (edge.tunnel || edge.bridge || edge.points.size() < 2 || !(plan.spacingM > 0)) return;
  constexpr double kEndTolerance = 1e-9;
  std::vector<NetworkPoint> out;
  out.reserve(edge.points.size() * 2);
  std::vector<double> at;  // segment parameters of the crossings, in (0, 1)
  for (std::size_t k = 0; k + 1 < edge.points.size(); ++k) {
    const NetworkPoint& a = edge.points[k];
    const NetworkPoint& b = edge.points[k + 1];
    out.push_back(a);
    const auto ga = gridCoordinates(plan, a.easting, a.northing);
    const auto gb = gridCoordinates(plan, b.easting, b.northing);
    // The mesh's edges in grid coordinates (i, j): i = const, j = const and i + j = const, all
    // at whole numbers. Each coordinate is linear along the segment, so its crossings are too.
    at.clear();
    auto crossings = [&](double x0, double x1) {
      if (!(std::abs(x1 - x0) > 0) || !std::isfinite(x0) || !std::isfinite(x1)) return;
      const double lo = std::min(x0, x1), hi = std::max(x0, x1);
      for (double c = std::ceil(lo); c <= hi; c += 1) {
        const double t = (c - x0) / (x1 - x0);
        if (t > kEndTolerance && t < 1 - kEndTolerance) at.push_back(t);
      }
    };
    crossings(ga[0], gb[0]);
    crossings(ga[1], gb[1]);
    crossings(ga[0] + ga[1], gb[0] + gb[1]);
    std::sort(at.begin(), at.end());
    double last = 0;
    for (const double t : at) {
      if (t - last <= kEndTolerance) continue;  // through a grid vertex: three lines at once
      last = t;
      NetworkPoint p;
      p.easting = a.easting + t * (b.easting - a.easting);
      p.northing = a.northing + t * (b.northing - a.northing);
      p.meshCrossing = true;
      out.push_back(p);
    }
  }
  out.push_back(edge.points.back());
  edge.points = std::move(out);
}

void drapeRoads(RoadNetwork& network, const DemSource& dem, const GridPlan& plan, const BakeSettings& settings) {
  for (auto& edge : network.edges) insertMeshCrossings(edge, plan);
  // Every height to fill, grouped by the tile that owns it: one window read per tile.
  std::map<std::size_t, std::vector<double*>> heights;
  std::map<std::size_t, std::vector<std::array<double, 2>>> where;
  auto add = [&](double e, double n, double& h) {
    const std::size_t t = tileSlot(plan, owningTile(plan, e, n));
    heights[t].push_back(&h);
    where[t].push_back(gridCoordinates(plan, e, n));
  };
  for (auto& node : network.nodes) add(node.easting, node.northing, node.heightM);
  for (auto& edge : network.edges)
    for (auto& p : edge.points) add(p.easting, p.northing, p.heightM);
  std::vector<std::size_t> tiles;
  for (const auto& [t, unused] : heights) tiles.push_back(t);

  const int threads = settings.threads > 0 ? settings.threads : static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  tbb::task_arena arena(threads);
  tbb::enumerable_thread_specific<std::unique_ptr<DemSampler>> samplers;
  arena.execute([&] {
    tbb::parallel_for(std::size_t{0}, tiles.size(), [&](std::size_t k) {
      const std::size_t t = tiles[k];
      const auto columns = static_cast<std::size_t>(plan.tileRange.width());
      const TileAddress address{plan.tileRange.x0 + static_cast<int>(t % columns), plan.tileRange.y0 + static_cast<int>(t / columns)};
      auto& sampler = samplers.local();
      if (!sampler) sampler = std::make_unique<DemSampler>(dem, plan);
      // The same window and fill as the terrain tile, so heights agree with its mesh.
      const VertexRange tile = tileVertices(plan, address);
      constexpr VertexRange kNoPositions{0, 0, -1, -1};  // heights only: no WGS84 positions needed
      VertexWindow window;
      sampler->sample(grownRange(plan, tile, settings.voidSearchCells + 1), kNoPositions, window);
      fillVoids(window.heightM, window.state, window.range.width(), window.range.height(), settings.voidSearchCells);
      const auto& targets = heights.at(t);
      const auto& coords = where.at(t);
      for (std::size_t p = 0; p < targets.size(); ++p) *targets[p] = meshHeight(window, plan, coords[p][0], coords[p][1]);
    });
  });
  interpolateTunnelHeights(network);
}

RoadLandmarks findRoadLandmarks(const RoadNetwork& network, const GridPlan& plan, const RoadLandmarkOptions& options) {
  // Incident edges of every node.
  std::vector<std::vector<std::uint32_t>> incident(network.nodes.size());
  for (std::uint32_t e = 0; e < network.edges.size(); ++e) {
    incident[network.edges[e].from].push_back(e);
    incident[network.edges[e].to].push_back(e);
  }
  RoadLandmarks out;
  std::map<std::int64_t, std::uint32_t> nodeLandmark;  // node id -> landmark index (one per place)

  auto addLandmark = [&](RoadLandmarkKind kind, double e, double n, double h, std::uint64_t id, const NetworkEdge& road,
                         std::int64_t osmNode) {
    PlacedLandmark l;
    l.point = {id, {0, 0, 0}, kind, road.roadClass, road.wayId, osmNode, true};
    l.crs = {e, n, h};
    l.tile = owningTile(plan, e, n);
    out.landmarks.push_back(l);
    ++out.countByKind[static_cast<int>(kind)];
    return static_cast<std::uint32_t>(out.landmarks.size() - 1);
  };
  auto endLandmark = [&](std::uint32_t node, const NetworkEdge& road) -> std::optional<std::uint32_t> {
    const NetworkNode& nd = network.nodes[node];
    if (nd.kind != NodeKind::Junction && nd.kind != NodeKind::DeadEnd) return std::nullopt;
    if (const auto it = nodeLandmark.find(nd.id); it != nodeLandmark.end()) return it->second;
    const auto kind = nd.kind == NodeKind::Junction ? RoadLandmarkKind::Junction : RoadLandmarkKind::DeadEnd;
    const std::uint32_t index = addLandmark(kind, nd.easting, nd.northing, nd.heightM,
                                            mix(static_cast<std::uint64_t>(kind), static_cast<std::uint64_t>(nd.id)), road, nd.id);
    nodeLandmark[nd.id] = index;
    return index;
  };

  // Walk roads: from every node that is not a joint, along each unused incident edge, through
  // joints, and through junctions where the same OSM way goes on (a side road joining at a
  // hairpin must not cut the hairpin in two: the end margins would hide its extremum).
  std::vector<char> used(network.edges.size(), 0);
  auto walk = [&](std::uint32_t startNode, std::uint32_t firstEdge) {
    std::vector<NetworkPoint> chain;
    std::vector<std::pair<std::size_t, std::uint32_t>> passed;  // (chain point, junction node) passed through
    std::uint32_t node = startNode, edge = firstEdge;
    while (true) {
      used[edge] = 1;
      const NetworkEdge& e = network.edges[edge];
      const bool forward = e.from == node;
      const std::size_t n = e.points.size();
      for (std::size_t k = 0; k < n; ++k) {
        if (k == 0 && !chain.empty()) continue;  // the shared node is already the chain's last point
        // The road's shape is its source vertices; mesh crossings add none, and leaving them
        // out keeps landmark ids and positions independent of the terrain grid.
        const NetworkPoint& p = e.points[forward ? k : n - 1 - k];
        if (!p.meshCrossing) chain.push_back(p);
      }
      node = forward ? e.to : e.from;
      if (node == startNode) break;  // a loop
      const NodeKind kind = network.nodes[node].kind;
      if (kind != NodeKind::Joint && kind != NodeKind::Junction) break;
      const auto& next = incident[node];
      const auto it = std::find_if(next.begin(), next.end(), [&](std::uint32_t c) {
        return !used[c] && (kind == NodeKind::Joint || network.edges[c].wayId == e.wayId);
      });
      if (it == next.end()) break;
      if (kind == NodeKind::Junction) passed.emplace_back(chain.size() - 1, node);
      edge = *it;
    }
    const NetworkEdge& road = network.edges[firstEdge];
    std::vector<std::array<double, 2>> xy;
    std::vector<double> arc{0.0};
    for (const auto& p : chain) {
      if (!xy.empty()) arc.push_back(arc.back() + std::hypot(p.easting - xy.back()[0], p.northing - xy.back()[1]));
      xy.push_back({p.easting, p.northing});
    }
    // Stable across bakes: the way, both end nodes and the first node after the start (two
    // roads between the same nodes of one way differ there).
    std::uint64_t chainKey = mix(static_cast<std::uint64_t>(road.wayId), static_cast<std::uint64_t>(network.nodes[startNode].id));
    chainKey = mix(chainKey, static_cast<std::uint64_t>(network.nodes[node].id));
    chainKey = mix(chainKey, static_cast<std::uint64_t>(chain.size() > 1 ? chain[1].nodeId : 0));

    // The chain segment holding arc length `s`, and the fraction along it.
    auto locate = [&](double s) {
      const auto at = std::upper_bound(arc.begin(), arc.end(), s);
      const std::size_t k = std::clamp<std::size_t>(static_cast<std::size_t>(at - arc.begin()), 1, arc.size() - 1);
      const double span = arc[k] - arc[k - 1];
      return std::pair{k, span > 0 ? std::clamp((s - arc[k - 1]) / span, 0.0, 1.0) : 0.0};
    };
    std::vector<CurvatureLandmark> curvature = findCurvatureLandmarks(xy, options);
    // A short sharp piece of road between two junctions (a roundabout's arc, a hairpin with side
    // roads at both ends) lies within the kernel's end margins or has constant curvature; its
    // turn still needs a landmark: one at its middle, where a route through it turns most.
    // Departure from the paper, which has no roundabouts.
    std::vector<std::size_t> cuts{0};
    for (const auto& [point, junction] : passed) cuts.push_back(point);
    cuts.push_back(chain.size() - 1);
    for (std::size_t c = 1; c < cuts.size(); ++c) {
      const std::size_t p0 = cuts[c - 1], p1 = cuts[c];
      const double a = arc[p0], b = arc[p1], length = b - a;
      if (p1 < p0 + 2 || length <= 0 || length > 4 * options.endMarginM) continue;
      if (std::any_of(curvature.begin(), curvature.end(), [&](const CurvatureLandmark& l) {
            return l.kind == RoadLandmarkKind::CurvatureExtremum && l.arcLengthM >= a && l.arcLengthM <= b;
          }))
        continue;
      double turning = 0;
      for (std::size_t k = p0 + 2; k <= p1; ++k) {
        const double h0 = std::atan2(xy[k - 1][1] - xy[k - 2][1], xy[k - 1][0] - xy[k - 2][0]);
        const double h1 = std::atan2(xy[k][1] - xy[k - 1][1], xy[k][0] - xy[k - 1][0]);
        turning += std::remainder(h1 - h0, 2 * std::numbers::pi);
      }
      if (std::abs(turning) / length <= options.minCurvature || std::abs(turning) <= std::numbers::pi / 4) continue;
      const double mid = a + length / 2;
      const auto [k, t] = locate(mid);
      CurvatureLandmark l;
      l.kind = RoadLandmarkKind::CurvatureExtremum;
      l.arcLengthM = mid;
      l.xy = {xy[k - 1][0] + t * (xy[k][0] - xy[k - 1][0]), xy[k - 1][1] + t * (xy[k][1] - xy[k - 1][1])};
      l.curvature = turning / length;
      l.nearestVertex = t < 0.5 ? k - 1 : k;
      curvature.push_back(l);
    }

    // The road's landmarks in order: its start, curvature landmarks and junctions passed
    // through (by arc length), its end.
    std::vector<std::pair<double, std::uint32_t>> ordered;
    std::uint64_t ordinal = 0;
    for (const CurvatureLandmark& c : curvature) {
      // Height at the landmark's arc length, linear between the draped chain points.
      const auto [k, t] = locate(c.arcLengthM);
      const double h = chain[k - 1].heightM + t * (chain[k].heightM - chain[k - 1].heightM);
      ordered.emplace_back(c.arcLengthM, addLandmark(c.kind, c.xy[0], c.xy[1], h, mix(chainKey, ++ordinal), road,
                                                     chain[std::min(c.nearestVertex, chain.size() - 1)].nodeId));
    }
    for (const auto& [point, junction] : passed)
      if (auto l = endLandmark(junction, road)) ordered.emplace_back(arc[point], *l);
    std::stable_sort(ordered.begin(), ordered.end(), [](const auto& a, const auto& b) { return a.first < b.first; });
    std::vector<std::uint32_t> sequence;
    if (auto a = endLandmark(startNode, road)) sequence.push_back(*a);
    for (const auto& [s, l] : ordered) sequence.push_back(l);
    if (auto b = endLandmark(node, road)) sequence.push_back(*b);  // a loop closes on its start
    for (std::size_t k = 1; k < sequence.size(); ++k)
      if (sequence[k - 1] != sequence[k]) out.links.push_back({sequence[k - 1], sequence[k]});
  };
  for (std::uint32_t n = 0; n < network.nodes.size(); ++n)
    if (network.nodes[n].kind != NodeKind::Joint)
      for (std::uint32_t e : incident[n])
        if (!used[e]) walk(n, e);
  // Loops made only of joints (a closed way with no junction).
  for (std::uint32_t e = 0; e < network.edges.size(); ++e)
    if (!used[e]) walk(network.edges[e].from, e);
  return out;
}

std::vector<TileOverlay> cutRoads(const RoadNetwork& network, const RoadLandmarks& landmarks, const GridPlan& plan) {
  std::vector<TileOverlay> overlays(static_cast<std::size_t>(plan.tileRange.width()) *
                                    static_cast<std::size_t>(plan.tileRange.height()));
  const GridProjection projection(plan);
  std::map<std::size_t, TileLattice> lattices;
  // A bake-CRS point in tile `a`'s frame, on its lattice.
  auto inTile = [&](TileAddress a, const std::array<double, 3>& p) {
    const std::size_t slot = tileSlot(plan, a);
    auto it = lattices.find(slot);
    if (it == lattices.end()) it = lattices.emplace(slot, tileLattice(plan, a, projection)).first;
    return latticeOffset(it->second, projection.ecef(p[0], p[1], p[2]));
  };

  // Road pieces: every segment clipped (Liang-Barsky) to each tile rectangle it crosses.
  for (const NetworkEdge& edge : network.edges) {
    std::map<std::size_t, std::size_t> open;  // tile -> index of its piece of this edge being extended
    std::map<std::size_t, std::array<double, 3>> lastEnd;
    const std::uint8_t flags = static_cast<std::uint8_t>((edge.tunnel ? kEdgeTunnel : 0) | (edge.bridge ? kEdgeBridge : 0));
    for (std::size_t k = 1; k < edge.points.size(); ++k) {
      const NetworkPoint& a = edge.points[k - 1];
      const NetworkPoint& b = edge.points[k];
      const TileAddress ta = owningTile(plan, a.easting, a.northing), tb = owningTile(plan, b.easting, b.northing);
      for (int ty = std::min(ta.y, tb.y); ty <= std::max(ta.y, tb.y); ++ty)
        for (int tx = std::min(ta.x, tb.x); tx <= std::max(ta.x, tb.x); ++tx) {
          const VertexRange r = tileVertices(plan, {tx, ty});
          const double x0 = r.i0 * plan.spacingM, x1 = r.i1 * plan.spacingM;
          const double y0 = r.j0 * plan.spacingM, y1 = r.j1 * plan.spacingM;
          double t0 = 0, t1 = 1;
          const double dx = b.easting - a.easting, dy = b.northing - a.northing;
          const double p[4] = {-dx, dx, -dy, dy};
          const double q[4] = {a.easting - x0, x1 - a.easting, a.northing - y0, y1 - a.northing};
          bool inside = true;
          for (int s = 0; s < 4 && inside; ++s) {
            if (p[s] == 0) {
              inside = q[s] >= 0;
            } else {
              const double t = q[s] / p[s];
              if (p[s] < 0) t0 = std::max(t0, t);
              else t1 = std::min(t1, t);
            }
          }
          if (!inside || t0 > t1) continue;
          auto lerp = [&](double t) -> std::array<double, 3> {
            return {a.easting + t * dx, a.northing + t * dy, a.heightM + t * (b.heightM - a.heightM)};
          };
          const auto start = lerp(t0), end = lerp(t1);
          const std::size_t ti = tileSlot(plan, {tx, ty});
          auto& tile = overlays[ti];
          const auto it = open.find(ti);
          if (it == open.end() || lastEnd[ti] != start) {
            tile.roads.push_back({edge.wayId, edge.roadClass, flags, {}});
            open[ti] = tile.roads.size() - 1;
            tile.roads.back().points.push_back(inTile({tx, ty}, start));
          }
          tile.roads[open[ti]].points.push_back(inTile({tx, ty}, end));
          lastEnd[ti] = end;
        }
    }
  }

  // Landmarks to their owners; each link to the tile of its first landmark, with the far end
  // repeated (not owned) where it lies in another tile.
  std::vector<std::map<std::uint32_t, std::uint32_t>> local(overlays.size());
  auto place = [&](std::size_t tile, std::uint32_t global, bool owned) {
    auto& m = local[tile];
    if (const auto it = m.find(global); it != m.end()) return it->second;
    RoadLandmarkPoint p = landmarks.landmarks[global].point;
    p.owned = owned;
    const auto columns = static_cast<std::size_t>(plan.tileRange.width());
    const TileAddress address{plan.tileRange.x0 + static_cast<int>(tile % columns),
                              plan.tileRange.y0 + static_cast<int>(tile / columns)};
    p.position = inTile(address, landmarks.landmarks[global].crs);
    overlays[tile].roadLandmarks.push_back(p);
    const auto index = static_cast<std::uint32_t>(overlays[tile].roadLandmarks.size() - 1);
    m[global] = index;
    return index;
  };
  for (std::uint32_t g = 0; g < landmarks.landmarks.size(); ++g) place(tileSlot(plan, landmarks.landmarks[g].tile), g, true);
  for (const auto& [a, b] : landmarks.links) {
    const std::size_t tile = tileSlot(plan, landmarks.landmarks[a].tile);
    const bool sameTile = tileSlot(plan, landmarks.landmarks[b].tile) == tile;
    overlays[tile].landmarkLinks.push_back({place(tile, a, true), place(tile, b, sameTile)});
  }
  return overlays;
}

}  // namespace clearroute::bake
