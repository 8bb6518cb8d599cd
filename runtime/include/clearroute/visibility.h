// clearroute runtime: how much of the route ahead the driver can see, measured on a rendered frame.
//
// The measure of occlusion (Takahashi et al. 2006, Sec. 1 and 5.1: the route of interest must not
// be hidden by mountains). Route points are sampled at a fixed spacing ahead of the car; a sample
// counts when it projects inside the viewport, in front of the camera and before the far plane,
// and is not in a tunnel (tunnels are meant to be hidden). It is visible when its depth, moved
// depthBiasM metres towards the eye along its line of sight, is not behind the terrain depth at
// its pixel (plus depthSlopeBiasPx pixels of the terrain's depth change there). The depth buffer must hold the terrain only (renderTerrain, before drawLines and
// drawCar, which do not write depth anyway): the metric asks whether terrain hides the route.
//
// Thread-safety: pure function of its arguments; safe to call concurrently.
#pragma once

#include <clearroute/render_export.h>
#include <clearroute/render.h>
#include <clearroute/route.h>

#include <cstdint>
#include <vector>

namespace clearroute {

struct VisibilityOptions {
  double sampleSpacingM = 10;  ///< along-route distance between samples, metres (> 0)
  double lookAheadM = 3000;    ///< samples from the car to this far ahead along the route, metres
  /// Tolerance along the line of sight, metres: a draped route lies up to a metre or two under
  /// the mesh's flat triangles between grid posts and must not count as hidden for it.
  double depthBiasM = 2.0;
  /// Plus this many pixels' worth of the terrain's depth change at the sample's pixel, as lines are
  /// drawn (render.h kDefaultDepthSlopeBiasPx: at grazing angles a fixed bias is a twentieth of a pixel).
  double depthSlopeBiasPx = kDefaultDepthSlopeBiasPx;
};

struct VisibilityResult {
  int samples = 0;  ///< samples counted: inside the viewport, in front, not in tunnels
  int visible = 0;  ///< of those, not hidden by the terrain
  double visibleFraction = 1;  ///< visible / samples; 1 when there are no samples
  /// Maximal runs of consecutive hidden samples. A run ends at any sample that is not a counted,
  /// hidden one (a visible sample, or one skipped as off-screen or in a tunnel).
  int hiddenStretches = 0;
  double firstHiddenDistanceM = -1;  ///< along-route metres from the car to the first hidden sample; -1: none
};

/// How the metric judged one route sample.
enum class SampleState : std::uint8_t {
  NotCounted,  ///< off screen, behind the camera or beyond the far plane, in a tunnel, or before the route's start
  Visible,     ///< counted, not hidden by the terrain
  Hidden,      ///< counted, behind the terrain
};

/// One route sample as the metric saw it, for whoever draws or lists what the terrain hides (the
/// drive tool's ghost of the hidden route): the same depth test, not a second one.
struct RouteSample {
  double aheadM = 0;    ///< along-route metres from the car (k * sampleSpacingM)
  Enu point;            ///< the sample on the route, ENU metres (unset before the route's start)
  double x = 0, y = 0;  ///< screen pixels (x right, y down); meaningful for counted samples only
  SampleState state = SampleState::NotCounted;
};

/// Samples the route at carDistanceM + k * sampleSpacingM (k = 0, 1, ...; route distance in
/// metres, Route::distanceM) up to carDistanceM + lookAheadM and the route's end. A sample lies
/// in a tunnel when both ends of its segment are tunnel points (Route::tunnel), or when it falls
/// exactly on a tunnel point. Bad input (empty route, mismatched arrays, non-finite numbers, a
/// buffer not matching the camera) gives a result with 0 samples. Never throws.
CLEARROUTE_RENDER_EXPORT VisibilityResult measureRouteVisibility(const CameraView& camera, const FrameBuffers& terrainOnly, const Route& route,
                                        double carDistanceM, const VisibilityOptions& options = {});

/// The same measurement, also listing every sample in order along the route with its verdict.
/// `samples` is cleared first and only grows, so a caller that keeps it does not allocate in
/// steady state; on bad input it is left empty.
VisibilityResult measureRouteVisibility(const CameraView& camera, const FrameBuffers& terrainOnly, const Route& route,
                                        double carDistanceM, const VisibilityOptions& options,
                                        std::vector<RouteSample>& samples);

}  // namespace clearroute
