// clearroute runtime: the navigation camera (Takahashi et al. 2006, Sec. 3.1:
// "the tilt angle of the camera is set to 30 degrees and the distance of the camera from the
// current car position is fixed to be constant ... The car position is fixed at the lower center
// of the 2D screen").
//
// The camera types (Mat4, CameraView, ScreenPoint) and the frames (world, eye, clip, screen) are
// projection.h's, which this header builds on.
//
// Conventions:
//   heading   the travel direction in the east-north plane, radians from east towards north
//             (counter-clockwise seen from above): 0 = east, pi/2 = north.
//
// Thread-safety: plain value types and pure functions; any number of threads may call them.
#pragma once

#include <clearroute/nav_export.h>
#include <clearroute/drive.h>
#include <clearroute/geodesy.h>
#include <clearroute/projection.h>
#include <clearroute/result.h>

namespace clearroute {

/// The paper's tilt (Sec. 3.1): the view direction 30 deg below the horizontal.
inline constexpr double kDefaultNavTiltDeg = 30;
/// The tilt range of commercial systems the paper quotes (Sec. 3.1), degrees; outside is an error.
inline constexpr double kMinNavTiltDeg = 20;
inline constexpr double kMaxNavTiltDeg = 70;
/// Eye-to-car distance, metres. The paper fixes it but gives no value. Why 1000 m: with tilt 30
/// and fovy 45 the car ray is 44 deg below the horizontal, so the eye is ~690 m above the car and
/// ~720 m behind it; the top edge of the screen looks 7.5 deg down and reaches flat ground
/// ~4.5 km ahead of the car, which shows the next few km of mountain road (several hairpins)
/// while a 50 m DEM cell at the car still covers ~20 x 30 px at 640x480, enough to read the relief.
inline constexpr double kDefaultNavDistanceM = 1000;
/// The car's screen y as a fraction of the height from the top: lower centre (Sec. 3.1).
inline constexpr double kDefaultCarScreenFraction = 0.8;

/// Options of the navigation camera.
struct NavCameraOptions {
  double tiltDeg = kDefaultNavTiltDeg;       ///< view direction below the horizontal, degrees, in [20, 70]
  double distanceM = kDefaultNavDistanceM;   ///< eye to car, metres (see kDefaultNavDistanceM), > 0
  double fovyDeg = 45;                       ///< vertical full field of view, degrees, in (0, 180)
  int width = 640, height = 480;             ///< viewport, pixels, > 0 (the paper's 640x480)
  double carScreenFraction = kDefaultCarScreenFraction;  ///< car's screen y / height, from the top, in [0, 1]
  /// Gaussian sigma (metres of route) for the heading, when the heading comes from a route
  /// (navigationCameraOnRoute); see kDefaultHeadingSmoothingM in drive.h for why 150 m.
  double headingSmoothingM = kDefaultHeadingSmoothingM;
  double nearM = 10, farM = 20000;           ///< clip planes, metres, 0 < near < far; the car must lie between
};

/// Checks the options; the errors say which field is wrong. Also rejects combinations in which
/// the car ray would be at or beyond vertical (tilt + the car's angle below the axis >= 90 deg) or
/// the car would be clipped by the near or far plane.
CLEARROUTE_NAV_EXPORT ErrorList validate(const NavCameraOptions& options);

/// The navigation camera for a car at `car` (tileset ENU metres) travelling towards `headingRad`
/// (radians from east, counter-clockwise): the camera is behind the car (opposite the heading)
/// and above it, its view direction (optical axis) is `tiltDeg` below the horizontal in the
/// vertical plane of the heading, the eye is exactly `distanceM` from the car, and the car
/// projects exactly to (width / 2, carScreenFraction * height). The axis is therefore aimed at a
/// point ahead of the car: the car ray lies alpha = atan((carScreenFraction - 0.5) * 2 *
/// tan(fovy / 2)) below the axis, so the eye is at car - distance * (cos(tilt + alpha) * h -
/// sin(tilt + alpha) * z) with h the unit heading. Screen up is world up tilted with the axis (no
/// roll). Errors: invalid options (see validate) or a non-finite car or heading.
CLEARROUTE_NAV_EXPORT Result<CameraView> navigationCamera(const NavCameraOptions& options, const Enu& car, double headingRad);

/// navigationCamera for the car at `distanceM` along `route`: pointAtDistance and
/// smoothedHeading(route, distanceM, options.headingSmoothingM). Errors: as navigationCamera, and
/// an empty route.
CLEARROUTE_NAV_EXPORT Result<CameraView> navigationCameraOnRoute(const NavCameraOptions& options, const Route& route, double distanceM);

}  // namespace clearroute
