// Sight lines over the terrain (sight_lines.h): the walk behind the visibility floor and the
// visibility repair. Takahashi et al. 2006, Sec. 5.1 for p and q; the floor and the repair are ours
// (docs/design/occlusion-free.md).
#include "deform/sight_lines.h"

#include <clearroute/drive.h>
#include "deform/select_landmarks.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>

namespace clearroute::detail {
namespace {

using Vec4 = std::array<double, 4>;

// projection * view * (x, y, z, w), column-major.
Vec4 clipOf(const CameraView& c, double x, double y, double z, double w) {
  const Mat4& v = c.view;
  const double ex = v[0] * x + v[4] * y + v[8] * z + v[12] * w, ey = v[1] * x + v[5] * y + v[9] * z + v[13] * w;
  const double ez = v[2] * x + v[6] * y + v[10] * z + v[14] * w, ew = v[3] * x + v[7] * y + v[11] * z + v[15] * w;
  const Mat4& p = c.projection;
  return {p[0] * ex + p[4] * ey + p[8] * ez + p[12] * ew, p[1] * ex + p[5] * ey + p[9] * ez + p[13] * ew,
          p[2] * ex + p[6] * ey + p[10] * ez + p[14] * ew, p[3] * ex + p[7] * ey + p[11] * ez + p[15] * ew};
}

// The single raster's height at (e, n), bilinear; NaN outside or next to a missing post.
double heightOn(const HeightRaster& r, double e, double n) {
  if (r.nx < 2 || r.ny < 2) return std::numeric_limits<double>::quiet_NaN();
  const double gx = (e - r.x0) / r.step, gy = (n - r.y0) / r.step;
  if (!(gx >= 0 && gy >= 0 && gx <= r.nx - 1 && gy <= r.ny - 1)) return std::numeric_limits<double>::quiet_NaN();
  const int i = std::min(static_cast<int>(gx), r.nx - 2), j = std::min(static_cast<int>(gy), r.ny - 2);
  const double fx = gx - i, fy = gy - j;
  const float* a = r.h.data() + static_cast<std::size_t>(j) * r.nx + i;
  const float* b = a + r.nx;
  return (1 - fy) * ((1 - fx) * a[0] + fx * a[1]) + fy * ((1 - fx) * b[0] + fx * b[1]);
}

}  // namespace

std::optional<Enu> routeSampleOutsideTunnel(const Route& route, double distanceM) {
  if (route.points.size() < 2 || route.distanceM.size() != route.points.size()) return std::nullopt;
  const auto it = std::upper_bound(route.distanceM.begin(), route.distanceM.end(), distanceM);
  const std::size_t seg = std::min<std::size_t>(
      static_cast<std::size_t>(std::max<std::ptrdiff_t>(it - route.distanceM.begin() - 1, 0)), route.points.size() - 2);
  if (route.tunnel.size() == route.points.size() && route.tunnel[seg] != 0 && route.tunnel[seg + 1] != 0)
    return std::nullopt;
  return pointAtDistance(route, distanceM);
}

int routeSamplesAhead(const Route& route, double carDistanceM, double lookAheadM, double spacingM) {
  const double end = std::min(route.lengthM, carDistanceM + lookAheadM);
  int count = 0;
  while (count <= static_cast<int>(kMaxWalkSteps) && carDistanceM + count * spacingM <= end) ++count;
  return count;
}

HeightRaster mergeHeightRasters(std::span<const HeightRaster* const> rasters) {
  HeightRaster out;
  double step = 0, x0 = 0, y0 = 0, x1 = 0, y1 = 0;
  bool first = true;
  auto aligned = [&](const HeightRaster& r) {
    const double ox = (r.x0 - x0) / step, oy = (r.y0 - y0) / step;
    return r.step == step && std::abs(ox - std::round(ox)) < 1e-6 && std::abs(oy - std::round(oy)) < 1e-6;
  };
  for (const HeightRaster* r : rasters) {
    if (r == nullptr || r->nx < 1 || r->ny < 1 || r->h.size() != static_cast<std::size_t>(r->nx) * r->ny) continue;
    if (first) {
      step = r->step, x0 = r->x0, y0 = r->y0;
      x1 = r->x0 + (r->nx - 1) * step, y1 = r->y0 + (r->ny - 1) * step;
      first = false;
      continue;
    }
    if (!aligned(*r)) continue;
    x0 = std::min(x0, r->x0), y0 = std::min(y0, r->y0);
    x1 = std::max(x1, r->x0 + (r->nx - 1) * step), y1 = std::max(y1, r->y0 + (r->ny - 1) * step);
  }
  if (first || !(step > 0)) return out;
  out.step = step;
  out.x0 = x0;
  out.y0 = y0;
  out.nx = static_cast<int>(std::lround((x1 - x0) / step)) + 1;
  out.ny = static_cast<int>(std::lround((y1 - y0) / step)) + 1;
  if (static_cast<double>(out.nx) * out.ny > 1 << 26) return {};
  out.h.assign(static_cast<std::size_t>(out.nx) * out.ny, std::numeric_limits<float>::quiet_NaN());
  for (const HeightRaster* r : rasters) {
    if (r == nullptr || r->nx < 1 || r->ny < 1 || r->h.size() != static_cast<std::size_t>(r->nx) * r->ny ||
        !aligned(*r))
      continue;
    const int oi = static_cast<int>(std::lround((r->x0 - x0) / step)), oj = static_cast<int>(std::lround((r->y0 - y0) / step));
    for (int j = 0; j < r->ny; ++j)
      for (int i = 0; i < r->nx; ++i) {
        const float v = r->h[static_cast<std::size_t>(j) * r->nx + i];
        float& dst = out.h[static_cast<std::size_t>(j + oj) * out.nx + i + oi];
        if (std::isfinite(v) && !std::isfinite(dst)) dst = v;
      }
  }
  return out;
}

bool walkSightLine(const VisibilityFloorOptions& o, double marginPx, const CameraView& camera, double planeU,
                   const Enu& s, const HeightRaster& heights, SightLine& line) {
  line.s = s;
  line.points.clear();
  const double w = camera.width, h = camera.height;
  // Screen position of a clip point, and whether it is in front of the eye.
  auto screen = [&](const Vec4& c, double& x, double& y) {
    if (!(c[3] > 0)) return false;
    x = (c[0] / c[3] + 1) * 0.5 * w;
    y = (1 - c[1] / c[3]) * 0.5 * h;
    return true;
  };
  double psx = 0, psy = 0, qsx = 0, qsy = 0, usx = 0, usy = 0;
  const double depthS = eyeDepthM(camera, s);
  if (!(depthS > 0) || !screen(clipOf(camera, s.e, s.n, s.u, 1), psx, psy) ||
      !screen(clipOf(camera, s.e, s.n, planeU, 1), qsx, qsy) || !screen(clipOf(camera, s.e, s.n, s.u + 10, 1), usx, usy))
    return false;
  // Unit vector of the plane's screen line, pointing up the screen (towards the horizon).
  double ex = usx - psx, ey = usy - psy;
  const double len = std::hypot(ex, ey);
  if (!(len > 0)) return false;
  ex /= len, ey /= len;
  auto along = [&](double x, double y) { return (x - psx) * ex + (y - psy) * ey; };
  line.bS = along(qsx, qsy);
  line.ps = {psx, psy};
  line.up = {ex, ey};
  // The line's points X(f, h) = (eye + f (s - eye) in plan, height h) in clip space: A + f B + h U,
  // so each step costs a few multiply-adds.
  const double de = s.e - camera.eye[0], dn = s.n - camera.eye[1];
  const double run = std::hypot(de, dn);
  // Bounded: an eye thousands of kilometres away would take for ever (and a step added to a
  // distance of 1e17 m leaves it as it was).
  if (!(run / o.marchStepM <= kMaxWalkSteps)) return false;
  const Vec4 A = clipOf(camera, camera.eye[0], camera.eye[1], 0, 1), B = clipOf(camera, de, dn, 0, 0),
             U = clipOf(camera, 0, 0, 1, 0);
  const Mat4& v = camera.view;
  const double zA = v[2] * camera.eye[0] + v[6] * camera.eye[1] + v[14], zB = v[2] * de + v[6] * dn, zU = v[10];
  auto visit = [&](double x) {
    const double f = x / run;
    const double e = camera.eye[0] + f * de, n = camera.eye[1] + f * dn;
    const double hX = heightOn(heights, e, n);
    if (!std::isfinite(hX)) return;
    // Terrain within the metric's depth tolerance of s does not hide it (visibility.h).
    if (!(-(zA + f * zB + hX * zU) < depthS - o.depthToleranceM)) return;
    double pxx = 0, pxy = 0, qxx = 0, qxy = 0;
    const Vec4 cp{A[0] + f * B[0] + hX * U[0], A[1] + f * B[1] + hX * U[1], A[2] + f * B[2] + hX * U[2],
                  A[3] + f * B[3] + hX * U[3]};
    const Vec4 cq{A[0] + f * B[0] + planeU * U[0], A[1] + f * B[1] + planeU * U[1], A[2] + f * B[2] + planeU * U[2],
                  A[3] + f * B[3] + planeU * U[3]};
    if (!screen(cp, pxx, pxy) || !screen(cq, qxx, qxy)) return;
    // On the horizontal plane (phi = 1) X lies below s (bX < bS); the margin never asks for more
    // than half that gap.
    const double bX = along(qxx, qxy);
    const double gap = line.bS - bX;
    if (!(gap > 0)) return;
    line.points.push_back({Enu{e, n, hX}, along(pxx, pxy), bX, std::min(marginPx, 0.5 * gap)});
  };
  // Coarse steps from the eye, fine ones over the last fineRunM before s: a road cut into a slope
  // is hidden by the terrain a few metres uphill of it.
  for (double x = o.marchStepM; x < run - o.fineRunM; x += o.marchStepM) visit(x);
  for (double x = std::max(o.marchStepM, run - o.fineRunM); x < run - 1; x += o.fineStepM) visit(x);
  return true;
}

double uniformFloor(const SightLine& line, const SampledField& lo, const SampledField& hi, double sampleFlattening) {
  const double phiS =
      sampleFlattening >= 0 ? sampleFlattening : std::clamp(sampleAt(hi, line.s.e, line.s.n), 0.0, 1.0);
  double phi = 0;
  for (const SightPoint& p : line.points) {
    const double phiX = std::clamp(sampleAt(lo, p.x.e, p.x.n), 0.0, 1.0);
    // Screen height of X above s (plus the margin) when the floor is phiF: <= 0 shows s. At
    // phiF = 1 both lie on the car's plane, where X is below s by the gap.
    auto above = [&](double phiF) {
      const double fx = std::max(phiX, phiF), fs = std::max(phiS, phiF);
      return (p.aX + fx * (p.bX - p.aX)) - fs * line.bS + p.margin;
    };
    if (above(0) <= 0) continue;
    double a = 0, b = 1;  // above(a) > 0 >= above(b)
    for (int it = 0; it < 20; ++it) {
      const double mid = 0.5 * (a + b);
      (above(mid) > 0 ? a : b) = mid;
    }
    phi = std::max(phi, b);
  }
  return phi;
}

namespace {

// Raises `raise` towards `target` around (e, n): fully within innerM, fading (smoothstep) to
// nothing at outerM. raise holds, per sample of the field, the least flattening asked there.
void stamp(const SampledField& field, std::vector<float>& raise, double e, double n, double target, double innerM,
           double outerM) {
  const double r = outerM / field.step;
  const double gx = (e - field.x0) / field.step, gy = (n - field.y0) / field.step;
  const int i0 = std::max(0, static_cast<int>(std::ceil(gx - r))), i1 = std::min(field.nx - 1, static_cast<int>(gx + r));
  const int j0 = std::max(0, static_cast<int>(std::ceil(gy - r))), j1 = std::min(field.ny - 1, static_cast<int>(gy + r));
  for (int j = j0; j <= j1; ++j)
    for (int i = i0; i <= i1; ++i) {
      const double d = std::hypot((i - gx) * field.step, (j - gy) * field.step);
      if (d >= outerM) continue;
      const double u = d <= innerM ? 0 : (d - innerM) / (outerM - innerM);
      const double k = 1 - u * u * (3 - 2 * u);
      const std::size_t idx = static_cast<std::size_t>(j) * field.nx + i;
      // The flattening the kernel asks here: a k-weighted step from what it is towards the target.
      const double asked = field.v[idx] + k * (target - field.v[idx]);
      if (asked > raise[idx]) raise[idx] = static_cast<float>(asked);
    }
}

}  // namespace

RepairResult repairVisibility(const DeformOptions& o, ViewDeformation& frame, const Route& route,
                              double carDistanceM, const HeightRaster& heights, std::span<const LocatedTile> tiles,
                              RepairWorkspace& ws) {
  RepairResult result;
  const CameraView& camera = frame.camera;
  SampledField& phi = frame.flattening;
  const VisibilityRepairOptions& r = o.repair;
  if (!r.enabled || phi.nx < 2 || phi.ny < 2 || phi.v.size() != static_cast<std::size_t>(phi.nx) * phi.ny ||
      heights.nx < 2 || heights.ny < 2 || route.points.size() < 2 || route.distanceM.size() != route.points.size())
    return result;
  VisibilityFloorOptions walk = o.floor;
  walk.sampleSpacingM = r.sampleSpacingM;
  walk.marchStepM = r.marchStepM;
  for (int pass = 0; pass < 2; ++pass) {
    // The raised field starts as a copy of phi, made at the first stamp: most frames need none.
    bool raised = false;
    auto stampAt = [&](double e, double n, double value) {
      if (!raised) ws.raise.assign(phi.v.begin(), phi.v.end());
      raised = true;
      stamp(phi, ws.raise, e, n, value, r.innerRadiusM, r.outerRadiusM);
    };
    const int samples = routeSamplesAhead(route, carDistanceM, walk.lookAheadM, r.sampleSpacingM);
    for (int k = 0; k < samples; ++k) {
      const double dist = carDistanceM + k * r.sampleSpacingM;
      const std::optional<Enu> sample = routeSampleOutsideTunnel(route, dist);
      if (!sample) continue;
      const Enu s = *sample;
      const ScreenPoint ps = projectToScreen(camera, s);
      if (!ps.inFront || ps.x < 0 || ps.y < 0 || ps.x >= camera.width || ps.y >= camera.height) continue;
      if (!walkSightLine(walk, r.marginPx, camera, frame.planeHeightM, s, heights, ws.line)) continue;
      if (pass == 0) ++result.samplesChecked;
      // What the frame must not lose: the sample's clearance in the perspective view (pixels its
      // terrain in front ends below it at phi = 0). A sample the perspective view hides is the
      // floors' business; one it shows keeps at least that clearance, up to the margin.
      double clearance = std::numeric_limits<double>::infinity();
      for (const SightPoint& x : ws.line.points) clearance = std::min(clearance, -x.aX);
      if (!(clearance > 0)) continue;
      for (SightPoint& x : ws.line.points) x.margin = std::min(x.margin, clearance);
      // The sample as drawn: draped on the deformed mesh, which at a steep change of the
      // flattening sinks it by its triangle's corners' flattening, not by its own. Its flattening
      // here is that position's along the plane's screen line.
      const ScreenPoint drawn = projectToScreen(camera, deformDraped(frame, tiles, s));
      if (!drawn.inFront) continue;
      const double phiS = std::clamp(ws.line.alongOf(drawn.x, drawn.y) / ws.line.bS, 0.0, 1.0);
      // The least uniform flattening of the line that shows s, exactly as drawn (no range).
      const double phiF = uniformFloor(ws.line, phi, phi, phiS);
      if (phiF <= 0) continue;
      // The uniform solution has s and its whole line at max(phi, phiF). The sample goes to it when
      // it is flattened less; of the terrain, only the points that still hide s with s there need
      // raising. Any flattening between a point's own and phiF keeps it clear of s (its screen
      // height is linear in it, and clear at both ends), so the kernels' spill does no harm here.
      const double fs = std::max(phiS, phiF);
      bool any = false;
      if (phiF > phiS) {
        stampAt(s.e, s.n, phiF);
        any = true;
      }
      // The kernel is flat within innerRadiusM, so a failing point whose four field samples all lie
      // inside the last stamp's flat top needs no stamp of its own.
      const double skip = r.innerRadiusM - phi.step * std::sqrt(2.0);
      const Enu* last = nullptr;
      for (const SightPoint& x : ws.line.points) {
        const double phiX = std::clamp(sampleAt(phi, x.x.e, x.x.n), 0.0, 1.0);
        if ((x.aX + phiX * (x.bX - x.aX)) - fs * ws.line.bS + x.margin <= 0) continue;
        any = true;
        if (last != nullptr && std::hypot(x.x.e - last->e, x.x.n - last->n) < skip) continue;
        stampAt(x.x.e, x.x.n, phiF);
        last = &x.x;
      }
      if (!any) continue;
      ++result.samplesRepaired;
    }
    if (!raised) break;
    for (std::size_t k = 0; k < phi.v.size(); ++k) {
      const float v = std::clamp(ws.raise[k], phi.v[k], 1.0f);
      result.raiseMax = std::max(result.raiseMax, static_cast<double>(v - phi.v[k]));
      phi.v[k] = v;
    }
  }
  return result;
}

}  // namespace clearroute::detail
