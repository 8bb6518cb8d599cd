#include <clearroute/camera.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <string>

namespace clearroute {
namespace {

using V3 = std::array<double, 3>;

constexpr double kDegToRad = std::numbers::pi / 180.0;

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

/// The car ray's angle below the optical axis, radians (negative when the car is above centre).
double carAngleBelowAxis(const NavCameraOptions& o) {
  return std::atan((o.carScreenFraction - 0.5) * 2.0 * std::tan(0.5 * o.fovyDeg * kDegToRad));
}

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

ErrorList validate(const NavCameraOptions& o) {
  ErrorList errs;
  auto num = [](double x) { return std::to_string(x); };
  if (!(o.tiltDeg >= kMinNavTiltDeg && o.tiltDeg <= kMaxNavTiltDeg))
    errs.addError("navigation camera: tiltDeg " + num(o.tiltDeg) + " outside [20, 70] degrees");
  if (!(o.distanceM > 0) || !std::isfinite(o.distanceM))
    errs.addError("navigation camera: distanceM " + num(o.distanceM) + " must be finite and > 0");
  if (!(o.fovyDeg > 0 && o.fovyDeg < 180))
    errs.addError("navigation camera: fovyDeg " + num(o.fovyDeg) + " outside (0, 180) degrees");
  if (o.width <= 0 || o.height <= 0)
    errs.addError("navigation camera: viewport " + std::to_string(o.width) + "x" + std::to_string(o.height) +
                  " must be positive");
  if (!(o.carScreenFraction >= 0 && o.carScreenFraction <= 1))
    errs.addError("navigation camera: carScreenFraction " + num(o.carScreenFraction) + " outside [0, 1]");
  if (!(o.headingSmoothingM >= 0) || !std::isfinite(o.headingSmoothingM))
    errs.addError("navigation camera: headingSmoothingM " + num(o.headingSmoothingM) + " must be finite and >= 0");
  if (!(o.nearM > 0) || !(o.farM > o.nearM) || !std::isfinite(o.farM))
    errs.addError("navigation camera: clip planes near " + num(o.nearM) + ", far " + num(o.farM) +
                  " need 0 < near < far");
  if (errs.hasErrors()) return errs;
  const double alpha = carAngleBelowAxis(o);
  const double carDown = o.tiltDeg * kDegToRad + alpha;
  if (!(carDown < 0.5 * std::numbers::pi))
    errs.addError("navigation camera: tilt " + num(o.tiltDeg) + " plus the car's angle below the axis " +
                  num(alpha / kDegToRad) + " reaches vertical; lower the tilt or carScreenFraction");
  const double carDepth = o.distanceM * std::cos(alpha);
  if (!(carDepth > o.nearM && carDepth < o.farM))
    errs.addError("navigation camera: the car's depth " + num(carDepth) + " m lies outside the clip planes [" +
                  num(o.nearM) + ", " + num(o.farM) + "] m");
  return errs;
}

Result<CameraView> navigationCamera(const NavCameraOptions& o, const Enu& car, double headingRad) {
  Result<CameraView> out;
  out.errors = validate(o);
  if (!std::isfinite(car.e) || !std::isfinite(car.n) || !std::isfinite(car.u))
    out.errors.addError("navigation camera: non-finite car position");
  if (!std::isfinite(headingRad)) out.errors.addError("navigation camera: non-finite heading");
  if (out.errors.hasErrors()) return out;

  const double tilt = o.tiltDeg * kDegToRad;
  const double carDown = tilt + carAngleBelowAxis(o);
  const double he = std::cos(headingRad), hn = std::sin(headingRad);
  // The car ray (eye -> car) is carDown below the horizontal, along the heading.
  const double back = o.distanceM * std::cos(carDown), up = o.distanceM * std::sin(carDown);
  const V3 eye{car.e - back * he, car.n - back * hn, car.u + up};
  // The optical axis: tilt below the horizontal, along the heading.
  const V3 axis{std::cos(tilt) * he, std::cos(tilt) * hn, -std::sin(tilt)};
  const V3 target{eye[0] + o.distanceM * axis[0], eye[1] + o.distanceM * axis[1], eye[2] + o.distanceM * axis[2]};
  // Screen up: world up tilted with the axis (perpendicular to it, in the heading's vertical plane).
  const V3 screenUp{std::sin(tilt) * he, std::sin(tilt) * hn, std::cos(tilt)};

  CameraView view;
  view.view = lookAt(eye, target, screenUp);
  view.projection = perspective(o.fovyDeg, static_cast<double>(o.width) / static_cast<double>(o.height), o.nearM, o.farM);
  view.eye = eye;
  view.width = o.width;
  view.height = o.height;
  view.fovyDeg = o.fovyDeg;
  out.value = view;
  return out;
}

Result<CameraView> navigationCameraOnRoute(const NavCameraOptions& o, const Route& route, double distanceM) {
  if (route.points.empty()) return Result<CameraView>::failure("navigation camera: empty route");
  if (!std::isfinite(distanceM)) return Result<CameraView>::failure("navigation camera: non-finite distance along the route");
  return navigationCamera(o, pointAtDistance(route, distanceM), smoothedHeading(route, distanceM, o.headingSmoothingM));
}

}  // namespace clearroute
