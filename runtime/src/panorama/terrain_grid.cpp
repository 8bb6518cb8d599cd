// Decoded tiles back to one regular grid (terrain_grid.h), and the feature map on it.
#include <clearroute/terrain_grid.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>

namespace clearroute {
namespace {

using P = std::array<double, 2>;

std::size_t at(int i, int j, int nx) {
  return static_cast<std::size_t>(j) * static_cast<std::size_t>(nx) + static_cast<std::size_t>(i);
}

// A texcoord more than this many texels from a texel centre is not a grid vertex. The worst
// quantisation is format 1's 12 bits, 257 / 4096 / 2 = 0.03 texel.
constexpr double kTexelTolerance = 0.1;

double segmentDistance(const P& p, const P& a, const P& b) {
  const double dx = b[0] - a[0], dy = b[1] - a[1];
  const double len2 = dx * dx + dy * dy;
  double t = len2 > 0 ? ((p[0] - a[0]) * dx + (p[1] - a[1]) * dy) / len2 : 0;
  t = std::clamp(t, 0.0, 1.0);
  return std::hypot(p[0] - (a[0] + t * dx), p[1] - (a[1] + t * dy));
}

}  // namespace

std::vector<std::array<int, 2>> tileVertexGridIndices(const TileMesh& tile) {
  std::vector<std::array<int, 2>> ij(tile.vertexCount(), {-1, -1});
  if (tile.texcoords.size() != 2 * tile.vertexCount()) return ij;
  const auto& r = tile.gridRange;
  const double w = r[2] - r[0] + 1, h = r[3] - r[1] + 1;
  if (w < 1 || h < 1) return ij;
  for (std::size_t v = 0; v < ij.size(); ++v) {
    // u = (i - i0 + 0.5) / w, v = (j1 - j + 0.5) / h (tile-format.md).
    const double fi = r[0] + double(tile.texcoords[2 * v]) * w - 0.5;
    const double fj = r[3] + 0.5 - double(tile.texcoords[2 * v + 1]) * h;
    const double gi = std::round(fi), gj = std::round(fj);
    if (std::abs(fi - gi) > kTexelTolerance || std::abs(fj - gj) > kTexelTolerance) continue;
    if (gi < r[0] || gi > r[2] || gj < r[1] || gj > r[3]) continue;
    ij[v] = {static_cast<int>(gi), static_cast<int>(gj)};
  }
  return ij;
}

Result<TerrainGrid> stitchTerrainGrid(std::span<const std::shared_ptr<const TileMesh>> tiles,
                                      const TilesetInfo& tileset, const GridWindow& window) {
  using R = Result<TerrainGrid>;
  if (window.nx < 2 || window.ny < 2) return R::failure("the region must have at least 2 x 2 vertices");
  const auto range = levelGridRange(tileset, window.level);
  if (window.i0 < range[0] || window.j0 < range[1] || window.i0 + window.nx - 1 > range[2] ||
      window.j0 + window.ny - 1 > range[3])
    return R::failure("the region [" + std::to_string(window.i0) + ", " + std::to_string(window.j0) + "] + " +
                      std::to_string(window.nx) + " x " + std::to_string(window.ny) + " vertices of level " +
                      std::to_string(window.level) + " is not inside the grid range [" + std::to_string(range[0]) +
                      ", " + std::to_string(range[1]) + "] .. [" + std::to_string(range[2]) + ", " +
                      std::to_string(range[3]) + "]");
  TerrainGrid g;
  g.window = window;
  g.spacingM = std::ldexp(tileset.gridSpacingM, window.level);
  const std::size_t n = static_cast<std::size_t>(window.nx) * static_cast<std::size_t>(window.ny);
  g.positions.assign(3 * n, 0.0f);
  g.normals.assign(3 * n, 0.0f);
  g.texcoords.assign(2 * n, 0.0f);
  constexpr auto kNone = std::numeric_limits<std::uint32_t>::max();
  g.sourceTile.assign(n, kNone);
  auto inWindow = [&](int i, int j) {
    return i >= window.i0 && j >= window.j0 && i < window.i0 + window.nx && j < window.j0 + window.ny;
  };
  for (std::size_t t = 0; t < tiles.size(); ++t) {
    if (!tiles[t] || tiles[t]->address.level != window.level) continue;
    const TileMesh& tile = *tiles[t];
    const auto ij = tileVertexGridIndices(tile);
    const bool hasNormals = tile.normals.size() == tile.positions.size();
    auto normal = [&](std::size_t v, int k) { return hasNormals ? tile.normals[3 * v + k] : (k == 2 ? 1.0f : 0.0f); };
    // The tile's own vertices first.
    for (std::size_t v = 0; v < ij.size(); ++v) {
      if (ij[v][0] < 0 && ij[v][1] < 0) continue;
      if (!inWindow(ij[v][0], ij[v][1])) continue;
      const std::size_t r = at(ij[v][0] - window.i0, ij[v][1] - window.j0, window.nx);
      if (g.sourceTile[r] != kNone) continue;  // a shared border vertex: the first tile's copy
      g.sourceTile[r] = static_cast<std::uint32_t>(t);
      for (int k = 0; k < 3; ++k) {
        g.positions[3 * r + k] = tile.positions[3 * v + k];
        g.normals[3 * r + k] = normal(v, k);
      }
      g.texcoords[2 * r] = tile.texcoords[2 * v];
      g.texcoords[2 * r + 1] = tile.texcoords[2 * v + 1];
    }
    // Grid points a simplified tile left out: linear on the triangle over them, barycentric in
    // grid coordinates (the tile's triangles are triangles of grid points).
    for (std::size_t f = 0; f + 2 < tile.indices.size(); f += 3) {
      const std::uint32_t a = tile.indices[f], b = tile.indices[f + 1], c = tile.indices[f + 2];
      if (a >= ij.size() || b >= ij.size() || c >= ij.size()) continue;
      const std::array<int, 2> pa = ij[a], pb = ij[b], pc = ij[c];
      if (pa[0] < 0 || pb[0] < 0 || pc[0] < 0) continue;
      const long det = long(pb[0] - pa[0]) * (pc[1] - pa[1]) - long(pc[0] - pa[0]) * (pb[1] - pa[1]);
      if (det == 0) continue;
      const int lo0 = std::max({std::min({pa[0], pb[0], pc[0]}), window.i0});
      const int hi0 = std::min({std::max({pa[0], pb[0], pc[0]}), window.i0 + window.nx - 1});
      const int lo1 = std::max({std::min({pa[1], pb[1], pc[1]}), window.j0});
      const int hi1 = std::min({std::max({pa[1], pb[1], pc[1]}), window.j0 + window.ny - 1});
      for (int j = lo1; j <= hi1; ++j)
        for (int i = lo0; i <= hi0; ++i) {
          const std::size_t r = at(i - window.i0, j - window.j0, window.nx);
          if (g.sourceTile[r] != kNone) continue;
          const long wb = long(i - pa[0]) * (pc[1] - pa[1]) - long(pc[0] - pa[0]) * (j - pa[1]);
          const long wc = long(pb[0] - pa[0]) * (j - pa[1]) - long(i - pa[0]) * (pb[1] - pa[1]);
          // Inside or on the triangle, for either orientation.
          const bool inside = det > 0 ? (wb >= 0 && wc >= 0 && wb + wc <= det) : (wb <= 0 && wc <= 0 && wb + wc >= det);
          if (!inside) continue;
          const double lb = double(wb) / double(det), lc = double(wc) / double(det), la = 1 - lb - lc;
          g.sourceTile[r] = static_cast<std::uint32_t>(t);
          double nrm[3], len = 0;
          for (int k = 0; k < 3; ++k) {
            g.positions[3 * r + k] = static_cast<float>(la * tile.positions[3 * a + k] + lb * tile.positions[3 * b + k] +
                                                        lc * tile.positions[3 * c + k]);
            nrm[k] = la * normal(a, k) + lb * normal(b, k) + lc * normal(c, k);
            len += nrm[k] * nrm[k];
          }
          len = len > 0 ? std::sqrt(len) : 1;
          for (int k = 0; k < 3; ++k) g.normals[3 * r + k] = static_cast<float>(nrm[k] / len);
          for (int k = 0; k < 2; ++k)
            g.texcoords[2 * r + k] = static_cast<float>(la * tile.texcoords[2 * a + k] + lb * tile.texcoords[2 * b + k] +
                                                        lc * tile.texcoords[2 * c + k]);
        }
    }
  }
  const auto missing = std::count(g.sourceTile.begin(), g.sourceTile.end(), kNone);
  if (missing > 0) return R::failure(std::to_string(missing) + " vertices of the region are in no tile");
  R out;
  out.value = std::move(g);
  return out;
}

Image stitchTexture(const TerrainGrid& grid, std::span<const Image* const> textures) {
  const int nx = grid.window.nx, ny = grid.window.ny;
  Image out{nx, ny, std::vector<std::uint8_t>(3 * static_cast<std::size_t>(nx) * static_cast<std::size_t>(ny), 0)};
  for (int j = 0; j < ny; ++j)
    for (int i = 0; i < nx; ++i) {
      const std::size_t v = at(i, j, nx);
      if (v >= grid.sourceTile.size() || grid.sourceTile[v] >= textures.size()) continue;
      const Image* tex = textures[grid.sourceTile[v]];
      if (tex == nullptr || tex->width <= 0 || tex->height <= 0 ||
          tex->rgb.size() != 3 * static_cast<std::size_t>(tex->width) * static_cast<std::size_t>(tex->height))
        continue;
      const int tx = std::clamp(static_cast<int>(grid.texcoords[2 * v] * float(tex->width)), 0, tex->width - 1);
      const int ty = std::clamp(static_cast<int>(grid.texcoords[2 * v + 1] * float(tex->height)), 0, tex->height - 1);
      const std::size_t src = 3 * at(tx, ty, tex->width);
      const std::size_t dst = 3 * at(i, ny - 1 - j, nx);  // row 0 north
      std::copy_n(tex->rgb.begin() + static_cast<std::ptrdiff_t>(src), 3, out.rgb.begin() + static_cast<std::ptrdiff_t>(dst));
    }
  return out;
}

std::vector<float> gridTexcoords(int nx, int ny) {
  std::vector<float> uv(2 * static_cast<std::size_t>(std::max(nx, 0)) * static_cast<std::size_t>(std::max(ny, 0)));
  for (int j = 0; j < ny; ++j)
    for (int i = 0; i < nx; ++i) {
      const std::size_t v = at(i, j, nx);
      uv[2 * v] = static_cast<float>((i + 0.5) / nx);
      uv[2 * v + 1] = static_cast<float>((ny - 1 - j + 0.5) / ny);
    }
  return uv;
}

std::vector<std::uint32_t> gridIndices(int nx, int ny) {
  std::vector<std::uint32_t> idx;
  idx.reserve(6 * static_cast<std::size_t>(std::max(nx - 1, 0)) * static_cast<std::size_t>(std::max(ny - 1, 0)));
  const auto w = static_cast<std::uint32_t>(std::max(nx, 0));
  for (std::uint32_t j = 0; j + 1 < static_cast<std::uint32_t>(std::max(ny, 0)); ++j)
    for (std::uint32_t i = 0; i + 1 < w; ++i) {
      const std::uint32_t a = j * w + i, b = a + 1, c = a + w + 1, d = a + w;
      idx.insert(idx.end(), {a, b, c, a, c, d});
    }
  return idx;
}

GridWindow centredWindow(double ci, double cj, int nx, int ny, std::array<int, 4> range, int level) {
  GridWindow w;
  w.level = level;
  const int width = std::max(0, range[2] - range[0] + 1), height = std::max(0, range[3] - range[1] + 1);
  w.nx = std::clamp(nx, 0, width);
  w.ny = std::clamp(ny, 0, height);
  w.i0 = std::clamp(static_cast<int>(std::lround(ci)) - w.nx / 2, range[0], range[0] + width - w.nx);
  w.j0 = std::clamp(static_cast<int>(std::lround(cj)) - w.ny / 2, range[1], range[1] + height - w.ny);
  return w;
}

std::optional<GridWindow> coveredWindow(std::span<const std::shared_ptr<const TileMesh>> tiles,
                                        [[maybe_unused]] const TilesetInfo& tileset, const GridWindow& wanted) {
  if (wanted.nx < 1 || wanted.ny < 1) return std::nullopt;
  // The tiles' bounding range, and a coverage mask over it with a 2D prefix sum, so each
  // candidate window is checked in O(1).
  int bi0 = std::numeric_limits<int>::max(), bj0 = bi0, bi1 = std::numeric_limits<int>::min(), bj1 = bi1;
  for (const auto& t : tiles) {
    if (!t || t->address.level != wanted.level) continue;
    const auto& r = t->gridRange;
    bi0 = std::min(bi0, r[0]);
    bj0 = std::min(bj0, r[1]);
    bi1 = std::max(bi1, r[2]);
    bj1 = std::max(bj1, r[3]);
  }
  if (bi1 < bi0 || bj1 < bj0) return std::nullopt;
  const int w = bi1 - bi0 + 1, h = bj1 - bj0 + 1;
  if (wanted.nx > w || wanted.ny > h) return std::nullopt;
  std::vector<std::uint8_t> covered(static_cast<std::size_t>(w) * static_cast<std::size_t>(h), 0);
  for (const auto& t : tiles) {
    if (!t || t->address.level != wanted.level) continue;
    const auto& r = t->gridRange;
    for (int j = r[1]; j <= r[3]; ++j)
      for (int i = r[0]; i <= r[2]; ++i) covered[at(i - bi0, j - bj0, w)] = 1;
  }
  // sum[(j + 1) * (w + 1) + (i + 1)] = covered vertices in [0, i] x [0, j].
  std::vector<int> sum(static_cast<std::size_t>(w + 1) * static_cast<std::size_t>(h + 1), 0);
  for (int j = 0; j < h; ++j)
    for (int i = 0; i < w; ++i)
      sum[at(i + 1, j + 1, w + 1)] =
          covered[at(i, j, w)] + sum[at(i, j + 1, w + 1)] + sum[at(i + 1, j, w + 1)] - sum[at(i, j, w + 1)];
  const int full = wanted.nx * wanted.ny;
  std::optional<GridWindow> best;
  long bestCost = std::numeric_limits<long>::max();
  for (int j0 = 0; j0 + wanted.ny <= h; ++j0)
    for (int i0 = 0; i0 + wanted.nx <= w; ++i0) {
      const int c = sum[at(i0 + wanted.nx, j0 + wanted.ny, w + 1)] - sum[at(i0, j0 + wanted.ny, w + 1)] -
                    sum[at(i0 + wanted.nx, j0, w + 1)] + sum[at(i0, j0, w + 1)];
      if (c != full) continue;
      const long cost = std::labs(long(i0 + bi0) - wanted.i0) + std::labs(long(j0 + bj0) - wanted.j0);
      if (cost < bestCost) {  // scanning j then i, so ties keep the smaller dj, then di
        bestCost = cost;
        best = GridWindow{i0 + bi0, j0 + bj0, wanted.nx, wanted.ny, wanted.level};
      }
    }
  return best;
}

std::optional<std::array<int, 2>> nearestGridVertex(std::span<const std::shared_ptr<const TileMesh>> tiles,
                                                    [[maybe_unused]] const TilesetInfo& tileset, const Enu& p) {
  std::optional<std::array<int, 2>> best;
  double bestD2 = std::numeric_limits<double>::infinity();
  for (const auto& t : tiles) {
    if (!t) continue;
    const auto ij = tileVertexGridIndices(*t);
    for (std::size_t v = 0; v < ij.size(); ++v) {
      if (ij[v][0] < 0) continue;
      const double de = t->positions[3 * v] - p.e, dn = t->positions[3 * v + 1] - p.n;
      const double d2 = de * de + dn * dn;
      if (d2 < bestD2) {
        bestD2 = d2;
        best = ij[v];
      }
    }
  }
  return best;
}

SurfacePoint surfacePoint(std::span<const float> positions, int nx, int ny, double fi, double fj) {
  fi = std::clamp(fi, 0.0, double(nx - 1));
  fj = std::clamp(fj, 0.0, double(ny - 1));
  const int ci = std::min(static_cast<int>(fi), nx - 2), cj = std::min(static_cast<int>(fj), ny - 2);
  const double s = fi - ci, t = fj - cj;
  auto vertex = [&](int i, int j) {
    const std::size_t v = 3 * at(i, j, nx);
    return std::array<double, 3>{positions[v], positions[v + 1], positions[v + 2]};
  };
  const auto a = vertex(ci, cj), b = vertex(ci + 1, cj), c = vertex(ci + 1, cj + 1), d = vertex(ci, cj + 1);
  std::array<double, 3> p{}, e1{}, e2{};
  for (int k = 0; k < 3; ++k) {
    if (s >= t) {  // triangle (a, b, c)
      p[k] = (1 - s) * a[k] + (s - t) * b[k] + t * c[k];
      e1[k] = b[k] - a[k];
      e2[k] = c[k] - a[k];
    } else {  // triangle (a, c, d)
      p[k] = (1 - t) * a[k] + s * c[k] + (t - s) * d[k];
      e1[k] = c[k] - a[k];
      e2[k] = d[k] - a[k];
    }
  }
  std::array<double, 3> n{e1[1] * e2[2] - e1[2] * e2[1], e1[2] * e2[0] - e1[0] * e2[2], e1[0] * e2[1] - e1[1] * e2[0]};
  const double len = std::sqrt(n[0] * n[0] + n[1] * n[1] + n[2] * n[2]);
  if (len > 0)
    for (double& x : n) x /= len;
  return {{p[0], p[1], p[2]}, n};
}

std::optional<std::array<double, 2>> gridCoordinates(std::span<const float> positions, int nx, int ny, const Enu& p) {
  if (nx < 2 || ny < 2 || positions.size() != 3 * static_cast<std::size_t>(nx) * static_cast<std::size_t>(ny) ||
      !std::isfinite(p.e) || !std::isfinite(p.n))
    return std::nullopt;
  auto plan = [&](int i, int j) {
    const std::size_t v = 3 * at(i, j, nx);
    return P{positions[v], positions[v + 1]};
  };
  // The corner-affine guess: (i, j) from the two edge vectors at vertex (0, 0).
  const P o = plan(0, 0), ex = plan(nx - 1, 0), ey = plan(0, ny - 1);
  const double ax = (ex[0] - o[0]) / (nx - 1), ay = (ex[1] - o[1]) / (nx - 1);
  const double bx = (ey[0] - o[0]) / (ny - 1), by = (ey[1] - o[1]) / (ny - 1);
  const double det = ax * by - ay * bx;
  if (!(std::abs(det) > 0) || !std::isfinite(det)) return std::nullopt;
  double fi = ((p.e - o[0]) * by - (p.n - o[1]) * bx) / det;
  double fj = (ax * (p.n - o[1]) - ay * (p.e - o[0])) / det;
  // Newton on the bilinear map of the cell holding the current estimate (clamped to the grid,
  // so outside points extrapolate the border cell). The grid is nearly affine, so a few steps
  // converge to well below a millimetre; the cell may change between steps.
  for (int it = 0; it < 8; ++it) {
    const int ci = std::clamp(static_cast<int>(std::floor(fi)), 0, nx - 2);
    const int cj = std::clamp(static_cast<int>(std::floor(fj)), 0, ny - 2);
    const double s = fi - ci, t = fj - cj;
    const P a = plan(ci, cj), b = plan(ci + 1, cj), c = plan(ci + 1, cj + 1), d = plan(ci, cj + 1);
    P q{}, ds{}, dt{};
    for (int k = 0; k < 2; ++k) {
      q[k] = (1 - s) * (1 - t) * a[k] + s * (1 - t) * b[k] + s * t * c[k] + (1 - s) * t * d[k];
      ds[k] = (1 - t) * (b[k] - a[k]) + t * (c[k] - d[k]);
      dt[k] = (1 - s) * (d[k] - a[k]) + s * (c[k] - b[k]);
    }
    const double jd = ds[0] * dt[1] - ds[1] * dt[0];
    if (!(std::abs(jd) > 0)) return std::nullopt;
    const double rx = p.e - q[0], ry = p.n - q[1];
    const double dsi = (rx * dt[1] - ry * dt[0]) / jd, dtj = (ds[0] * ry - ds[1] * rx) / jd;
    fi += dsi;
    fj += dtj;
    if (std::abs(dsi) + std::abs(dtj) < 1e-9) break;
  }
  if (!std::isfinite(fi) || !std::isfinite(fj)) return std::nullopt;
  return std::array<double, 2>{fi, fj};
}

std::vector<float> rasterizePolylines(int nx, int ny, std::span<const WeightedPolyline> lines, double falloffCells) {
  std::vector<float> f(static_cast<std::size_t>(std::max(nx, 0)) * static_cast<std::size_t>(std::max(ny, 0)), 0.0f);
  if (nx <= 0 || ny <= 0 || !(falloffCells > 0)) return f;
  for (const WeightedPolyline& line : lines) {
    const double w = std::clamp(line.weight, 0.0, 1.0);
    for (std::size_t k = 0; k + 1 < line.ij.size(); ++k) {
      const P& a = line.ij[k];
      const P& b = line.ij[k + 1];
      // Only the vertices within the falloff of the segment's bounding box can change.
      const int i0 = std::max(0, static_cast<int>(std::floor(std::min(a[0], b[0]) - falloffCells)));
      const int i1 = std::min(nx - 1, static_cast<int>(std::ceil(std::max(a[0], b[0]) + falloffCells)));
      const int j0 = std::max(0, static_cast<int>(std::floor(std::min(a[1], b[1]) - falloffCells)));
      const int j1 = std::min(ny - 1, static_cast<int>(std::ceil(std::max(a[1], b[1]) + falloffCells)));
      for (int j = j0; j <= j1; ++j)
        for (int i = i0; i <= i1; ++i) {
          const double d = segmentDistance({double(i), double(j)}, a, b);
          if (d >= falloffCells) continue;
          const auto value = static_cast<float>(w * (1 - d / falloffCells));
          float& cell = f[at(i, j, nx)];
          cell = std::max(cell, value);
        }
    }
  }
  return f;
}

}  // namespace clearroute
