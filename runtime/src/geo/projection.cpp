// Camera matrices and projection (projection.h): lookAt, perspective, orthographic, projection to
// the screen and back at a known eye depth, and tile-level frustum culling.
#include <clearroute/projection.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>

namespace clearroute {
namespace {

using V3 = std::array<double, 3>;

constexpr double kDegToRad = std::numbers::pi / 180.0;
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

V3 sub(const V3& a, const V3& b) { return {a[0] - b[0], a[1] - b[1], a[2] - b[2]}; }
double dot(const V3& a, const V3& b) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; }
V3 cross(const V3& a, const V3& b) {
  return {a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]};
}

Mat4 identity() {
  Mat4 m{};
  m[0] = m[5] = m[10] = m[15] = 1;
  return m;
}

bool finite3(const V3& v) { return std::isfinite(v[0]) && std::isfinite(v[1]) && std::isfinite(v[2]); }

}  // namespace

Mat4 lookAt(const V3& eye, const V3& target, const V3& up) {
  if (!finite3(eye) || !finite3(target) || !finite3(up)) return identity();
  V3 f = sub(target, eye);
  const double fl = std::sqrt(dot(f, f));
  if (!(fl > 0)) {
    Mat4 m = identity();
    m[12] = -eye[0];
    m[13] = -eye[1];
    m[14] = -eye[2];
    return m;
  }
  f = {f[0] / fl, f[1] / fl, f[2] / fl};
  V3 s{1, 0, 0};
  // Fall back to north, then east, when up is (nearly) parallel to the view direction.
  for (const V3& candidate : {up, V3{0, 1, 0}, V3{1, 0, 0}}) {
    const V3 c = cross(f, candidate);
    const double cl = std::sqrt(dot(c, c));
    if (cl > 1e-9 * std::max(1.0, std::sqrt(dot(candidate, candidate)))) {
      s = {c[0] / cl, c[1] / cl, c[2] / cl};
      break;
    }
  }
  const V3 u = cross(s, f);
  // Rows s, u, -f; column-major: m[c * 4 + r].
  return Mat4{s[0], u[0], -f[0], 0, s[1], u[1], -f[1], 0, s[2], u[2], -f[2], 0, -dot(s, eye), -dot(u, eye), dot(f, eye), 1};
}

Mat4 lookAt(const Enu& eye, const Enu& target, const Enu& up) {
  return lookAt(V3{eye.e, eye.n, eye.u}, V3{target.e, target.n, target.u}, V3{up.e, up.n, up.u});
}

Mat4 perspective(double fovyDeg, double aspect, double nearM, double farM) {
  if (!(fovyDeg > 0 && fovyDeg < 180) || !(aspect > 0) || !std::isfinite(aspect) || !(nearM > 0) ||
      !(farM > nearM) || !std::isfinite(farM))
    return identity();
  const double f = 1.0 / std::tan(0.5 * fovyDeg * kDegToRad);
  Mat4 m{};
  m[0] = f / aspect;
  m[5] = f;
  m[10] = (farM + nearM) / (nearM - farM);
  m[11] = -1;
  m[14] = 2.0 * farM * nearM / (nearM - farM);
  return m;
}

std::optional<std::array<double, 2>> perspectiveDepthRange(const CameraView& camera) {
  const Mat4& m = camera.projection;
  if (m[11] != -1 || m[15] != 0 || m[3] != 0 || m[7] != 0 || !(m[10] - 1 != 0) || !(m[10] + 1 != 0))
    return std::nullopt;
  const double nearM = m[14] / (m[10] - 1), farM = m[14] / (m[10] + 1);
  if (!(nearM > 0) || !(farM > nearM) || !std::isfinite(farM)) return std::nullopt;
  return std::array<double, 2>{nearM, farM};
}

CameraView withDepthRange(const CameraView& camera, double nearM, double farM) {
  if (!perspectiveDepthRange(camera) || !(nearM > 0) || !(farM > nearM) || !std::isfinite(farM)) return camera;
  CameraView out = camera;
  out.projection[10] = (farM + nearM) / (nearM - farM);
  out.projection[14] = 2.0 * farM * nearM / (nearM - farM);
  return out;
}

Mat4 orthographic(double left, double right, double bottom, double top, double nearM, double farM) {
  const bool finite = std::isfinite(left) && std::isfinite(right) && std::isfinite(bottom) && std::isfinite(top) &&
                      std::isfinite(nearM) && std::isfinite(farM);
  if (!finite || !(left < right) || !(bottom < top) || !(nearM < farM)) return identity();
  Mat4 m{};
  m[0] = 2.0 / (right - left);
  m[5] = 2.0 / (top - bottom);
  m[10] = -2.0 / (farM - nearM);
  m[12] = -(right + left) / (right - left);
  m[13] = -(top + bottom) / (top - bottom);
  m[14] = -(farM + nearM) / (farM - nearM);
  m[15] = 1;
  return m;
}

ScreenPoint projectToScreen(const CameraView& camera, const V3& world) {
  const Mat4& v = camera.view;
  const Mat4& p = camera.projection;
  std::array<double, 4> e{};
  for (std::size_t r = 0; r < 4; ++r)
    e[r] = v[0 * 4 + r] * world[0] + v[1 * 4 + r] * world[1] + v[2 * 4 + r] * world[2] + v[3 * 4 + r];
  std::array<double, 4> c{};
  for (std::size_t r = 0; r < 4; ++r)
    c[r] = p[0 * 4 + r] * e[0] + p[1 * 4 + r] * e[1] + p[2 * 4 + r] * e[2] + p[3 * 4 + r] * e[3];
  ScreenPoint out;
  if (!(c[3] > 0)) {
    out.x = out.y = out.depthNdc = std::numeric_limits<double>::quiet_NaN();
    return out;
  }
  const double nx = c[0] / c[3], ny = c[1] / c[3];
  out.x = 0.5 * (nx + 1.0) * camera.width;
  out.y = 0.5 * (1.0 - ny) * camera.height;
  out.depthNdc = c[2] / c[3];
  out.inFront = true;
  out.beyondNear = c[2] >= -c[3];
  return out;
}

ScreenPoint projectToScreen(const CameraView& camera, const Enu& world) {
  return projectToScreen(camera, V3{world.e, world.n, world.u});
}

double eyeDepthM(const CameraView& c, const Enu& p) {
  const Mat4& v = c.view;
  return -(v[2] * p.e + v[6] * p.n + v[10] * p.u + v[14]);
}

Enu unprojectAtEyeDepth(const CameraView& c, double x, double y, double depthM) {
  if (!(depthM > 0) || c.width <= 0 || c.height <= 0) return {kNaN, kNaN, kNaN};
  const Mat4& m = c.projection;
  // Perspective and orthographic projections both have a last row (0, 0, m32, m33), so at a known
  // eye z the clip w is known and x, y follow from a 2 x 2 system.
  const double ze = -depthM;
  const double w = m[11] * ze + m[15];
  const double nx = 2 * x / c.width - 1, ny = 1 - 2 * y / c.height;
  const double bx = nx * w - m[8] * ze - m[12], by = ny * w - m[9] * ze - m[13];
  const double det = m[0] * m[5] - m[4] * m[1];
  if (!(std::abs(det) > 0) || std::abs(m[3]) > 0 || std::abs(m[7]) > 0) return {kNaN, kNaN, kNaN};
  const double xe = (bx * m[5] - m[4] * by) / det, ye = (m[0] * by - bx * m[1]) / det;
  // eye = R world + t with R rigid, so world = R^T (eye - t).
  const Mat4& v = c.view;
  const double d[3] = {xe - v[12], ye - v[13], ze - v[14]};
  Enu out;
  out.e = v[0] * d[0] + v[1] * d[1] + v[2] * d[2];
  out.n = v[4] * d[0] + v[5] * d[1] + v[6] * d[2];
  out.u = v[8] * d[0] + v[9] * d[1] + v[10] * d[2];
  return out;
}

double eyeDepthFromDepth01(const CameraView& c, double depth01) {
  const Mat4& m = c.projection;
  // NDC z = (m10 ze + m14) / (m11 ze + m15), solved for the eye z.
  const double ndc = 2 * depth01 - 1;
  const double den = ndc * m[11] - m[10];
  if (!(std::abs(den) > 0)) return kNaN;
  return -(m[14] - ndc * m[15]) / den;
}

bool boxInView(const CameraView& camera, const std::array<double, 12>& box) {
  const Mat4 m = multiply(camera.projection, camera.view);
  int outside[6] = {0, 0, 0, 0, 0, 0};
  for (int corner = 0; corner < 8; ++corner) {
    double p[3];
    for (std::size_t a = 0; a < 3; ++a)
      p[a] = box[a] + ((corner & 1) ? 1 : -1) * box[3 + a] + ((corner & 2) ? 1 : -1) * box[6 + a] +
             ((corner & 4) ? 1 : -1) * box[9 + a];
    const double cx = m[0] * p[0] + m[4] * p[1] + m[8] * p[2] + m[12];
    const double cy = m[1] * p[0] + m[5] * p[1] + m[9] * p[2] + m[13];
    const double cz = m[2] * p[0] + m[6] * p[1] + m[10] * p[2] + m[14];
    const double cw = m[3] * p[0] + m[7] * p[1] + m[11] * p[2] + m[15];
    outside[0] += cx < -cw;
    outside[1] += cx > cw;
    outside[2] += cy < -cw;
    outside[3] += cy > cw;
    outside[4] += cz < -cw;
    outside[5] += cz > cw;
  }
  for (int plane : outside)
    if (plane == 8) return false;
  return true;
}

}  // namespace clearroute
