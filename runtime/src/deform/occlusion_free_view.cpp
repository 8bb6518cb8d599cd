// The occlusion-free view: Takahashi et al. 2006 Sec. 4.4 to 7 run per frame as one object
// (occlusion_free_view.h). Keyframes (steps 1 to 3, deform.h deformFrame) at a fixed rate, the
// temporal blend of Sec. 7.2 over 2M + 2 of them, the visibility floor's maximum and the clamp.
#include <clearroute/drive.h>
#include <clearroute/occlusion_free_view.h>

#include "deform/deform_frame.h"
#include "deform/mba.h"
#include "deform/sight_lines.h"
#include "deform/temporal_blend.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <exception>
#include <limits>
#include <map>
#include <optional>
#include <set>
#include <utility>

namespace clearroute {

// The view's building blocks, private to runtime/src/deform/.
using detail::addVisibilityFloor;
using detail::blendFields;
using detail::clampFlattening;
using detail::DeformScratch;
using detail::deformKeyframeField;
using detail::FlatteningRange;
using detail::flatteningRange;
using detail::floorWalkBounds;
using detail::FrameDeformation;
using detail::gaussianWeights;
using detail::MbaGridScratch;
using detail::MbaLattice;
using detail::sampleFieldInto;
using detail::sampleGridOf;

namespace {

using Clock = std::chrono::steady_clock;
double msSince(Clock::time_point t) { return std::chrono::duration<double, std::milli>(Clock::now() - t).count(); }

// Height rasters for the visibility floor and the draped route: half a DEM cell, so the
// sight-line walk sees every grid post's relief.
constexpr double kHeightRasterStepM = 25;

std::uint64_t addressKey(TileAddress a) {
  return (static_cast<std::uint64_t>(static_cast<std::uint32_t>(a.x)) << 32) | static_cast<std::uint32_t>(a.y);
}

// One keyframe: its pose, its landmark field (steps 1 to 3) and, once made, its visibility floor;
// what it measured. A failed step leaves the lattice empty.
struct Keyframe {
  CameraView camera;
  Enu car;
  double distanceM = 0;
  bool hasField = false, hasFloor = false;
  MbaLattice field, floor;  // valid when hasField / hasFloor
  FrameDeformation stats;   // the measures (its lattices are moved out to field and floor)
};

// A grid index from a coordinate in grid units, clamped to 0 .. n - 1 as a double before the cast:
// a car or an eye far from the grid (3.5e306 m, found by the C API's fuzz run) gives values far
// outside int. NaN gives 0.
int gridIndex(double v, int n) { return !(v >= 0) ? 0 : !(v <= n - 1) ? n - 1 : static_cast<int>(v); }

// phi = max(phi, floor) sample by sample, the floor sampled only over the samples its non-zero
// control points reach (a cubic B-spline is exactly 0 where its 16 controls are): the floor is
// zero over most of the area in most frames, and phi is clamped to [0, 1] afterwards, so the max
// with 0 elsewhere changes nothing.
void raiseToFloor(const MbaLattice& floor, SampledField& phi, SampledField& part, MbaGridScratch& scratch) {
  const int w = floor.cellsX + 3, h = floor.cellsY + 3;
  int i0 = w, i1 = -1, j0 = h, j1 = -1;
  for (int j = 0; j < h; ++j)
    for (int i = 0; i < w; ++i)
      if (floor.control[static_cast<std::size_t>(j) * w + i] != 0) {
        i0 = std::min(i0, i), i1 = std::max(i1, i), j0 = std::min(j0, j), j1 = std::max(j1, j);
      }
  if (i1 < 0) return;
  // Control i (at u = i - 1 cells from the origin) reaches u in (i - 3, i + 1).
  const double ex0 = floor.x0 + (i0 - 3) * floor.spacing, ex1 = floor.x0 + (i1 + 1) * floor.spacing;
  const double ey0 = floor.y0 + (j0 - 3) * floor.spacing, ey1 = floor.y0 + (j1 + 1) * floor.spacing;
  const int a0 = gridIndex(std::floor((ex0 - phi.x0) / phi.step), phi.nx);
  const int a1 = gridIndex(std::ceil((ex1 - phi.x0) / phi.step), phi.nx);
  const int b0 = gridIndex(std::floor((ey0 - phi.y0) / phi.step), phi.ny);
  const int b1 = gridIndex(std::ceil((ey1 - phi.y0) / phi.step), phi.ny);
  if (a0 > a1 || b0 > b1) return;
  part.x0 = phi.x0 + a0 * phi.step, part.y0 = phi.y0 + b0 * phi.step, part.step = phi.step;
  part.nx = a1 - a0 + 1, part.ny = b1 - b0 + 1;
  if (!sampleFieldInto(floor, part, scratch)) return;
  for (int j = 0; j < part.ny; ++j) {
    float* row = phi.v.data() + static_cast<std::size_t>(j + b0) * phi.nx + a0;
    const float* f = part.v.data() + static_cast<std::size_t>(j) * part.nx;
    for (int i = 0; i < part.nx; ++i) row[i] = std::max(row[i], f[i]);
  }
}

// Narrows the sample grid `grid` (nodes only) to the deformation area's box: the part of the disc
// of the area's radius around the car that lies in front of the eye (the area is also inside the
// double-sized screen, landmark_selection.h), grown by two knots of the field. Every constraint of
// the fields and floors lies in the area, so outside it the field is only the fit's leakage, and
// the frame draws it as 0 (sampleAt is 0 outside the grid). Halves the samples of a frame. False
// when nothing is left.
bool clipToArea(const DeformOptions& o, const CameraView& camera, const Enu& car, SampledField& grid) {
  const double r = o.selection.region.radiusM;
  // The view direction in plan (eye space -z in world coordinates: minus the view matrix's third row).
  double fe = -camera.view[2], fn = -camera.view[6];
  const double len = std::hypot(fe, fn);
  double x0 = car.e - r, y0 = car.n - r, x1 = car.e + r, y1 = car.n + r;
  if (len > 1e-9) {
    fe /= len, fn /= len;
    // The half-disc in front of the eye: the circle's points in front, and where the line through
    // the eye across the view meets the circle.
    x0 = y0 = std::numeric_limits<double>::infinity();
    x1 = y1 = -std::numeric_limits<double>::infinity();
    auto add = [&](double e, double n) {
      x0 = std::min(x0, e), y0 = std::min(y0, n), x1 = std::max(x1, e), y1 = std::max(y1, n);
    };
    const double ahead = (car.e - camera.eye[0]) * fe + (car.n - camera.eye[1]) * fn;  // car in front of the eye, metres
    for (int k = 0; k < 72; ++k) {
      const double a = k * (2 * 3.14159265358979323846 / 72);
      const double e = car.e + r * std::cos(a), n = car.n + r * std::sin(a);
      if ((e - camera.eye[0]) * fe + (n - camera.eye[1]) * fn >= 0) add(e, n);
    }
    const double half = ahead < r ? std::sqrt(r * r - ahead * ahead) : 0;  // the chord through the eye
    add(car.e - ahead * fe - half * fn, car.n - ahead * fn + half * fe);
    add(car.e - ahead * fe + half * fn, car.n - ahead * fn - half * fe);
    if (!(x1 >= x0)) return false;
    // The 72 points cut corners of the circle by at most r (1 - cos 2.5 deg), under a metre.
  }
  const double pad = 2 * grid.step / o.sampleStepKnots;
  const int i0 = gridIndex(std::floor((x0 - pad - grid.x0) / grid.step), grid.nx);
  const int j0 = gridIndex(std::floor((y0 - pad - grid.y0) / grid.step), grid.ny);
  const int i1 = gridIndex(std::ceil((x1 + pad - grid.x0) / grid.step), grid.nx);
  const int j1 = gridIndex(std::ceil((y1 + pad - grid.y0) / grid.step), grid.ny);
  if (i1 - i0 < 1 || j1 - j0 < 1) return false;
  grid.x0 += i0 * grid.step;
  grid.y0 += j0 * grid.step;
  grid.nx = i1 - i0 + 1;
  grid.ny = j1 - j0 + 1;
  return true;
}

}  // namespace

struct OcclusionFreeView::State {
  OcclusionFreeViewOptions options;
  Route route;
  std::vector<std::array<double, 3>> viewDirections;
  double intervalS = 1;  // time between keyframes

  // The schedule: keyframe k is at time t0 + k * intervalS; set by the first update.
  bool started = false;
  double t0 = 0;
  int nextField = 0;               // the next keyframe whose landmark field is to be made
  int nextFloor = 0;               // the next keyframe whose floor is to be made
  std::map<int, Keyframe> keyframes;  // by index, from the oldest in a window to the newest field
  std::vector<Keyframe> spare;        // keyframes out of the window, their lattices' memory reused
  std::set<int> provisional;       // keyframes whose field was made while tiles were missing

  // Height rasters of the tiles of the last update, by tile address; with the tile they came from.
  struct Raster {
    std::shared_ptr<const TileMesh> tile;
    HeightRaster raster;
  };
  std::map<std::uint64_t, Raster> rasters;
  HeightRaster heights;  // the rasters merged, for the sight lines; remade when the tiles change

  // The last update's deformation (valid when haveDeformation), and the buffers it is made in,
  // kept from frame to frame so a steady frame allocates nothing.
  ViewDeformation deformation;
  bool haveDeformation = false;
  std::vector<double> weights;
  std::vector<const MbaLattice*> window;
  MbaLattice blendedField, blendedFloor;
  SampledField floorSampled;
  MbaGridScratch gridScratch;
  detail::RepairWorkspace repair;
  DeformScratch scratch;
  FlatteningRange range;
  std::vector<const MbaLattice*> rangeFields, rangeFloors;
  std::vector<const TileMesh*> tiles;  // the last update's, borrowed for the call
  std::vector<LocatedTile> located;  // the rasters' tiles, for draping the route
};

OcclusionFreeView::OcclusionFreeView(std::unique_ptr<State> state) : state_(std::move(state)) {}
OcclusionFreeView::~OcclusionFreeView() = default;

Result<std::unique_ptr<OcclusionFreeView>> OcclusionFreeView::create(const OcclusionFreeViewOptions& options,
                                                                     Route route,
                                                                     std::vector<std::array<double, 3>> viewDirections) {
  Result<std::unique_ptr<OcclusionFreeView>> result;
  result.errors = validate(options.deform);
  result.errors.merge(validate(options.camera));
  if (!(options.framesPerSecond > 0) || !std::isfinite(options.framesPerSecond))
    result.errors.addError("view: framesPerSecond must be finite and > 0");
  if (result.errors.hasErrors()) return result;
  auto state = std::make_unique<State>();
  state->options = options;
  const int every =
      std::max(1, static_cast<int>(std::lround(options.framesPerSecond / options.deform.keyframeRateHz)));
  state->intervalS = every / options.framesPerSecond;
  state->viewDirections = std::move(viewDirections);
  std::unique_ptr<OcclusionFreeView> view(new OcclusionFreeView(std::move(state)));
  const ErrorList e = view->setRoute(std::move(route));
  if (e.hasErrors()) {
    result.errors = e;
    return result;
  }
  result.value = std::move(view);
  return result;
}

ErrorList OcclusionFreeView::setRoute(Route route) {
  ErrorList e;
  if (route.points.size() < 2 || route.distanceM.size() != route.points.size()) {
    e.addError("view: the route needs at least two points with distances");
    return e;
  }
  State& s = *state_;
  s.route = std::move(route);
  s.started = false;
  s.nextField = 0;
  s.nextFloor = 0;
  s.keyframes.clear();
  s.provisional.clear();
  s.haveDeformation = false;
  return e;
}

const Route& OcclusionFreeView::route() const { return state_->route; }

double OcclusionFreeView::wantedRadiusM() const { return state_->options.deform.selection.region.radiusM; }

ViewUpdate OcclusionFreeView::update(const ViewFrameInput& in) {
  ViewUpdate out;
  State& s = *state_;
  try {
    const DeformOptions& o = s.options.deform;
    if (!std::isfinite(in.timeS) || !std::isfinite(in.carDistanceM) || !std::isfinite(in.speedMps) ||
        !std::isfinite(in.car.e) || !std::isfinite(in.car.n) || !std::isfinite(in.car.u)) {
      out.errors.addError("view: the frame's time, car or speed is not finite");
      s.haveDeformation = false;
      return out;
    }
    if (!s.started) {
      s.started = true;
      s.t0 = in.timeS;
    }
    const int m = o.temporalM;
    const double position = (in.timeS - s.t0) / s.intervalS;
    // Keyframe indices are ints: a frame a billion keyframe intervals from the first (years) is
    // refused like a non-finite time, before the conversion would overflow.
    if (!(std::abs(position) < 1e9)) {
      out.errors.addError("view: the frame's time is too far from the first frame's");
      s.haveDeformation = false;
      return out;
    }
    const int base = static_cast<int>(std::floor(position + 1e-9));
    const double phase = std::clamp(position - base, 0.0, std::nextafter(1.0, 0.0));

    // Height rasters of the tiles at hand, built once per tile while it stays in use; the merged
    // grid is made again only when the tiles change.
    auto t = Clock::now();
    s.tiles.clear();
    bool same = true;
    std::size_t present = 0;
    for (const auto& tile : in.tiles) {
      if (!tile) continue;
      s.tiles.push_back(tile.get());
      ++present;
      const auto it = s.rasters.find(addressKey(tile->address));
      same = same && it != s.rasters.end() && it->second.tile == tile;
    }
    if (!same || present != s.rasters.size()) {
      std::map<std::uint64_t, State::Raster> keep;
      for (const auto& tile : in.tiles) {
        if (!tile) continue;
        const std::uint64_t key = addressKey(tile->address);
        auto it = s.rasters.find(key);
        if (it != s.rasters.end() && it->second.tile == tile) keep.emplace(key, std::move(it->second));
        else keep.emplace(key, State::Raster{tile, rasterizeHeights(*tile, kHeightRasterStepM)});
      }
      s.rasters = std::move(keep);
      std::vector<const HeightRaster*> rasters;
      for (const auto& [key, r] : s.rasters) rasters.push_back(&r.raster);
      s.heights = detail::mergeHeightRasters(rasters);
    }
    const std::span<const TileMesh* const> tiles = s.tiles;
    out.timings.select += msSince(t);

    // Keyframe k's landmark field, for the car predicted along the route at the frame's speed.
    auto makeField = [&](int k) {
      auto [slot, fresh] = s.keyframes.try_emplace(k);
      Keyframe& kf = slot->second;
      if (fresh && !s.spare.empty()) {
        kf = std::move(s.spare.back());
        s.spare.pop_back();
      }
      kf.hasField = kf.hasFloor = false;
      const double when = s.t0 + k * s.intervalS;
      kf.distanceM = std::clamp(in.carDistanceM + in.speedMps * (when - in.timeS), 0.0, s.route.lengthM);
      kf.car = pointAtDistance(s.route, kf.distanceM);
      const auto camera = navigationCamera(s.options.camera, kf.car,
                                           smoothedHeading(s.route, kf.distanceM, s.options.camera.headingSmoothingM));
      if (!camera.ok()) {
        out.errors.addError("view: keyframe " + std::to_string(k) + ": " + camera.errors.joinedErrors());
        return;
      }
      kf.camera = *camera.value;
      kf.stats.field = std::move(kf.field);
      kf.stats.floorField = std::move(kf.floor);
      const ErrorList e =
          deformKeyframeField(o, kf.camera, kf.car, tiles, s.viewDirections, s.route, kf.distanceM, kf.stats, s.scratch);
      kf.field = std::move(kf.stats.field);
      kf.floor = std::move(kf.stats.floorField);
      if (e.hasErrors()) {
        out.errors.addError("view: keyframe " + std::to_string(k) + ": " + e.joinedErrors());
        return;
      }
      out.timings.select += kf.stats.selectMs;
      out.timings.cdt += kf.stats.cdtMs;
      out.timings.springs += kf.stats.springsMs;
      out.timings.mbaFit += kf.stats.mbaFitMs;
      kf.hasField = true;
    };
    // Keyframe k's visibility floor, in the worst case over every field and floor it may be blended
    // with: the frames that blend k's floor (bases k - M - 1 .. k + M) blend keyframes k - 2M - 1 ..
    // k + 2M + 1, so the fields are made that far ahead (kFieldLead) and the floors of the earlier
    // keyframes are in the range too.
    auto makeFloor = [&](int k) {
      const auto it = s.keyframes.find(k);
      if (it == s.keyframes.end() || !it->second.hasField) return;
      Keyframe& kf = it->second;
      const auto t1 = Clock::now();
      s.rangeFields.clear();
      s.rangeFloors.clear();
      for (int j = k - 2 * m - 1; j <= k + 2 * m + 1; ++j) {
        const auto f = s.keyframes.find(j);
        if (f == s.keyframes.end()) continue;
        if (f->second.hasField) s.rangeFields.push_back(&f->second.field);
        if (o.floor.wholeWindow && j < k && f->second.hasFloor) s.rangeFloors.push_back(&f->second.floor);
      }
      flatteningRange(o, kf.car, s.rangeFields, s.rangeFloors, floorWalkBounds(o, kf.camera, s.route, kf.distanceM),
                      s.range, s.scratch);
      const double rangeMs = msSince(t1);
      kf.stats.floorField = std::move(kf.floor);
      addVisibilityFloor(o, kf.camera, kf.car, s.route, kf.distanceM, s.heights, s.range, kf.stats, s.scratch);
      kf.stats.floorMs += rangeMs;
      out.timings.floor += kf.stats.floorMs;
      kf.floor = std::move(kf.stats.floorField);
      kf.hasFloor = true;
      out.newest.terrainLandmarks = kf.stats.terrainLandmarks, out.newest.roadLandmarks = kf.stats.roadLandmarks;
      out.newest.edges = kf.stats.edges;
      out.newest.displacementPxMedian = kf.stats.displacementPxMedian;
      out.newest.displacementPxMax = kf.stats.displacementPxMax;
      out.newest.sideViolations = kf.stats.sideViolations, out.newest.foldOvers = kf.stats.foldOvers;
      out.newest.fallbacks = kf.stats.fallbacks, out.newest.fitMaxResidual = kf.stats.fitMaxResidual;
      out.newest.floorSamples = kf.stats.floorSamples, out.newest.floorMax = kf.stats.floorMax;
      out.newest.floorMs = kf.stats.floorMs, out.newest.selectMs = kf.stats.selectMs, out.newest.cdtMs = kf.stats.cdtMs;
      out.newest.springsMs = kf.stats.springsMs, out.newest.mbaFitMs = kf.stats.mbaFitMs;
      out.newestKeyframe = k;
      ++out.keyframesMade;
    };
    const int floorLead = m + 1, fieldLead = o.floor.wholeWindow ? 3 * m + 2 : floorLead;
    auto pastEnd = [&](int k) { return in.carDistanceM + in.speedMps * (s.t0 + k * s.intervalS - in.timeS) > s.route.lengthM; };
    // Keyframes made while tiles were missing saw only part of the terrain (their floor misses the
    // occluders there): they are made again once every wanted tile has arrived, while still in use.
    if (in.tilesComplete && !s.provisional.empty()) {
      int firstFloor = s.nextFloor;
      for (const int k : s.provisional)
        if (k >= base - m) {
          makeField(k);
          if (k < s.nextFloor) firstFloor = std::min(firstFloor, k);
        }
      s.provisional.clear();
      for (int k = std::max(firstFloor, base - m); k < s.nextFloor; ++k) makeFloor(k);
    }
    // A frame long after the last one (a paused drive, a clock jump) needs only the keyframes of
    // its own window, as the first frame does: the ones in between would be made and dropped at
    // once (8,940 of them after a 2.5 h jump that fuzz_c_api made: 14 s and 1.3 GB).
    if (s.nextField < base - m) {
      s.nextField = base - m;
      s.nextFloor = std::max(s.nextFloor, s.nextField);
    }
    for (; s.nextField <= base + fieldLead && !pastEnd(s.nextField); ++s.nextField) {
      makeField(s.nextField);
      if (!in.tilesComplete) s.provisional.insert(s.nextField);
    }
    for (; s.nextFloor <= base + floorLead && s.nextFloor < s.nextField; ++s.nextFloor) makeFloor(s.nextFloor);
    while (!s.keyframes.empty() && s.keyframes.begin()->first < base - m) {
      if (s.spare.size() < 4) s.spare.push_back(std::move(s.keyframes.begin()->second));
      s.keyframes.erase(s.keyframes.begin());
    }

    // The keyframes' fields and floors, blended around this frame; its flattening is the larger.
    t = Clock::now();
    gaussianWeights(m, o.temporalSigmaFrames, phase, s.weights);
    auto blendWindow = [&](bool floor, MbaLattice& into) {
      s.window.clear();
      for (int k = -m; k <= m + 1; ++k) {
        const auto it = s.keyframes.find(base + k);
        const MbaLattice* f = nullptr;
        if (it != s.keyframes.end() && (floor ? it->second.hasFloor : it->second.hasField))
          f = floor ? &it->second.floor : &it->second.field;
        s.window.push_back(f);
      }
      const MbaLattice* lattice = s.window[static_cast<std::size_t>(m)];
      for (const MbaLattice* w : s.window)
        if (lattice == nullptr && w != nullptr) lattice = w;
      if (lattice == nullptr) return false;
      const ErrorList e = blendFields(*lattice, s.window, s.weights, into);
      out.errors.merge(e);
      return !e.hasErrors();
    };
    const bool haveField = blendWindow(false, s.blendedField);
    const bool haveFloor = blendWindow(true, s.blendedFloor);
    s.haveDeformation = false;
    if (haveField && sampleGridOf(s.blendedField, s.blendedField.spacing * o.sampleStepKnots, s.deformation.flattening) &&
        clipToArea(o, in.camera, in.car, s.deformation.flattening) &&
        sampleFieldInto(s.blendedField, s.deformation.flattening, s.gridScratch)) {
      SampledField& phi = s.deformation.flattening;
      if (haveFloor) raiseToFloor(s.blendedFloor, phi, s.floorSampled, s.gridScratch);
      clampFlattening(phi);
      s.deformation.camera = in.camera;
      s.deformation.planeHeightM = in.car.u;
      s.haveDeformation = true;
      out.timings.blend = msSince(t);
      // The frame's own check, in its own camera (deform.h VisibilityRepairOptions).
      t = Clock::now();
      s.located.clear();
      for (const auto& [key, r] : s.rasters) s.located.push_back({r.tile.get(), &r.raster});
      const detail::RepairResult repaired =
          detail::repairVisibility(o, s.deformation, s.route, in.carDistanceM, s.heights, s.located, s.repair);
      out.repairedSamples = repaired.samplesRepaired;
      out.repairMax = repaired.raiseMax;
      out.timings.repair = msSince(t);
    } else {
      out.timings.blend = msSince(t);
    }
    out.deformation = s.haveDeformation ? &s.deformation : nullptr;
  } catch (const std::exception& e) {
    out.errors.addError(std::string("view: internal error: ") + e.what());
    s.haveDeformation = false;
    out.deformation = nullptr;
  } catch (...) {
    out.errors.addError("view: internal error");
    s.haveDeformation = false;
    out.deformation = nullptr;
  }
  return out;
}

Enu OcclusionFreeView::deformDraped(const Enu& p) const {
  const State& s = *state_;
  if (!s.haveDeformation) return p;
  return clearroute::deformDraped(s.deformation, s.located, p);
}

std::size_t OcclusionFreeView::memoryBytes() const {
  const State& s = *state_;
  std::size_t bytes = sizeof(State);
  auto lattice = [](const MbaLattice& l) { return l.control.capacity() * sizeof(double); };
  for (const auto& [k, kf] : s.keyframes) bytes += lattice(kf.field) + lattice(kf.floor) + sizeof(Keyframe);
  for (const Keyframe& kf : s.spare) bytes += lattice(kf.field) + lattice(kf.floor) + sizeof(Keyframe);
  bytes += s.scratch.mba.work.capacity() * sizeof(double) + s.scratch.fit.lattice.control.capacity() * sizeof(double) +
           (s.scratch.rangeLo.control.capacity() + s.scratch.rangeHi.control.capacity()) * 2 * sizeof(double) +
           s.scratch.floorCells.capacity() * sizeof(std::pair<Enu, double>) +
           (s.range.lo.v.capacity() + s.range.hi.v.capacity()) * sizeof(float);
  for (const auto& [key, r] : s.rasters)
    bytes += r.raster.h.capacity() * sizeof(float) + r.raster.triangle.capacity() * sizeof(std::int32_t);
  bytes += s.heights.h.capacity() * sizeof(float);
  bytes += s.deformation.flattening.v.capacity() * sizeof(float) + s.floorSampled.v.capacity() * sizeof(float) +
           (s.blendedField.control.capacity() + s.blendedFloor.control.capacity()) * sizeof(double);
  bytes += s.repair.raise.capacity() * sizeof(float) + s.repair.line.points.capacity() * sizeof(detail::SightPoint);
  bytes += s.route.points.capacity() * sizeof(Enu) + s.route.distanceM.capacity() * sizeof(double) +
           s.route.pointIds.capacity() * sizeof(std::int64_t);
  return bytes;
}

bool boxTouchesField(const std::array<double, 12>& box, const SampledField& field) {
  const double halfE = std::abs(box[3]) + std::abs(box[6]) + std::abs(box[9]);
  const double halfN = std::abs(box[4]) + std::abs(box[7]) + std::abs(box[10]);
  return box[0] + halfE >= field.x0 && box[0] - halfE <= field.x0 + (field.nx - 1) * field.step &&
         box[1] + halfN >= field.y0 && box[1] - halfN <= field.y0 + (field.ny - 1) * field.step;
}

}  // namespace clearroute
