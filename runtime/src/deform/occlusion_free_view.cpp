// The occlusion-free view: Takahashi et al. 2006 Sec. 4.4 to 7 run per frame as one object
// (occlusion_free_view.h). Keyframes (steps 1 to 3, deform.h deformFrame) at a fixed rate, the
// temporal blend of Sec. 7.2 over 2M + 2 of them, the visibility floor's maximum and the clamp.
#include <clearroute/drive.h>
#include <clearroute/occlusion_free_view.h>

#include "sight_lines.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <exception>
#include <map>
#include <optional>
#include <set>
#include <utility>

namespace clearroute {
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
  std::optional<MbaLattice> field, floor;
  FrameDeformation stats;  // the measures (its lattices moved out to field and floor)
};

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
  std::set<int> provisional;       // keyframes whose field was made while tiles were missing

  // Height rasters of the tiles of the last update, by tile address; with the tile they came from.
  struct Raster {
    std::shared_ptr<const TileMesh> tile;
    HeightRaster raster;
  };
  std::map<std::uint64_t, Raster> rasters;
  HeightRaster heights;  // the rasters merged, for the sight lines; remade when the tiles change

  std::optional<ViewDeformation> deformation;  // the last update's
  deform::RepairWorkspace repair;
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
  s.deformation.reset();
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
      s.deformation.reset();
      return out;
    }
    if (!s.started) {
      s.started = true;
      s.t0 = in.timeS;
    }
    const int m = o.temporalM;
    const double position = (in.timeS - s.t0) / s.intervalS;
    const int base = static_cast<int>(std::floor(position + 1e-9));
    const double phase = std::clamp(position - base, 0.0, std::nextafter(1.0, 0.0));

    // Height rasters of the tiles at hand, built once per tile while it stays in use.
    auto t = Clock::now();
    std::map<std::uint64_t, State::Raster> keep;
    std::vector<const TileMesh*> tiles;
    bool changed = false;
    for (const auto& tile : in.tiles) {
      if (!tile) continue;
      tiles.push_back(tile.get());
      const std::uint64_t key = addressKey(tile->address);
      auto it = s.rasters.find(key);
      if (it != s.rasters.end() && it->second.tile == tile) {
        keep.emplace(key, std::move(it->second));
      } else {
        keep.emplace(key, State::Raster{tile, rasterizeHeights(*tile, kHeightRasterStepM)});
        changed = true;
      }
    }
    changed = changed || keep.size() != s.rasters.size();
    s.rasters = std::move(keep);
    if (changed) {
      std::vector<const HeightRaster*> rasters;
      for (const auto& [key, r] : s.rasters) rasters.push_back(&r.raster);
      s.heights = deform::mergeHeightRasters(rasters);
    }
    out.timings.select += msSince(t);

    // Keyframe k's landmark field, for the car predicted along the route at the frame's speed.
    auto makeField = [&](int k) {
      Keyframe& kf = s.keyframes[k];
      kf = {};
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
      auto d = deformKeyframeField(o, kf.camera, kf.car, tiles, s.viewDirections, s.route, kf.distanceM);
      if (!d.ok()) {
        out.errors.addError("view: keyframe " + std::to_string(k) + ": " + d.errors.joinedErrors());
        return;
      }
      out.timings.select += d.value->selectMs;
      out.timings.cdt += d.value->cdtMs;
      out.timings.springs += d.value->springsMs;
      out.timings.mbaFit += d.value->mbaFitMs;
      kf.field = std::move(d.value->field);
      kf.stats = std::move(*d.value);
    };
    // Keyframe k's visibility floor, in the worst case over every field and floor it may be blended
    // with: the frames that blend k's floor (bases k - M - 1 .. k + M) blend keyframes k - 2M - 1 ..
    // k + 2M + 1, so the fields are made that far ahead (kFieldLead) and the floors of the earlier
    // keyframes are in the range too.
    auto makeFloor = [&](int k) {
      const auto it = s.keyframes.find(k);
      if (it == s.keyframes.end() || !it->second.field) return;
      Keyframe& kf = it->second;
      const auto t1 = Clock::now();
      std::vector<const MbaLattice*> fields, floors;
      for (int j = k - 2 * m - 1; j <= k + 2 * m + 1; ++j) {
        const auto f = s.keyframes.find(j);
        if (f == s.keyframes.end()) continue;
        if (f->second.field) fields.push_back(&*f->second.field);
        if (j < k && f->second.floor) floors.push_back(&*f->second.floor);
      }
      const FlatteningRange range = flatteningRange(o, kf.car, fields, floors,
                                                    floorWalkBounds(o, kf.camera, s.route, kf.distanceM));
      const double rangeMs = msSince(t1);
      addVisibilityFloor(o, kf.camera, kf.car, s.route, kf.distanceM, s.heights, range, kf.stats);
      kf.stats.floorMs += rangeMs;
      out.timings.floor += kf.stats.floorMs;
      kf.floor = std::move(kf.stats.floorField);
      kf.stats.floorField = {};
      out.newest = kf.stats;
      out.newestKeyframe = k;
      ++out.keyframesMade;
    };
    const int fieldLead = 3 * m + 2, floorLead = m + 1;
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
    for (; s.nextField <= base + fieldLead && !pastEnd(s.nextField); ++s.nextField) {
      makeField(s.nextField);
      if (!in.tilesComplete) s.provisional.insert(s.nextField);
    }
    for (; s.nextFloor <= base + floorLead && s.nextFloor < s.nextField; ++s.nextFloor) makeFloor(s.nextFloor);
    while (!s.keyframes.empty() && s.keyframes.begin()->first < base - m) s.keyframes.erase(s.keyframes.begin());

    // The keyframes' fields and floors, blended around this frame; its flattening is the larger.
    t = Clock::now();
    const std::vector<double> weights = gaussianWeights(m, o.temporalSigmaFrames, phase);
    auto blendWindow = [&](bool floor) -> std::optional<MbaLattice> {
      std::vector<const MbaLattice*> window;
      for (int k = -m; k <= m + 1; ++k) {
        const auto it = s.keyframes.find(base + k);
        const std::optional<MbaLattice>* f =
            it == s.keyframes.end() ? nullptr : floor ? &it->second.floor : &it->second.field;
        window.push_back(f != nullptr && *f ? &**f : nullptr);
      }
      const MbaLattice* lattice = window[static_cast<std::size_t>(m)];
      for (const MbaLattice* w : window)
        if (lattice == nullptr && w != nullptr) lattice = w;
      if (lattice == nullptr) return std::nullopt;
      auto blended = blendFields(*lattice, window, weights);
      if (!blended.ok()) {
        out.errors.merge(blended.errors);
        return std::nullopt;
      }
      return std::move(*blended.value);
    };
    const auto field = blendWindow(false);
    const auto floor = blendWindow(true);
    s.deformation.reset();
    if (field) {
      SampledField phi = sampleField(*field, field->spacing * o.sampleStepKnots);
      if (floor) {
        const SampledField f = sampleFieldOn(*floor, phi);
        if (f.nx == phi.nx && f.ny == phi.ny)
          for (std::size_t k = 0; k < phi.v.size(); ++k) phi.v[k] = std::max(phi.v[k], f.v[k]);
      }
      clampFlattening(phi);
      out.timings.blend = msSince(t);
      s.deformation = ViewDeformation{in.camera, in.car.u, std::move(phi)};
      // The frame's own check, in its own camera (deform.h VisibilityRepairOptions).
      t = Clock::now();
      s.located.clear();
      for (const auto& [key, r] : s.rasters) s.located.push_back({r.tile.get(), &r.raster});
      const deform::RepairResult repaired = deform::repairVisibility(o, *s.deformation, s.route, in.carDistanceM,
                                                                     s.heights, s.located, s.repair);
      out.repairedSamples = repaired.samplesRepaired;
      out.repairMax = repaired.raiseMax;
      out.timings.repair = msSince(t);
    } else {
      out.timings.blend = msSince(t);
    }
    out.deformation = s.deformation ? &*s.deformation : nullptr;
  } catch (const std::exception& e) {
    out.errors.addError(std::string("view: internal error: ") + e.what());
    s.deformation.reset();
    out.deformation = nullptr;
  } catch (...) {
    out.errors.addError("view: internal error");
    s.deformation.reset();
    out.deformation = nullptr;
  }
  return out;
}

Enu OcclusionFreeView::deformDraped(const Enu& p) const {
  const State& s = *state_;
  if (!s.deformation) return p;
  return clearroute::deformDraped(*s.deformation, s.located, p);
}

std::size_t OcclusionFreeView::memoryBytes() const {
  const State& s = *state_;
  std::size_t bytes = sizeof(State);
  auto lattice = [](const std::optional<MbaLattice>& l) { return l ? l->control.capacity() * sizeof(double) : 0; };
  for (const auto& [k, kf] : s.keyframes) bytes += lattice(kf.field) + lattice(kf.floor) + sizeof(Keyframe);
  for (const auto& [key, r] : s.rasters)
    bytes += r.raster.h.capacity() * sizeof(float) + r.raster.triangle.capacity() * sizeof(std::int32_t);
  bytes += s.heights.h.capacity() * sizeof(float);
  if (s.deformation) bytes += s.deformation->flattening.v.capacity() * sizeof(float);
  bytes += s.repair.raise.capacity() * sizeof(float) + s.repair.line.points.capacity() * sizeof(deform::SightPoint);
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
