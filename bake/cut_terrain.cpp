#include "cut_terrain.h"

#include "bake_error.h"
#include "write_file.h"

#include <clearroute/geodesy.h>
#include <clearroute/tile.h>

#include <algorithm>
#include <bit>
#include <cmath>
#include <tuple>
#include <unordered_map>

namespace clearroute::bake {
namespace {

constexpr const char* kStage = "cut_terrain";

// One side of the rectangle: which coordinate (0 longitude, 1 latitude), its value, and whether
// the inside is above it.
struct Side {
  int axis;
  double value;
  bool keepAbove;
};

double coordinate(const GeoPoint& p, int axis) {
  return axis == 0 ? p.lonDeg : p.latDeg;
}

bool inside(const GeoPoint& p, const Side& s) {
  const double v = coordinate(p, s.axis);
  return s.keepAbove ? v >= s.value : v <= s.value;
}

bool lexicographicLess(const GeoPoint& p, const GeoPoint& q) {
  return std::tie(p.lonDeg, p.latDeg, p.heightM) < std::tie(q.lonDeg, q.latDeg, q.heightM);
}

// The point of segment pq on the side's line, from the endpoints in lexicographic order (so the
// result does not depend on the segment's direction), its cut coordinate set exactly.
GeoPoint cut(GeoPoint p, GeoPoint q, const Side& s) {
  if (lexicographicLess(q, p)) std::swap(p, q);
  const double t = (s.value - coordinate(p, s.axis)) / (coordinate(q, s.axis) - coordinate(p, s.axis));
  GeoPoint r{p.lonDeg + t * (q.lonDeg - p.lonDeg), p.latDeg + t * (q.latDeg - p.latDeg),
             p.heightM + t * (q.heightM - p.heightM)};
  (s.axis == 0 ? r.lonDeg : r.latDeg) = s.value;
  return r;
}

double cross(const GeoPoint& a, const GeoPoint& b, const GeoPoint& c) {
  return (b.lonDeg - a.lonDeg) * (c.latDeg - a.latDeg) - (b.latDeg - a.latDeg) * (c.lonDeg - a.lonDeg);
}

struct PointHash {
  std::size_t operator()(const GeoPoint& p) const {
    std::uint64_t h = std::bit_cast<std::uint64_t>(p.lonDeg);
    h = h * 0x9E3779B97F4A7C15ull ^ std::bit_cast<std::uint64_t>(p.latDeg);
    h = h * 0x9E3779B97F4A7C15ull ^ std::bit_cast<std::uint64_t>(p.heightM);
    return static_cast<std::size_t>(h ^ (h >> 29));
  }
};
struct PointEqual {
  bool operator()(const GeoPoint& p, const GeoPoint& q) const {
    return p.lonDeg == q.lonDeg && p.latDeg == q.latDeg && p.heightM == q.heightM;
  }
};

}  // namespace

int clipTriangleToRectangle(const GeoPoint& a, const GeoPoint& b, const GeoPoint& c, const LonLatRect& rect,
                            std::array<GeoPoint, 9>& out) {
  const Side sides[4] = {{0, rect.west, true}, {0, rect.east, false}, {1, rect.south, true}, {1, rect.north, false}};
  std::array<GeoPoint, 9> buffer;
  int n = 3;
  out[0] = a;
  out[1] = b;
  out[2] = c;
  for (const Side& s : sides) {
    int m = 0;
    for (int k = 0; k < n; ++k) {
      const GeoPoint& p = out[k];
      const GeoPoint& q = out[(k + 1) % n];
      const bool pin = inside(p, s), qin = inside(q, s);
      if (pin) buffer[m++] = p;
      if (pin != qin) buffer[m++] = cut(p, q, s);
    }
    n = m;
    std::copy(buffer.begin(), buffer.begin() + n, out.begin());
    if (n == 0) break;
  }
  return n;
}

std::array<std::vector<std::uint32_t>, 4> edgeVertices(std::span<const GeoPoint> points, const LonLatRect& rect) {
  std::array<std::vector<std::uint32_t>, 4> edges;
  for (std::uint32_t v = 0; v < points.size(); ++v) {
    const GeoPoint& p = points[v];
    if (p.lonDeg == rect.west) edges[0].push_back(v);
    if (p.latDeg == rect.south) edges[1].push_back(v);
    if (p.lonDeg == rect.east) edges[2].push_back(v);
    if (p.latDeg == rect.north) edges[3].push_back(v);
  }
  auto by = [&](auto key) {
    return [&, key](std::uint32_t u, std::uint32_t v) { return key(points[u]) < key(points[v]); };
  };
  std::sort(edges[0].begin(), edges[0].end(), by([](const GeoPoint& p) { return p.latDeg; }));   // south to north
  std::sort(edges[1].begin(), edges[1].end(), by([](const GeoPoint& p) { return -p.lonDeg; }));  // east to west
  std::sort(edges[2].begin(), edges[2].end(), by([](const GeoPoint& p) { return -p.latDeg; }));  // north to south
  std::sort(edges[3].begin(), edges[3].end(), by([](const GeoPoint& p) { return p.lonDeg; }));   // west to east
  return edges;
}

TerrainSurface cutTerrainTile(std::span<const GeoMesh> meshes, const LonLatRect& rect) {
  TerrainSurface out;
  std::unordered_map<GeoPoint, std::uint32_t, PointHash, PointEqual> index;
  auto vertex = [&](const GeoPoint& p) {
    const auto [it, added] = index.try_emplace(p, static_cast<std::uint32_t>(out.points.size()));
    if (added) out.points.push_back(p);
    return it->second;
  };
  double area = 0;
  std::array<GeoPoint, 9> polygon;
  for (const GeoMesh& mesh : meshes) {
    const LonLatRect& b = mesh.bounds;
    if (b.east < rect.west || b.west > rect.east || b.north < rect.south || b.south > rect.north) continue;
    for (std::size_t t = 0; t + 2 < mesh.indices.size(); t += 3) {
      const GeoPoint& a = mesh.points[mesh.indices[t]];
      const GeoPoint& p = mesh.points[mesh.indices[t + 1]];
      const GeoPoint& c = mesh.points[mesh.indices[t + 2]];
      if (std::max({a.lonDeg, p.lonDeg, c.lonDeg}) < rect.west ||
          std::min({a.lonDeg, p.lonDeg, c.lonDeg}) > rect.east ||
          std::max({a.latDeg, p.latDeg, c.latDeg}) < rect.south ||
          std::min({a.latDeg, p.latDeg, c.latDeg}) > rect.north)
        continue;
      const int n = clipTriangleToRectangle(a, p, c, rect, polygon);
      for (int k = 1; k + 1 < n; ++k) {
        const double twice = cross(polygon[0], polygon[k], polygon[k + 1]);
        if (!(twice > 0)) continue;  // a sliver of collinear cut points (or a fold): no area
        area += 0.5 * twice;
        out.indices.insert(out.indices.end(), {vertex(polygon[0]), vertex(polygon[k]), vertex(polygon[k + 1])});
      }
    }
  }
  out.edges = edgeVertices(out.points, rect);
  out.coveredFraction = area / ((rect.east - rect.west) * (rect.north - rect.south));
  return out;
}

bool coversRectangle(const TerrainSurface& surface) {
  return std::abs(surface.coveredFraction - 1.0) <= 1e-9;
}

std::vector<GeoMesh> readLevelZeroSurface(std::span<const std::filesystem::path> paths) {
  std::vector<GeoMesh> meshes;
  meshes.reserve(paths.size());
  for (const std::filesystem::path& path : paths) {
    const auto tile = decodeTile(readFileBytes(path));
    if (!tile.ok() || tile.value->frame.kind != TileFrame::Kind::EcefOffset)
      throw BakeError(ExitCode::BadData, kStage, path.string(),
                      tile.ok() ? "not a format 3 tile (ECEF-offset frame)" : tile.errors.joinedErrors());
    const TileMesh& m = *tile.value;
    const Ecef o = m.frame.ecefOrigin;
    GeoMesh g;
    g.points.reserve(m.vertexCount());
    g.bounds = {1e9, 1e9, -1e9, -1e9};
    for (std::size_t v = 0; v < m.vertexCount(); ++v) {
      const Geodetic p =
          ecefToGeodetic({o.x + m.positions[3 * v], o.y + m.positions[3 * v + 1], o.z + m.positions[3 * v + 2]});
      g.points.push_back({p.lonDeg, p.latDeg, p.heightM});
      g.bounds = {std::min(g.bounds.west, p.lonDeg), std::min(g.bounds.south, p.latDeg),
                  std::max(g.bounds.east, p.lonDeg), std::max(g.bounds.north, p.latDeg)};
    }
    g.indices = m.indices;
    meshes.push_back(std::move(g));
  }
  return meshes;
}

}  // namespace clearroute::bake
