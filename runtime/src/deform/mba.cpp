// Multilevel B-spline approximation (mba.h).
//
// Lee, Wolberg & Shin 1997, "Scattered Data Interpolation with Multilevel B-Splines", IEEE TVCG
// 3(3): Sec. 3 (the BA algorithm: each point proposes the 4 x 4 control values w_kl z / sum w^2
// that interpolate it, and each control point takes the w^2-weighted mean of its proposals),
// Sec. 4.2 (MBA with B-spline refinement: the accumulated coarser lattice is subdivided into the
// next finer one and the finer level's BA of the residuals added, so one lattice remains).
// Used for the displacement surface of Takahashi et al. 2006, Sec. 6.1.
// Departures: the optional least-squares plane fitted before the hierarchy (mba.h,
// MbaOptions::fitAffineTrend); the domain is closed and evaluation returns 0 outside it.
//
// Coordinates inside: u = (x - x0) / h, v = (y - y0) / h in finest cells. A level with `factor`
// finest cells per cell uses u / factor (exact: factor is a power of two). In cell c with local
// parameter s the 4 control indices are c .. c + 3 (Lee's i = floor(u) - 1, shifted by the +1 of
// our 0-based indices).
#include "deform/mba.h"

#include <algorithm>
#include <limits>
#include <cmath>
#include <cstddef>
#include <string>

namespace clearroute::detail {
namespace {

constexpr int kMaxChannels = 4;
constexpr int kMaxLevels = 16;
constexpr double kMaxControlPoints = 16777216;  // 2^24: a larger lattice is a caller's mistake
/// Points this close outside the rectangle (in knot spacings) count as on its boundary.
constexpr double kBoundaryToleranceCells = 1e-9;
/// Relative spacing difference addScaled accepts as the same knot spacing.
constexpr double kSpacingTolerance = 1e-9;
/// Distance from an integer, in knots, addScaled accepts as an integer origin offset.
constexpr double kOffsetToleranceKnots = 1e-6;
/// Below this ratio of the small to the large spread of the points (det / trace^2 of their
/// covariance), the points lie on a line and the trend's slopes are undetermined.
constexpr double kCollinearRatio = 1e-10;

/// The uniform cubic B-spline basis at local parameter s in [0, 1] (Lee et al. Sec. 3).
inline void cubicBasis(double s, double* w) {
  constexpr double kSixth = 1.0 / 6.0;  // a multiply: the compiler may not turn "/ 6" into one
  const double s2 = s * s, s3 = s2 * s, t = 1 - s;
  w[0] = t * t * t * kSixth;
  w[1] = (3 * s3 - 6 * s2 + 4) * kSixth;
  w[2] = (-3 * s3 + 3 * s2 + 3 * s + 1) * kSixth;
  w[3] = s3 * kSixth;
}

/// Cell and local parameter of coordinate u (in cells) on an axis of `cells` cells, u already
/// known to be inside [-tol, cells + tol]. The closed upper end belongs to the last cell (s = 1).
inline int cellOf(double u, int cells, double& s) {
  // Truncation is floor for u >= 0 and gives 0 for the tolerated -tol < u < 0, where the clamp
  // would put it anyway; it avoids a call to floor on targets without SSE4.1.
  const int c = std::clamp(static_cast<int>(u), 0, cells - 1);
  s = std::clamp(u - c, 0.0, 1.0);
  return c;
}

inline bool insideAxis(double u, int cells) {
  return u >= -kBoundaryToleranceCells && u <= cells + kBoundaryToleranceCells;  // false for NaN
}

std::size_t controlCount(int cellsX, int cellsY, int channels) {
  return static_cast<std::size_t>(cellsX + 3) * static_cast<std::size_t>(cellsY + 3) *
         static_cast<std::size_t>(channels);
}

bool latticeValid(const MbaLattice& l) {
  return l.channels >= 1 && l.channels <= kMaxChannels && l.cellsX >= 1 && l.cellsY >= 1 &&
         std::isfinite(l.x0) && std::isfinite(l.y0) && std::isfinite(l.spacing) && l.spacing > 0 &&
         (l.cellsX + 3.0) * (l.cellsY + 3.0) <= kMaxControlPoints &&
         l.control.size() == controlCount(l.cellsX, l.cellsY, l.channels);
}

using PointBasis = MbaWorkspace::Basis;

/// One BA level (Lee et al. Sec. 3, Eq. 3 to 5) of the residuals r on a lattice of cx x cy cells
/// with `factor` finest cells per cell. work holds C + 1 doubles per node, interleaved so a
/// point's 16 updates touch 4 short runs of memory: first omega = sum w^2, then per channel
/// delta = sum w^2 phi_c; on return each node holds omega and phi = delta / omega.
template <int C>
void baLevel(std::span<const double> u, std::span<const double> v, std::span<const double> r, int factor, int cx,
             int cy, PointBasis& basis, std::vector<double>& work) {
  constexpr int N = C + 1;
  const std::size_t stride = static_cast<std::size_t>(cx) + 3;
  const std::size_t nodes = stride * (static_cast<std::size_t>(cy) + 3);
  std::fill_n(work.begin(), nodes * N, 0.0);
  const double inv = 1.0 / factor;
  const std::size_t n = u.size();
  for (std::size_t p = 0; p < n; ++p) {
    double sx, sy;
    const int ix = cellOf(u[p] * inv, cx, sx), iy = cellOf(v[p] * inv, cy, sy);
    double* wx = &basis.wx[4 * p];
    double* wy = &basis.wy[4 * p];
    cubicBasis(sx, wx);
    cubicBasis(sy, wy);
    basis.cellX[p] = ix;
    basis.cellY[p] = iy;
    double wx2[4], wx3[4];
    for (int k = 0; k < 4; ++k) {
      wx2[k] = wx[k] * wx[k];
      wx3[k] = wx2[k] * wx[k];
    }
    const double sumX = wx2[0] + wx2[1] + wx2[2] + wx2[3];
    const double sumY = wy[0] * wy[0] + wy[1] * wy[1] + wy[2] * wy[2] + wy[3] * wy[3];
    // phi_kl = w_kl z / sum w^2; the node gathers w_kl^2 phi_kl = w_kl^3 z / sum w^2 and w_kl^2.
    const double norm = 1.0 / (sumX * sumY);
    double z[C];
    for (int c = 0; c < C; ++c) z[c] = r[p * C + c] * norm;
    for (int l = 0; l < 4; ++l) {
      const double wy2 = wy[l] * wy[l], wy3 = wy2 * wy[l];
      double* node = &work[((static_cast<std::size_t>(iy) + l) * stride + ix) * N];
      for (int k = 0; k < 4; ++k) {
        node[k * N] += wx2[k] * wy2;
        const double w3 = wx3[k] * wy3;
        for (int c = 0; c < C; ++c) node[k * N + 1 + c] += w3 * z[c];
      }
    }
  }
  for (std::size_t i = 0; i < nodes; ++i) {
    // A node no point reaches (omega 0) keeps 0, as in Lee et al.
    double* node = &work[i * N];
    const double scale = node[0] > 0 ? 1.0 / node[0] : 0.0;
    for (int c = 0; c < C; ++c) node[1 + c] *= scale;
  }
}

/// r -= the level's field (phi in baLevel's work) at the points, with the basis baLevel stored.
/// Returns the largest |r| afterwards.
template <int C>
double subtractLevel(const PointBasis& basis, int cx, const std::vector<double>& work, std::span<double> r) {
  constexpr int N = C + 1;
  const std::size_t stride = static_cast<std::size_t>(cx) + 3;
  const std::size_t n = basis.cellX.size();
  double maxAbs = 0;
  for (std::size_t p = 0; p < n; ++p) {
    const double* wx = &basis.wx[4 * p];
    const double* wy = &basis.wy[4 * p];
    double f[C] = {};
    for (int l = 0; l < 4; ++l) {
      const double* node = &work[((static_cast<std::size_t>(basis.cellY[p]) + l) * stride + basis.cellX[p]) * N + 1];
      double g[C] = {};
      for (int k = 0; k < 4; ++k)
        for (int c = 0; c < C; ++c) g[c] += wx[k] * node[k * N + c];
      for (int c = 0; c < C; ++c) f[c] += wy[l] * g[c];
    }
    for (int c = 0; c < C; ++c) {
      r[p * C + c] -= f[c];
      maxAbs = std::max(maxAbs, std::abs(r[p * C + c]));
    }
  }
  return maxAbs;
}

/// B-spline subdivision (Lee et al. Sec. 4.2), in place: lattice holds a coarse lattice of
/// cx x cy cells on entry and the lattice of 2cx x 2cy cells representing the same function on
/// return (it must have room for it). Per axis, fine index 2A - 1 sits on coarse knot A and takes
/// (c[A-1] + 6 c[A] + c[A+1]) / 8; fine index 2A lies midway between coarse knots A and A + 1 and
/// takes (c[A] + c[A+1]) / 2. Separable: the x pass into tmp, the y pass back into lattice.
void refine(std::vector<double>& lattice, int cx, int cy, int channels, std::vector<double>& tmp) {
  const std::size_t inW = static_cast<std::size_t>(cx) + 3, inH = static_cast<std::size_t>(cy) + 3;
  const std::size_t outW = 2 * inW - 3, outH = 2 * inH - 3;
  const std::size_t ch = static_cast<std::size_t>(channels);
  for (std::size_t j = 0; j < inH; ++j) {
    const double* in = &lattice[j * inW * ch];
    double* out = &tmp[j * outW * ch];
    for (std::size_t a = 0; a < outW; ++a)
      for (std::size_t c = 0; c < ch; ++c) {
        if (a & 1) {
          const std::size_t A = (a + 1) / 2;
          out[a * ch + c] = (in[(A - 1) * ch + c] + 6 * in[A * ch + c] + in[(A + 1) * ch + c]) * 0.125;
        } else {
          const std::size_t A = a / 2;
          out[a * ch + c] = (in[A * ch + c] + in[(A + 1) * ch + c]) * 0.5;
        }
      }
  }
  const std::size_t rowLen = outW * ch;
  for (std::size_t b = 0; b < outH; ++b) {
    double* out = &lattice[b * rowLen];
    if (b & 1) {
      const std::size_t B = (b + 1) / 2;
      const double* r0 = &tmp[(B - 1) * rowLen];
      const double* r1 = &tmp[B * rowLen];
      const double* r2 = &tmp[(B + 1) * rowLen];
      for (std::size_t i = 0; i < rowLen; ++i) out[i] = (r0[i] + 6 * r1[i] + r2[i]) * 0.125;
    } else {
      const std::size_t B = b / 2;
      const double* r0 = &tmp[B * rowLen];
      const double* r1 = &tmp[(B + 1) * rowLen];
      for (std::size_t i = 0; i < rowLen; ++i) out[i] = (r0[i] + r1[i]) * 0.5;
    }
  }
}

/// Per channel: value = mean + slopeU * (u - cu) + slopeV * (v - cv), u and v in finest cells.
struct AffineTrend {
  double cu = 0, cv = 0;
  double mean[kMaxChannels] = {};
  double slopeU[kMaxChannels] = {};
  double slopeV[kMaxChannels] = {};
};

/// Least-squares plane through the points (centred, so the constant decouples from the slopes).
AffineTrend fitTrend(std::span<const double> u, std::span<const double> v, std::span<const double> z,
                     int channels) {
  AffineTrend t;
  const std::size_t n = u.size();
  for (std::size_t p = 0; p < n; ++p) {
    t.cu += u[p];
    t.cv += v[p];
    for (int c = 0; c < channels; ++c) t.mean[c] += z[p * channels + c];
  }
  const double inv = 1.0 / static_cast<double>(n);
  t.cu *= inv;
  t.cv *= inv;
  for (int c = 0; c < channels; ++c) t.mean[c] *= inv;
  double suu = 0, suv = 0, svv = 0, suz[kMaxChannels] = {}, svz[kMaxChannels] = {};
  for (std::size_t p = 0; p < n; ++p) {
    const double du = u[p] - t.cu, dv = v[p] - t.cv;
    suu += du * du;
    suv += du * dv;
    svv += dv * dv;
    for (int c = 0; c < channels; ++c) {
      const double dz = z[p * channels + c] - t.mean[c];
      suz[c] += du * dz;
      svz[c] += dv * dz;
    }
  }
  const double det = suu * svv - suv * suv, trace = suu + svv;
  if (!(trace > 0) || det <= kCollinearRatio * trace * trace) return t;  // mean only
  for (int c = 0; c < channels; ++c) {
    t.slopeU[c] = (svv * suz[c] - suv * svz[c]) / det;
    t.slopeV[c] = (suu * svz[c] - suv * suz[c]) / det;
  }
  return t;
}

template <int C>
void fitChannels(std::span<const double> u, std::span<const double> v, std::vector<double>& r, int pointsIgnored,
                 double x0, double y0, double h, int cellsX, int cellsY, const MbaOptions& options, MbaWorkspace& ws,
                 MbaFit& fit) {
  const std::size_t n = u.size();
  fit.stats = {};
  fit.stats.pointsUsed = static_cast<int>(n);
  fit.stats.pointsIgnored = pointsIgnored;
  MbaLattice& lat = fit.lattice;
  lat.x0 = x0;
  lat.y0 = y0;
  lat.spacing = h;
  lat.cellsX = cellsX;
  lat.cellsY = cellsY;
  lat.channels = C;
  const std::size_t size = controlCount(cellsX, cellsY, C);

  AffineTrend trend;
  if (options.fitAffineTrend) {
    trend = fitTrend(u, v, r, C);
    for (std::size_t p = 0; p < n; ++p)
      for (int c = 0; c < C; ++c)
        r[p * C + c] -= trend.mean[c] + trend.slopeU[c] * (u[p] - trend.cu) + trend.slopeV[c] * (v[p] - trend.cv);
  }

  // Scratch, sized for the finest level once: no allocation inside the level loop. acc is the
  // accumulated lattice, refined in place; refine's x pass borrows work, which the level's BA
  // only fills afterwards.
  PointBasis& basis = ws.basis;
  basis.cellX.resize(n);
  basis.cellY.resize(n);
  basis.wx.resize(4 * n);
  basis.wy.resize(4 * n);
  const std::size_t nodes = size / C;
  std::vector<double>& work = ws.work;
  work.resize(nodes * (C + 1));
  std::vector<double>& acc = lat.control;
  acc.resize(size);

  const int levels = options.levels;
  fit.stats.maxResidualPerLevel.reserve(static_cast<std::size_t>(levels));
  for (int level = 0; level < levels; ++level) {
    const int factor = 1 << (levels - 1 - level);
    const int cx = cellsX / factor, cy = cellsY / factor;
    if (level > 0) refine(acc, cx / 2, cy / 2, C, work);
    baLevel<C>(u, v, r, factor, cx, cy, basis, work);
    fit.stats.maxResidualPerLevel.push_back(subtractLevel<C>(basis, cx, work, r));
    const std::size_t levelNodes = controlCount(cx, cy, 1);
    if (level == 0) {
      for (std::size_t i = 0; i < levelNodes; ++i)
        for (int c = 0; c < C; ++c) acc[i * C + c] = work[i * (C + 1) + 1 + c];
    } else {
      for (std::size_t i = 0; i < levelNodes; ++i)
        for (int c = 0; c < C; ++c) acc[i * C + c] += work[i * (C + 1) + 1 + c];
    }
  }
  if (options.fitAffineTrend) {
    // A uniform cubic B-spline whose control values are a linear function at the knots is that
    // linear function, so the plane enters the lattice exactly. Control i sits at u = i - 1.
    const int w = cellsX + 3;
    for (int j = 0; j < cellsY + 3; ++j)
      for (int i = 0; i < w; ++i) {
        double* q = &lat.control[(static_cast<std::size_t>(j) * w + i) * C];
        for (int c = 0; c < C; ++c)
          q[c] += trend.mean[c] + trend.slopeU[c] * (i - 1 - trend.cu) + trend.slopeV[c] * (j - 1 - trend.cv);
      }
  }

  double sumSq = 0;
  for (const double e : r) sumSq += e * e;
  fit.stats.maxResidual = fit.stats.maxResidualPerLevel.back();
  fit.stats.rmsResidual = std::sqrt(sumSq / static_cast<double>(r.size()));
}

template <int C>
void evaluatePoints(const MbaLattice& lat, std::span<const MbaPoint> points, std::span<double> out) {
  const double invH = 1.0 / lat.spacing;
  const std::size_t stride = static_cast<std::size_t>(lat.cellsX) + 3;
  for (std::size_t p = 0; p < points.size(); ++p) {
    const double u = (points[p].x - lat.x0) * invH, v = (points[p].y - lat.y0) * invH;
    double* o = &out[p * C];
    if (!insideAxis(u, lat.cellsX) || !insideAxis(v, lat.cellsY)) {
      for (int c = 0; c < C; ++c) o[c] = 0;
      continue;
    }
    double sx, sy, wx[4], wy[4];
    const int ix = cellOf(u, lat.cellsX, sx), iy = cellOf(v, lat.cellsY, sy);
    cubicBasis(sx, wx);
    cubicBasis(sy, wy);
    double f[C] = {};
    for (int l = 0; l < 4; ++l) {
      const double* rowp = &lat.control[((static_cast<std::size_t>(iy) + l) * stride + ix) * C];
      double g[C] = {};
      for (int k = 0; k < 4; ++k)
        for (int c = 0; c < C; ++c) g[c] += wx[k] * rowp[k * C + c];
      for (int c = 0; c < C; ++c) f[c] += wy[l] * g[c];
    }
    for (int c = 0; c < C; ++c) o[c] = f[c];
  }
}

template <int C, typename T>
void evaluateGrid(const MbaLattice& lat, const MbaGrid& grid, std::span<T> out, MbaGridScratch& scratch) {
  const double invH = 1.0 / lat.spacing;
  const std::size_t nx = static_cast<std::size_t>(grid.nx);
  const std::size_t stride = static_cast<std::size_t>(lat.cellsX) + 3;
  // Column basis once; cell -1 marks a column outside the domain.
  std::vector<int>& colCell = scratch.colCell;
  std::vector<double>& colW = scratch.colW;
  colCell.resize(nx);
  colW.resize(4 * nx);
  int lo = lat.cellsX, hi = -1;
  for (std::size_t i = 0; i < nx; ++i) {
    const double u = (grid.x0 + static_cast<double>(i) * grid.dx - lat.x0) * invH;
    if (!insideAxis(u, lat.cellsX)) {
      colCell[i] = -1;
      continue;
    }
    double s;
    colCell[i] = cellOf(u, lat.cellsX, s);
    cubicBasis(s, &colW[4 * i]);
    lo = std::min(lo, colCell[i]);
    hi = std::max(hi, colCell[i]);
  }
  // A grid whose step divides the knot spacing, wholly inside the domain, repeats its columns'
  // basis every `period` samples (one cell further on): the rows then take the filter loop below.
  std::size_t period = 0;
  bool periodic = false;
  if (C == 1 && grid.dx > 0 && nx > 0) {
    const double ratio = lat.spacing / grid.dx, offset = (grid.x0 - lat.x0) / grid.dx;
    period = static_cast<std::size_t>(std::lround(ratio));
    // Integer steps per knot, samples on the knot grid's subdivision, and every sample inside: then
    // sample j0 + c * period lies in cell colCell[j0] + c at the same fraction. (A sample exactly on
    // a knot may sit at s = 1 of one cell or s = 0 of the next; the basis gives the same value.)
    periodic = period >= 1 && period <= 16 && std::abs(ratio - static_cast<double>(period)) < 1e-9 * ratio &&
               std::abs(offset - std::round(offset)) < 1e-6 && colCell[0] >= 0 && colCell[nx - 1] >= 0;
    for (std::size_t j0 = 0; periodic && j0 < period && j0 < nx; ++j0) {
      const std::size_t last = j0 + (nx - 1 - j0) / period * period;
      periodic = colCell[j0] + static_cast<int>((last - j0) / period) + 3 < static_cast<int>(stride);
    }
  }
  // One row of the lattice collapsed along y, only over the control columns the grid reaches.
  std::vector<double>& rowBuf = scratch.rowBuf;
  rowBuf.resize(stride * C);
  const std::size_t aLo = hi >= 0 ? static_cast<std::size_t>(lo) * C : 0;
  const std::size_t aHi = hi >= 0 ? (static_cast<std::size_t>(hi) + 4) * C : 0;
  for (int j = 0; j < grid.ny; ++j) {
    T* o = &out[static_cast<std::size_t>(j) * nx * C];
    const double v = (grid.y0 + j * grid.dy - lat.y0) * invH;
    if (!insideAxis(v, lat.cellsY) || hi < 0) {
      std::fill_n(o, nx * C, T{0});
      continue;
    }
    double s, wy[4];
    const int iy = cellOf(v, lat.cellsY, s);
    cubicBasis(s, wy);
    const double* r0 = &lat.control[static_cast<std::size_t>(iy) * stride * C];
    const double* r1 = r0 + stride * C;
    const double* r2 = r1 + stride * C;
    const double* r3 = r2 + stride * C;
    for (std::size_t a = aLo; a < aHi; ++a) rowBuf[a] = wy[0] * r0[a] + wy[1] * r1[a] + wy[2] * r2[a] + wy[3] * r3[a];
    if (periodic) {
      // The columns repeat every `period` samples one cell further on: per phase, a 4-tap filter
      // running along the collapsed row (contiguous loads, the compiler's vector loop).
      for (std::size_t j0 = 0; j0 < period && j0 < nx; ++j0) {
        const double* w = &colW[4 * j0];
        const double* q = &rowBuf[static_cast<std::size_t>(colCell[j0])];
        const std::size_t count = (nx - j0 + period - 1) / period;
        T* dst = o + j0;
        for (std::size_t c = 0; c < count; ++c)
          dst[c * period] = static_cast<T>(w[0] * q[c] + w[1] * q[c + 1] + w[2] * q[c + 2] + w[3] * q[c + 3]);
      }
      continue;
    }
    for (std::size_t i = 0; i < nx; ++i) {
      const int ix = colCell[i];
      if (ix < 0) {
        for (int c = 0; c < C; ++c) o[i * C + c] = 0;
        continue;
      }
      const double* w = &colW[4 * i];
      const double* q = &rowBuf[static_cast<std::size_t>(ix) * C];
      for (int c = 0; c < C; ++c)
        o[i * C + c] = static_cast<T>(w[0] * q[c] + w[1] * q[C + c] + w[2] * q[2 * C + c] + w[3] * q[3 * C + c]);
    }
  }
}

std::string str(double v) { return std::to_string(v); }

}  // namespace

Result<MbaFit> fitMba(std::span<const MbaPoint> points, std::span<const double> values, int channels, double x0,
                      double y0, double h, int cellsX, int cellsY, const MbaOptions& options) {
  MbaWorkspace ws;
  Result<MbaFit> result;
  MbaFit fit;
  result.errors = fitMba(points, values, channels, x0, y0, h, cellsX, cellsY, options, ws, fit);
  if (!result.errors.hasErrors()) result.value = std::move(fit);
  return result;
}

ErrorList fitMba(std::span<const MbaPoint> points, std::span<const double> values, int channels, double x0, double y0,
                 double h, int cellsX, int cellsY, const MbaOptions& options, MbaWorkspace& ws, MbaFit& fit) {
  ErrorList errors;
  if (channels < 1 || channels > kMaxChannels) errors.addError("mba: channels must be 1 to 4, got " + std::to_string(channels));
  if (!std::isfinite(x0) || !std::isfinite(y0)) errors.addError("mba: non-finite lattice origin");
  if (!std::isfinite(h) || !(h > 0)) errors.addError("mba: knot spacing must be finite and > 0, got " + str(h));
  if (cellsX < 1 || cellsY < 1)
    errors.addError("mba: cell counts must be >= 1, got " + std::to_string(cellsX) + " x " + std::to_string(cellsY));
  else if ((cellsX + 3.0) * (cellsY + 3.0) > kMaxControlPoints)
    errors.addError("mba: lattice of " + std::to_string(cellsX) + " x " + std::to_string(cellsY) + " cells is too large");
  if (options.levels < 1 || options.levels > kMaxLevels) {
    errors.addError("mba: levels must be 1 to 16, got " + std::to_string(options.levels));
  } else if (cellsX >= 1 && cellsY >= 1) {
    const int factor = 1 << (options.levels - 1);
    if (cellsX % factor != 0 || cellsY % factor != 0)
      errors.addError("mba: cells " + std::to_string(cellsX) + " x " + std::to_string(cellsY) +
                      " are not divisible by 2^(levels - 1) = " + std::to_string(factor));
  }
  if (errors.hasErrors()) return errors;
  if (values.size() != points.size() * static_cast<std::size_t>(channels)) {
    errors.addError("mba: " + std::to_string(values.size()) + " values for " + std::to_string(points.size()) +
                    " points of " + std::to_string(channels) + " channels");
    return errors;
  }
  std::size_t badPoints = 0, firstBad = 0;
  for (std::size_t p = 0; p < points.size(); ++p) {
    bool ok = std::isfinite(points[p].x) && std::isfinite(points[p].y);
    for (int c = 0; c < channels; ++c) ok = ok && std::isfinite(values[p * channels + c]);
    if (!ok && badPoints++ == 0) firstBad = p;
  }
  if (badPoints > 0) {
    errors.addError("mba: " + std::to_string(badPoints) + " constraints with a non-finite position or value (first: index " +
                    std::to_string(firstBad) + ")");
    return errors;
  }

  // The points inside the domain, in finest-cell coordinates, and their values.
  const double invH = 1.0 / h;
  std::vector<double>& u = ws.u;
  std::vector<double>& v = ws.v;
  std::vector<double>& r = ws.r;
  u.clear();
  v.clear();
  r.clear();
  int ignored = 0;
  for (std::size_t p = 0; p < points.size(); ++p) {
    const double pu = (points[p].x - x0) * invH, pv = (points[p].y - y0) * invH;
    if (!insideAxis(pu, cellsX) || !insideAxis(pv, cellsY)) {
      ++ignored;
      continue;
    }
    u.push_back(pu);
    v.push_back(pv);
    for (int c = 0; c < channels; ++c) r.push_back(values[p * channels + c]);
  }

  if (u.empty()) {
    fit.lattice.x0 = x0, fit.lattice.y0 = y0, fit.lattice.spacing = h;
    fit.lattice.cellsX = cellsX, fit.lattice.cellsY = cellsY, fit.lattice.channels = channels;
    fit.lattice.control.assign(controlCount(cellsX, cellsY, channels), 0.0);
    fit.stats = {};
    fit.stats.pointsIgnored = ignored;
    fit.stats.maxResidualPerLevel.assign(static_cast<std::size_t>(options.levels), 0.0);
    errors.addWarning("mba: no constraint inside the domain (" + std::to_string(ignored) + " outside); the field is zero");
    return errors;
  }
  switch (channels) {
    case 1: fitChannels<1>(u, v, r, ignored, x0, y0, h, cellsX, cellsY, options, ws, fit); break;
    case 2: fitChannels<2>(u, v, r, ignored, x0, y0, h, cellsX, cellsY, options, ws, fit); break;
    case 3: fitChannels<3>(u, v, r, ignored, x0, y0, h, cellsX, cellsY, options, ws, fit); break;
    default: fitChannels<4>(u, v, r, ignored, x0, y0, h, cellsX, cellsY, options, ws, fit); break;
  }
  return errors;
}

std::array<double, 4> evaluateMba(const MbaLattice& lattice, double x, double y) {
  std::array<double, 4> out{};
  if (!latticeValid(lattice)) return out;
  const MbaPoint p{x, y};
  evaluateMba(lattice, std::span<const MbaPoint>(&p, 1), std::span<double>(out.data(), static_cast<std::size_t>(lattice.channels)));
  return out;
}

ErrorList evaluateMba(const MbaLattice& lattice, std::span<const MbaPoint> points, std::span<double> out) {
  ErrorList errors;
  if (!latticeValid(lattice)) {
    errors.addError("mba: malformed lattice");
    return errors;
  }
  if (out.size() != points.size() * static_cast<std::size_t>(lattice.channels)) {
    errors.addError("mba: output of " + std::to_string(out.size()) + " values for " + std::to_string(points.size()) +
                    " points of " + std::to_string(lattice.channels) + " channels");
    return errors;
  }
  switch (lattice.channels) {
    case 1: evaluatePoints<1>(lattice, points, out); break;
    case 2: evaluatePoints<2>(lattice, points, out); break;
    case 3: evaluatePoints<3>(lattice, points, out); break;
    default: evaluatePoints<4>(lattice, points, out); break;
  }
  return errors;
}

namespace {

template <typename T>
ErrorList evaluateGridChecked(const MbaLattice& lattice, const MbaGrid& grid, std::span<T> out, MbaGridScratch& scratch) {
  ErrorList errors;
  if (!latticeValid(lattice)) errors.addError("mba: malformed lattice");
  if (grid.nx < 0 || grid.ny < 0) errors.addError("mba: negative grid size");
  if (!std::isfinite(grid.x0) || !std::isfinite(grid.y0) || !std::isfinite(grid.dx) || !std::isfinite(grid.dy))
    errors.addError("mba: non-finite grid");
  if (errors.hasErrors()) return errors;
  const std::size_t expected = static_cast<std::size_t>(grid.nx) * static_cast<std::size_t>(grid.ny) *
                               static_cast<std::size_t>(lattice.channels);
  if (out.size() != expected) {
    errors.addError("mba: grid output of " + std::to_string(out.size()) + " values, expected " + std::to_string(expected));
    return errors;
  }
  switch (lattice.channels) {
    case 1: evaluateGrid<1>(lattice, grid, out, scratch); break;
    case 2: evaluateGrid<2>(lattice, grid, out, scratch); break;
    case 3: evaluateGrid<3>(lattice, grid, out, scratch); break;
    default: evaluateGrid<4>(lattice, grid, out, scratch); break;
  }
  return errors;
}

}  // namespace

ErrorList evaluateMbaGrid(const MbaLattice& lattice, const MbaGrid& grid, std::span<double> out) {
  MbaGridScratch scratch;
  return evaluateGridChecked(lattice, grid, out, scratch);
}

ErrorList evaluateMbaGrid(const MbaLattice& lattice, const MbaGrid& grid, std::span<float> out,
                          MbaGridScratch& scratch) {
  return evaluateGridChecked(lattice, grid, out, scratch);
}

ErrorList addScaled(MbaLattice& acc, const MbaLattice& other, double weight) {
  ErrorList errors;
  if (!latticeValid(acc) || !latticeValid(other)) {
    errors.addError("mba: malformed lattice");
    return errors;
  }
  if (acc.channels != other.channels)
    errors.addError("mba: channels differ (" + std::to_string(acc.channels) + " and " + std::to_string(other.channels) + ")");
  if (std::abs(acc.spacing - other.spacing) > kSpacingTolerance * std::max(acc.spacing, other.spacing))
    errors.addError("mba: knot spacings differ (" + str(acc.spacing) + " and " + str(other.spacing) + " m)");
  if (!std::isfinite(weight)) errors.addError("mba: non-finite weight");
  const double ox = (other.x0 - acc.x0) / acc.spacing, oy = (other.y0 - acc.y0) / acc.spacing;
  const double rx = std::round(ox), ry = std::round(oy);
  if (std::abs(ox - rx) > kOffsetToleranceKnots || std::abs(oy - ry) > kOffsetToleranceKnots)
    errors.addError("mba: origins are not an integer number of knots apart (" + str(ox) + ", " + str(oy) + " knots)");
  if (errors.hasErrors()) return errors;

  // Control point i of other is control point i + rx of acc. Work in doubles first: the offset of
  // far-apart lattices may not fit an int.
  const int accW = acc.cellsX + 3, accH = acc.cellsY + 3, otherW = other.cellsX + 3, otherH = other.cellsY + 3;
  const double iLo = std::max(0.0, rx), iHi = std::min(static_cast<double>(accW), rx + otherW);
  const double jLo = std::max(0.0, ry), jHi = std::min(static_cast<double>(accH), ry + otherH);
  if (iLo >= iHi || jLo >= jHi) return errors;
  const int shiftX = static_cast<int>(rx), shiftY = static_cast<int>(ry);
  const std::size_t ch = static_cast<std::size_t>(acc.channels);
  for (int j = static_cast<int>(jLo); j < static_cast<int>(jHi); ++j) {
    double* dst = &acc.control[(static_cast<std::size_t>(j) * accW + static_cast<std::size_t>(iLo)) * ch];
    const double* src = &other.control[(static_cast<std::size_t>(j - shiftY) * otherW +
                                         static_cast<std::size_t>(static_cast<int>(iLo) - shiftX)) * ch];
    const std::size_t count = static_cast<std::size_t>(static_cast<int>(iHi) - static_cast<int>(iLo)) * ch;
    for (std::size_t k = 0; k < count; ++k) dst[k] += weight * src[k];
  }
  return errors;
}

ErrorList boundLattices(std::span<const MbaLattice* const> lattices, MbaLattice& lo, MbaLattice& hi) {
  ErrorList errors;
  if (!latticeValid(lo) || !latticeValid(hi) || lo.channels != 1 || hi.channels != 1 || lo.cellsX != hi.cellsX ||
      lo.cellsY != hi.cellsY || lo.x0 != hi.x0 || lo.y0 != hi.y0 || lo.spacing != hi.spacing) {
    errors.addError("mba: boundLattices needs two 1-channel lattices of the same geometry");
    return errors;
  }
  const int w = lo.cellsX + 3, h = lo.cellsY + 3;
  constexpr double kInf = std::numeric_limits<double>::infinity();
  std::fill(lo.control.begin(), lo.control.end(), kInf);
  std::fill(hi.control.begin(), hi.control.end(), -kInf);
  // lo = min(lo, v) and hi = max(hi, v) over [k0, k1) of a row, v from src (or 0 when null).
  auto bound = [&](std::size_t k0, std::size_t k1, const double* src) {
    double* l = lo.control.data();
    double* g = hi.control.data();
    for (std::size_t k = k0; k < k1; ++k) {
      const double v = src != nullptr ? src[k - k0] : 0.0;
      l[k] = std::min(l[k], v);
      g[k] = std::max(g[k], v);
    }
  };
  bool any = false;
  for (const MbaLattice* other : lattices) {
    if (other == nullptr) continue;
    if (!latticeValid(*other) || other->channels != 1) {
      errors.addError("mba: malformed lattice");
      return errors;
    }
    if (std::abs(lo.spacing - other->spacing) > kSpacingTolerance * std::max(lo.spacing, other->spacing)) {
      errors.addError("mba: knot spacings differ (" + str(lo.spacing) + " and " + str(other->spacing) + " m)");
      return errors;
    }
    const double ox = (other->x0 - lo.x0) / lo.spacing, oy = (other->y0 - lo.y0) / lo.spacing;
    const double rx = std::round(ox), ry = std::round(oy);
    if (std::abs(ox - rx) > kOffsetToleranceKnots || std::abs(oy - ry) > kOffsetToleranceKnots) {
      errors.addError("mba: origins are not an integer number of knots apart (" + str(ox) + ", " + str(oy) + " knots)");
      return errors;
    }
    any = true;
    // Control point (i, j) of lo is control point (i - rx, j - ry) of other; outside it counts as 0.
    const int ow = other->cellsX + 3, oh = other->cellsY + 3;
    const double iLo = std::clamp(rx, 0.0, static_cast<double>(w)), iHi = std::clamp(rx + ow, 0.0, static_cast<double>(w));
    const int i0 = static_cast<int>(iLo), i1 = static_cast<int>(iHi);
    for (int j = 0; j < h; ++j) {
      const std::size_t row = static_cast<std::size_t>(j) * w;
      const double oj = j - ry;
      if (!(oj >= 0 && oj < oh) || i0 >= i1) {
        bound(row, row + w, nullptr);
        continue;
      }
      bound(row, row + i0, nullptr);
      bound(row + i0, row + i1,
            &other->control[static_cast<std::size_t>(oj) * ow + static_cast<std::size_t>(i0 - static_cast<int>(rx))]);
      bound(row + i1, row + w, nullptr);
    }
  }
  if (!any) {
    std::fill(lo.control.begin(), lo.control.end(), 0.0);
    std::fill(hi.control.begin(), hi.control.end(), 0.0);
  }
  return errors;
}

}  // namespace clearroute::detail
