// One keyframe's displacement surface: Takahashi et al. 2006, Sec. 6 (6.1 unprojection at equal
// depth and the multilevel B-spline fit; 6.2 the restricted area), fed by Sec. 4.4 (selection)
// and Sec. 5 (arrangement); the visibility floor and the flattening range (deform_frame.h).
// Departures are in deform.h and select_landmarks.h.
#include "deform/deform_frame.h"

#include <clearroute/drive.h>
#include <clearroute/statistics.h>

#include "deform/arrange_landmarks.h"
#include "deform/arrangement_input.h"
#include "deform/select_landmarks.h"
#include "deform/sight_lines.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <string>
#include <utility>

namespace clearroute::detail {
namespace {

// The most floor cells one keyframe's sight lines may cover: 4,096 x 4,096, 164 km square at the
// default 40 m (the look-ahead and the eye span a few kilometres).
constexpr double kMaxFloorCells = 1 << 24;

using Clock = std::chrono::steady_clock;
double msSince(Clock::time_point t) { return std::chrono::duration<double, std::milli>(Clock::now() - t).count(); }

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
  const ArrangementInput arrangement = arrangementInput(camera, car, sel);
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
    SightLine line;
    // Constraints merged per cellM cell: the largest phi asked in a cell, at the point that asked
    // it. A dense grid over the sight lines' box (every point raised lies in it), columns east.
    const std::array<double, 4> box = floorWalkBounds(o, camera, route, carDistanceM);
    const double c0 = std::floor(box[0] / fo.cellM), r0 = std::floor(box[1] / fo.cellM);
    // Counted as doubles before the casts: an eye 1e12 m from the route (a camera distance the
    // options allow) would overflow int and ask for 1e20 cells. Such a box gets no floor.
    const double colsD = std::floor(box[2] / fo.cellM) - c0 + 1, rowsD = std::floor(box[3] / fo.cellM) - r0 + 1;
    const bool boxOk = colsD * rowsD <= kMaxFloorCells;
    const int cols = boxOk ? static_cast<int>(colsD) : 0;
    const int rows = boxOk ? static_cast<int>(rowsD) : 0;
    std::vector<std::pair<Enu, double>>& cells = scratch.floorCells;
    cells.assign(static_cast<std::size_t>(cols) * static_cast<std::size_t>(rows), {Enu{}, -1.0});
    auto raise = [&](const Enu& p, double phi) {
      const int i = static_cast<int>(std::floor(p.e / fo.cellM) - c0), j = static_cast<int>(std::floor(p.n / fo.cellM) - r0);
      if (i < 0 || j < 0 || i >= cols || j >= rows) return;
      auto& cell = cells[static_cast<std::size_t>(i) * rows + j];  // column-major: ordered by (east, north)
      if (phi > cell.second) cell = {p, phi};
    };
    const int samples = boxOk ? routeSamplesAhead(route, carDistanceM, fo.lookAheadM, fo.sampleSpacingM) : 0;
    for (int k = 0; k < samples; ++k) {
      const double dist = carDistanceM + k * fo.sampleSpacingM;
      const std::optional<Enu> sample = routeSampleOutsideTunnel(route, dist);
      if (!sample) continue;
      const Enu s = *sample;
      const double w = regionWeight(o.selection.region, camera, car, s);
      if (w <= 0) continue;
      if (!walkSightLine(fo, fo.marginPx, camera, car.u, s, heights, line)) continue;
      const double needed = uniformFloor(line, range.lo, range.hi);
      if (needed <= 0) continue;
      // The whole sight line in front of s takes the floor: the walk assumed one phi along it
      // (flattening only the occluders would sink s below the rest).
      const double phi = std::min(1.0, needed * fo.headroom) * w;
      ++f.floorSamples;
      f.floorMax = std::max(f.floorMax, phi);
      raise(s, phi);
      for (const SightPoint& x : line.points) raise(x.x, phi);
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
  addVisibilityFloor(o, camera, car, route, carDistanceM, mergeHeightRasters(heights), range, f, scratch);
  f.floorMs += rangeMs;
  return result;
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

}  // namespace clearroute::detail
