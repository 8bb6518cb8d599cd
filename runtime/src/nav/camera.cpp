#include <clearroute/camera.h>

#include <algorithm>
#include <cmath>
#include <numbers>
#include <string>

namespace clearroute {
namespace {

using V3 = std::array<double, 3>;

constexpr double kDegToRad = std::numbers::pi / 180.0;

/// The car ray's angle below the optical axis, radians (negative when the car is above centre).
double carAngleBelowAxis(const NavCameraOptions& o) {
  return std::atan((o.carScreenFraction - 0.5) * 2.0 * std::tan(0.5 * o.fovyDeg * kDegToRad));
}

}  // namespace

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
