#include "build_mesh.h"

#include <cassert>
#include <cmath>

namespace clearroute::bake {

std::array<double, 3> vertexNormal(const Enu& west, const Enu& east, const Enu& south, const Enu& north) {
  const double ax = east.e - west.e, ay = east.n - west.n, az = east.u - west.u;
  const double bx = north.e - south.e, by = north.n - south.n, bz = north.u - south.u;
  const double nx = ay * bz - az * by, ny = az * bx - ax * bz, nz = ax * by - ay * bx;
  const double len = std::sqrt(nx * nx + ny * ny + nz * nz);
  return {nx / len, ny / len, nz / len};
}

EnuGrid toEnuGrid(const VertexWindow& window, const VertexRange& range, const GridPlan& plan) {
  assert(window.range.contains(range.i0, range.j0) && window.range.contains(range.i1, range.j1));
  EnuGrid grid;
  grid.range = range;
  grid.points.reserve(static_cast<std::size_t>(range.width()) * static_cast<std::size_t>(range.height()));
  for (int j = range.j0; j <= range.j1; ++j)
    for (int i = range.i0; i <= range.i1; ++i) {
      const std::size_t k = window.index(i, j);
      grid.points.push_back(plan.frame.toEnu(Geodetic{window.latDeg[k], window.lonDeg[k], window.heightM[k]}));
    }
  return grid;
}

TileGeometry buildMesh(const VertexWindow& window, const EnuGrid& enu, const VertexRange& tile, const GridPlan& plan) {
  const VertexRange around = grownRange(plan, tile, 1);
  assert(enu.range.contains(around.i0, around.j0) && enu.range.contains(around.i1, around.j1));
  auto at = [&](int i, int j) -> const Enu& { return enu.at(i, j); };

  TileGeometry g;
  g.range = tile;
  const int w = tile.width(), h = tile.height();
  const std::size_t n = static_cast<std::size_t>(w) * static_cast<std::size_t>(h);
  g.positionsGltf.resize(n * 3);
  g.normalsGltf.resize(n * 3);
  g.texcoords.resize(n * 2);
  g.heightM.resize(n);
  g.normalEnu.resize(n * 3);
  for (int j = tile.j0; j <= tile.j1; ++j)
    for (int i = tile.i0; i <= tile.i1; ++i) {
      const std::size_t v = static_cast<std::size_t>(j - tile.j0) * w + (i - tile.i0);
      const Enu& p = at(i, j);
      g.positionsGltf[v * 3 + 0] = static_cast<float>(p.e);
      g.positionsGltf[v * 3 + 1] = static_cast<float>(p.u);
      g.positionsGltf[v * 3 + 2] = static_cast<float>(-p.n);
      g.heightM[v] = window.heightM[window.index(i, j)];

      // Central differences across the grid; one-sided where the grid ends.
      const Enu& east = at(std::min(i + 1, around.i1), j);
      const Enu& west = at(std::max(i - 1, around.i0), j);
      const Enu& north = at(i, std::min(j + 1, around.j1));
      const Enu& south = at(i, std::max(j - 1, around.j0));
      const auto [nx, ny, nz] = vertexNormal(west, east, south, north);
      g.normalEnu[v * 3 + 0] = nx;
      g.normalEnu[v * 3 + 1] = ny;
      g.normalEnu[v * 3 + 2] = nz;
      g.normalsGltf[v * 3 + 0] = static_cast<float>(nx);
      g.normalsGltf[v * 3 + 1] = static_cast<float>(nz);
      g.normalsGltf[v * 3 + 2] = static_cast<float>(-ny);

      // Texel centres of a w x h image whose row 0 is the tile's north edge.
      g.texcoords[v * 2 + 0] = static_cast<float>((i - tile.i0 + 0.5) / w);
      g.texcoords[v * 2 + 1] = static_cast<float>((tile.j1 - j + 0.5) / h);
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
