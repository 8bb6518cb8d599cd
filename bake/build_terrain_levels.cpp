#include "build_terrain_levels.h"

#include <clearroute/geodesy.h>

#include <algorithm>
#include <cmath>

namespace clearroute::bake {
namespace {

// Barycentric weights of p in the triangle (a, b, c) in longitude/latitude; nothing when p is
// outside it (a tolerance of 1e-12 keeps points on an edge).
std::optional<std::array<double, 3>> weights(const GeoPoint& a, const GeoPoint& b, const GeoPoint& c, double lon,
                                             double lat) {
  const double d = (b.latDeg - c.latDeg) * (a.lonDeg - c.lonDeg) + (c.lonDeg - b.lonDeg) * (a.latDeg - c.latDeg);
  if (d == 0) return std::nullopt;
  const double wa = ((b.latDeg - c.latDeg) * (lon - c.lonDeg) + (c.lonDeg - b.lonDeg) * (lat - c.latDeg)) / d;
  const double wb = ((c.latDeg - a.latDeg) * (lon - c.lonDeg) + (a.lonDeg - c.lonDeg) * (lat - c.latDeg)) / d;
  const double wc = 1.0 - wa - wb;
  constexpr double kTolerance = -1e-12;
  if (wa < kTolerance || wb < kTolerance || wc < kTolerance) return std::nullopt;
  return std::array<double, 3>{wa, wb, wc};
}

int bucketOf(double v, double lo, double hi, int n) {
  if (!(hi > lo)) return 0;
  return std::clamp(static_cast<int>((v - lo) / (hi - lo) * n), 0, n - 1);
}

}  // namespace

SurfaceSampler::SurfaceSampler(std::span<const GeoMesh> meshes) : meshes_(meshes), buckets_(meshes.size()) {
  for (std::size_t m = 0; m < meshes.size(); ++m) {
    const GeoMesh& mesh = meshes[m];
    const LonLatRect& b = mesh.bounds;
    auto& grid = buckets_[m];
    grid.assign(kBuckets * kBuckets, {});
    for (std::uint32_t t = 0; t + 2 < mesh.indices.size(); t += 3) {
      double w = 1e9, e = -1e9, s = 1e9, n = -1e9;
      for (int k = 0; k < 3; ++k) {
        const GeoPoint& p = mesh.points[mesh.indices[t + k]];
        w = std::min(w, p.lonDeg), e = std::max(e, p.lonDeg), s = std::min(s, p.latDeg), n = std::max(n, p.latDeg);
      }
      const int i0 = bucketOf(w, b.west, b.east, kBuckets), i1 = bucketOf(e, b.west, b.east, kBuckets);
      const int j0 = bucketOf(s, b.south, b.north, kBuckets), j1 = bucketOf(n, b.south, b.north, kBuckets);
      for (int j = j0; j <= j1; ++j)
        for (int i = i0; i <= i1; ++i) grid[j * kBuckets + i].push_back(t);
    }
  }
}

std::optional<double> SurfaceSampler::heightAt(double lon, double lat) const {
  for (std::size_t m = 0; m < meshes_.size(); ++m) {
    const GeoMesh& mesh = meshes_[m];
    const LonLatRect& b = mesh.bounds;
    if (lon < b.west || lon > b.east || lat < b.south || lat > b.north) continue;
    const int i = bucketOf(lon, b.west, b.east, kBuckets), j = bucketOf(lat, b.south, b.north, kBuckets);
    for (const std::uint32_t t : buckets_[m][j * kBuckets + i]) {
      const GeoPoint& a = mesh.points[mesh.indices[t]];
      const GeoPoint& p = mesh.points[mesh.indices[t + 1]];
      const GeoPoint& c = mesh.points[mesh.indices[t + 2]];
      if (const auto w = weights(a, p, c, lon, lat))
        return (*w)[0] * a.heightM + (*w)[1] * p.heightM + (*w)[2] * c.heightM;
    }
  }
  return std::nullopt;
}

CoarseTerrainTile buildCoarseTerrainTile(const SurfaceSampler& sampler, GeoTile tile,
                                         const TerrainLevelOptions& options) {
  const LonLatRect r = tileRectangle(tile);
  const int n = options.gridCells, side = n + 1;
  auto lonOf = [&](int i) { return i == n ? r.east : r.west + (r.east - r.west) * i / n; };
  auto latOf = [&](int j) { return j == n ? r.north : r.south + (r.north - r.south) * j / n; };

  // The grid: heights from the level-0 surface (or the ellipsoid), positions in the ENU frame
  // of the tile's centre for the simplifier.
  const LocalFrame enu(Geodetic{0.5 * (r.south + r.north), 0.5 * (r.west + r.east), 0.0});
  std::vector<GeoPoint> points(static_cast<std::size_t>(side) * side);
  std::vector<std::uint8_t> onSurface(points.size()), valid(points.size(), 1);
  std::vector<float> positions;
  positions.reserve(points.size() * 3);
  for (int j = 0; j <= n; ++j)
    for (int i = 0; i <= n; ++i) {
      const std::size_t k = static_cast<std::size_t>(j) * side + i;
      const auto h = sampler.heightAt(lonOf(i), latOf(j));
      points[k] = {lonOf(i), latOf(j), h.value_or(0.0)};
      onSurface[k] = h.has_value();
      const Enu p = enu.toEnu({points[k].latDeg, points[k].lonDeg, points[k].heightM});
      positions.insert(positions.end(), {static_cast<float>(p.e), static_cast<float>(p.n), static_cast<float>(p.u)});
    }
  std::vector<std::uint32_t> triangles;
  for (int j = 0; j < n; ++j)
    for (int i = 0; i < n; ++i) {
      const auto a = static_cast<std::uint32_t>(j * side + i), b = a + 1, c = a + side, d = c + 1;
      triangles.insert(triangles.end(), {a, b, d, a, d, c});
    }
  GridMesh grid{side, side, positions, valid, triangles, {0, 0, 1}};

  // The pyramid's stated error: half a cell of this tile's grid (its north-south cell, metres).
  constexpr double kMetresPerDegreeLatitude = 111'133.0;
  const double cellM = (r.north - r.south) / n * kMetresPerDegreeLatitude;
  std::vector<std::uint32_t> kept = triangles;
  double simplificationErrorM = 0;
  if (tile.level >= options.simplifyFromLevel) {
    SimplifiedGrid simplified = simplifyGrid(grid, options.method, options.maxErrorCells * cellM);
    kept = std::move(simplified.triangles);
    simplificationErrorM = simplified.maxVerticalErrorM;
  }

  // Measured error: every level-0 vertex in a cell whose corners all lie on the surface, against
  // the grid's triangle over it; the simplification's measured error on top.
  double samplingErrorM = 0;
  for (const GeoMesh& mesh : sampler.meshes()) {
    const LonLatRect& b = mesh.bounds;
    if (b.east < r.west || b.west > r.east || b.north < r.south || b.south > r.north) continue;
    for (const GeoPoint& p : mesh.points) {
      if (p.lonDeg < r.west || p.lonDeg > r.east || p.latDeg < r.south || p.latDeg > r.north) continue;
      const double u = (p.lonDeg - r.west) / (r.east - r.west) * n, v = (p.latDeg - r.south) / (r.north - r.south) * n;
      const int i = std::clamp(static_cast<int>(u), 0, n - 1), j = std::clamp(static_cast<int>(v), 0, n - 1);
      const std::size_t a = static_cast<std::size_t>(j) * side + i, bb = a + 1, c = a + side, d = c + 1;
      if (!(onSurface[a] && onSurface[bb] && onSurface[c] && onSurface[d])) continue;
      const double fu = u - i, fv = v - j;
      const double h = fu >= fv ? points[a].heightM + fu * (points[bb].heightM - points[a].heightM) +
                                      fv * (points[d].heightM - points[bb].heightM)
                                : points[a].heightM + fv * (points[c].heightM - points[a].heightM) +
                                      fu * (points[d].heightM - points[c].heightM);
      samplingErrorM = std::max(samplingErrorM, std::abs(h - p.heightM));
    }
  }

  // Compact to the vertices the kept triangles use.
  CoarseTerrainTile out;
  std::vector<std::uint32_t> remap(points.size(), UINT32_MAX);
  for (const std::uint32_t v : kept) {
    if (remap[v] == UINT32_MAX) {
      remap[v] = static_cast<std::uint32_t>(out.surface.points.size());
      out.surface.points.push_back(points[v]);
    }
    out.surface.indices.push_back(remap[v]);
  }
  out.surface.edges = edgeVertices(out.surface.points, r);
  out.surface.coveredFraction = 1.0;
  out.geometricErrorM = samplingErrorM + simplificationErrorM;
  return out;
}

}  // namespace clearroute::bake
