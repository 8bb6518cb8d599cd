// Internal to the renderer: small vector maths shared by the triangle, line and metric code.
#pragma once

#include <clearroute/render.h>

#include <cmath>

namespace clearroute::detail {

struct Vec4 {
  double x = 0, y = 0, z = 0, w = 0;
};

/// m * (x, y, z, 1), column-major.
inline Vec4 transformPoint(const Mat4& m, double x, double y, double z) {
  return {m[0] * x + m[4] * y + m[8] * z + m[12], m[1] * x + m[5] * y + m[9] * z + m[13],
          m[2] * x + m[6] * y + m[10] * z + m[14], m[3] * x + m[7] * y + m[11] * z + m[15]};
}

/// m * v, column-major.
inline Vec4 transform(const Mat4& m, const Vec4& v) {
  return {m[0] * v.x + m[4] * v.y + m[8] * v.z + m[12] * v.w, m[1] * v.x + m[5] * v.y + m[9] * v.z + m[13] * v.w,
          m[2] * v.x + m[6] * v.y + m[10] * v.z + m[14] * v.w, m[3] * v.x + m[7] * v.y + m[11] * v.z + m[15] * v.w};
}

inline Vec4 lerp(const Vec4& a, const Vec4& b, double t) {
  return {a.x + t * (b.x - a.x), a.y + t * (b.y - a.y), a.z + t * (b.z - a.z), a.w + t * (b.w - a.w)};
}

/// Viewport sizes the renderer accepts (render.h: kMaxViewportPx); others give empty buffers
/// (bad data, not a crash or a multi-gigabyte allocation).
inline bool validViewport(const CameraView& c) {
  return c.width > 0 && c.height > 0 && c.width <= kMaxViewportPx && c.height <= kMaxViewportPx;
}

/// Depth-buffer value of an eye-space point: NDC z of projection * p mapped to [0, 1]; 0 when the
/// point is not in front of the near plane.
inline double eyeToDepth01(const Mat4& projection, const Vec4& eye) {
  const Vec4 c = transform(projection, eye);
  if (!(c.w > 0) || !(c.z >= -c.w)) return 0;
  return 0.5 * c.z / c.w + 0.5;
}

/// True for a projection whose clip w does not depend on the point (bottom row 0 0 0 1: an
/// orthographic matrix, clip w = 1): every line of sight is then parallel to the eye's -z axis.
inline bool isAffineProjection(const Mat4& projection) {
  return projection[3] == 0 && projection[7] == 0 && projection[11] == 0 && projection[15] == 1;
}

/// The eye-space point moved biasM metres towards the viewer along its line of sight: towards
/// the eye (the origin) for a perspective projection, the eye itself when the point is closer
/// than that; along +z (the parallel line of sight) for an orthographic one.
inline Vec4 pullTowardsEye(const Mat4& projection, const Vec4& eye, double biasM) {
  if (isAffineProjection(projection)) return {eye.x, eye.y, eye.z + biasM, 1};
  const double d = std::sqrt(eye.x * eye.x + eye.y * eye.y + eye.z * eye.z);
  const double s = d > biasM ? 1 - biasM / d : 0;
  return {eye.x * s, eye.y * s, eye.z * s, 1};
}

}  // namespace clearroute::detail
