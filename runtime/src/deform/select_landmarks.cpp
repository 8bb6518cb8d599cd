// Landmark selection and the deformation area: Takahashi et al. 2006, Sec. 4.4 and 6.2.
// Departures from the paper are listed in select_landmarks.h (fade bands, route samples,
// the per-view silhouette filter).
#include <clearroute/drive.h>
#include "deform/select_landmarks.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <numbers>
#include <set>
#include <unordered_map>
#include <unordered_set>
#include <utility>

namespace clearroute::detail {
namespace {

double smoothstep01(double t) {
  t = std::clamp(t, 0.0, 1.0);
  return t * t * (3 - 2 * t);
}

bool maskHas(const std::array<std::uint32_t, kViewMaskWords>& mask, std::size_t k) {
  return (mask[k / 32] >> (k % 32) & 1u) != 0;
}

// A terrain landmark lies on a silhouette as seen from the eye when one of the sampled view
// directions near the eye-to-landmark direction has its bit set.
bool silhouetteFromEye(const TerrainLandmarkPoint& l, const CameraView& camera,
                       std::span<const std::array<double, 3>> directions, double cosMax) {
  double d[3] = {l.position[0] - camera.eye[0], l.position[1] - camera.eye[1], l.position[2] - camera.eye[2]};
  const double len = std::sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]);
  if (!(len > 0)) return false;
  for (double& c : d) c /= len;
  for (std::size_t k = 0; k < directions.size(); ++k) {
    const auto& v = directions[k];
    if (d[0] * v[0] + d[1] * v[1] + d[2] * v[2] >= cosMax && maskHas(l.viewMask, k)) return true;
  }
  return false;
}

Enu toEnu(const std::array<float, 3>& p) { return {p[0], p[1], p[2]}; }

double horizontalDistance(const Enu& a, const Enu& b) { return std::hypot(a.e - b.e, a.n - b.n); }

// Route point index range [first, last) whose distances lie within [from, to].
std::pair<std::size_t, std::size_t> routeWindow(const Route& route, double from, double to) {
  const auto b = std::lower_bound(route.distanceM.begin(), route.distanceM.end(), from);
  const auto e = std::upper_bound(route.distanceM.begin(), route.distanceM.end(), to);
  return {static_cast<std::size_t>(b - route.distanceM.begin()), static_cast<std::size_t>(e - route.distanceM.begin())};
}

// Whether the route at distance s runs in a tunnel (both ends of its segment are tunnel points),
// the rule visibility.h uses for its samples.
bool tunnelAt(const Route& route, double s) {
  const auto& d = route.distanceM;
  if (d.size() < 2 || route.tunnel.size() != d.size()) return false;
  const auto it = std::upper_bound(d.begin(), d.end(), s);
  std::size_t i = static_cast<std::size_t>(it - d.begin());
  i = std::min(i == 0 ? 0 : i - 1, d.size() - 2);
  return route.tunnel[i] != 0 && route.tunnel[i + 1] != 0;
}

}  // namespace

double regionWeight(const RegionOptions& o, const CameraView& camera, const Enu& car, const Enu& p) {
  const double d = horizontalDistance(car, p);
  if (!(d < o.radiusM)) return 0;
  const ScreenPoint s = projectToScreen(camera, p);
  if (!s.inFront || camera.width <= 0 || camera.height <= 0) return 0;
  const double ndcX = 2 * s.x / camera.width - 1, ndcY = 1 - 2 * s.y / camera.height;
  const double wx = smoothstep01((o.screenScale - std::abs(ndcX)) / o.screenFadeNdc);
  const double wy = smoothstep01((o.screenScale - std::abs(ndcY)) / o.screenFadeNdc);
  const double wr = smoothstep01((o.radiusM - d) / o.radialFadeM);
  return wx * wy * wr;
}

SelectedLandmarks selectLandmarks(const SelectionOptions& o, const CameraView& camera, const Enu& car,
                                  std::span<const TileMesh* const> tiles,
                                  std::span<const std::array<double, 3>> viewDirections, const Route& route,
                                  double carDistanceM) {
  SelectedLandmarks out;
  const double cosMax = std::cos(o.silhouetteAngleDeg * std::numbers::pi / 180);
  const bool filter = o.silhouettesForView && !viewDirections.empty();
  const bool routeOk = route.points.size() >= 2 && route.distanceM.size() == route.points.size();

  // Terrain landmarks (Sec. 4.2): inside the area and, optionally, silhouettes from this eye.
  std::unordered_set<std::uint64_t> seenTerrain;
  for (const TileMesh* tile : tiles) {
    if (tile == nullptr) continue;
    for (const TerrainLandmarkPoint& l : tile->terrainLandmarks) {
      const Enu p = toEnu(l.position);
      const double w = regionWeight(o.region, camera, car, p);
      if (w <= 0 || (filter && !silhouetteFromEye(l, camera, viewDirections, cosMax))) continue;
      if (!seenTerrain.insert(l.id).second) continue;
      out.landmarks.push_back({LandmarkSource::Terrain, l.id, p, false, false, w});
    }
  }
  out.terrainCount = static_cast<int>(out.landmarks.size());

  // Route points near the area, by node id, for the road landmarks on the route.
  std::unordered_map<std::int64_t, std::size_t> routeNodeAt;  // node id -> route point index
  if (routeOk && route.pointIds.size() == route.points.size()) {
    const auto [first, last] =
        routeWindow(route, carDistanceM - o.region.radiusM * 2, carDistanceM + o.region.radiusM * 2);
    for (std::size_t k = first; k < last; ++k) {
      if (route.pointIds[k] == 0) continue;  // a point the bake added at a mesh crossing: no node
      // Nearest the car wins when the route passes a node twice.
      const auto it = routeNodeAt.find(route.pointIds[k]);
      if (it == routeNodeAt.end() ||
          std::abs(route.distanceM[k] - carDistanceM) < std::abs(route.distanceM[it->second] - carDistanceM))
        routeNodeAt[route.pointIds[k]] = k;
    }
  }

  // Road landmarks (Sec. 4.3): those on the route first, then the rest near its junctions.
  struct Candidate {
    const RoadLandmarkPoint* landmark;
    Enu position;
    double weight;
  };
  std::map<std::uint64_t, Candidate> roads;  // ordered by id: deterministic output
  for (const TileMesh* tile : tiles) {
    if (tile == nullptr) continue;
    for (const RoadLandmarkPoint& l : tile->roadLandmarks) {
      if (roads.count(l.id) != 0 && !l.owned) continue;  // keep the owned copy's data
      const Enu p = toEnu(l.position);
      const double w = regionWeight(o.region, camera, car, p);
      if (w > 0) roads[l.id] = {&l, p, w};
    }
  }
  std::vector<std::pair<double, std::uint32_t>> chain;  // route distance -> landmark index
  std::vector<Enu> routeJunctions;
  std::unordered_map<std::uint64_t, std::uint32_t> roadIndex;
  for (const auto& [id, c] : roads) {
    const auto it = routeNodeAt.find(c.landmark->osmNodeId);
    if (it == routeNodeAt.end()) continue;
    if (route.tunnel.size() == route.points.size() && route.tunnel[it->second] != 0) continue;
    const auto index = static_cast<std::uint32_t>(out.landmarks.size());
    out.landmarks.push_back({LandmarkSource::Road, id, c.position, true, true, c.weight});
    roadIndex[id] = index;
    chain.emplace_back(route.distanceM[it->second], index);
    if (c.landmark->kind == RoadLandmarkKind::Junction) routeJunctions.push_back(c.position);
  }
  for (const auto& [id, c] : roads) {
    if (roadIndex.count(id) != 0) continue;
    const Enu position = c.position;  // a lambda may not capture a structured binding in clang 14
    const bool nearJunction = std::any_of(routeJunctions.begin(), routeJunctions.end(), [&](const Enu& j) {
      return horizontalDistance(j, position) <= o.junctionRadiusM;
    });
    if (!nearJunction) continue;
    roadIndex[id] = static_cast<std::uint32_t>(out.landmarks.size());
    out.landmarks.push_back({LandmarkSource::Road, id, c.position, true, false, c.weight});
  }

  // Route samples at fixed route distances (so they are the same points from frame to frame).
  // A sample's index is its id: the first one's is checked before the cast (a route of 1e77 m, or
  // a tiny spacing, would overflow it; the route matcher and validate() refuse both).
  const double from = std::max(0.0, carDistanceM - o.region.radiusM);
  const double to = std::min(route.lengthM, carDistanceM + o.region.radiusM);
  const double firstSample = o.routeSampleSpacingM > 0 ? std::ceil(from / o.routeSampleSpacingM) : 0;
  if (routeOk && o.routeSampleSpacingM > 0 && firstSample < 0x1p53) {
    for (auto k = static_cast<std::uint64_t>(firstSample);
         static_cast<double>(k) * o.routeSampleSpacingM <= to; ++k) {
      const double s = static_cast<double>(k) * o.routeSampleSpacingM;
      if (tunnelAt(route, s)) continue;
      const Enu p = pointAtDistance(route, s);
      const double w = regionWeight(o.region, camera, car, p);
      if (w <= 0) continue;
      chain.emplace_back(s, static_cast<std::uint32_t>(out.landmarks.size()));
      out.landmarks.push_back({LandmarkSource::RouteSample, k, p, true, true, w});
    }
  }
  out.roadCount = static_cast<int>(out.landmarks.size()) - out.terrainCount;

  // Constraint edges: the route's landmarks chained in route order, then the tiles' links.
  std::set<std::pair<std::uint32_t, std::uint32_t>> edges;
  auto addEdge = [&](std::uint32_t a, std::uint32_t b) {
    if (a != b) edges.insert({std::min(a, b), std::max(a, b)});
  };
  std::sort(chain.begin(), chain.end());
  for (std::size_t k = 1; k < chain.size(); ++k) addEdge(chain[k - 1].second, chain[k].second);
  for (const TileMesh* tile : tiles) {
    if (tile == nullptr) continue;
    for (const auto& link : tile->landmarkLinks) {
      if (link[0] >= tile->roadLandmarks.size() || link[1] >= tile->roadLandmarks.size()) continue;
      const auto a = roadIndex.find(tile->roadLandmarks[link[0]].id);
      const auto b = roadIndex.find(tile->roadLandmarks[link[1]].id);
      if (a == roadIndex.end() || b == roadIndex.end()) continue;
      // Links between two route landmarks are the route's own chain already (or a shortcut
      // the chain does not take, which would cut across the route's shape).
      if (out.landmarks[a->second].onRoute && out.landmarks[b->second].onRoute) continue;
      addEdge(a->second, b->second);
    }
  }
  out.edges.reserve(edges.size());
  for (const auto& [a, b] : edges) out.edges.push_back({a, b});
  return out;
}

}  // namespace clearroute::detail
