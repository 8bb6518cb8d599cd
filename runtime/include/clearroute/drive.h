// clearroute runtime: sampling a route by distance, the smoothed heading, and the simulated drive
// (Takahashi et al. 2006, Sec. 3.1: "the system then simulates a drive on the route"; Sec. 7:
// the animation along it).
//
// Frames: positions are in the tileset ENU frame (metres, z up, see geodesy.h). Distances along a
// route are Route::distanceM, the cumulative 3D length of the polyline (metres). Headings are
// angles of the travel direction in the east-north plane, radians, measured from east towards
// north (counter-clockwise seen from above): 0 = east, pi/2 = north; results lie in [-pi, pi].
//
// Thread-safety: every function here is pure (reads its arguments only), so any number of
// threads may call them at once, also on one shared Route.
#pragma once

#include <clearroute/nav_export.h>
#include <clearroute/geodesy.h>
#include <clearroute/result.h>
#include <clearroute/route.h>

#include <vector>

namespace clearroute {

/// Default Gaussian sigma of the heading smoothing, metres of arc length. Why 150 m: at 50 km/h
/// (13.9 m/s) the +-3 sigma window spans 900 m, about a minute of driving, so a hairpin's 180 deg
/// turn is spread over the whole approach and exit and the view turns at most
/// 180 deg * g(0) = pi / (150 * sqrt(2 pi)) rad/m = 0.48 deg per metre (about 6.7 deg/s at
/// 50 km/h), rather than at the road's own rate (1/radius: 3-6 deg per metre for a 10-20 m
/// hairpin). It is also the sigma of the bake's silhouette pre-filter (README: --silhouette-sigma),
/// so the camera does not turn on features finer than the landmarks it is meant to show.
inline constexpr double kDefaultHeadingSmoothingM = 150;

/// The point at `distanceM` metres along the route (3D arc length), interpolated linearly on its
/// segment; distances outside [0, lengthM] are clamped to the ends, NaN gives the start. An empty
/// route gives the ENU origin {0, 0, 0}. ENU metres.
CLEARROUTE_NAV_EXPORT Enu pointAtDistance(const Route& route, double distanceM);

/// The heading (radians from east, counter-clockwise, in [-pi, pi]) of the route at `distanceM`
/// (metres along it), smoothed so that bends and hairpins do not jerk the view:
///
///   heading(d) = wrap( sum_k theta_k W_k / sum_k W_k ),  W_k = integral over segment k, clipped
///                to [d - 3 sigma, d + 3 sigma] and to the route, of the Gaussian g_sigma(s - d) ds
///
/// where theta_k is the 2D (east, north) direction angle of segment k, unwrapped along the route
/// (each step between consecutive segments taken in (-pi, pi]). The integrals are exact (erf), so
/// the heading is a continuous function of d: it changes at most by
/// (total turning inside the window) * g_sigma(0) per metre. On a straight route it is exactly the
/// route's direction.
///
/// Why angles and not unit vectors: a Gaussian average of the unit direction vectors is also
/// continuous, but on a hairpin (a 180 deg turn of half-width r) the average vector shrinks to
/// length ~2r g(0) at the apex and swings round there at ~1/r rad/m whatever sigma is: the view
/// would still whip round at the road's own rate. Averaging the unwrapped angle spreads the turn
/// over the window instead.
///
/// Segments without horizontal extent (vertical or zero length) carry no direction and get no
/// weight. sigmaM <= 0 (or NaN) gives the unsmoothed direction of the segment at d. A route with
/// no segment of horizontal extent gives 0 (east). Cost: O(segments in the window + log points).
CLEARROUTE_NAV_EXPORT double smoothedHeading(const Route& route, double distanceM, double sigmaM = kDefaultHeadingSmoothingM);

/// How to drive a route.
struct DriveOptions {
  double speedKmh = 50;         ///< constant speed, km/h, > 0
  double framesPerSecond = 10;  ///< animation frame rate, Hz, > 0 (the paper renders 4-5 fps, Sec. 8.3)
  double startM = 0;            ///< where the drive starts, metres along the route, in [0, lengthM]
  double endM = -1;             ///< where it ends, metres along the route, in [startM, lengthM]; negative = route end
  /// false: each frame shows the exact route position at its time. true: the position comes from
  /// simulated GNSS fixes at `gnssHz` (exact route positions, no noise, at t = k / gnssHz, plus a
  /// last fix at the end of the drive), and frames between fixes interpolate linearly in time
  /// between the two fixes around them. Consequences: on a straight road at constant speed this is
  /// exact; on a curve of radius R the frame lies on the chord, off the road by at most the
  /// sagitta R (1 - cos(c / 2R)) ~ c^2 / 8R for the fix spacing c = speed / gnssHz (13.9 m at
  /// 50 km/h and 1 Hz: 0.12 m on R = 200 m, 1.2 m on R = 20 m), and exactly on it at the fixes.
  /// Interpolating needs the next fix, so a live system doing this shows the car one fix interval
  /// (1 / gnssHz s, i.e. 13.9 m at 50 km/h and 1 Hz) late; the simulation shows that interpolation
  /// without the lag, at each frame's own time.
  bool gnss = false;
  double gnssHz = 1;            ///< GNSS fix rate, Hz, > 0 when gnss (receivers: 1-2 Hz, Sec. 8.3)
  double headingSmoothingM = kDefaultHeadingSmoothingM;  ///< sigma for smoothedHeading, metres, >= 0
};

/// One animation frame of a drive.
struct DriveFrame {
  int index = 0;          ///< 0, 1, 2, ...
  double timeS = 0;       ///< seconds since the start of the drive, = index / framesPerSecond
  double distanceM = 0;   ///< true position along the route, metres (startM + speed * timeS)
  Enu car;                ///< displayed car position, ENU metres (the GNSS interpolation when gnss)
  double headingRad = 0;  ///< smoothedHeading at distanceM: radians from east, counter-clockwise
};

/// The frames of a drive at constant speed from startM to endM: floor(duration * fps) + 1 frames
/// with duration = (endM - startM) / speed (a frame at t = 0 and every 1 / fps s after it while
/// t <= duration; the last frame is not forced onto endM), so consecutive frames are
/// speed / fps metres apart along the route. Errors (never throws): an empty route, a speed,
/// frame rate or GNSS rate that is not finite and > 0, a start or end outside the route or an
/// end before the start, a negative or NaN smoothing sigma, or more than 10 million frames.
CLEARROUTE_NAV_EXPORT Result<std::vector<DriveFrame>> simulateDrive(const Route& route, const DriveOptions& options);

}  // namespace clearroute
