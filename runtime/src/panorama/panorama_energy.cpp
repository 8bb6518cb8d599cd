// The energies of Degener & Klein 2009, Sec. 3 (Eqs. 1, 6, 7 and the occlusion measure of
// Sec. 3.2.2) on a regular grid, with analytic gradients. The discretisation and its departures
// from the paper (the curvature term, the back-face term, the image-space occlusion distances)
// are documented in clearroute/panorama.h.
#include "panorama_energy.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>

namespace clearroute::detail {
namespace {

constexpr int kCurv = static_cast<int>(PanoramaTerm::Curvature);
constexpr int kTang = static_cast<int>(PanoramaTerm::Tangential);
constexpr int kScreen = static_cast<int>(PanoramaTerm::Screen);
constexpr int kBack = static_cast<int>(PanoramaTerm::BackFace);
constexpr int kOcc = static_cast<int>(PanoramaTerm::Occlusion);
constexpr int kAnchor = static_cast<int>(PanoramaTerm::Anchor);

/// h_occ is treated as exactly 0 below this many sigmas (Phi(-6) ~ 1e-9), which bounds the
/// screen-y range a feature point has to look at in its column.
constexpr double kOccTailSigmas = 6.0;
/// Buckets of the column binning cover screen x in [-W, 2W]: vertices projected further off
/// screen than a whole viewport cannot occlude anything shown, and bounding the range keeps the
/// bucket count bounded when a perspective camera sees vertices near its eye plane.
constexpr double kOccBucketMarginViewports = 1.0;

void addScaled(double* g, const std::array<double, 3>& d, double s) {
  g[0] += s * d[0];
  g[1] += s * d[1];
  g[2] += s * d[2];
}

double dot3(const double* a, const double* b) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; }

// ---------------------------------------------------------------------------------------------
// E_curv: (spacing^2 / A_tot) sum_v a_v |L u_v|^2 / 4 at interior vertices, u = x_B - x_A.
double curvatureTerm(const EnergyModel& m, std::span<const double> xb, double gw, std::span<double> grad) {
  const double h2 = m.spacing * m.spacing;
  const double scale = h2 / m.totalArea;
  double e = 0;
  for (int j = 1; j + 1 < m.ny; ++j) {
    for (int i = 1; i + 1 < m.nx; ++i) {
      const int c = j * m.nx + i;
      const std::array<int, 5> idx{c, c - 1, c + 1, c - m.nx, c + m.nx};
      const std::array<double, 5> w{-4.0 / h2, 1.0 / h2, 1.0 / h2, 1.0 / h2, 1.0 / h2};
      std::array<double, 3> lu{0, 0, 0};
      for (int k = 0; k < 5; ++k)
        for (int a = 0; a < 3; ++a) {
          const std::size_t o = 3 * static_cast<std::size_t>(idx[k]) + a;
          lu[a] += w[k] * (xb[o] - m.rest[o]);
        }
      const double av = m.vertexArea[c];
      e += scale * av * 0.25 * (lu[0] * lu[0] + lu[1] * lu[1] + lu[2] * lu[2]);
      if (gw != 0 && !grad.empty()) {
        const double s = gw * scale * av * 0.5;
        for (int k = 0; k < 5; ++k)
          for (int a = 0; a < 3; ++a) grad[3 * static_cast<std::size_t>(idx[k]) + a] += s * lu[a] * w[k];
      }
    }
  }
  return e;
}

// ---------------------------------------------------------------------------------------------
// E_anchor: (1 / (A_tot L^2)) sum_v a_v |x_B - x_A|^2 / tau_v^2, L = anchorFraction * the region's
// side, over the vertices the taper lets move (tau_v > 0). Through the taper the solver sets
// x_B - x_A = tau u, so this is the area-weighted |u|^2: the displacement cannot grow in the
// border band to make up for the taper.
double anchorTerm(const EnergyModel& m, std::span<const double> xb, double gw, std::span<double> grad) {
  const double length = m.options.anchorFraction * (std::min(m.nx, m.ny) - 1) * m.spacing;
  const double scale = 1.0 / (m.totalArea * length * length);
  double e = 0;
  for (std::size_t v = 0; v < m.vertexArea.size(); ++v) {
    if (!(m.taper[v] > 0)) continue;
    const double w = scale * m.vertexArea[v] / (m.taper[v] * m.taper[v]);
    for (std::size_t a = 0; a < 3; ++a) {
      const double u = xb[3 * v + a] - m.rest[3 * v + a];
      e += w * u * u;
      if (gw != 0 && !grad.empty()) grad[3 * v + a] += gw * w * 2 * u;
    }
  }
  return e;
}

// ---------------------------------------------------------------------------------------------
// E_tang (Eq. 6, Clarenz et al. 2004) per triangle with G = g_B g_A^-1, shifted to 0 at G = I.
double tangentialTerm(const EnergyModel& m, std::span<const double> xb, double gw, std::span<double> grad) {
  const PanoramaOptions& o = m.options;
  const double al = o.alphaLength, aa = o.alphaArea, ac = o.alphaAngle;
  const double shift = 3 * al + 2 * aa;
  const bool wantGrad = gw != 0 && !grad.empty();
  double e = 0;
  for (std::size_t t = 0; t < m.triangles.size(); ++t) {
    const Triangle& tri = m.triangles[t];
    const RestTriangle& r = m.restTriangles[t];
    const double* p0 = &xb[3 * static_cast<std::size_t>(tri.v[0])];
    const double* p1 = &xb[3 * static_cast<std::size_t>(tri.v[1])];
    const double* p2 = &xb[3 * static_cast<std::size_t>(tri.v[2])];
    const double b1[3] = {p1[0] - p0[0], p1[1] - p0[1], p1[2] - p0[2]};
    const double b2[3] = {p2[0] - p0[0], p2[1] - p0[1], p2[2] - p0[2]};
    const double B11 = dot3(b1, b1), B12 = dot3(b1, b2), B22 = dot3(b2, b2);
    const double detB = B11 * B22 - B12 * B12;
    const double invA = 1.0 / r.detA;
    // trace(g_B g_A^-1) with g_A^-1 = [a22 -a12; -a12 a11] / detA.
    const double tr = (B11 * r.a22 - 2 * B12 * r.a12 + B22 * r.a11) * invA;
    const double d = detB * invA;
    if (!(d > 1e-12)) return std::numeric_limits<double>::infinity();  // degenerate: barrier
    const double ev = al * tr + aa * d + (al + aa) / d + ac * (tr * tr / d - 4) - shift;
    e += r.area * ev;
    if (!wantGrad) continue;
    const double deDt = al + 2 * ac * tr / d;
    const double deDd = aa - (al + aa) / (d * d) - ac * tr * tr / (d * d);
    // d e / d B11, B12, B22 through t and d.
    const double gB11 = deDt * r.a22 * invA + deDd * B22 * invA;
    const double gB12 = deDt * (-2 * r.a12) * invA + deDd * (-2 * B12) * invA;
    const double gB22 = deDt * r.a11 * invA + deDd * B11 * invA;
    const double s = gw * r.area / m.totalArea;
    double g1[3], g2[3];
    for (int a = 0; a < 3; ++a) {
      g1[a] = s * (2 * gB11 * b1[a] + gB12 * b2[a]);
      g2[a] = s * (gB12 * b1[a] + 2 * gB22 * b2[a]);
    }
    for (int a = 0; a < 3; ++a) {
      grad[3 * static_cast<std::size_t>(tri.v[1]) + a] += g1[a];
      grad[3 * static_cast<std::size_t>(tri.v[2]) + a] += g2[a];
      grad[3 * static_cast<std::size_t>(tri.v[0]) + a] -= g1[a] + g2[a];
    }
  }
  return e / m.totalArea;
}

// ---------------------------------------------------------------------------------------------
// E_screen (Eq. 7) and E_back over the feature triangles, from the signed screen area element.
struct ScreenValues {
  double screen = 0, back = 0;
};

/// The viewport window along one axis of length `length` pixels: 0 outside, rising smoothly
/// (smoothstep, C1) to 1 `margin` pixels inside either edge. `d` receives its derivative.
double window(double c, double length, double margin, double& d) {
  auto ramp = [margin](double u, double& du) {
    const double t = u / margin;
    if (t <= 0) {
      du = 0;
      return 0.0;
    }
    if (t >= 1) {
      du = 0;
      return 1.0;
    }
    du = 6 * t * (1 - t) / margin;
    return t * t * (3 - 2 * t);
  };
  double dl = 0, dr = 0;
  const double l = ramp(c, dl), r = ramp(length - c, dr);
  d = dl * r - l * dr;
  return l * r;
}

ScreenValues screenTerms(const EnergyModel& m, std::span<const Projected> proj, bool wantScreen, bool wantBack,
                         double gwScreen, double gwBack, std::span<double> grad) {
  const PanoramaOptions& o = m.options;
  const double sFull = std::pow(o.screenFullPixelsPerCell / m.spacing, 2);
  const double beta = o.hullSteepness;
  const double margin = o.screenMarginFraction * std::min(m.projector.width, m.projector.height);
  ScreenValues out;
  for (int t : m.featureTriangles) {
    const Triangle& tri = m.triangles[static_cast<std::size_t>(t)];
    const RestTriangle& r = m.restTriangles[static_cast<std::size_t>(t)];
    const Projected& q0 = proj[static_cast<std::size_t>(tri.v[0])];
    const Projected& q1 = proj[static_cast<std::size_t>(tri.v[1])];
    const Projected& q2 = proj[static_cast<std::size_t>(tri.v[2])];
    if (!q0.valid || !q1.valid || !q2.valid) continue;
    // Screen with y up (Y = -y), so counter-clockwise = front-facing = positive.
    const double X0 = q0.x, X1 = q1.x, X2 = q2.x, Y0 = -q0.y, Y1 = -q1.y, Y2 = -q2.y;
    const double S = 0.5 * ((X1 - X0) * (Y2 - Y0) - (X2 - X0) * (Y1 - Y0));
    const double z = S / r.area / sFull;
    const double weight = r.feature * r.area / m.featureArea;
    const double th = std::tanh(beta * (z - 0.5));
    double dEdz = 0;
    // The screen reward counts only on screen: v is the viewport window at the centroid, so
    // moving a feature out of the frame (e.g. by pulling it at the camera to enlarge it) costs.
    double dEdcx = 0, dEdcy = 0;
    if (wantScreen) {
      const double cx = (q0.x + q1.x + q2.x) / 3, cy = (q0.y + q1.y + q2.y) / 3;
      double dwx = 0, dwy = 0;
      const double wx = margin > 0 ? window(cx, m.projector.width, margin, dwx) : 1.0;
      const double wy = margin > 0 ? window(cy, m.projector.height, margin, dwy) : 1.0;
      const double hull = -0.5 * (1 + th);
      out.screen += weight * hull * wx * wy;
      dEdz += gwScreen * weight * (-0.5 * beta * (1 - th * th)) * wx * wy;
      dEdcx = gwScreen * weight * hull * dwx * wy;
      dEdcy = gwScreen * weight * hull * wx * dwy;
    }
    if (wantBack && z < 0) {
      out.back += weight * z * z;
      dEdz += gwBack * weight * 2 * z;
    }
    if ((dEdz == 0 && dEdcx == 0 && dEdcy == 0) || grad.empty()) continue;
    const double dEdS = dEdz / (r.area * sFull);
    // dS/dX_k and dS/dY_k; then dY/dp = -dy/dp.
    const std::array<double, 3> dX{0.5 * (Y1 - Y2), 0.5 * (Y2 - Y0), 0.5 * (Y0 - Y1)};
    const std::array<double, 3> dY{0.5 * (X2 - X1), 0.5 * (X0 - X2), 0.5 * (X1 - X0)};
    const std::array<const Projected*, 3> q{&q0, &q1, &q2};
    for (int k = 0; k < 3; ++k) {
      double* g = &grad[3 * static_cast<std::size_t>(tri.v[static_cast<std::size_t>(k)])];
      addScaled(g, q[static_cast<std::size_t>(k)]->dx, dEdS * dX[static_cast<std::size_t>(k)]);
      addScaled(g, q[static_cast<std::size_t>(k)]->dy, -dEdS * dY[static_cast<std::size_t>(k)]);
      addScaled(g, q[static_cast<std::size_t>(k)]->dx, dEdcx / 3);
      addScaled(g, q[static_cast<std::size_t>(k)]->dy, dEdcy / 3);
    }
  }
  return out;
}

// ---------------------------------------------------------------------------------------------
// E_occ (Sec. 3.2.2) with screen-column binning.
double normalCdf(double x) { return 0.5 * std::erfc(-x / std::numbers::sqrt2); }
double normalPdf(double x) { return std::exp(-0.5 * x * x) / std::sqrt(2 * std::numbers::pi); }

double occlusionTerm(const EnergyModel& m, std::span<const Projected> proj, double gw, std::span<double> grad) {
  const PanoramaOptions& o = m.options;
  const double sigma = o.occSigmaPx, kappa = o.occOffsetSigmas;
  const double halfWidth = m.occHalfWidthPx;
  const double ramp = o.occDepthRampCells * m.spacing;
  const double yReach = (kOccTailSigmas + kappa) * sigma;  // q lower than y_p + yReach can count
  const bool wantGrad = gw != 0 && !grad.empty();

  // Bucket the projected vertices by screen column, each bucket sorted by screen y.
  const double x0 = -kOccBucketMarginViewports * m.projector.width;
  const double x1 = (1 + kOccBucketMarginViewports) * m.projector.width;
  const int nBuckets = std::max(1, static_cast<int>(std::ceil((x1 - x0) / halfWidth)));
  std::vector<std::vector<int>> buckets(static_cast<std::size_t>(nBuckets));
  for (std::size_t v = 0; v < proj.size(); ++v) {
    const Projected& p = proj[v];
    if (!p.valid || !(p.x >= x0 && p.x < x1)) continue;
    const int b = std::clamp(static_cast<int>((p.x - x0) / halfWidth), 0, nBuckets - 1);
    buckets[static_cast<std::size_t>(b)].push_back(static_cast<int>(v));
  }
  for (auto& b : buckets)
    std::sort(b.begin(), b.end(), [&](int a, int c) {
      const double ya = proj[static_cast<std::size_t>(a)].y, yc = proj[static_cast<std::size_t>(c)].y;
      return ya < yc || (ya == yc && a < c);
    });

  const double cellArea = m.spacing * m.spacing;
  double e = 0;
  for (int pv : m.featureVertices) {
    const Projected& p = proj[static_cast<std::size_t>(pv)];
    if (!p.valid || !(p.x >= x0 && p.x < x1)) continue;
    const double fp = m.feature[static_cast<std::size_t>(pv)] * m.vertexArea[static_cast<std::size_t>(pv)] /
                      m.featureVertexArea;
    const int b0 = std::max(0, static_cast<int>(std::floor((p.x - halfWidth - x0) / halfWidth)));
    const int b1 = std::min(nBuckets - 1, static_cast<int>(std::floor((p.x + halfWidth - x0) / halfWidth)));
    double gp[3] = {0, 0, 0};
    for (int b = b0; b <= b1; ++b) {
      for (int qv : buckets[static_cast<std::size_t>(b)]) {
        const Projected& q = proj[static_cast<std::size_t>(qv)];
        if (q.y >= p.y + yReach) break;  // sorted by y: everything after is too far below p
        const double dt = q.depth - p.depth;
        if (!(dt < 0)) continue;
        const double dx = q.x - p.x;
        const double r = dx / halfWidth;
        if (!(r * r < 1)) continue;
        const double u = std::min(1.0, -dt / ramp);
        const double wt = u * u * (3 - 2 * u);
        const double wx = (1 - r * r) * (1 - r * r);
        const double ds = p.y - q.y;
        const double hz = ds / sigma + kappa;
        const double hocc = normalCdf(hz);
        const double coef = fp * m.vertexArea[static_cast<std::size_t>(qv)] / cellArea;
        e += coef * hocc * wt * wx;
        if (!wantGrad) continue;
        const double dH = normalPdf(hz) / sigma;                   // d h_occ / d d_s
        const double dWt = u < 1 ? 6 * u * (1 - u) * (-1 / ramp) : 0;  // d w_t / d d_t
        const double dWx = 2 * (1 - r * r) * (-2 * r) / halfWidth;  // d w_x / d dx
        const double s = gw * coef;
        const double cDs = s * dH * wt * wx, cDt = s * hocc * dWt * wx, cDx = s * hocc * wt * dWx;
        // d_s = y_p - y_q, d_t = depth_q - depth_p, dx = x_q - x_p.
        for (int a = 0; a < 3; ++a) {
          gp[a] += cDs * p.dy[static_cast<std::size_t>(a)] - cDt * p.ddepth[static_cast<std::size_t>(a)] -
                   cDx * p.dx[static_cast<std::size_t>(a)];
        }
        double* gq = &grad[3 * static_cast<std::size_t>(qv)];
        addScaled(gq, q.dy, -cDs);
        addScaled(gq, q.ddepth, cDt);
        addScaled(gq, q.dx, cDx);
      }
    }
    if (wantGrad)
      for (int a = 0; a < 3; ++a) grad[3 * static_cast<std::size_t>(pv) + a] += gp[a];
  }
  return e;
}

}  // namespace

double borderTaper(int i, int n, double widthVertices) {
  if (!(widthVertices > 0)) return 1.0;
  const double t = std::clamp(std::min(i, n - 1 - i) / widthVertices, 0.0, 1.0);
  return t * t * t * (t * (6 * t - 15) + 10);
}

Projector makeProjector(const CameraView& camera) {
  Projector p;
  for (int r = 0; r < 4; ++r)
    for (int c = 0; c < 4; ++c) {
      double s = 0;
      for (int k = 0; k < 4; ++k) s += camera.projection[k * 4 + r] * camera.view[c * 4 + k];
      p.clipFromWorld[static_cast<std::size_t>(c * 4 + r)] = s;
    }
  p.view = camera.view;
  p.width = camera.width;
  p.height = camera.height;
  return p;
}

Projected project(const Projector& pr, const double* w) {
  const Mat4& m = pr.clipFromWorld;
  std::array<double, 4> c{};
  for (std::size_t r = 0; r < 4; ++r) c[r] = m[0 * 4 + r] * w[0] + m[4 + r] * w[1] + m[8 + r] * w[2] + m[12 + r];
  Projected out;
  if (!(c[3] > 0)) return out;
  const double invW = 1.0 / c[3];
  const double nx = c[0] * invW, ny = c[1] * invW;
  out.x = 0.5 * (nx + 1.0) * pr.width;
  out.y = 0.5 * (1.0 - ny) * pr.height;
  out.depth = -(pr.view[2] * w[0] + pr.view[6] * w[1] + pr.view[10] * w[2] + pr.view[14]);
  for (std::size_t a = 0; a < 3; ++a) {
    // d(c_r / c_w) / dw_a = (M[r][a] - ndc_r * M[3][a]) / c_w.
    out.dx[a] = 0.5 * pr.width * (m[a * 4 + 0] - nx * m[a * 4 + 3]) * invW;
    out.dy[a] = -0.5 * pr.height * (m[a * 4 + 1] - ny * m[a * 4 + 3]) * invW;
    out.ddepth[a] = -pr.view[a * 4 + 2];
  }
  out.valid = true;
  return out;
}

EnergyModel buildModel(const PanoramaRegion& region, const CameraView& camera, const PanoramaOptions& options) {
  EnergyModel m;
  m.nx = region.nx;
  m.ny = region.ny;
  m.spacing = region.spacingM;
  m.options = options;
  m.projector = makeProjector(camera);
  const std::size_t n = static_cast<std::size_t>(m.nx) * static_cast<std::size_t>(m.ny);
  m.rest.assign(region.positions.begin(), region.positions.begin() + static_cast<std::ptrdiff_t>(3 * n));
  const double taperWidth = options.borderTaperFraction * (std::min(m.nx, m.ny) - 1);
  m.taper.resize(n);
  m.feature.resize(n);
  for (int j = 0; j < m.ny; ++j)
    for (int i = 0; i < m.nx; ++i) {
      const std::size_t v = static_cast<std::size_t>(j) * static_cast<std::size_t>(m.nx) + static_cast<std::size_t>(i);
      m.taper[v] = borderTaper(i, m.nx, taperWidth) * borderTaper(j, m.ny, taperWidth);
      m.feature[v] = region.feature[v] * m.taper[v];
    }
  m.vertexArea.assign(n, 0.0);
  for (int j = 0; j + 1 < m.ny; ++j) {
    for (int i = 0; i + 1 < m.nx; ++i) {
      const int v00 = j * m.nx + i, v10 = v00 + 1, v01 = v00 + m.nx, v11 = v01 + 1;
      m.triangles.push_back({{v00, v10, v11}});
      m.triangles.push_back({{v00, v11, v01}});
    }
  }
  m.restTriangles.resize(m.triangles.size());
  for (std::size_t t = 0; t < m.triangles.size(); ++t) {
    const auto& v = m.triangles[t].v;
    const double* p0 = &m.rest[3 * static_cast<std::size_t>(v[0])];
    const double* p1 = &m.rest[3 * static_cast<std::size_t>(v[1])];
    const double* p2 = &m.rest[3 * static_cast<std::size_t>(v[2])];
    const double a1[3] = {p1[0] - p0[0], p1[1] - p0[1], p1[2] - p0[2]};
    const double a2[3] = {p2[0] - p0[0], p2[1] - p0[1], p2[2] - p0[2]};
    RestTriangle& r = m.restTriangles[t];
    r.a11 = dot3(a1, a1);
    r.a12 = dot3(a1, a2);
    r.a22 = dot3(a2, a2);
    r.detA = r.a11 * r.a22 - r.a12 * r.a12;
    r.area = 0.5 * std::sqrt(std::max(0.0, r.detA));
    r.feature = (m.feature[static_cast<std::size_t>(v[0])] + m.feature[static_cast<std::size_t>(v[1])] +
                 m.feature[static_cast<std::size_t>(v[2])]) / 3.0;
    for (int k : v) m.vertexArea[static_cast<std::size_t>(k)] += r.area / 3.0;
    m.totalArea += r.area;
    if (r.feature > 0) {
      m.featureTriangles.push_back(static_cast<int>(t));
      m.featureArea += r.feature * r.area;
    }
  }
  for (std::size_t v = 0; v < n; ++v) {
    if (m.feature[v] > 0) {
      m.featureVertices.push_back(static_cast<int>(v));
      m.featureVertexArea += m.feature[v] * m.vertexArea[v];
    }
  }
  // The occlusion column's width: at least occColumnMinCells projected cells (panorama.h). A
  // cell's on-screen x extent at a feature vertex is the larger |dx| of its east and north edges.
  std::vector<double> cellPx;
  for (int v : m.featureVertices) {
    const int i = v % m.nx, j = v / m.nx;
    const Projected p = project(m.projector, &m.rest[3 * static_cast<std::size_t>(v)]);
    if (!p.valid) continue;
    double extent = 0;
    for (int nb : {i + 1 < m.nx ? v + 1 : v - 1, j + 1 < m.ny ? v + m.nx : v - m.nx}) {
      const Projected q = project(m.projector, &m.rest[3 * static_cast<std::size_t>(nb)]);
      if (q.valid) extent = std::max(extent, std::abs(q.x - p.x));
    }
    cellPx.push_back(extent);
  }
  double medianCellPx = 0;
  if (!cellPx.empty()) {
    auto mid = cellPx.begin() + static_cast<std::ptrdiff_t>(cellPx.size() / 2);
    std::nth_element(cellPx.begin(), mid, cellPx.end());
    medianCellPx = *mid;
  }
  m.occHalfWidthPx = std::max(options.occColumnHalfWidthPx, options.occColumnMinCells * medianCellPx);
  return m;
}

std::array<double, kPanoramaTermCount> evaluateTerms(const EnergyModel& m, std::span<const double> xb,
                                                     const TermSelection& sel, std::span<double> grad) {
  std::fill(grad.begin(), grad.end(), 0.0);
  std::array<double, kPanoramaTermCount> values{};
  const auto& ev = sel.evaluate;
  const auto& gw = sel.gradientWeight;
  if (ev[kCurv]) values[kCurv] = curvatureTerm(m, xb, gw[kCurv], grad);
  if (ev[kTang]) values[kTang] = tangentialTerm(m, xb, gw[kTang], grad);
  if (ev[kAnchor]) values[kAnchor] = anchorTerm(m, xb, gw[kAnchor], grad);
  if (ev[kScreen] || ev[kBack] || ev[kOcc]) {
    const std::size_t n = xb.size() / 3;
    std::vector<Projected> proj(n);
    for (std::size_t v = 0; v < n; ++v) proj[v] = project(m.projector, &xb[3 * v]);
    if (ev[kScreen] || ev[kBack]) {
      const ScreenValues s = screenTerms(m, proj, ev[kScreen], ev[kBack], ev[kScreen] ? gw[kScreen] : 0,
                                         ev[kBack] ? gw[kBack] : 0, grad);
      values[kScreen] = s.screen;
      values[kBack] = s.back;
    }
    if (ev[kOcc]) values[kOcc] = occlusionTerm(m, proj, gw[kOcc], grad);
  }
  return values;
}

}  // namespace clearroute::detail
