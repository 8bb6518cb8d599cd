// clearroute deform (private): sight lines from the eye to route samples over the terrain, the walk
// behind the visibility floor of a keyframe (deform.h, VisibilityFloorOptions) and the visibility
// repair of a displayed frame (occlusion_free_view.h).
//
// In the vertical plane through the eye and a route sample s, every terrain point's perspective
// position p and its position q on the car's horizontal plane lie on one screen line (the image of
// the vertical through s), so "the terrain in front of s ends below s on the screen" is a linear
// condition in each point's flattening phi (Takahashi et al. 2006, Sec. 5.1 defines p and q).
//
// Frames and units: world = the tileset ENU frame, metres, z up; screen = pixels, y down.
// Thread-safety: pure functions over their arguments; a workspace must not be shared by threads.
// Private to runtime/src/deform (not installed); exported from the library only so the tests can
// call it when the runtime is built as shared libraries.
#pragma once

#include <clearroute/deform_export.h>
#include <clearroute/projection.h>
#include <clearroute/deform.h>
#include <clearroute/route.h>

#include <array>
#include <optional>
#include <span>
#include <vector>

namespace clearroute::detail {

/// The route's point `distanceM` metres along it (clamped to the route), or nothing when it lies
/// in a tunnel (both ends of its segment flagged): the samples of the route ahead that the floor
/// and the repair walk sight lines to. Pure.
CLEARROUTE_DEFORM_EXPORT std::optional<Enu> routeSampleOutsideTunnel(const Route& route, double distanceM);

/// How many route samples a walk ahead of the car takes: those at carDistanceM + k * spacingM
/// (k = 0, 1, ...) up to lookAheadM ahead and the route's end, at most kMaxWalkSteps + 1. Callers
/// compute each distance from k, never by summing: a spacing added to 1e17 m is 1e17 m again.
CLEARROUTE_DEFORM_EXPORT int routeSamplesAhead(const Route& route, double carDistanceM, double lookAheadM, double spacingM);

/// Height rasters of several tiles (rasterizeHeights, all with the same step and origins on one
/// grid of that step) merged into one over their union; NaN where none has terrain. Rasters on
/// another grid are skipped.
CLEARROUTE_DEFORM_EXPORT HeightRaster mergeHeightRasters(std::span<const HeightRaster* const> rasters);

/// One terrain point of a sight line in front of the sample: where it is and its screen positions
/// along the plane's screen line (pixels up the screen from the sample's perspective position):
/// aX at phi = 0, bX on the car's plane (phi = 1).
struct SightPoint {
  Enu x;
  double aX = 0, bX = 0;
  double margin = 0;  ///< pixels it must end below the sample (<= the option, <= half the gap at phi = 1)
};

/// A sample's sight line: its points (those that could hide it) and the sample's own positions.
struct SightLine {
  Enu s;
  double bS = 0;  ///< the sample's position on the car's plane, pixels up the screen line (aS = 0)
  std::array<double, 2> ps{}, up{};  ///< the sample's perspective screen point and the line's unit direction up
  std::vector<SightPoint> points;
  /// A screen point's position along the line, pixels up from the sample's perspective position.
  [[nodiscard]] double alongOf(double x, double y) const { return (x - ps[0]) * up[0] + (y - ps[1]) * up[1]; }
};

/// Walks the terrain from the eye to the route sample s (VisibilityFloorOptions: coarse steps,
/// fine ones over the last fineRunM, terrain within depthToleranceM of s in depth skipped) and
/// fills `line`. False when s cannot be tested (behind the eye, degenerate screen line).
CLEARROUTE_DEFORM_EXPORT bool walkSightLine(const VisibilityFloorOptions& options, double marginPx, const CameraView& camera, double planeU,
                   const Enu& s, const HeightRaster& heights, SightLine& line);

/// The least uniform flattening phiF of the whole line (sample and terrain in front) that shows the
/// sample when the sample is drawn at max(phiS, phiF) and each point X at max(phiX, phiF), with
/// phiS from `hi` (or sampleFlattening when it is >= 0) and phiX from `lo` (the worst case of a
/// range; pass one field twice for an exact field). 0 when nothing hides it.
CLEARROUTE_DEFORM_EXPORT double uniformFloor(const SightLine& line, const SampledField& lo, const SampledField& hi,
                    double sampleFlattening = -1);

/// Scratch memory of repairVisibility, kept by its caller so a steady frame allocates nothing.
struct RepairWorkspace {
  SightLine line;
  std::vector<float> raise;  // per sample of the field: the flattening it is raised to (or below)
};

/// What repairVisibility did.
struct RepairResult {
  int samplesChecked = 0;
  int samplesRepaired = 0;  ///< samples whose terrain in front needed raising (both passes)
  double raiseMax = 0;      ///< the largest raise of the flattening anywhere
};

/// The displayed frame's visibility repair (deform.h VisibilityRepairOptions): with the frame's
/// deformation exactly as it will be drawn (the route draped on the deformed mesh, deformDraped
/// over `tiles`), every route sample ahead whose terrain in front would end less than the margin
/// below it gets that terrain's flattening raised, by the least amount that shows it, spread by a
/// flat-topped smooth kernel; frame.flattening is changed in place (and stays in [0, 1]). A second
/// pass catches samples the first pass's raises hid.
CLEARROUTE_DEFORM_EXPORT RepairResult repairVisibility(const DeformOptions& options, ViewDeformation& frame, const Route& route,
                              double carDistanceM, const HeightRaster& heights, std::span<const LocatedTile> tiles,
                              RepairWorkspace& workspace);

}  // namespace clearroute::detail
