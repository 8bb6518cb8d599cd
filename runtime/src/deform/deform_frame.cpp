// The per-frame displacement surface: Takahashi et al. 2006, Sec. 6 (6.1 unprojection at equal
// depth and the multilevel B-spline fit; 6.2 the restricted area), fed by Sec. 4.4 (selection)
// and Sec. 5 (arrangement). Departures are in deform.h and landmark_selection.h.
#include <clearroute/deform.h>

#include "sight_lines.h"
#include <clearroute/drive.h>
#include <clearroute/statistics.h>

#include "deform/arrangement_input.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <map>
#include <utility>
#include <string>

namespace clearroute {
namespace {

using Clock = std::chrono::steady_clock;
double msSince(Clock::time_point t) { return std::chrono::duration<double, std::milli>(Clock::now() - t).count(); }

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// A flattening below this moves a point a few thousandths of a pixel; most of a tile lies where
// the field has decayed to that, and skipping it halves the cost of applying the field.
constexpr double kNegligiblePhi = 1e-4;

bool finite(const Enu& p) { return std::isfinite(p.e) && std::isfinite(p.n) && std::isfinite(p.u); }

// The field's lattice for a frame: a square of latticeCells cells around the car covering the
// area's radius with a cell of margin on each side, its origin snapped to the knot spacing so
// every frame's lattice lies on one world-aligned knot grid (what blendFields needs).
struct Domain {
  double x0 = 0, y0 = 0, h = 1;
  int cells = 0;
};

Domain domainFor(const DeformOptions& o, const Enu& car) {
  Domain d;
  d.cells = o.latticeCells;
  // Two cells of slack: one for the snapping, one so the area's edge is not the lattice's edge.
  d.h = 2 * o.selection.region.radiusM / (o.latticeCells - 4);
  d.x0 = (std::floor((car.e - o.selection.region.radiusM) / d.h) - 1) * d.h;
  d.y0 = (std::floor((car.n - o.selection.region.radiusM) / d.h) - 1) * d.h;
  return d;
}

// The floor's lattice: knots floor.coarsening times the main lattice's apart, its origin snapped
// to its own knot spacing (so successive frames' floors share one knot grid too), and wide enough
// to cover the main domain.
Domain floorDomainFor(const DeformOptions& o, const Enu& car) {
  const Domain main = domainFor(o, car);
  Domain d;
  d.h = main.h * o.floor.coarsening;
  d.x0 = std::floor(main.x0 / d.h) * d.h;
  d.y0 = std::floor(main.y0 / d.h) * d.h;
  const int multiple = 1 << std::clamp(o.floor.levels - 1, 0, 10);
  d.cells = (main.cells / o.floor.coarsening / multiple + 1) * multiple;
  return d;
}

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
  if (!(o.selection.routeSampleSpacingM >= 0)) e.addError("deform: selection.routeSampleSpacingM must be >= 0");
  if (o.mba.levels < 1 || o.mba.levels > 10) e.addError("deform: mba.levels must be in 1 .. 10");
  const int coarsest = 1 << std::clamp(o.mba.levels - 1, 0, 10);
  if (o.latticeCells < 8 || o.latticeCells > 1024 || o.latticeCells % coarsest != 0)
    e.addError("deform: latticeCells must be in 8 .. 1024 and divisible by 2^(mba.levels - 1)");
  if (o.exteriorEveryCells < 1) e.addError("deform: exteriorEveryCells must be >= 1");
  if (o.floor.coarsening < 1 || o.latticeCells % o.floor.coarsening != 0 ||
      (o.latticeCells / o.floor.coarsening) % (1 << std::clamp(o.floor.levels - 1, 0, 10)) != 0)
    e.addError("deform: floor.coarsening must divide latticeCells into cells divisible by 2^(floor.levels - 1)");
  if (!(o.floor.sampleSpacingM > 0) || !(o.floor.marchStepM > 0) || !(o.floor.cellM > 0))
    e.addError("deform: floor spacings must be > 0");
  if (!(o.repair.sampleSpacingM > 0) || !(o.repair.marchStepM > 0) || !(o.repair.marginPx >= 0) || !(o.repair.innerRadiusM > 0) ||
      !(o.repair.outerRadiusM > o.repair.innerRadiusM))
    e.addError("deform: repair spacing must be > 0, margin >= 0 and 0 < innerRadiusM < outerRadiusM");
  if (o.temporalM < 0 || o.temporalM > 32) e.addError("deform: temporalM must be in 0 .. 32");
  if (!(o.temporalSigmaFrames > 0)) e.addError("deform: temporalSigmaFrames must be > 0");
  if (!(o.keyframeRateHz > 0)) e.addError("deform: keyframeRateHz must be > 0");
  return e;
}

double eyeDepthM(const CameraView& c, const Enu& p) {
  const Mat4& v = c.view;
  return -(v[2] * p.e + v[6] * p.n + v[10] * p.u + v[14]);
}

Enu unprojectAtEyeDepth(const CameraView& c, double x, double y, double depthM) {
  if (!(depthM > 0) || c.width <= 0 || c.height <= 0) return {kNaN, kNaN, kNaN};
  const Mat4& m = c.projection;
  // Perspective and orthographic projections both have a last row (0, 0, m32, m33), so at a known
  // eye z the clip w is known and x, y follow from a 2 x 2 system.
  const double ze = -depthM;
  const double w = m[11] * ze + m[15];
  const double nx = 2 * x / c.width - 1, ny = 1 - 2 * y / c.height;
  const double bx = nx * w - m[8] * ze - m[12], by = ny * w - m[9] * ze - m[13];
  const double det = m[0] * m[5] - m[4] * m[1];
  if (!(std::abs(det) > 0) || std::abs(m[3]) > 0 || std::abs(m[7]) > 0) return {kNaN, kNaN, kNaN};
  const double xe = (bx * m[5] - m[4] * by) / det, ye = (m[0] * by - bx * m[1]) / det;
  // eye = R world + t with R rigid, so world = R^T (eye - t).
  const Mat4& v = c.view;
  const double d[3] = {xe - v[12], ye - v[13], ze - v[14]};
  Enu out;
  out.e = v[0] * d[0] + v[1] * d[1] + v[2] * d[2];
  out.n = v[4] * d[0] + v[5] * d[1] + v[6] * d[2];
  out.u = v[8] * d[0] + v[9] * d[1] + v[10] * d[2];
  return out;
}

Result<FrameDeformation> deformKeyframeField(const DeformOptions& o, const CameraView& camera, const Enu& car,
                                             std::span<const TileMesh* const> tiles,
                                             std::span<const std::array<double, 3>> viewDirections,
                                             const Route& route, double carDistanceM) {
  Result<FrameDeformation> result;
  DeformScratch scratch;
  FrameDeformation f;
  result.errors = deformKeyframeField(o, camera, car, tiles, viewDirections, route, carDistanceM, f, scratch);
  if (!result.errors.hasErrors()) result.value = std::move(f);
  return result;
}

ErrorList deformKeyframeField(const DeformOptions& o, const CameraView& camera, const Enu& car,
                              std::span<const TileMesh* const> tiles,
                              std::span<const std::array<double, 3>> viewDirections, const Route& route,
                              double carDistanceM, FrameDeformation& f, DeformScratch& scratch) {
  struct {
    ErrorList errors;
  } result;
  result.errors = validate(o);
  if (result.errors.hasErrors()) return result.errors;
  if (!finite(car)) {
    result.errors.addError("deform: the car position is not finite");
    return result.errors;
  }
  MbaLattice field = std::move(f.field);  // its memory is reused for this keyframe's field
  f = {};

  // 1. Selection (Sec. 4.4).
  auto t = Clock::now();
  const SelectedLandmarks sel = selectLandmarks(o.selection, camera, car, tiles, viewDirections, route, carDistanceM);
  f.selectMs = msSince(t);

  // p_i and q_i (Sec. 5.1), and the road edges between the landmarks kept (arrangement_input.h;
  // the area's weight is already 0 for points behind the eye).
  const deform::ArrangementInput arrangement = deform::arrangementInput(camera, car, sel);
  const std::vector<ArrangeLandmark>& input = arrangement.landmarks;
  const std::vector<std::uint32_t>& used = arrangement.selected;  // input index -> selection index
  const std::vector<RoadEdge>& edges = arrangement.edges;
  for (const ArrangeLandmark& a : input) (a.kind == LandmarkKind::Road ? f.roadLandmarks : f.terrainLandmarks)++;
  f.edges = static_cast<int>(edges.size());

  // 2. Arrangement (Sec. 5).
  std::vector<MbaPoint>& points = scratch.points;
  std::vector<double>& values = scratch.values;
  points.clear();
  values.clear();
  if (!input.empty()) {
    auto arranged = arrangeLandmarks(input, edges, o.arrange);
    if (!arranged.ok()) {
      result.errors.addError("deform: arrangement failed: " + arranged.errors.joinedErrors());
      return result.errors;
    }
    const ArrangeResult& a = *arranged.value;
    f.cdtMs = a.cdtMs;
    f.springsMs = a.springsMs;
    f.sideViolations = static_cast<int>(a.sideViolations);
    f.foldOvers = static_cast<int>(a.foldOvers);
    f.fallbacks = static_cast<int>(a.fallbacks);

    // 3. The flattening of each landmark, phi_i = 1 - t_i, scaled by the area weight so
    // landmarks fade in and out at the area's edge (Sec. 7.1).
    std::vector<double> pixels;
    pixels.reserve(input.size());
    for (std::size_t k = 0; k < input.size(); ++k) {
      const SelectedLandmark& l = sel.landmarks[used[k]];
      pixels.push_back(std::hypot(a.r[k].x - input[k].p.x, a.r[k].y - input[k].p.y));
      points.push_back({l.position.e, l.position.n});
      values.push_back(l.weight * (1 - a.t[k]));
    }
    f.displacementPxMedian = median(pixels);
    f.displacementPxMax = pixels.empty() ? 0 : *std::max_element(pixels.begin(), pixels.end());
  }

  // Zero displacement outside the area (Sec. 6.2), on a coarse grid at the car's height, and at
  // the car itself: the car stays where the navigation camera put it.
  t = Clock::now();
  const Domain d = domainFor(o, car);
  points.push_back({car.e, car.n});
  values.push_back(0.0);
  for (int j = 0; j <= d.cells; j += o.exteriorEveryCells)
    for (int i = 0; i <= d.cells; i += o.exteriorEveryCells) {
      const Enu g{d.x0 + i * d.h, d.y0 + j * d.h, car.u};
      if (regionWeight(o.selection.region, camera, car, g) > 0) continue;
      points.push_back({g.e, g.n});
      values.push_back(0.0);
    }
  MbaFit& fit = scratch.fit;
  fit.lattice = std::move(field);
  const ErrorList fitted = fitMba(points, values, 1, d.x0, d.y0, d.h, d.cells, d.cells, o.mba, scratch.mba, fit);
  if (fitted.hasErrors()) {
    result.errors.addError("deform: displacement fit failed: " + fitted.joinedErrors());
    return result.errors;
  }
  f.field = std::move(fit.lattice);
  f.fitMaxResidual = fit.stats.maxResidual;
  f.mbaFitMs = msSince(t);
  return result.errors;
}

void addVisibilityFloor(const DeformOptions& o, const CameraView& camera, const Enu& car, const Route& route,
                        double carDistanceM, const HeightRaster& heights, const FlatteningRange& range,
                        FrameDeformation& f, DeformScratch& scratch) {
  // Route samples, their occluders, and landmarks in their cells (deform.h, VisibilityFloorOptions).
  const auto t = Clock::now();
  MbaLattice floorLattice = std::move(f.floorField);  // its memory is reused
  f.floorField = {};
  f.floorSamples = 0;
  f.floorMax = 0;
  const VisibilityFloorOptions& fo = o.floor;
  if (fo.enabled && heights.nx >= 2 && heights.ny >= 2 && route.points.size() >= 2 &&
      route.distanceM.size() == route.points.size()) {
    deform::SightLine line;
    // Constraints merged per cellM cell: the largest phi asked in a cell, at the point that asked
    // it. A dense grid over the sight lines' box (every point raised lies in it), columns east.
    const std::array<double, 4> box = floorWalkBounds(o, camera, route, carDistanceM);
    const double c0 = std::floor(box[0] / fo.cellM), r0 = std::floor(box[1] / fo.cellM);
    const int cols = static_cast<int>(std::floor(box[2] / fo.cellM) - c0) + 1;
    const int rows = static_cast<int>(std::floor(box[3] / fo.cellM) - r0) + 1;
    std::vector<std::pair<Enu, double>>& cells = scratch.floorCells;
    cells.assign(static_cast<std::size_t>(cols) * static_cast<std::size_t>(rows), {Enu{}, -1.0});
    auto raise = [&](const Enu& p, double phi) {
      const int i = static_cast<int>(std::floor(p.e / fo.cellM) - c0), j = static_cast<int>(std::floor(p.n / fo.cellM) - r0);
      if (i < 0 || j < 0 || i >= cols || j >= rows) return;
      auto& cell = cells[static_cast<std::size_t>(i) * rows + j];  // column-major: ordered by (east, north)
      if (phi > cell.second) cell = {p, phi};
    };
    for (double dist = carDistanceM; dist <= std::min(route.lengthM, carDistanceM + fo.lookAheadM);
         dist += fo.sampleSpacingM) {
      const auto it = std::upper_bound(route.distanceM.begin(), route.distanceM.end(), dist);
      const std::size_t seg = std::min<std::size_t>(
          static_cast<std::size_t>(std::max<std::ptrdiff_t>(it - route.distanceM.begin() - 1, 0)), route.points.size() - 2);
      if (route.tunnel.size() == route.points.size() && route.tunnel[seg] != 0 && route.tunnel[seg + 1] != 0) continue;
      const Enu s = pointAtDistance(route, dist);
      const double w = regionWeight(o.selection.region, camera, car, s);
      if (w <= 0) continue;
      if (!deform::walkSightLine(fo, fo.marginPx, camera, car.u, s, heights, line)) continue;
      const double needed = deform::uniformFloor(line, range.lo, range.hi);
      if (needed <= 0) continue;
      // The whole sight line in front of s takes the floor: the walk assumed one phi along it
      // (flattening only the occluders would sink s below the rest).
      const double phi = std::min(1.0, needed * fo.headroom) * w;
      ++f.floorSamples;
      f.floorMax = std::max(f.floorMax, phi);
      raise(s, phi);
      for (const deform::SightPoint& x : line.points) raise(x.x, phi);
    }
    // The floor's own smooth field: its knots floorCoarsening times the main lattice's apart, so
    // a route sample and the terrain in front of it get nearly the same phi (the walk assumed so).
    std::vector<MbaPoint>& fp = scratch.points;
    std::vector<double>& fv = scratch.values;
    fp.clear();
    fv.clear();
    for (const auto& [p, phi] : cells)
      if (phi >= 0) {
        fp.push_back({p.e, p.n});
        fv.push_back(phi);
      }
    const Domain fd = floorDomainFor(o, car);
    fp.push_back({car.e, car.n});
    fv.push_back(0.0);
    const Domain md = domainFor(o, car);
    for (int j = 0; j <= md.cells; j += o.exteriorEveryCells * 2)
      for (int i = 0; i <= md.cells; i += o.exteriorEveryCells * 2) {
        const Enu g{md.x0 + i * md.h, md.y0 + j * md.h, car.u};
        if (regionWeight(o.selection.region, camera, car, g) > 0) continue;
        fp.push_back({g.e, g.n});
        fv.push_back(0.0);
      }
    MbaOptions mo = o.mba;
    mo.levels = std::min(o.mba.levels, fo.levels);
    scratch.fit.lattice = std::move(floorLattice);
    if (!fitMba(fp, fv, 1, fd.x0, fd.y0, fd.h, fd.cells, fd.cells, mo, scratch.mba, scratch.fit).hasErrors())
      f.floorField = std::move(scratch.fit.lattice);
    else
      floorLattice = std::move(scratch.fit.lattice);
  }
  if (f.floorField.control.empty()) {  // no floor: a zero field on the floor's lattice
    const Domain fd = floorDomainFor(o, car);
    f.floorField = std::move(floorLattice);
    f.floorField.x0 = fd.x0, f.floorField.y0 = fd.y0, f.floorField.spacing = fd.h;
    f.floorField.cellsX = fd.cells, f.floorField.cellsY = fd.cells, f.floorField.channels = 1;
    f.floorField.control.assign(static_cast<std::size_t>(fd.cells + 3) * (fd.cells + 3), 0.0);
  }
  f.floorMs = msSince(t);

}

std::array<double, 4> floorWalkBounds(const DeformOptions& o, const CameraView& camera, const Route& route,
                                      double carDistanceM) {
  std::array<double, 4> b{camera.eye[0], camera.eye[1], camera.eye[0], camera.eye[1]};
  for (std::size_t k = 0; k < route.points.size() && k < route.distanceM.size(); ++k) {
    if (route.distanceM[k] < carDistanceM - o.floor.sampleSpacingM ||
        route.distanceM[k] > carDistanceM + o.floor.lookAheadM + o.floor.sampleSpacingM)
      continue;
    b = {std::min(b[0], route.points[k].e), std::min(b[1], route.points[k].n), std::max(b[2], route.points[k].e),
         std::max(b[3], route.points[k].n)};
  }
  return b;
}

FlatteningRange flatteningRange(const DeformOptions& o, const Enu& car, std::span<const MbaLattice* const> fields,
                                std::span<const MbaLattice* const> floors, const std::array<double, 4>& bounds) {
  FlatteningRange range;
  DeformScratch scratch;
  flatteningRange(o, car, fields, floors, bounds, range, scratch);
  return range;
}

void flatteningRange(const DeformOptions& o, const Enu& car, std::span<const MbaLattice* const> fields,
                     std::span<const MbaLattice* const> floors, const std::array<double, 4>& bounds,
                     FlatteningRange& range, DeformScratch& scratch) {
  const Domain d = domainFor(o, car), fd = floorDomainFor(o, car);
  // The samples: on the grid the drawn field is sampled on (a third of a knot, from a knot), over
  // the bounds, so the range holds sample by sample and hence bilinearly between samples.
  SampledField& lo = range.lo;
  SampledField& hi = range.hi;
  lo.nx = lo.ny = hi.nx = hi.ny = 0;
  lo.v.clear();
  hi.v.clear();
  lo.step = d.h * o.sampleStepKnots;
  const double x1 = std::min(bounds[2], d.x0 + d.cells * d.h), y1 = std::min(bounds[3], d.y0 + d.cells * d.h);
  lo.x0 = d.x0 + std::floor(std::max(0.0, bounds[0] - d.x0) / lo.step) * lo.step;
  lo.y0 = d.y0 + std::floor(std::max(0.0, bounds[1] - d.y0) / lo.step) * lo.step;
  if (!(x1 > lo.x0) || !(y1 > lo.y0)) return;
  lo.nx = static_cast<int>(std::ceil((x1 - lo.x0) / lo.step)) + 1;
  lo.ny = static_cast<int>(std::ceil((y1 - lo.y0) / lo.step)) + 1;
  hi.x0 = lo.x0, hi.y0 = lo.y0, hi.step = lo.step, hi.nx = lo.nx, hi.ny = lo.ny;
  // The control-point bounds of a set of lattices on a domain, sampled on the range's grid.
  auto bound = [&](const Domain& dom, std::span<const MbaLattice* const> lattices, MbaLattice& l, MbaLattice& h,
                   SampledField& sl, SampledField& sh) {
    for (MbaLattice* x : {&l, &h}) {
      x->x0 = dom.x0, x->y0 = dom.y0, x->spacing = dom.h, x->cellsX = x->cellsY = dom.cells, x->channels = 1;
      x->control.resize(static_cast<std::size_t>(dom.cells + 3) * (dom.cells + 3));
    }
    if (boundLattices(lattices, l, h).hasErrors()) return false;
    for (SampledField* x : {&sl, &sh}) x->x0 = lo.x0, x->y0 = lo.y0, x->step = lo.step, x->nx = lo.nx, x->ny = lo.ny;
    return sampleFieldInto(l, sl, scratch.grid) && sampleFieldInto(h, sh, scratch.grid);
  };
  if (!bound(d, fields, scratch.rangeLo, scratch.rangeHi, lo, hi)) {
    lo.nx = lo.ny = hi.nx = hi.ny = 0;
    return;
  }
  // The drawn flattening is max(blended field, blended floor), clamped.
  if (!floors.empty() && bound(fd, floors, scratch.floorLo, scratch.floorHi, scratch.floorLoSamples, scratch.floorHiSamples))
    for (std::size_t k = 0; k < lo.v.size(); ++k) {
      lo.v[k] = std::max(lo.v[k], scratch.floorLoSamples.v[k]);
      hi.v[k] = std::max(hi.v[k], scratch.floorHiSamples.v[k]);
    }
  clampFlattening(lo);
  clampFlattening(hi);
}

Result<FrameDeformation> deformFrame(const DeformOptions& o, const CameraView& camera, const Enu& car,
                                     std::span<const TileMesh* const> tiles,
                                     std::span<const std::array<double, 3>> viewDirections, const Route& route,
                                     double carDistanceM, std::span<const HeightRaster* const> heights,
                                     std::span<const MbaLattice* const> neighbourFields) {
  auto result = deformKeyframeField(o, camera, car, tiles, viewDirections, route, carDistanceM);
  if (!result.ok()) return result;
  FrameDeformation& f = *result.value;
  std::vector<const MbaLattice*> fields(neighbourFields.begin(), neighbourFields.end());
  fields.push_back(&f.field);
  const auto t = Clock::now();
  const FlatteningRange range = flatteningRange(o, car, fields, {}, floorWalkBounds(o, camera, route, carDistanceM));
  const double rangeMs = msSince(t);
  DeformScratch scratch;
  addVisibilityFloor(o, camera, car, route, carDistanceM, deform::mergeHeightRasters(heights), range, f, scratch);
  f.floorMs += rangeMs;
  return result;
}

double eyeDepthFromDepth01(const CameraView& c, double depth01) {
  const Mat4& m = c.projection;
  // NDC z = (m10 ze + m14) / (m11 ze + m15), solved for the eye z.
  const double ndc = 2 * depth01 - 1;
  const double den = ndc * m[11] - m[10];
  if (!(std::abs(den) > 0)) return kNaN;
  return -(m[14] - ndc * m[15]) / den;
}

bool sampleGridOf(const MbaLattice& field, double stepM, SampledField& grid) {
  if (!(stepM > 0)) return false;
  grid.x0 = field.x0;
  grid.y0 = field.y0;
  grid.step = stepM;
  // A hair of tolerance: the domain's extent is a whole number of steps up to rounding.
  grid.nx = static_cast<int>(std::floor(field.cellsX * field.spacing / stepM + 1e-6)) + 1;
  grid.ny = static_cast<int>(std::floor(field.cellsY * field.spacing / stepM + 1e-6)) + 1;
  return true;
}

SampledField sampleField(const MbaLattice& field, double stepM) {
  SampledField grid;
  if (!sampleGridOf(field, stepM, grid)) return grid;
  return sampleFieldOn(field, grid);
}

SampledField sampleFieldOn(const MbaLattice& field, const SampledField& grid) {
  SampledField s = grid;
  MbaGridScratch scratch;
  if (!sampleFieldInto(field, s, scratch)) return {};
  return s;
}

bool sampleFieldInto(const MbaLattice& field, SampledField& grid, MbaGridScratch& scratch) {
  if (field.channels != 1 || grid.nx < 0 || grid.ny < 0) return false;
  grid.v.resize(static_cast<std::size_t>(grid.nx) * static_cast<std::size_t>(grid.ny));
  return !evaluateMbaGrid(field, {grid.x0, grid.y0, grid.step, grid.step, grid.nx, grid.ny}, grid.v, scratch).hasErrors();
}

void clampFlattening(SampledField& field) {
  for (float& v : field.v) v = std::clamp(v, 0.0f, 1.0f);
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
