// clearroute deform (private): what a frame hands the landmark arrangement (Takahashi et al. 2006,
// Sec. 5.1) and what the arrangement triangulates (Sec. 5.2), in one place, so that deformFrame,
// arrangeLandmarks and the tests that compare triangulations on real keyframes use the same
// conversion.
//
// Frames: landmarks in the tileset ENU frame (metres, z up) in; screen pixels (x right, y down)
// out, through the frame's camera.
// Thread-safety: pure functions; any number of threads may call them.
// Private to runtime/src/deform (not installed); exported from the library only so the tests can
// call it when the runtime is built as shared libraries.
#pragma once

#include <clearroute/deform_export.h>

#include "deform/cdt.h"

#include "deform/arrange_landmarks.h"
#include <clearroute/projection.h>
#include "deform/select_landmarks.h"

#include <cstdint>
#include <span>
#include <vector>

namespace clearroute::detail {

/// The arrangement's input for one frame.
struct ArrangementInput {
  std::vector<ArrangeLandmark> landmarks;  ///< p and q in screen pixels, the kind
  std::vector<std::uint32_t> selected;     ///< per landmark, its index in SelectedLandmarks::landmarks
  std::vector<RoadEdge> edges;             ///< the selection's edges between kept landmarks, as landmark indices
};

/// p_i (the perspective projection of the landmark) and q_i (the projection of the landmark
/// dropped onto the horizontal plane at the car's height, car.u), Sec. 5.1. A landmark whose p
/// or q is behind the eye cannot be arranged; it is dropped with its edges.
CLEARROUTE_DEFORM_EXPORT ArrangementInput arrangementInput(const CameraView& camera, const Enu& car, const SelectedLandmarks& selection);

/// The points arrangeLandmarks triangulates: each landmark's q (its constraints are the road edges
/// as given).
CLEARROUTE_DEFORM_EXPORT std::vector<CdtPoint> arrangementCdtPoints(std::span<const ArrangeLandmark> landmarks);

}  // namespace clearroute::detail
