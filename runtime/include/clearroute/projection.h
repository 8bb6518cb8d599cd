// clearroute runtime: camera matrices and projection, the ground floor every view builds on (the
// navigation camera, camera.h; the renderers, render.h and gl_renderer.h; the deformation, deform.h).
//
// Conventions (OpenGL):
//   Mat4      4x4 matrix, column-major: element (row r, column c) is m[c * 4 + r].
//   world     the tileset ENU frame (metres, z up; geodesy.h).
//   eye       the camera frame (metres): the camera at the origin, looking down -z, y up, x right.
//   clip/NDC  projection * eye; NDC = clip.xyz / clip.w, each in [-1, 1] inside the frustum
//             (z = -1 on the near plane, +1 on the far plane).
//   screen    pixels: x right from the left edge, y DOWN from the top edge, both continuous, so
//             pixel (i, j) covers [i, i+1) x [j, j+1) and its centre is (i + 0.5, j + 0.5).
//   depth01   a depth-buffer value: NDC z mapped to [0, 1] (render.h's FrameBuffers::depth).
//
// Thread-safety: plain value types and pure functions; any number of threads may call them.
#pragma once

#include <clearroute/core_export.h>
#include <clearroute/geodesy.h>

#include <array>
#include <optional>

namespace clearroute {

/// 4x4 matrix, column-major (OpenGL): element (row r, column c) is m[c * 4 + r].
using Mat4 = std::array<double, 16>;

/// A camera: what a renderer needs to draw one frame.
struct CameraView {
  Mat4 view{};                   ///< world (tileset ENU, metres) -> eye (metres, looks down -z, y up)
  Mat4 projection{};             ///< eye -> clip (OpenGL, NDC z in [-1, 1])
  std::array<double, 3> eye{};   ///< camera position, tileset ENU metres
  int width = 640;               ///< viewport, pixels (the paper's 640x480, Sec. 8.3)
  int height = 480;              ///< viewport, pixels
  double fovyDeg = 45;           ///< vertical field of view, degrees (full angle)
};

/// The view matrix of a camera at `eye` looking at `target` with `up` showing up on screen
/// (gluLookAt): world -> eye. All in world metres (ENU). Always a valid rigid transform: when
/// `up` is (nearly) parallel to the view direction, north and then east are used as up instead;
/// eye == target gives the identity rotation translated to the eye; non-finite input gives the
/// identity.
CLEARROUTE_CORE_EXPORT Mat4 lookAt(const std::array<double, 3>& eye, const std::array<double, 3>& target, const std::array<double, 3>& up);
CLEARROUTE_CORE_EXPORT Mat4 lookAt(const Enu& eye, const Enu& target, const Enu& up);

/// The projection matrix (gluPerspective): eye -> clip, NDC z in [-1, 1]. fovyDeg: vertical full
/// angle, degrees, in (0, 180); aspect = width / height > 0; 0 < nearM < farM, metres. Invalid
/// input gives the identity.
CLEARROUTE_CORE_EXPORT Mat4 perspective(double fovyDeg, double aspect, double nearM, double farM);

/// The orthographic projection matrix (glOrtho): eye -> clip, clip w = 1, NDC z in [-1, 1]. The
/// view volume is the box x in [left, right], y in [bottom, top] (eye metres) and eye distance
/// (-z) in [nearM, farM]; nearM may be 0 or negative (glOrtho allows it). Needs left < right,
/// bottom < top, nearM < farM, all finite; invalid input gives the identity. For a camera of
/// width x height pixels and a visible height of H metres: right = -left = H / 2 * width / height,
/// top = -bottom = H / 2.
CLEARROUTE_CORE_EXPORT Mat4 orthographic(double left, double right, double bottom, double top, double nearM, double farM);

/// A world point projected to the screen.
struct ScreenPoint {
  double x = 0;            ///< pixels from the left edge
  double y = 0;            ///< pixels from the top edge (y down)
  double depthNdc = 0;     ///< NDC z: -1 on the near plane, +1 on the far plane
  bool inFront = false;    ///< in front of the eye (clip w > 0); when false x, y, depthNdc are NaN
  bool beyondNear = false; ///< inFront and not nearer than the near plane (clip z >= -w)
};

/// Projects a world point (tileset ENU metres) with `camera`'s view and projection to pixels.
/// Points outside the frustum but in front still get their (off-screen) pixel coordinates.
CLEARROUTE_CORE_EXPORT ScreenPoint projectToScreen(const CameraView& camera, const Enu& world);
CLEARROUTE_CORE_EXPORT ScreenPoint projectToScreen(const CameraView& camera, const std::array<double, 3>& world);

/// The eye depth of a world point: its distance in front of the camera along the view axis
/// (metres, = -z in eye space). Negative behind the eye.
CLEARROUTE_CORE_EXPORT double eyeDepthM(const CameraView& camera, const Enu& world);

/// The world point (ENU metres) that projects to screen point (x, y) (pixels, y down) at eye
/// depth depthM (metres, > 0): the Fig. 9 unprojection that keeps a landmark's distance from
/// the screen. Exact inverse of projectToScreen for points at that depth. NaN for depth <= 0 or a
/// singular camera.
CLEARROUTE_CORE_EXPORT Enu unprojectAtEyeDepth(const CameraView& camera, double x, double y, double depthM);

/// The eye depth (metres in front of the camera) of a depth-buffer value ([0, 1], render.h) for
/// the camera's projection (perspective or orthographic). NaN for a singular projection.
CLEARROUTE_CORE_EXPORT double eyeDepthFromDepth01(const CameraView& camera, double depth01);

/// The near and far clip planes (metres of eye depth) of a perspective projection (m[11] == -1,
/// m[15] == 0, as perspective() makes it); empty for any other projection. Pure.
CLEARROUTE_CORE_EXPORT std::optional<std::array<double, 2>> perspectiveDepthRange(const CameraView& camera);

/// The same camera (view, viewport, field of view, and the projection's x and y rows) with other
/// near and far planes, 0 < nearM < farM (metres): the distant layer of a view to the horizon
/// (render.h's DistantLayer). A projection that is not a perspective one, or planes that are not
/// finite and ordered, give the camera unchanged. Pure.
CLEARROUTE_CORE_EXPORT CameraView withDepthRange(const CameraView& camera, double nearM, double farM);

/// Tile-level frustum culling: false when all 8 corners of the oriented box (3D Tiles layout:
/// centre, then the three half-axis vectors; ENU metres, as TilesetTile::box) lie outside the same
/// clip plane (left, right, bottom, top, near or far) of camera.projection * camera.view, so
/// nothing of the box can be drawn. Conservative: true may still draw nothing. Pure.
CLEARROUTE_CORE_EXPORT bool boxInView(const CameraView& camera, const std::array<double, 12>& box);

}  // namespace clearroute
