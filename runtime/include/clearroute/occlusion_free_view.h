// clearroute runtime: the occlusion-free view (Takahashi et al. 2006) as one object a head unit
// embeds. Each frame it takes the camera, the car's place on the route and the tiles at hand, and
// returns the frame's deformation: a flattening field the caller applies to vertex positions on
// the CPU (deformPositions) or uploads as a float texture for a vertex shader.
//
// What it owns, and does every frame (update):
//   - the keyframe schedule: steps 1 to 3 of deform.h (select, arrange, fit, and the visibility
//     floor) run on keyframes at DeformOptions::keyframeRateHz, up to M + 1 keyframes ahead of the
//     car, their cameras predicted along the route at the car's speed (Sec. 7.2 blends future
//     frames, which the known route allows);
//   - the landmark fields and floors of the 2M + 2 keyframes of the blend window;
//   - provisional keyframes: one made while tiles were missing is made again once they are all
//     there, while it is still in the window;
//   - time jumps: a frame past the window of the last one (a paused drive) starts the schedule
//     again at its own window, as the first frame does, instead of making the keyframes between;
//   - the height rasters of the tiles in use (for the floor and for draping the route);
//   - the blend (gaussianWeights), the floor maximum and the clamp to [0, 1];
//   - the frame's visibility repair in its own camera (deform.h VisibilityRepairOptions).
// The design and its measurements: docs/design/occlusion-free.md.
//
// Frames and units: world = the tileset ENU frame (geodesy.h), metres, z up; distances along the
// route are Route::distanceM (metres); times are the caller's clock in seconds (monotonic; only
// differences matter); screen = pixels, x right, y down (projection.h).
//
// The field (ViewDeformation::flattening, a SampledField, deform.h) as a float texture: nx x ny
// float32 values, row-major, row 0 the southernmost (n = y0), column 0 the westernmost (e = x0);
// texel (i, j) = v[j * nx + i] is phi at ENU (x0 + i * step, y0 + j * step) metres, over ORIGINAL
// horizontal positions; bilinear between texel centres, 0 outside the grid, values in [0, 1]. It
// belongs to ViewDeformation::camera and to the plane at ViewDeformation::planeHeightM (ENU
// metres); deformPoint (deform.h) is the reference of how it is applied.
//
// Errors: update() never throws and never fails the caller's frame: bad tiles, a failed keyframe,
// a non-finite frame, a time a billion keyframe intervals from the first frame's, or an internal
// error come back in ViewUpdate::errors, and the view carries on (the frame is then
// drawn with the keyframes it has, or undeformed when it has none).
// Thread-safety: one object per view; its member functions must not be called concurrently.
// Different objects are independent.
#pragma once

#include <clearroute/deform_export.h>
#include <clearroute/camera.h>
#include <clearroute/deform.h>
#include <clearroute/result.h>
#include <clearroute/route.h>
#include <clearroute/tile.h>

#include <array>
#include <cstddef>
#include <memory>
#include <span>
#include <vector>

namespace clearroute {

struct OcclusionFreeViewOptions {
  DeformOptions deform;      ///< the method's options (deform.h), defaults from the paper and our measurements
  NavCameraOptions camera;   ///< the navigation camera, for the cameras of keyframes ahead of the car
  /// The display's nominal frame rate, Hz (> 0). Keyframes are every max(1, round(fps / keyframeRateHz))
  /// frames' worth of time apart, so a drive at or below the keyframe rate deforms every frame.
  double framesPerSecond = 10;
};

/// What the view needs each frame.
struct ViewFrameInput {
  double timeS = 0;         ///< the frame's time, seconds (caller's monotonic clock)
  double carDistanceM = 0;  ///< the car along the route, metres (Route::distanceM)
  double speedMps = 0;      ///< the car's speed, metres per second (>= 0), to place keyframes ahead
  CameraView camera;        ///< this frame's camera (tileset ENU)
  Enu car;                  ///< the car as drawn, ENU metres (the plane of q is at its height)
  /// The decoded tiles available now: those drawn and those within the deformation radius of the
  /// car (wantedTiles). Borrowed for the call; the view keeps only their height rasters.
  std::span<const std::shared_ptr<const TileMesh>> tiles;
  /// False when some wanted tiles are still missing: keyframes made now are made again later.
  bool tilesComplete = true;
};

/// Stage timings of one update, wall milliseconds.
struct ViewTimings {
  double select = 0;  ///< landmark selection of the keyframes made (and the height rasters)
  double cdt = 0, springs = 0, mbaFit = 0, floor = 0;  ///< the keyframes' steps 2 and 3
  double blend = 0;   ///< the temporal blend, the floor maximum and the clamp
  double repair = 0;  ///< the frame's visibility repair (deform.h VisibilityRepairOptions)
  [[nodiscard]] double keyframes() const { return select + cdt + springs + mbaFit + floor; }
  [[nodiscard]] double total() const { return keyframes() + blend + repair; }
};

/// What one update made.
struct ViewUpdate {
  /// The frame's deformation, valid until the next update() or setRoute(); null while no keyframe
  /// has a field yet (draw the frame undeformed).
  const ViewDeformation* deformation = nullptr;
  int keyframesMade = 0;     ///< keyframes deformed in this update (new and remade)
  /// The newest keyframe made in this update (when keyframesMade > 0): its index, and what its
  /// arrangement measured (deform.h KeyframeMeasures: landmarks, displacement, side violations,
  /// fold-overs, fallbacks, the fit's residual and the floor).
  int newestKeyframe = -1;
  KeyframeMeasures newest;
  int repairedSamples = 0;   ///< route samples whose terrain in front the frame's repair raised
  double repairMax = 0;      ///< the largest raise of the flattening by the repair
  ViewTimings timings;
  ErrorList errors;          ///< what went wrong this frame; the view carries on
};

class CLEARROUTE_DEFORM_EXPORT OcclusionFreeView {
 public:
  /// A view over `route` (tileset ENU) with the tileset's view directions (TilesetInfo::viewDirections,
  /// for the silhouette filter; may be empty). Errors: invalid options, a route with fewer than two
  /// points or without distances.
  static Result<std::unique_ptr<OcclusionFreeView>> create(const OcclusionFreeViewOptions& options, Route route,
                                                           std::vector<std::array<double, 3>> viewDirections);
  ~OcclusionFreeView();
  OcclusionFreeView(const OcclusionFreeView&) = delete;
  OcclusionFreeView& operator=(const OcclusionFreeView&) = delete;

  /// Replaces the route (a new route from the head unit's router); forgets every keyframe.
  ErrorList setRoute(Route route);
  [[nodiscard]] const Route& route() const;

  /// The frame's deformation (see ViewUpdate). Never throws.
  ViewUpdate update(const ViewFrameInput& input);

  /// Radius around the car (metres, horizontal) whose tiles the view wants in ViewFrameInput::tiles
  /// besides the drawn ones: the deformation area's (SelectionOptions::region.radiusM).
  [[nodiscard]] double wantedRadiusM() const;

  /// The last update's deformation applied to a point draped on the terrain (a route or road
  /// point): deformDraped (deform.h) over the height rasters of the last update's tiles. The point
  /// itself when there is no deformation.
  [[nodiscard]] Enu deformDraped(const Enu& p) const;

  /// The view's own memory: keyframe fields, floors, height rasters, the blended field and the
  /// workspaces (bytes, capacities counted).
  [[nodiscard]] std::size_t memoryBytes() const;

 private:
  struct State;
  explicit OcclusionFreeView(std::unique_ptr<State> state);
  std::unique_ptr<State> state_;
};

/// Whether an oriented box (3D Tiles layout: centre, then three half-axes; ENU metres, as
/// TilesetTile::box) overlaps a sampled field's domain in plan: tiles outside it are drawn as they
/// are. Pure.
CLEARROUTE_DEFORM_EXPORT bool boxTouchesField(const std::array<double, 12>& box, const SampledField& field);

}  // namespace clearroute
