// clearroute runtime: the car's wedge, the one shape both renderers draw for the car (render.h's
// drawCar and the GL renderer, gl_renderer.h).
//
// Frames: ENU metres (tileset frame, z up); heading in radians from east towards north.
// Thread-safety: a pure function.
#pragma once

#include <clearroute/render_export.h>
#include <clearroute/geodesy.h>
#include <clearroute/render.h>

#include <array>

namespace clearroute {

/// The three corners of the car's wedge (render.h: kCarLengthM long, kCarWidthM wide, pointing
/// along headingRad) in the horizontal plane at position.u, its centroid at `position`: the tip
/// 2/3 of the length ahead, the back corners 1/3 behind and half the width to either side.
CLEARROUTE_RENDER_EXPORT std::array<Enu, 3> carWedgeCorners(const Enu& position, double headingRad);

}  // namespace clearroute
