#include "build_mesh.h"

#include <cassert>
#include <cmath>
#include <numbers>

namespace clearroute::bake {

std::array<double, 3> vertexNormal(const std::array<double, 3>& west, const std::array<double, 3>& east,
                                   const std::array<double, 3>& south, const std::array<double, 3>& north) {
  const double ax = east[0] - west[0], ay = east[1] - west[1], az = east[2] - west[2];
  const double bx = north[0] - south[0], by = north[1] - south[1], bz = north[2] - south[2];
  const double nx = ay * bz - az * by, ny = az * bx - ax * bz, nz = ax * by - ay * bx;
  const double len = std::sqrt(nx * nx + ny * ny + nz * nz);
  return {nx / len, ny / len, nz / len};
}

std::array<double, 3> vertexNormal(const Enu& west, const Enu& east, const Enu& south, const Enu& north) {
  using P = std::array<double, 3>;
  return vertexNormal(P{west.e, west.n, west.u}, P{east.e, east.n, east.u}, P{south.e, south.n, south.u},
                      P{north.e, north.n, north.u});
}

EcefGrid toEcefGrid(const VertexWindow& window, const VertexRange& range) {
  assert(window.range.contains(range.i0, range.j0) && window.range.contains(range.i1, range.j1));
  EcefGrid grid;
  grid.range = range;
  grid.points.reserve(static_cast<std::size_t>(range.width()) * static_cast<std::size_t>(range.height()));
  for (int j = range.j0; j <= range.j1; ++j)
    for (int i = range.i0; i <= range.i1; ++i) {
      const std::size_t k = window.index(i, j);
      grid.points.push_back(geodeticToEcef(Geodetic{window.latDeg[k], window.lonDeg[k], window.heightM[k]}));
    }
  return grid;
}

std::vector<Enu> toEnuPoints(const EcefGrid& grid, const LocalFrame& frame) {
  std::vector<Enu> out;
  out.reserve(grid.points.size());
  for (const Ecef& p : grid.points) out.push_back(frame.fromEcef(p));
  return out;
}

TileGeometry buildMesh(const VertexWindow& window, const EcefGrid& ecef, const VertexRange& tile, const GridPlan& plan,
                       const TileLattice& lattice) {
  const VertexRange around = grownRange(plan, tile, 1);
  assert(ecef.range.contains(around));
  auto at = [&](int i, int j) {
    const Ecef& p = ecef.at(i, j);
    return std::array<double, 3>{p.x, p.y, p.z};
  };

  TileGeometry g;
  g.range = tile;
  const int w = tile.width(), h = tile.height();
  const std::size_t n = static_cast<std::size_t>(w) * static_cast<std::size_t>(h);
  g.positions.resize(n * 3);
  g.normals.resize(n * 3);
  g.texcoords.resize(n * 2);
  g.heightM.resize(n);
  g.normalEnu.resize(n * 3);
  for (int j = tile.j0; j <= tile.j1; ++j)
    for (int i = tile.i0; i <= tile.i1; ++i) {
      const std::size_t v = static_cast<std::size_t>(j - tile.j0) * w + (i - tile.i0);
      const std::array<float, 3> q = latticeOffset(lattice, ecef.at(i, j));
      for (int a = 0; a < 3; ++a) g.positions[v * 3 + a] = q[a];
      const std::size_t k = window.index(i, j);
      g.heightM[v] = window.heightM[k];

      // Central differences across the grid; one-sided where the data ends.
      const auto [nx, ny, nz] = vertexNormal(at(std::max(i - 1, around.i0), j), at(std::min(i + 1, around.i1), j),
                                             at(i, std::max(j - 1, around.j0)), at(i, std::min(j + 1, around.j1)));
      g.normals[v * 3 + 0] = static_cast<float>(nx);
      g.normals[v * 3 + 1] = static_cast<float>(ny);
      g.normals[v * 3 + 2] = static_cast<float>(nz);
      // The shading normal in the vertex's own ENU frame: a function of the vertex alone.
      const double lat = window.latDeg[k] * std::numbers::pi / 180.0, lon = window.lonDeg[k] * std::numbers::pi / 180.0;
      const double sp = std::sin(lat), cp = std::cos(lat), sl = std::sin(lon), cl = std::cos(lon);
      g.normalEnu[v * 3 + 0] = -sl * nx + cl * ny;
      g.normalEnu[v * 3 + 1] = -sp * cl * nx - sp * sl * ny + cp * nz;
      g.normalEnu[v * 3 + 2] = cp * cl * nx + cp * sl * ny + sp * nz;

      // Texel centres of a w x h image whose row 0 is the tile's north edge.
      g.texcoords[v * 2 + 0] = static_cast<float>((i - tile.i0 + 0.5) / w);
      g.texcoords[v * 2 + 1] = static_cast<float>((tile.j1 - j + 0.5) / h);
    }

  for (int r = 0; r < h; ++r) {
    g.edges[0].push_back(static_cast<std::uint32_t>(r * w));
    g.edges[2].push_back(static_cast<std::uint32_t>(r * w + w - 1));
  }
  for (int c = 0; c < w; ++c) {
    g.edges[1].push_back(static_cast<std::uint32_t>(c));
    g.edges[3].push_back(static_cast<std::uint32_t>((h - 1) * w + c));
  }
  g.indices.reserve(static_cast<std::size_t>(w - 1) * static_cast<std::size_t>(h - 1) * 6);
  for (int r = 0; r + 1 < h; ++r)
    for (int c = 0; c + 1 < w; ++c) {
      const auto v00 = static_cast<std::uint32_t>(r * w + c);
      const auto v10 = v00 + 1;
      const auto v01 = v00 + static_cast<std::uint32_t>(w);
      const auto v11 = v01 + 1;
      g.indices.insert(g.indices.end(), {v00, v10, v01, v10, v11, v01});
    }
  return g;
}

}  // namespace clearroute::bake
