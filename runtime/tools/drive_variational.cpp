// One clearroute-drive frame with the variational solver (Degener & Klein 2009): see
// drive_variational.h.
#include "drive_variational.h"

#include "drive_scene.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <numeric>

namespace clearroute::tools {
namespace {

using Clock = std::chrono::steady_clock;

double msSince(Clock::time_point t) { return std::chrono::duration<double, std::milli>(Clock::now() - t).count(); }

// The route point `d` metres along the route (clamped to it), linear between its points.
Enu routePointAt(const Route& route, double d) {
  const auto& dist = route.distanceM;
  if (d <= dist.front()) return route.points.front();
  if (d >= dist.back()) return route.points.back();
  const auto hi = static_cast<std::size_t>(std::upper_bound(dist.begin(), dist.end(), d) - dist.begin());
  const std::size_t lo = hi - 1;
  const double span = dist[hi] - dist[lo];
  const double t = span > 0 ? (d - dist[lo]) / span : 0;
  const Enu& a = route.points[lo];
  const Enu& b = route.points[hi];
  return {a.e + t * (b.e - a.e), a.n + t * (b.n - a.n), a.u + t * (b.u - a.u)};
}

// The route between `from` and `to` metres as polylines without their tunnel segments (a segment
// is in a tunnel when both its ends are, as visibility.h counts it), ends interpolated.
std::vector<std::vector<Enu>> routeAheadOutsideTunnels(const Route& route, double from, double to) {
  std::vector<std::vector<Enu>> pieces;
  std::vector<Enu> piece;
  auto flush = [&] {
    if (piece.size() >= 2) pieces.push_back(piece);
    piece.clear();
  };
  for (std::size_t k = 0; k + 1 < route.points.size(); ++k) {
    const double d0 = route.distanceM[k], d1 = route.distanceM[k + 1];
    if (d1 <= from || d0 >= to) continue;
    const bool tunnel = route.tunnel.size() == route.points.size() && route.tunnel[k] != 0 && route.tunnel[k + 1] != 0;
    if (tunnel) {
      flush();
      continue;
    }
    if (piece.empty()) piece.push_back(d0 < from ? routePointAt(route, from) : route.points[k]);
    piece.push_back(d1 > to ? routePointAt(route, to) : route.points[k + 1]);
  }
  flush();
  return pieces;
}

// The route with points inserted so that no segment is longer than maxStepM (inserted points on
// the original chords; distances, tunnel flags and edge starts carried over; inserted points take
// the point id of their segment's start). Why: the deformed route is the route's points moved
// with the terrain, and a long chord between two of them cuts under the deformed, now curved,
// surface; points every half grid cell follow it.
Route densified(const Route& route, double maxStepM) {
  Route out = route;
  out.points.clear();
  out.distanceM.clear();
  out.tunnel.clear();
  out.pointIds.clear();
  std::vector<std::uint32_t> newIndex(route.points.size());
  const bool hasTunnel = route.tunnel.size() == route.points.size();
  const bool hasIds = route.pointIds.size() == route.points.size();
  for (std::size_t k = 0; k < route.points.size(); ++k) {
    newIndex[k] = static_cast<std::uint32_t>(out.points.size());
    out.points.push_back(route.points[k]);
    out.distanceM.push_back(route.distanceM[k]);
    out.tunnel.push_back(hasTunnel ? route.tunnel[k] : std::uint8_t{0});
    out.pointIds.push_back(hasIds ? route.pointIds[k] : 0);
    if (k + 1 == route.points.size()) break;
    const Enu& a = route.points[k];
    const Enu& b = route.points[k + 1];
    const double len = std::hypot(b.e - a.e, b.n - a.n);
    const int pieces = static_cast<int>(std::ceil(len / maxStepM));
    for (int q = 1; q < pieces; ++q) {
      const double t = double(q) / pieces;
      out.points.push_back({a.e + t * (b.e - a.e), a.n + t * (b.n - a.n), a.u + t * (b.u - a.u)});
      out.distanceM.push_back(route.distanceM[k] + t * (route.distanceM[k + 1] - route.distanceM[k]));
      out.tunnel.push_back(hasTunnel && route.tunnel[k] != 0 && route.tunnel[k + 1] != 0 ? 1 : 0);
      out.pointIds.push_back(hasIds ? route.pointIds[k] : 0);
    }
  }
  for (auto& first : out.edgeFirstPoint)
    if (first < newIndex.size()) first = newIndex[first];
  return out;
}

// The region's deformation as a map of world points: the displacement of the region's surface,
// interpolated linearly on its triangles, at the point's plan position; points outside the
// region do not move (the region's border is pinned, so the map is continuous there).
//
// Draped points (the route and roads outside tunnels) are also put back ON the deformed surface
// when they were below it: a road draped on the DEM lies up to a couple of metres under the
// mesh's flat triangles, which the visibility metric's line-of-sight bias (2 m) forgives at the
// rest view, but not once the solver has turned that terrain to a more grazing angle (seen on
// the Andorra drive: the route next to the car counted hidden under its own surface). Points
// above the surface (bridges) and tunnel points keep their height above or below it.
struct RegionDeformation {
  const TerrainGrid* grid = nullptr;
  std::span<const float> deformed;  // xyz per vertex of the region, solved

  [[nodiscard]] Enu apply(const Enu& p, bool draped) const {
    const int nx = grid->window.nx, ny = grid->window.ny;
    const auto ij = gridCoordinates(grid->positions, nx, ny, p);
    if (!ij || (*ij)[0] < 0 || (*ij)[1] < 0 || (*ij)[0] > nx - 1 || (*ij)[1] > ny - 1) return p;
    const Enu rest = surfacePoint(grid->positions, nx, ny, (*ij)[0], (*ij)[1]).position;
    const Enu moved = surfacePoint(deformed, nx, ny, (*ij)[0], (*ij)[1]).position;
    const double above = draped ? std::max(0.0, p.u - rest.u) : p.u - rest.u;
    return {p.e + (moved.e - rest.e), p.n + (moved.n - rest.n), moved.u + above};
  }
};

// The window to stitch: centred on the grid vertex nearest the route point ahead, moved (and if
// need be shrunk) until all its vertices are in drawn tiles.
Result<GridWindow> chooseWindow(const VariationalFrameInput& in, std::vector<std::string>& warnings) {
  const Enu centre = routePointAt(*in.route, in.carDistanceM + in.frame.centreAheadM);
  const auto c = nearestGridVertex(in.tiles, *in.tileset, centre);
  if (!c) return Result<GridWindow>::failure("no drawn tile has grid vertices (texture coordinates)");
  for (int n = in.frame.regionVertices; n >= in.frame.minRegionVertices;
       n = static_cast<int>(std::floor(n * in.frame.shrinkFactor))) {
    const GridWindow wanted = centredWindow((*c)[0], (*c)[1], n, n, levelGridRange(*in.tileset, 0));
    const auto got = coveredWindow(in.tiles, *in.tileset, wanted);
    if (!got) continue;
    if (n != in.frame.regionVertices)
      warnings.push_back("the drawn tiles hold no " + std::to_string(in.frame.regionVertices) + "-vertex region: using " +
                         std::to_string(n));
    Result<GridWindow> r;
    r.value = *got;
    return r;
  }
  return Result<GridWindow>::failure("no region of at least " + std::to_string(in.frame.minRegionVertices) +
                                     " vertices a side lies wholly in the drawn tiles");
}

}  // namespace

Result<VariationalFrame> solveVariationalFrame(const VariationalFrameInput& in) {
  using R = Result<VariationalFrame>;
  const auto start = Clock::now();
  if (in.route == nullptr || in.textures == nullptr || in.tileset == nullptr)
    return R::failure("variational frame: route, textures and tileset must be given");
  const Route& route = *in.route;
  if (route.points.size() < 2 || route.distanceM.size() != route.points.size())
    return R::failure("variational frame: the route has fewer than 2 points");
  if (in.frame.regionVertices < 8 || in.frame.minRegionVertices < 2 || !(in.frame.shrinkFactor > 0) ||
      !(in.frame.shrinkFactor < 1) || !(in.frame.falloffCells > 0) || !std::isfinite(in.frame.centreAheadM))
    return R::failure("variational frame: regionVertices >= 8, minRegionVertices >= 2, shrinkFactor in (0, 1), "
                      "falloffCells > 0 and a finite centreAheadM are required");
  VariationalFrame out;

  // The region.
  const auto window = chooseWindow(in, out.warnings);
  if (!window.ok()) return R::failure("variational frame: " + window.errors.joinedErrors());
  auto stitched = stitchTerrainGrid(in.tiles, *in.tileset, *window.value);
  if (!stitched.ok()) return R::failure("variational frame: " + stitched.errors.joinedErrors());
  const TerrainGrid& grid = *stitched.value;
  const int nx = grid.window.nx, ny = grid.window.ny;
  out.window = grid.window;

  // The feature map: the route's next lookAheadM.
  std::vector<WeightedPolyline> lines;
  for (const auto& piece : routeAheadOutsideTunnels(route, in.carDistanceM, in.carDistanceM + in.visibility.lookAheadM)) {
    WeightedPolyline line{1.0, {}};
    for (const Enu& p : piece)
      if (const auto ij = gridCoordinates(grid.positions, nx, ny, p)) line.ij.push_back(*ij);
    if (line.ij.size() >= 2) lines.push_back(std::move(line));
  }
  const std::vector<float> feature = rasterizePolylines(nx, ny, lines, in.frame.falloffCells);
  if (std::none_of(feature.begin(), feature.end(), [](float f) { return f > 0; }))
    return R::failure("variational frame: the route ahead does not cross the region");

  // The solve.
  const PanoramaRegion region{nx, ny, grid.spacingM, grid.positions, feature};
  auto solved = solvePanorama(region, in.view, in.panorama);
  if (!solved.ok()) return R::failure("variational frame: " + solved.errors.joinedErrors());
  const PanoramaResult& res = *solved.value;
  out.warnings.insert(out.warnings.end(), solved.errors.warnings.begin(), solved.errors.warnings.end());
  out.energiesBefore = res.before;
  out.energiesAfter = res.after;
  out.iterationsPerLevel = res.iterationsPerLevel;
  out.iterations = std::accumulate(res.iterationsPerLevel.begin(), res.iterationsPerLevel.end(), 0);
  out.solveMs = res.wallSeconds * 1000.0;

  const RegionDeformation deformation{&grid, res.positions};

  // The drawn tiles, whole (before) and without the region's triangles (after).
  const GridWindow& w = grid.window;
  auto inWindow = [&](const std::array<int, 2>& ij) {
    return ij[0] >= w.i0 && ij[1] >= w.j0 && ij[0] < w.i0 + w.nx && ij[1] < w.j0 + w.ny;
  };
  std::vector<std::vector<std::uint32_t>> outsideIndices(in.tiles.size());
  std::vector<RenderMesh> before, after;
  for (std::size_t t = 0; t < in.tiles.size(); ++t) {
    const TileMesh& tile = *in.tiles[t];
    const auto it = in.textures->find(tileName(tile.address));
    const Image* texture = it != in.textures->end() && it->second.width > 0 ? &it->second : nullptr;
    before.push_back({tile.positions, tile.normals, tile.texcoords, tile.indices, texture});
    // A triangle with all three vertices in the window is one of the region's own (same grid,
    // same diagonal), so the deformed region replaces it.
    const auto ij = tileVertexGridIndices(tile);
    auto& kept = outsideIndices[t];
    kept.reserve(tile.indices.size());
    for (std::size_t k = 0; k + 2 < tile.indices.size(); k += 3) {
      const std::uint32_t a = tile.indices[k], b = tile.indices[k + 1], c = tile.indices[k + 2];
      if (a < ij.size() && b < ij.size() && c < ij.size() && inWindow(ij[a]) && inWindow(ij[b]) && inWindow(ij[c]))
        continue;
      kept.insert(kept.end(), {a, b, c});
    }
    after.push_back({tile.positions, tile.normals, tile.texcoords, kept, texture});
  }
  std::vector<const Image*> tileTextures;
  for (const RenderMesh& m : before) tileTextures.push_back(m.texture);
  const Image regionTexture = stitchTexture(grid, tileTextures);
  const std::vector<float> regionUv = gridTexcoords(nx, ny);
  const std::vector<std::uint32_t> regionIndices = gridIndices(nx, ny);
  after.push_back({res.positions, grid.normals, regionUv, regionIndices, &regionTexture});

  // Render and measure: the ordinary view, then the deformed one (metric on terrain-only depth).
  FrameBuffers buffers;
  // The route is densified and draped the same way before and after (the identity deformation
  // before), so the two fractions differ by the deformation alone.
  const Route dense = densified(route, grid.spacingM / 2);
  const RegionDeformation identity{&grid, grid.positions};
  Route restRoute = dense, deformedRoute = dense;
  for (std::size_t k = 0; k < dense.points.size(); ++k) {
    restRoute.points[k] = identity.apply(dense.points[k], dense.tunnel[k] == 0);
    deformedRoute.points[k] = deformation.apply(dense.points[k], dense.tunnel[k] == 0);
  }
  renderTerrain(in.view, before, buffers, in.shading);
  out.visibilityOrdinary = measureRouteVisibility(in.view, buffers, route, in.carDistanceM, in.visibility);
  out.visibilityBefore = measureRouteVisibility(in.view, buffers, restRoute, in.carDistanceM, in.visibility);
  renderTerrain(in.view, after, buffers, in.shading);
  out.visibility = measureRouteVisibility(in.view, buffers, deformedRoute, in.carDistanceM, in.visibility);
  const auto drawn = driveLines(in.tiles, deformedRoute, in.carDistanceM, in.visibility,
                                [&](const Enu& p, bool tunnel) { return deformation.apply(p, !tunnel); });
  drawLines(in.view, drawn, buffers);
  drawCar(in.view, deformation.apply(in.car, true), in.headingRad, buffers);
  out.image = std::move(buffers.color);
  out.totalMs = msSince(start);
  R r;
  r.value = std::move(out);
  return r;
}

}  // namespace clearroute::tools
