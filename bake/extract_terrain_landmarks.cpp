#include "extract_terrain_landmarks.h"

#include <algorithm>
#include <bit>
#include <cmath>
#include <numbers>
#include <stdexcept>

namespace clearroute::bake {

namespace {

constexpr int kMaxDirections = 128;

void validate(const SilhouetteOptions& o) {
  if (o.directionCount < 1 || o.directionCount > kMaxDirections)
    throw std::invalid_argument("SilhouetteOptions.directionCount must be in 1..128");
  if (!(o.minElevationDeg >= 0 && o.minElevationDeg <= o.maxElevationDeg && o.maxElevationDeg < 90))
    throw std::invalid_argument("SilhouetteOptions elevations must satisfy 0 <= min <= max < 90 degrees");
  if (!(o.smoothingSigmaM >= 0)) throw std::invalid_argument("SilhouetteOptions.smoothingSigmaM must be >= 0");
  if (!(o.minSpacingM > 0)) throw std::invalid_argument("SilhouetteOptions.minSpacingM must be > 0");
}

std::size_t sz(int v) { return static_cast<std::size_t>(v); }

// Normalised kernel taps k = -radius..radius.
std::vector<double> gaussianTaps(double sigmaCells, int radius) {
  std::vector<double> taps(sz(2 * radius + 1));
  double sum = 0;
  for (int k = -radius; k <= radius; ++k) {
    const double x = k / sigmaCells;
    taps[sz(k + radius)] = std::exp(-0.5 * x * x);
    sum += taps[sz(k + radius)];
  }
  for (double& t : taps) t /= sum;
  return taps;
}

// Where tap position q of a field of n samples reads. Outside the field the field is continued by
// point reflection through its edge sample, value 2 f(edge) - f(index): a linear trend carries on
// (planes stay planes and an edge sample keeps its height) instead of flattening into the shelf
// that clamping would make, which turns a steep slope at the grid's edge into a fake ridge.
struct Tap {
  int index;
  int edge;
  bool reflected;
};
Tap tap(int q, int n) {
  if (q < 0) return {std::min(-q, n - 1), 0, true};
  if (q > n - 1) return {std::max(2 * (n - 1) - q, 0), n - 1, true};
  return {q, q, false};
}

}  // namespace

std::vector<std::array<double, 3>> sampleViewDirections(const SilhouetteOptions& options) {
  validate(options);
  constexpr double kPi = std::numbers::pi;
  const int n = options.directionCount;
  const double e0 = options.minElevationDeg * kPi / 180, e1 = options.maxElevationDeg * kPi / 180;
  int rings = 1;
  if (e1 > e0) {
    const double bandSolidAngle = 2 * kPi * (std::sin(e1) - std::sin(e0));
    const double meanSpacing = std::sqrt(bandSolidAngle / n);
    rings = std::clamp(static_cast<int>(std::lround((e1 - e0) / meanSpacing)), 1, n);
  }
  std::vector<double> elevation(sz(rings)), quota(sz(rings));
  double cosSum = 0;
  for (int r = 0; r < rings; ++r) {
    elevation[sz(r)] = e0 + (r + 0.5) * (e1 - e0) / rings;
    cosSum += std::cos(elevation[sz(r)]);
  }
  // Largest-remainder apportionment: counts proportional to the ring circumference, total n.
  std::vector<int> count(sz(rings));
  int assigned = 0;
  for (int r = 0; r < rings; ++r) {
    quota[sz(r)] = n * std::cos(elevation[sz(r)]) / cosSum;
    count[sz(r)] = static_cast<int>(std::floor(quota[sz(r)]));
    assigned += count[sz(r)];
  }
  std::vector<int> byRemainder(sz(rings));
  for (int r = 0; r < rings; ++r) byRemainder[sz(r)] = r;
  std::stable_sort(byRemainder.begin(), byRemainder.end(), [&](int a, int b) {
    return quota[sz(a)] - count[sz(a)] > quota[sz(b)] - count[sz(b)];
  });
  for (int k = 0; assigned < n; ++k, ++assigned) ++count[sz(byRemainder[sz(k % rings)])];

  std::vector<std::array<double, 3>> dirs;
  dirs.reserve(sz(n));
  for (int r = 0; r < rings; ++r) {
    const double ce = std::cos(elevation[sz(r)]), se = std::sin(elevation[sz(r)]);
    const double offset = (r % 2 == 1) ? 0.5 : 0.0;
    for (int m = 0; m < count[sz(r)]; ++m) {
      const double azimuth = 2 * kPi * (m + offset) / count[sz(r)];
      dirs.push_back({ce * std::sin(azimuth), ce * std::cos(azimuth), -se});
    }
  }
  return dirs;
}

int smoothingRadiusCells(double smoothingSigmaM, double spacingM) {
  if (!(smoothingSigmaM > 0)) return 0;
  return static_cast<int>(std::ceil(3.0 * smoothingSigmaM / spacingM));
}

std::vector<double> smoothHeights(std::span<const double> heightM, int width, int height, double smoothingSigmaM,
                                  double spacingM) {
  std::vector<double> rows, smoothed;
  smoothHeights(heightM, width, height, smoothingSigmaM, spacingM, rows, smoothed);
  return smoothed;
}

void smoothHeights(std::span<const double> heightM, int width, int height, double smoothingSigmaM, double spacingM,
                   std::vector<double>& rows, std::vector<double>& smoothed) {
  if (width < 1 || height < 1 || heightM.size() != sz(width) * sz(height))
    throw std::invalid_argument("smoothHeights: heightM must hold width * height values");
  const int radius = smoothingRadiusCells(smoothingSigmaM, spacingM);
  if (radius == 0) {
    smoothed.assign(heightM.begin(), heightM.end());
    return;
  }
  const std::vector<double> taps = gaussianTaps(smoothingSigmaM / spacingM, radius);

  // Every output is sum_k taps[k] * f(x + k), accumulated from 0 in tap order (f continued past
  // the edges by tap()). The interior loops below run tap-outer so that they vectorise across
  // outputs; they add in the same order as the edge code, so a value does not depend on which
  // path computed it (needed for bit-identical values across windows).
  const std::size_t w = sz(width);
  rows.assign(heightM.size(), 0.0);
  const int lo = std::min(radius, width), hi = std::max(lo, width - radius);  // interior x in [lo, hi)
  for (int y = 0; y < height; ++y) {
    const double* in = heightM.data() + sz(y) * w;
    double* out = rows.data() + sz(y) * w;
    for (int x = 0; x < width; ++x) {
      if (x == lo) x = hi;
      if (x >= width) break;
      double s = 0;
      for (int k = -radius; k <= radius; ++k) {
        const Tap q = tap(x + k, width);
        s += taps[sz(k + radius)] * (q.reflected ? 2 * in[q.edge] - in[q.index] : in[q.index]);
      }
      out[x] = s;
    }
    for (int k = -radius; k <= radius; ++k) {
      const double t = taps[sz(k + radius)];
      for (int x = lo; x < hi; ++x) out[x] += t * in[x + k];
    }
  }
  smoothed.assign(heightM.size(), 0.0);
  for (int y = 0; y < height; ++y) {
    double* out = smoothed.data() + sz(y) * w;
    for (int k = -radius; k <= radius; ++k) {
      const double t = taps[sz(k + radius)];
      const Tap q = tap(y + k, height);
      const double* in = rows.data() + sz(q.index) * w;
      if (!q.reflected) {
        for (std::size_t x = 0; x < w; ++x) out[x] += t * in[x];
      } else {
        const double* edge = rows.data() + sz(q.edge) * w;
        for (std::size_t x = 0; x < w; ++x) out[x] += t * (2 * edge[x] - in[x]);
      }
    }
  }
}

EdgeSilhouetteMasks silhouetteEdgeMasks(std::span<const double> positionsEnu, int width, int height,
                                        std::span<const std::array<double, 3>> directions) {
  EdgeSilhouetteMasks out;
  silhouetteEdgeMasks(positionsEnu, width, height, directions, out);
  return out;
}

// Compiled twice, for AVX2 and for baseline x86-64, the loader picking the one the CPU runs: the
// facing loop below then tests 4 triangles per instruction instead of 2. Without FMA in either
// (AVX2 does not imply it) each dot product is the same three products and two sums, rounded
// alike, so the masks are the same bits on every CPU (docs/design/bake-throughput.md).
#if defined(__x86_64__) && defined(__GNUC__)
__attribute__((target_clones("avx2", "default")))
#endif
void silhouetteEdgeMasks(std::span<const double> positionsEnu, int width, int height,
                         std::span<const std::array<double, 3>> directions, EdgeSilhouetteMasks& out) {
  if (width < 2 || height < 2 || positionsEnu.size() != 3 * sz(width) * sz(height))
    throw std::invalid_argument("silhouetteEdgeMasks: need >= 2 x 2 vertices and 3 coordinates per vertex");
  if (directions.size() > sz(kMaxDirections))
    throw std::invalid_argument("silhouetteEdgeMasks: at most 128 directions");
  const int cells = width - 1;
  const std::size_t nc = sz(cells);
  out.width = width;
  out.height = height;
  out.lo.assign(3 * nc * sz(height - 1), 0);
  out.hi.assign(out.lo.size(), 0);
  out.interiorEdges = static_cast<std::int64_t>(cells) * (height - 1)          // diagonals
                      + static_cast<std::int64_t>(cells) * (height - 2)        // south edges, r >= 1
                      + static_cast<std::int64_t>(cells - 1) * (height - 1);   // west edges, c >= 1

  // One row of cells at a time, structure of arrays: triangle A of cell c at t = c, B at
  // t = cells + c. Rows of a few hundred cells keep everything below in L1.
  const std::size_t nt = 2 * nc;
  std::vector<double> nx(nt), ny(nt), nz(nt);
  std::vector<std::uint64_t> lo(nt), hi(nt), prevLoB(nc), prevHiB(nc);
  const double* p = positionsEnu.data();
  const std::size_t w = sz(width);
  for (int r = 0; r + 1 < height; ++r) {
    for (std::size_t c = 0; c < nc; ++c) {
      const std::size_t v00 = sz(r) * w + c, v10 = v00 + 1, v01 = v00 + w, v11 = v01 + 1;
      // A = (v00, v10, v01): (v10 - v00) x (v01 - v00); B = (v10, v11, v01): (v11 - v10) x (v01 - v10).
      // Unnormalised: only the sign of the dot product matters.
      const double ax = p[3 * v10] - p[3 * v00], ay = p[3 * v10 + 1] - p[3 * v00 + 1], az = p[3 * v10 + 2] - p[3 * v00 + 2];
      const double bx = p[3 * v01] - p[3 * v00], by = p[3 * v01 + 1] - p[3 * v00 + 1], bz = p[3 * v01 + 2] - p[3 * v00 + 2];
      nx[c] = ay * bz - az * by;
      ny[c] = az * bx - ax * bz;
      nz[c] = ax * by - ay * bx;
      const double cx = p[3 * v11] - p[3 * v10], cy = p[3 * v11 + 1] - p[3 * v10 + 1], cz = p[3 * v11 + 2] - p[3 * v10 + 2];
      const double dx = p[3 * v01] - p[3 * v10], dy = p[3 * v01 + 1] - p[3 * v10 + 1], dz = p[3 * v01 + 2] - p[3 * v10 + 2];
      nx[nc + c] = cy * dz - cz * dy;
      ny[nc + c] = cz * dx - cx * dz;
      nz[nc + c] = cx * dy - cy * dx;
    }
    // Facing masks: one pass over the row's triangles per direction, branch-free (the compare
    // becomes a lane mask) so that the compiler vectorises it. This is bound by the 5 flops of
    // the dot product (SSE2 doubles, ~1.5 cycles per triangle and direction); grouping several
    // directions per pass to reuse the loaded normals measured no faster.
    std::fill(lo.begin(), lo.end(), 0);
    std::fill(hi.begin(), hi.end(), 0);
    const double* fx = nx.data();
    const double* fy = ny.data();
    const double* fz = nz.data();
    for (std::size_t k = 0; k < directions.size(); ++k) {
      const double dx = directions[k][0], dy = directions[k][1], dz = directions[k][2];
      const std::uint64_t bit = std::uint64_t{1} << (k & 63);
      std::uint64_t* word = k < 64 ? lo.data() : hi.data();
      for (std::size_t t = 0; t < nt; ++t) {
        const double d = fx[t] * dx + fy[t] * dy + fz[t] * dz;
        word[t] |= d < 0.0 ? bit : std::uint64_t{0};
      }
    }
    // Edges: two XORs each for 128 directions.
    std::uint64_t* outLo = out.lo.data() + 3 * nc * sz(r);
    std::uint64_t* outHi = out.hi.data() + 3 * nc * sz(r);
    for (std::size_t c = 0; c < nc; ++c) {
      outLo[3 * c] = lo[c] ^ lo[nc + c];
      outHi[3 * c] = hi[c] ^ hi[nc + c];
      if (r > 0) {
        outLo[3 * c + 1] = lo[c] ^ prevLoB[c];
        outHi[3 * c + 1] = hi[c] ^ prevHiB[c];
      }
      if (c > 0) {
        outLo[3 * c + 2] = lo[c] ^ lo[nc + c - 1];
        outHi[3 * c + 2] = hi[c] ^ hi[nc + c - 1];
      }
    }
    std::copy(lo.begin() + static_cast<std::ptrdiff_t>(nc), lo.end(), prevLoB.begin());
    std::copy(hi.begin() + static_cast<std::ptrdiff_t>(nc), hi.end(), prevHiB.begin());
  }
}

int terrainLandmarkMarginCells(const SilhouetteOptions& options, double spacingM) {
  validate(options);
  if (!(spacingM > 0)) throw std::invalid_argument("terrainLandmarkMarginCells: spacingM must be > 0");
  return smoothingRadiusCells(options.smoothingSigmaM, spacingM) + 1 +
         static_cast<int>(std::ceil(4.0 * options.minSpacingM / spacingM));
}

namespace {

using Cell = ThinningCell;

// Ordering of candidates inside a cell: most directions, nearest the centre, smallest (j, i).
bool better(int count, double dist2, int gi2, int gj2, const Cell& c) {
  if (count != c.count) return count > c.count;
  if (dist2 != c.dist2) return dist2 < c.dist2;
  if (gj2 != c.gj2) return gj2 < c.gj2;
  return gi2 < c.gi2;
}

}  // namespace

std::vector<TerrainLandmark> extractTerrainLandmarks(const TerrainWindow& window, int ownI0, int ownJ0, int ownI1,
                                                     int ownJ1, const SilhouetteOptions& options) {
  TerrainLandmarkWorkspace workspace;
  return extractTerrainLandmarks(window, ownI0, ownJ0, ownI1, ownJ1, options, workspace);
}

std::vector<TerrainLandmark> extractTerrainLandmarks(const TerrainWindow& window, int ownI0, int ownJ0, int ownI1,
                                                     int ownJ1, const SilhouetteOptions& options,
                                                     TerrainLandmarkWorkspace& workspace) {
  validate(options);
  const int w = window.width, h = window.height;
  if (w < 2 || h < 2) throw std::invalid_argument("extractTerrainLandmarks: window needs >= 2 x 2 vertices");
  if (!(window.spacingM > 0)) throw std::invalid_argument("extractTerrainLandmarks: spacingM must be > 0");
  const std::size_t nv = sz(w) * sz(h);
  if (window.heightM.size() != nv || window.enu.size() != 3 * nv)
    throw std::invalid_argument("extractTerrainLandmarks: heightM / enu size does not match the window");

  // (1) Smoothed mesh: heights filtered, vertices moved along the tileset up.
  std::vector<double>& smoothed = workspace.smoothed;
  smoothHeights(window.heightM, w, h, options.smoothingSigmaM, window.spacingM, workspace.rows, smoothed);
  std::vector<double>& positions = workspace.positions;
  positions.assign(window.enu.begin(), window.enu.end());
  for (std::size_t v = 0; v < nv; ++v) positions[3 * v + 2] += smoothed[v] - window.heightM[v];

  // (2-4) Silhouette masks of every edge.
  const std::vector<std::array<double, 3>> dirs = sampleViewDirections(options);
  EdgeSilhouetteMasks& masks = workspace.masks;
  silhouetteEdgeMasks(positions, w, h, dirs, masks);

  // (5) Candidates binned into thinning cells of side s grid units, over the cells the window
  // touches. Grid coordinates are handled doubled (2 i, 2 j) so that edge midpoints are integers.
  const double s = options.minSpacingM / window.spacingM;
  auto cellOf = [s](double g) { return static_cast<int>(std::floor(g / s)); };
  const int cx0 = cellOf(window.i0), cy0 = cellOf(window.j0);
  const int ncx = cellOf(window.i0 + w - 1) - cx0 + 1, ncy = cellOf(window.j0 + h - 1) - cy0 + 1;
  std::vector<Cell>& grid = workspace.cells;
  grid.assign(sz(ncx) * sz(ncy), Cell{});
  // Per axis, for each doubled window coordinate: the cell (relative to the first) and the offset
  // from that cell's centre, grid units. A function of the global coordinate only.
  struct AxisBin {
    int cell;
    double offset;
  };
  auto axisBins = [&](int first, int vertices, int cell0) {
    std::vector<AxisBin> bins(sz(2 * vertices - 1));
    for (int u = 0; u < 2 * vertices - 1; ++u) {
      const double g = 0.5 * (2 * first + u);
      const int cell = cellOf(g);
      bins[sz(u)] = {cell - cell0, g - (cell + 0.5) * s};
    }
    return bins;
  };
  const std::vector<AxisBin> binX = axisBins(window.i0, w, cx0), binY = axisBins(window.j0, h, cy0);
  const std::size_t nc = sz(w - 1);
  for (int r = 0; r + 1 < h; ++r)
    for (int c = 0; c + 1 < w; ++c) {
      const std::size_t slot = 3 * (sz(r) * nc + sz(c));
      for (int e = 0; e < 3; ++e) {
        const std::uint64_t mlo = masks.lo[slot + sz(e)], mhi = masks.hi[slot + sz(e)];
        if ((mlo | mhi) == 0) continue;
        const std::size_t v00 = sz(r) * sz(w) + sz(c);
        std::size_t va = 0, vb = 0;
        int u = 2 * c, v = 2 * r;  // doubled window coordinates of the midpoint
        if (e == 0) {  // diagonal v10-v01
          va = v00 + 1;
          vb = v00 + sz(w);
          u += 1;
          v += 1;
        } else if (e == 1) {  // south v00-v10
          va = v00;
          vb = v00 + 1;
          u += 1;
        } else {  // west v00-v01
          va = v00;
          vb = v00 + sz(w);
          v += 1;
        }
        const int gi2 = 2 * window.i0 + u, gj2 = 2 * window.j0 + v;
        const AxisBin bx = binX[sz(u)], by = binY[sz(v)];
        Cell& cell = grid[sz(by.cell) * sz(ncx) + sz(bx.cell)];
        const int count = std::popcount(mlo) + std::popcount(mhi);
        const double dist2 = bx.offset * bx.offset + by.offset * by.offset;
        cell.orLo |= mlo;
        cell.orHi |= mhi;
        if (cell.state == Cell::kEmpty || better(count, dist2, gi2, gj2, cell)) {
          cell.state = Cell::kOpen;
          cell.count = count;
          cell.dist2 = dist2;
          cell.gi2 = gi2;
          cell.gj2 = gj2;
          cell.va = va;
          cell.vb = vb;
        }
      }
    }

  // (6) Keep/drop sweeps by cell parity. The 8 neighbours of a cell all have another parity, so
  // within a sweep decisions are independent; a sweep only looks at cells kept by earlier ones.
  const double s2 = s * s;
  static constexpr int kSweeps[4][2] = {{0, 0}, {1, 0}, {0, 1}, {1, 1}};
  for (const auto& parity : kSweeps)
    for (int y = 0; y < ncy; ++y) {
      if (((cy0 + y) & 1) != parity[1]) continue;
      for (int x = 0; x < ncx; ++x) {
        if (((cx0 + x) & 1) != parity[0]) continue;
        Cell& cell = grid[sz(y) * sz(ncx) + sz(x)];
        if (cell.state != Cell::kOpen) continue;
        bool keep = true;
        for (int ny = std::max(y - 1, 0); keep && ny <= std::min(y + 1, ncy - 1); ++ny)
          for (int nx = std::max(x - 1, 0); nx <= std::min(x + 1, ncx - 1); ++nx) {
            const Cell& other = grid[sz(ny) * sz(ncx) + sz(nx)];
            if (other.state != Cell::kKept) continue;
            const double du = 0.5 * (cell.gi2 - other.gi2), dv = 0.5 * (cell.gj2 - other.gj2);
            if (du * du + dv * dv < s2) {
              keep = false;
              break;
            }
          }
        cell.state = keep ? Cell::kKept : Cell::kDropped;
      }
    }

  // Owned representatives, in id order (cells row by row, south first).
  std::vector<TerrainLandmark> landmarks;
  for (int y = 0; y < ncy; ++y)
    for (int x = 0; x < ncx; ++x) {
      const Cell& cell = grid[sz(y) * sz(ncx) + sz(x)];
      if (cell.state != Cell::kKept) continue;
      const double gi = 0.5 * cell.gi2, gj = 0.5 * cell.gj2;
      if (gi < ownI0 || gi >= ownI1 || gj < ownJ0 || gj >= ownJ1) continue;
      TerrainLandmark lm;
      lm.id = (static_cast<std::uint64_t>(static_cast<std::uint32_t>(cy0 + y)) << 32) |
              static_cast<std::uint32_t>(cx0 + x);
      for (int a = 0; a < 3; ++a)
        lm.enu[sz(a)] = 0.5 * (window.enu[3 * cell.va + sz(a)] + window.enu[3 * cell.vb + sz(a)]);
      lm.gridI = gi;
      lm.gridJ = gj;
      lm.viewMask = {static_cast<std::uint32_t>(cell.orLo), static_cast<std::uint32_t>(cell.orLo >> 32),
                     static_cast<std::uint32_t>(cell.orHi), static_cast<std::uint32_t>(cell.orHi >> 32)};
      landmarks.push_back(lm);
    }
  return landmarks;
}

}  // namespace clearroute::bake
