#include "build_pyramid.h"

#include <algorithm>
#include <cmath>

namespace clearroute::bake {
namespace {

double dot(const Ecef& u, const float* p) { return u.x * p[0] + u.y * p[1] + u.z * p[2]; }

// The grid's four edges as point indices in the compacted order `compact` (kNone: dropped),
// ordered west and east by increasing j, south and north by increasing i; invalid points left out.
constexpr std::uint32_t kNone = 0xffffffffu;

std::array<std::vector<std::uint32_t>, 4> gridEdges(const LevelGrid& g, const std::vector<std::uint32_t>& compact) {
  std::array<std::vector<std::uint32_t>, 4> edges;
  const VertexRange& r = g.range;
  auto add = [&](int side, int i, int j) {
    const std::uint32_t v = compact[g.index(i, j)];
    if (v != kNone) edges[static_cast<std::size_t>(side)].push_back(v);
  };
  for (int j = r.j0; j <= r.j1; ++j) add(0, r.i0, j);
  for (int i = r.i0; i <= r.i1; ++i) add(1, i, r.j0);
  for (int j = r.j0; j <= r.j1; ++j) add(2, r.i1, j);
  for (int i = r.i0; i <= r.i1; ++i) add(3, i, r.j1);
  return edges;
}

}  // namespace

TileAddress ancestor(TileAddress tile, int level) {
  const int d = level - tile.level;
  return {tile.x >> d, tile.y >> d, level};
}

LevelGrid levelZeroGrid(const TileGeometry& geometry, std::span<const std::uint8_t> rgb, const TileLattice& lattice,
                        TileAddress address, bool partial, int topLevel) {
  LevelGrid g;
  g.address = address;
  g.range = geometry.range;
  g.origin = lattice.origin;
  g.positions = geometry.positions;
  g.normals = geometry.normals;
  g.rgb.assign(rgb.begin(), rgb.end());
  g.valid.assign(geometry.positions.size() / 3, 1);
  g.partial = partial;
  // Each coarser level's grid over this tile, against every vertex: vertex (i, j) lies in cell
  // (i / s, j / s) of level L (s = 2^L), whose corners are vertices of this tile (cells nest in
  // tiles up to kMeasuredLevels), split as build_mesh splits cells. Cells the tile's clipped range
  // does not hold whole are skipped.
  const VertexRange& r = g.range;
  const Ecef up = lattice.enu.rotateToEcef({0, 0, 1});
  // Each vertex's height along the tile's up, once: every level below reads it several times.
  std::vector<double> ups(g.valid.size());
  for (std::size_t v = 0; v < ups.size(); ++v) ups[v] = dot(up, &g.positions[v * 3]);
  auto upAt = [&](int i, int j) { return ups[g.index(i, j)]; };
  g.levelErrorsM.assign(static_cast<std::size_t>(std::max(topLevel, 0)) + 1, 0.0);
  for (int level = 1; level <= std::min(topLevel, kMeasuredLevels); ++level) {
    const int step = 1 << level;
    double worst = 0;
    for (int j = r.j0; j <= r.j1; ++j)
      for (int i = r.i0; i <= r.i1; ++i) {
        const int i0 = floorDiv(i, step) * step, j0 = floorDiv(j, step) * step;
        const int i1 = i0 + step, j1 = j0 + step;
        if (i0 < r.i0 || j0 < r.j0 || (i != i0 && i1 > r.i1) || (j != j0 && j1 > r.j1)) continue;
        const double fx = double(i - i0) / step, fy = double(j - j0) / step;
        double surface;
        if (fx == 0 && fy == 0) continue;  // a vertex of that grid
        if (fx + fy <= 1) {
          const double u00 = upAt(i0, j0), u10 = fx > 0 ? upAt(i1, j0) : u00, u01 = fy > 0 ? upAt(i0, j1) : u00;
          surface = u00 + fx * (u10 - u00) + fy * (u01 - u00);
        } else {
          const double u11 = upAt(i1, j1), u01 = upAt(i0, j1), u10 = upAt(i1, j0);
          surface = u11 + (1 - fx) * (u01 - u11) + (1 - fy) * (u10 - u11);
        }
        worst = std::max(worst, std::abs(surface - upAt(i, j)));
      }
    // Plus the re-rounding of that level's points on its coarser lattice.
    g.levelErrorsM[static_cast<std::size_t>(level)] = worst + std::ldexp(lattice.stepM, level);
  }
  return g;
}

LevelGrid makePatch(const LevelGrid& child, TileAddress parent, const TileLattice& parentLattice) {
  const VertexRange& c = child.range;
  LevelGrid p;
  p.address = parent;
  p.origin = parentLattice.origin;
  // The child's even points, in parent indices.
  p.range = {-floorDiv(-c.i0, 2), -floorDiv(-c.j0, 2), floorDiv(c.i1, 2), floorDiv(c.j1, 2)};
  p.partial = child.partial;
  p.fingerprint = child.fingerprint;
  if (p.range.empty()) return p;
  const int w = p.range.width(), h = p.range.height();
  const std::size_t n = static_cast<std::size_t>(w) * static_cast<std::size_t>(h);
  p.positions.resize(3 * n);
  p.normals.resize(3 * n);
  p.rgb.resize(3 * n);
  p.valid.assign(n, 0);
  const int cw = c.width(), ch = c.height();
  // The child's texel at point (i, j) (child indices), clamped to the child.
  auto texel = [&](int i, int j, int k) {
    const int x = std::clamp(i - c.i0, 0, cw - 1), y = std::clamp(c.j1 - j, 0, ch - 1);
    return static_cast<int>(child.rgb[(static_cast<std::size_t>(y) * static_cast<std::size_t>(cw) + static_cast<std::size_t>(x)) * 3 +
                                      static_cast<std::size_t>(k)]);
  };
  for (int j = p.range.j0; j <= p.range.j1; ++j)
    for (int i = p.range.i0; i <= p.range.i1; ++i) {
      const std::size_t from = child.index(2 * i, 2 * j), to = p.index(i, j);
      p.valid[to] = child.valid[from];
      if (!p.valid[to]) continue;
      // The same ECEF point on the parent's (coarser) lattice: a function of the point alone.
      const float* q = &child.positions[from * 3];
      const auto moved = latticeOffset(parentLattice, {child.origin.x + q[0], child.origin.y + q[1], child.origin.z + q[2]});
      for (int k = 0; k < 3; ++k) {
        p.positions[to * 3 + static_cast<std::size_t>(k)] = moved[static_cast<std::size_t>(k)];
        p.normals[to * 3 + static_cast<std::size_t>(k)] = child.normals[from * 3 + static_cast<std::size_t>(k)];
      }
      // The texture at half resolution: a [1 2 1] x [1 2 1] / 16 filter of the child's texels.
      const std::size_t y = static_cast<std::size_t>(p.range.j1 - j), x = static_cast<std::size_t>(i - p.range.i0);
      for (int k = 0; k < 3; ++k) {
        int sum = 0;
        for (int dj = -1; dj <= 1; ++dj)
          for (int di = -1; di <= 1; ++di) sum += (2 - std::abs(di)) * (2 - std::abs(dj)) * texel(2 * i + di, 2 * j + dj, k);
        p.rgb[(y * static_cast<std::size_t>(w) + x) * 3 + static_cast<std::size_t>(k)] = static_cast<std::uint8_t>((sum + 8) / 16);
      }
    }

  // How far the child's points lie from the parent's regular grid over them. Each child point is
  // a parent vertex, the midpoint of a parent cell's edge or of its diagonal (build_mesh splits
  // cell (c, r) along (c + 1, r)-(c, r + 1)): the parent surface there is the mean of two points.
  const Ecef up = LocalFrame(ecefToGeodetic(child.origin)).rotateToEcef({0, 0, 1});
  auto upAt = [&](int i, int j) { return dot(up, &child.positions[child.index(i, j) * 3]); };
  auto validAt = [&](int i, int j) { return c.contains(i, j) && child.valid[child.index(i, j)] != 0; };
  double worst = 0;
  for (int j = c.j0; j <= c.j1; ++j)
    for (int i = c.i0; i <= c.i1; ++i) {
      if (!validAt(i, j)) continue;
      const bool oddI = (i & 1) != 0, oddJ = (j & 1) != 0;
      if (!oddI && !oddJ) continue;  // a parent vertex
      // The two parent points whose mean the parent surface is here.
      const int ai = oddI ? i - 1 : i, aj = oddJ && !oddI ? j - 1 : (oddJ ? j + 1 : j);
      const int bi = oddI ? i + 1 : i, bj = oddJ && !oddI ? j + 1 : (oddJ ? j - 1 : j);
      if (!validAt(ai, aj) || !validAt(bi, bj)) continue;  // beyond the parent's points: no surface there
      worst = std::max(worst, std::abs(upAt(i, j) - 0.5 * (upAt(ai, aj) + upAt(bi, bj))));
    }
  // Measured on level 0 where it could be (levelZeroGrid), else summed over the levels.
  const auto level = static_cast<std::size_t>(parent.level);
  p.levelErrorsM = child.levelErrorsM;
  p.gridErrorM = level < child.levelErrorsM.size() && parent.level <= kMeasuredLevels
                     ? child.levelErrorsM[level]
                     : child.gridErrorM + worst + parentLattice.stepM;
  return p;
}

LevelGrid assembleGrid(const GridPlan& plan, TileAddress parent, const TileLattice& lattice,
                       std::span<const LevelGrid> patches) {
  LevelGrid g;
  g.address = parent;
  g.range = tileVertices(plan, parent);
  g.origin = lattice.origin;
  const std::size_t n = static_cast<std::size_t>(g.range.width()) * static_cast<std::size_t>(g.range.height());
  g.positions.assign(3 * n, 0.0f);
  g.normals.assign(3 * n, 0.0f);
  g.rgb.assign(3 * n, 0);
  g.valid.assign(n, 0);
  for (const LevelGrid& p : patches) {
    g.gridErrorM = std::max(g.gridErrorM, p.gridErrorM);
    if (g.levelErrorsM.size() < p.levelErrorsM.size()) g.levelErrorsM.resize(p.levelErrorsM.size(), 0.0);
    for (std::size_t l = 0; l < p.levelErrorsM.size(); ++l) g.levelErrorsM[l] = std::max(g.levelErrorsM[l], p.levelErrorsM[l]);
    g.partial |= p.partial;
    if (p.range.empty()) continue;
    for (int j = p.range.j0; j <= p.range.j1; ++j)
      for (int i = p.range.i0; i <= p.range.i1; ++i) {
        const std::size_t from = p.index(i, j);
        if (!p.valid[from] || !g.range.contains(i, j)) continue;
        const std::size_t to = g.index(i, j);
        g.valid[to] = 1;
        for (std::size_t k = 0; k < 3; ++k) {
          g.positions[to * 3 + k] = p.positions[from * 3 + k];
          g.normals[to * 3 + k] = p.normals[from * 3 + k];
        }
        const std::size_t ys = static_cast<std::size_t>(p.range.j1 - j), xs = static_cast<std::size_t>(i - p.range.i0);
        const std::size_t yd = static_cast<std::size_t>(g.range.j1 - j), xd = static_cast<std::size_t>(i - g.range.i0);
        for (std::size_t k = 0; k < 3; ++k)
          g.rgb[(yd * static_cast<std::size_t>(g.range.width()) + xd) * 3 + k] =
              p.rgb[(ys * static_cast<std::size_t>(p.range.width()) + xs) * 3 + k];
      }
  }
  g.partial |= std::find(g.valid.begin(), g.valid.end(), 0) != g.valid.end();
  return g;
}

std::vector<std::uint32_t> gridTriangles(const LevelGrid& g) {
  const int w = g.range.width(), h = g.range.height();
  std::vector<std::uint32_t> out;
  out.reserve(static_cast<std::size_t>(std::max(0, w - 1)) * static_cast<std::size_t>(std::max(0, h - 1)) * 6);
  for (int r = 0; r + 1 < h; ++r)
    for (int c = 0; c + 1 < w; ++c) {
      const auto v00 = static_cast<std::uint32_t>(r * w + c), v10 = v00 + 1;
      const auto v01 = v00 + static_cast<std::uint32_t>(w), v11 = v01 + 1;
      if (g.valid[v00] && g.valid[v10] && g.valid[v01]) out.insert(out.end(), {v00, v10, v01});
      if (g.valid[v10] && g.valid[v11] && g.valid[v01]) out.insert(out.end(), {v10, v11, v01});
    }
  return out;
}

GridMesh gridMeshOf(const LevelGrid& grid, std::span<const std::uint32_t> triangles, const LocalFrame& enu) {
  GridMesh m;
  m.width = grid.range.width();
  m.height = grid.range.height();
  m.positions = grid.positions;
  m.valid = grid.valid;
  m.indices = triangles;
  const Ecef up = enu.rotateToEcef({0, 0, 1});
  m.up = {up.x, up.y, up.z};
  return m;
}

CoarseTile simplifyLevel(const LevelGrid& grid, const LocalFrame& enu, SimplifyMethod method, double maxErrorM) {
  const std::vector<std::uint32_t> regular = gridTriangles(grid);
  const GridMesh mesh = gridMeshOf(grid, regular, enu);
  const SimplifiedGrid simplified = simplifyGrid(mesh, method, maxErrorM);
  const std::vector<std::uint32_t>& kept = simplified.triangles;
  CoarseTile out;
  out.geometricErrorM = grid.gridErrorM + simplified.maxVerticalErrorM;
  // Compact to the points the triangles use, in grid order (row by row, as Draco and meshopt
  // code best), with the texel-centre texture coordinates of build_mesh.
  std::vector<std::uint32_t> compact(grid.valid.size(), kNone);
  for (const std::uint32_t v : kept) compact[v] = 0;
  TileGeometry& g = out.geometry;
  g.range = grid.range;
  const int w = grid.range.width(), h = grid.range.height();
  std::uint32_t next = 0;
  for (std::size_t v = 0; v < compact.size(); ++v) {
    if (compact[v] == kNone) continue;
    compact[v] = next++;
    const int i = static_cast<int>(v % static_cast<std::size_t>(w)), j = static_cast<int>(v / static_cast<std::size_t>(w));
    g.positions.insert(g.positions.end(), {grid.positions[v * 3], grid.positions[v * 3 + 1], grid.positions[v * 3 + 2]});
    g.normals.insert(g.normals.end(), {grid.normals[v * 3], grid.normals[v * 3 + 1], grid.normals[v * 3 + 2]});
    g.texcoords.insert(g.texcoords.end(), {static_cast<float>((i + 0.5) / w), static_cast<float>((h - 1 - j + 0.5) / h)});
  }
  g.indices.reserve(kept.size());
  for (const std::uint32_t v : kept) g.indices.push_back(compact[v]);
  g.edges = gridEdges(grid, compact);
  return out;
}

}  // namespace clearroute::bake
