// clearroute runtime, private to src/deform: steps 1 to 3 of one (key)frame of the occlusion-free
// deformation (Takahashi et al. 2006, Sec. 4.4 to 6, with deform.h's departures) and the
// sampling and range of its fields, for the view object (occlusion_free_view.h) and the tests.
//
// Frames and units: world = the tileset ENU frame, metres, z up; phi is dimensionless, over the
// ORIGINAL horizontal position (e, n). Screen = pixels, x right, y down (projection.h).
// Thread-safety: pure functions (the scratch-taking overloads write only their arguments).
// Private to runtime/src/deform (not installed); exported from the library only so the tests can
// call it when the runtime is built as shared libraries.
#pragma once

#include <clearroute/deform_export.h>
#include <clearroute/deform.h>
#include <clearroute/projection.h>
#include <clearroute/result.h>
#include <clearroute/route.h>
#include <clearroute/tile.h>

#include "deform/mba.h"

#include <array>
#include <span>
#include <utility>
#include <vector>

namespace clearroute::detail {

/// One frame's deformation (its two lattices) and what it measured.
struct FrameDeformation : KeyframeMeasures {
  /// The flattening phi = 1 - t over original horizontal ENU positions (metres); 1 channel.
  /// 0: the perspective position, 1: the position on the car's horizontal plane.
  MbaLattice field;
  /// The visibility floor of phi (VisibilityFloorOptions), on a coarser lattice over the same
  /// domain; empty (no control points) when no route sample needed one. The frame's flattening is
  /// max(field, floorField).
  MbaLattice floorField;
};

/// Steps 1 to 3 for one frame: the camera, the car (ENU metres, at carDistanceM along the route)
/// and the tiles around it. With no landmarks the field is zero. Errors: invalid options, a
/// non-finite car.
/// `heights`: rasters of the tiles around (rasterizeHeights) for the visibility floor; empty: no floor.
/// `neighbourFields`: the landmark fields (FrameDeformation::field) of the keyframes already made
/// that this one will be blended with; the floor then holds for any blend of them (see floorFor).
CLEARROUTE_DEFORM_EXPORT Result<FrameDeformation> deformFrame(const DeformOptions& options, const CameraView& camera, const Enu& car,
                                     std::span<const TileMesh* const> tiles,
                                     std::span<const std::array<double, 3>> viewDirections, const Route& route,
                                     double carDistanceM, std::span<const HeightRaster* const> heights = {},
                                     std::span<const MbaLattice* const> neighbourFields = {});

/// Samples a 1-channel field over its whole domain, stepM apart (> 0). Empty for a malformed lattice.
CLEARROUTE_DEFORM_EXPORT SampledField sampleField(const MbaLattice& field, double stepM);
/// The nodes sampleField samples on (x0, y0, step, nx, ny of `grid`; its values untouched).
/// False for stepM <= 0.
CLEARROUTE_DEFORM_EXPORT bool sampleGridOf(const MbaLattice& field, double stepM, SampledField& grid);

/// Samples a 1-channel field at the nodes of `grid` (its values are ignored), so two fields can be
/// combined sample by sample. Empty for a malformed lattice.
CLEARROUTE_DEFORM_EXPORT SampledField sampleFieldOn(const MbaLattice& field, const SampledField& grid);
/// sampleFieldOn in place: `grid` gives the nodes (x0, y0, step, nx, ny) and receives the values
/// (its memory reused). False for a malformed lattice.
CLEARROUTE_DEFORM_EXPORT bool sampleFieldInto(const MbaLattice& field, SampledField& grid, MbaGridScratch& scratch);

/// Clamps a flattening to [0, 1] before it is applied. Where we depart from the paper: its t may
/// reach 1 + delta (phi = -delta), which exaggerates the relief beyond the perspective view and
/// can only add occlusion (on Andorra route 4 it hid a stretch the perspective view showed), and
/// phi > 1 would push terrain below the car's plane. The arrangement and its metrics keep the
/// paper's range; only the drawn terrain is clamped.
CLEARROUTE_DEFORM_EXPORT void clampFlattening(SampledField& field);

/// Scratch memory of a keyframe's steps (deformKeyframeField, addVisibilityFloor), kept by a caller
/// that makes keyframes continually so a steady one allocates no large buffers (glibc returns
/// freed memory above its trim threshold to the system, and the next keyframe page-faults it in).
struct DeformScratch {
  MbaWorkspace mba;
  MbaFit fit;
  std::vector<MbaPoint> points;
  std::vector<double> values;
  std::vector<std::pair<Enu, double>> floorCells;
  MbaLattice rangeLo, rangeHi, floorLo, floorHi;
  SampledField floorLoSamples, floorHiSamples;
  MbaGridScratch grid;
};

/// Steps 1 to 3 without the visibility floor: the keyframe's landmark field (FrameDeformation::field
/// and its measures; floorField stays empty). Errors as deformFrame.
CLEARROUTE_DEFORM_EXPORT Result<FrameDeformation> deformKeyframeField(const DeformOptions& options, const CameraView& camera, const Enu& car,
                                             std::span<const TileMesh* const> tiles,
                                             std::span<const std::array<double, 3>> viewDirections,
                                             const Route& route, double carDistanceM);
/// The same into `f` (f.field's memory reused; the rest of f is overwritten), with the caller's scratch.
CLEARROUTE_DEFORM_EXPORT ErrorList deformKeyframeField(const DeformOptions& options, const CameraView& camera, const Enu& car,
                              std::span<const TileMesh* const> tiles,
                              std::span<const std::array<double, 3>> viewDirections, const Route& route,
                              double carDistanceM, FrameDeformation& f, DeformScratch& scratch);

/// The least and the greatest flattening any frame may draw at each point, for the floor's
/// worst case: the frames a keyframe's floor is blended into draw max(blend of landmark fields,
/// blend of floors), clamped, and every blend with non-negative weights lies between the
/// control-point-wise bounds of the lattices blended (mba.h boundLattices). Sampled on the grid
/// the drawn field is sampled on (DeformOptions::sampleStepKnots), so the bounds hold at every
/// point between samples too. Empty outside the bounds it was made for.
struct FlatteningRange {
  SampledField lo, hi;
};

/// The plan box (ENU metres: west, south, east, north) of the eye and the route from the car to
/// the floor's look-ahead: where the floor's sight lines run.
CLEARROUTE_DEFORM_EXPORT std::array<double, 4> floorWalkBounds(const DeformOptions& options, const CameraView& camera, const Route& route,
                                      double carDistanceM);

/// The range over the landmark fields and floors (null entries skipped) of the keyframes whose
/// blends a keyframe for the car at `car` takes part in, sampled over `bounds` (floorWalkBounds).
CLEARROUTE_DEFORM_EXPORT FlatteningRange flatteningRange(const DeformOptions& options, const Enu& car, std::span<const MbaLattice* const> fields,
                                std::span<const MbaLattice* const> floors, const std::array<double, 4>& bounds);
/// The same into `range` (its memory reused), with the caller's scratch.
CLEARROUTE_DEFORM_EXPORT void flatteningRange(const DeformOptions& options, const Enu& car, std::span<const MbaLattice* const> fields,
                     std::span<const MbaLattice* const> floors, const std::array<double, 4>& bounds,
                     FlatteningRange& range, DeformScratch& scratch);


/// The visibility floor of a keyframe (VisibilityFloorOptions): fills f.floorField, floorSamples,
/// floorMax and floorMs. `range` bounds the flattening the floor's frames draw (it must include the
/// keyframe's own field); `heights` is the terrain around, the tiles' rasters merged into one grid
/// (empty: no floor, a zero field on the floor's lattice).
CLEARROUTE_DEFORM_EXPORT void addVisibilityFloor(const DeformOptions& options, const CameraView& camera, const Enu& car, const Route& route,
                        double carDistanceM, const HeightRaster& heights, const FlatteningRange& range,
                        FrameDeformation& f, DeformScratch& scratch);

}  // namespace clearroute::detail
