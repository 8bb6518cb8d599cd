// The occlusion-free deformation as it is drawn (deform.h): its options checked, the tiles' height
// rasters, and the field applied to points, draped points and vertex arrays (Takahashi et al. 2006,
// Sec. 6.1, Fig. 9: every point moved on the screen from p towards q by its flattening, unprojected
// at its own eye depth). The keyframe steps that make the field are deform_frame.cpp.
#include <clearroute/deform.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <limits>

namespace clearroute {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// A flattening below this moves a point a few thousandths of a pixel; most of a tile lies where
// the field has decayed to that, and skipping it halves the cost of applying the field.
constexpr double kNegligiblePhi = 1e-4;

bool finite(const Enu& p) { return std::isfinite(p.e) && std::isfinite(p.n) && std::isfinite(p.u); }

}  // namespace

HeightRaster rasterizeHeights(const TileMesh& tile, double stepM) {
  HeightRaster r;
  if (!(stepM > 0) || tile.positions.size() < 9) return r;
  double lo[2] = {1e300, 1e300}, hi[2] = {-1e300, -1e300};
  for (std::size_t v = 0; v + 2 < tile.positions.size(); v += 3)
    for (int a = 0; a < 2; ++a) {
      lo[a] = std::min(lo[a], static_cast<double>(tile.positions[v + a]));
      hi[a] = std::max(hi[a], static_cast<double>(tile.positions[v + a]));
    }
  r.step = stepM;
  r.x0 = std::floor(lo[0] / stepM) * stepM;
  r.y0 = std::floor(lo[1] / stepM) * stepM;
  r.nx = static_cast<int>(std::ceil((hi[0] - r.x0) / stepM)) + 1;
  r.ny = static_cast<int>(std::ceil((hi[1] - r.y0) / stepM)) + 1;
  if (static_cast<double>(r.nx) * r.ny > 1 << 24) return {};
  r.h.assign(static_cast<std::size_t>(r.nx) * r.ny, std::numeric_limits<float>::quiet_NaN());
  r.triangle.assign(r.h.size(), -1);
  const auto& P = tile.positions;
  const std::size_t nv = P.size() / 3;
  for (std::size_t t = 0; t + 2 < tile.indices.size(); t += 3) {
    const std::uint32_t i0 = tile.indices[t], i1 = tile.indices[t + 1], i2 = tile.indices[t + 2];
    if (i0 >= nv || i1 >= nv || i2 >= nv) continue;
    const double x0 = P[3 * i0], y0 = P[3 * i0 + 1], z0 = P[3 * i0 + 2];
    const double x1 = P[3 * i1], y1 = P[3 * i1 + 1], z1 = P[3 * i1 + 2];
    const double x2 = P[3 * i2], y2 = P[3 * i2 + 1], z2 = P[3 * i2 + 2];
    const double det = (x1 - x0) * (y2 - y0) - (x2 - x0) * (y1 - y0);
    if (!(std::abs(det) > 0)) continue;
    const int ia = std::max(0, static_cast<int>(std::ceil((std::min({x0, x1, x2}) - r.x0) / stepM)));
    const int ib = std::min(r.nx - 1, static_cast<int>(std::floor((std::max({x0, x1, x2}) - r.x0) / stepM)));
    const int ja = std::max(0, static_cast<int>(std::ceil((std::min({y0, y1, y2}) - r.y0) / stepM)));
    const int jb = std::min(r.ny - 1, static_cast<int>(std::floor((std::max({y0, y1, y2}) - r.y0) / stepM)));
    for (int j = ja; j <= jb; ++j)
      for (int i = ia; i <= ib; ++i) {
        const double x = r.x0 + i * stepM, y = r.y0 + j * stepM;
        const double l1 = ((x - x0) * (y2 - y0) - (x2 - x0) * (y - y0)) / det;
        const double l2 = ((x1 - x0) * (y - y0) - (x - x0) * (y1 - y0)) / det;
        if (l1 < -1e-9 || l2 < -1e-9 || l1 + l2 > 1 + 1e-9) continue;
        r.h[static_cast<std::size_t>(j) * r.nx + i] = static_cast<float>(z0 + l1 * (z1 - z0) + l2 * (z2 - z0));
        r.triangle[static_cast<std::size_t>(j) * r.nx + i] = static_cast<std::int32_t>(t / 3);
      }
  }
  return r;
}

double heightAt(std::span<const HeightRaster* const> rasters, double e, double n) {
  for (const HeightRaster* r : rasters) {
    if (r == nullptr || r->nx < 2 || r->ny < 2) continue;
    const double gx = (e - r->x0) / r->step, gy = (n - r->y0) / r->step;
    if (!(gx >= 0 && gy >= 0 && gx <= r->nx - 1 && gy <= r->ny - 1)) continue;
    const int i = std::min(static_cast<int>(gx), r->nx - 2), j = std::min(static_cast<int>(gy), r->ny - 2);
    const double fx = gx - i, fy = gy - j;
    const float* a = r->h.data() + static_cast<std::size_t>(j) * r->nx + i;
    const float* b = a + r->nx;
    const double h = (1 - fy) * ((1 - fx) * a[0] + fx * a[1]) + fy * ((1 - fx) * b[0] + fx * b[1]);
    if (std::isfinite(h)) return h;
  }
  return kNaN;
}

ErrorList validate(const DeformOptions& o) {
  ErrorList e;
  const RegionOptions& r = o.selection.region;
  if (!(r.radiusM > 0)) e.addError("deform: selection.region.radiusM must be > 0");
  if (!(r.screenScale >= 1)) e.addError("deform: selection.region.screenScale must be >= 1");
  if (!(r.radialFadeM > 0 && r.radialFadeM <= r.radiusM))
    e.addError("deform: selection.region.radialFadeM must be in (0, radiusM]");
  if (!(r.screenFadeNdc > 0)) e.addError("deform: selection.region.screenFadeNdc must be > 0");
  if (!(o.selection.silhouetteAngleDeg > 0 && o.selection.silhouetteAngleDeg < 90))
    e.addError("deform: selection.silhouetteAngleDeg must be in (0, 90)");
  if (!(o.selection.junctionRadiusM >= 0)) e.addError("deform: selection.junctionRadiusM must be >= 0");
  if (!(o.selection.routeSampleSpacingM == 0 || (o.selection.routeSampleSpacingM >= 1 && std::isfinite(o.selection.routeSampleSpacingM))))
    e.addError("deform: selection.routeSampleSpacingM must be 0 (off) or at least 1 m");
  if (o.mba.levels < 1 || o.mba.levels > 10) e.addError("deform: mba.levels must be in 1 .. 10");
  const int coarsest = 1 << std::clamp(o.mba.levels - 1, 0, 10);
  if (o.latticeCells < 8 || o.latticeCells > 1024 || o.latticeCells % coarsest != 0)
    e.addError("deform: latticeCells must be in 8 .. 1024 and divisible by 2^(mba.levels - 1)");
  if (o.exteriorEveryCells < 1) e.addError("deform: exteriorEveryCells must be >= 1");
  if (o.floor.coarsening < 1 || o.latticeCells % o.floor.coarsening != 0 ||
      (o.latticeCells / o.floor.coarsening) % (1 << std::clamp(o.floor.levels - 1, 0, 10)) != 0)
    e.addError("deform: floor.coarsening must divide latticeCells into cells divisible by 2^(floor.levels - 1)");
  if (!(o.floor.sampleSpacingM > 0) || !(o.floor.marchStepM > 0) || !(o.floor.cellM > 0) || !(o.floor.fineStepM > 0))
    e.addError("deform: floor spacings must be > 0");
  if (!(o.floor.lookAheadM >= 0) || !(o.floor.fineRunM >= 0) || !(o.floor.lookAheadM / o.floor.sampleSpacingM <= kMaxWalkSteps) ||
      !(o.floor.lookAheadM / o.repair.sampleSpacingM <= kMaxWalkSteps) || !(o.floor.fineRunM / o.floor.fineStepM <= kMaxWalkSteps))
    e.addError("deform: floor.lookAheadM and fineRunM must be >= 0 and at most 100000 floor, repair and fine steps long");
  if (!(o.repair.sampleSpacingM > 0) || !(o.repair.marchStepM > 0) || !(o.repair.marginPx >= 0) || !(o.repair.innerRadiusM > 0) ||
      !(o.repair.outerRadiusM > o.repair.innerRadiusM))
    e.addError("deform: repair spacing must be > 0, margin >= 0 and 0 < innerRadiusM < outerRadiusM");
  if (o.temporalM < 0 || o.temporalM > 32) e.addError("deform: temporalM must be in 0 .. 32");
  if (!(o.temporalSigmaFrames > 0)) e.addError("deform: temporalSigmaFrames must be > 0");
  if (!(o.keyframeRateHz > 0)) e.addError("deform: keyframeRateHz must be > 0");
  return e;
}


namespace {

// deformPoint's arithmetic with what depends only on the frame worked out once (deformPositions
// applies it to hundreds of thousands of vertices a frame): clip = VP s, and the point on the car's
// plane is clip + (plane - s.u) * VP's third column. Screen positions are interpolated in NDC,
// which is the same as in pixels (the viewport map is affine). Unprojection at the point's eye
// depth as unprojectAtEyeDepth: the eye z is known, so x and y follow from a 2 x 2 system.
struct DeformKernel {
  Mat4 vp{};           // projection * view
  double det = 0;      // of the projection's upper-left 2 x 2
  bool ok = false;

  explicit DeformKernel(const CameraView& c) {
    const Mat4& p = c.projection;
    const Mat4& v = c.view;
    for (int col = 0; col < 4; ++col)
      for (int row = 0; row < 4; ++row) {
        double sum = 0;
        for (int k = 0; k < 4; ++k) sum += p[k * 4 + row] * v[col * 4 + k];
        vp[col * 4 + row] = sum;
      }
    det = p[0] * p[5] - p[4] * p[1];
    ok = std::abs(det) > 0 && p[3] == 0 && p[7] == 0 && c.width > 0 && c.height > 0;
  }

  // The deformed position of s with flattening phi (not negligible); s itself when it cannot be
  // moved (behind the eye, degenerate camera).
  Enu apply(const CameraView& c, double planeU, const Enu& s, double phi) const {
    if (!ok) return s;
    const Mat4& m = vp;
    const double cx = m[0] * s.e + m[4] * s.n + m[8] * s.u + m[12], cy = m[1] * s.e + m[5] * s.n + m[9] * s.u + m[13];
    const double cw = m[3] * s.e + m[7] * s.n + m[11] * s.u + m[15];
    const double dz = planeU - s.u;
    const double qx = cx + dz * m[8], qy = cy + dz * m[9], qw = cw + dz * m[11];
    const Mat4& v = c.view;
    const double ze = v[2] * s.e + v[6] * s.n + v[10] * s.u + v[14];  // eye z (-depth)
    if (!(cw > 0) || !(qw > 0) || !(ze < 0)) return s;
    const double px = cx / cw, py = cy / cw;
    const double nx = px + phi * (qx / qw - px), ny = py + phi * (qy / qw - py);
    const Mat4& pr = c.projection;
    const double w = pr[11] * ze + pr[15];
    const double bx = nx * w - pr[8] * ze - pr[12], by = ny * w - pr[9] * ze - pr[13];
    const double xe = (bx * pr[5] - pr[4] * by) / det, ye = (pr[0] * by - bx * pr[1]) / det;
    // eye = R world + t with R rigid, so world = R^T (eye - t).
    const double d0 = xe - v[12], d1 = ye - v[13], d2 = ze - v[14];
    const Enu out{v[0] * d0 + v[1] * d1 + v[2] * d2, v[4] * d0 + v[5] * d1 + v[6] * d2,
                  v[8] * d0 + v[9] * d1 + v[10] * d2};
    return finite(out) ? out : s;
  }
};

}  // namespace

Enu deformPoint(const ViewDeformation& d, const Enu& s) {
  const double phi = sampleAt(d.flattening, s.e, s.n);
  if (std::abs(phi) < kNegligiblePhi) return s;
  return DeformKernel(d.camera).apply(d.camera, d.planeHeightM, s, phi);
}

namespace {

// Barycentric coordinates of (e, n) in tile triangle tri (plan); false when outside.
bool barycentric(const TileMesh& m, std::int32_t tri, double e, double n, std::array<std::uint32_t, 3>& v,
                 std::array<double, 3>& l) {
  const std::size_t base = static_cast<std::size_t>(tri) * 3;
  if (tri < 0 || base + 2 >= m.indices.size()) return false;
  const std::size_t nv = m.positions.size() / 3;
  for (int k = 0; k < 3; ++k) {
    v[k] = m.indices[base + k];
    if (v[k] >= nv) return false;
  }
  const auto x = [&](int k) { return static_cast<double>(m.positions[3 * v[k]]); };
  const auto y = [&](int k) { return static_cast<double>(m.positions[3 * v[k] + 1]); };
  const double det = (x(1) - x(0)) * (y(2) - y(0)) - (x(2) - x(0)) * (y(1) - y(0));
  if (!(std::abs(det) > 0)) return false;
  l[1] = ((e - x(0)) * (y(2) - y(0)) - (x(2) - x(0)) * (n - y(0))) / det;
  l[2] = ((x(1) - x(0)) * (n - y(0)) - (e - x(0)) * (y(1) - y(0))) / det;
  l[0] = 1 - l[1] - l[2];
  constexpr double kEps = 1e-7;
  return l[0] >= -kEps && l[1] >= -kEps && l[2] >= -kEps;
}

}  // namespace

Enu deformDraped(const ViewDeformation& d, std::span<const LocatedTile> tiles, const Enu& p) {
  if (std::abs(sampleAt(d.flattening, p.e, p.n)) < kNegligiblePhi) return p;
  for (const LocatedTile& lt : tiles) {
    if (lt.tile == nullptr || lt.raster == nullptr) continue;
    const HeightRaster& r = *lt.raster;
    if (r.nx < 2 || r.ny < 2 || r.triangle.size() != r.h.size()) continue;
    const double gx = (p.e - r.x0) / r.step, gy = (p.n - r.y0) / r.step;
    if (!(gx >= 0 && gy >= 0 && gx <= r.nx - 1 && gy <= r.ny - 1)) continue;
    const int i0 = std::min(static_cast<int>(gx), r.nx - 2), j0 = std::min(static_cast<int>(gy), r.ny - 2);
    // The triangle holding one of the four raster nodes around p usually holds p too.
    for (int k = 0; k < 4; ++k) {
      const std::size_t node = static_cast<std::size_t>(j0 + k / 2) * r.nx + i0 + k % 2;
      std::array<std::uint32_t, 3> v{};
      std::array<double, 3> l{};
      if (!barycentric(*lt.tile, r.triangle[node], p.e, p.n, v, l)) continue;
      Enu out = p;
      for (int c = 0; c < 3; ++c) {
        const Enu s{lt.tile->positions[3 * v[c]], lt.tile->positions[3 * v[c] + 1], lt.tile->positions[3 * v[c] + 2]};
        const Enu w = deformPoint(d, s);
        out.e += l[c] * (w.e - s.e);
        out.n += l[c] * (w.n - s.n);
        out.u += l[c] * (w.u - s.u);
      }
      return out;
    }
  }
  return deformPoint(d, p);
}

bool deformPositions(const ViewDeformation& d, std::span<const float> in, std::span<float> out) {
  if (in.size() != out.size() || in.size() % 3 != 0) return false;
  const DeformKernel kernel(d.camera);
  const SampledField& f = d.flattening;
  const bool field = f.nx >= 2 && f.ny >= 2 && f.v.size() == static_cast<std::size_t>(f.nx) * f.ny;
  for (std::size_t v = 0; v < in.size(); v += 3) {
    const Enu s{in[v], in[v + 1], in[v + 2]};
    const double phi = field ? sampleAt(f, s.e, s.n) : 0;
    const Enu w = std::abs(phi) < kNegligiblePhi ? s : kernel.apply(d.camera, d.planeHeightM, s, phi);
    out[v] = static_cast<float>(w.e), out[v + 1] = static_cast<float>(w.n), out[v + 2] = static_cast<float>(w.u);
  }
  return true;
}

}  // namespace clearroute
