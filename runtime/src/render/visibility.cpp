// Route visibility metric (visibility.h).
#include <clearroute/visibility.h>

#include "render_internal.h"

#include <cmath>
#include <cstddef>

namespace clearroute {
namespace {

// The metric; `list`, when given, receives every sample with its verdict.
VisibilityResult measure(const CameraView& camera, const FrameBuffers& terrainOnly, const Route& route,
                         double carDistanceM, const VisibilityOptions& options, std::vector<RouteSample>* list) {
  VisibilityResult result;
  if (list != nullptr) list->clear();
  const std::size_t np = route.points.size();
  const std::size_t pixels = static_cast<std::size_t>(camera.width) * static_cast<std::size_t>(camera.height);
  if (np == 0 || route.distanceM.size() != np || (!route.tunnel.empty() && route.tunnel.size() != np) ||
      !detail::validViewport(camera) || terrainOnly.color.width != camera.width ||
      terrainOnly.color.height != camera.height || terrainOnly.depth.size() != pixels)
    return result;
  const double spacing = options.sampleSpacingM, lookAhead = options.lookAheadM;
  if (!(spacing > 0) || !std::isfinite(spacing) || !(lookAhead >= 0) || !std::isfinite(lookAhead) ||
      !std::isfinite(carDistanceM))
    return result;
  const double bias = std::isfinite(options.depthBiasM) ? options.depthBiasM : 0;
  // Bounded work even for absurd options: at most a million samples.
  const double count = std::floor(lookAhead / spacing + 1e-9);
  if (count > 1e6) return result;
  const long last = static_cast<long>(count);
  const double routeEnd = route.distanceM.back();
  const Mat4 viewProj = multiply(camera.projection, camera.view);

  std::size_t seg = 0;  // samples advance monotonically along the route
  bool inHiddenRun = false;
  for (long k = 0; k <= last; ++k) {
    const double d = carDistanceM + static_cast<double>(k) * spacing;
    if (d > routeEnd) break;
    bool counted = false, hidden = false;
    RouteSample sample;
    sample.aheadM = d - carDistanceM;
    if (d >= route.distanceM.front()) {
      while (seg + 1 < np && route.distanceM[seg + 1] < d) ++seg;
      Enu p = route.points[seg];
      bool tunnel = !route.tunnel.empty() && route.tunnel[seg] != 0;
      if (seg + 1 < np) {
        const double d0 = route.distanceM[seg], d1 = route.distanceM[seg + 1];
        const double t = d1 > d0 ? (d - d0) / (d1 - d0) : 0;
        const Enu& a = route.points[seg];
        const Enu& b = route.points[seg + 1];
        p = {a.e + t * (b.e - a.e), a.n + t * (b.n - a.n), a.u + t * (b.u - a.u)};
        if (!route.tunnel.empty()) {
          const bool ta = route.tunnel[seg] != 0, tb = route.tunnel[seg + 1] != 0;
          tunnel = t <= 0 ? ta : (t >= 1 ? tb : (ta && tb));
        }
      }
      sample.point = p;
      const detail::Vec4 c = detail::transformPoint(viewProj, p.e, p.n, p.u);
      if (!tunnel && c.w > 0 && c.z >= -c.w && c.z <= c.w) {
        const double x = (c.x / c.w + 1) * 0.5 * camera.width;
        const double y = (1 - c.y / c.w) * 0.5 * camera.height;
        if (x >= 0 && y >= 0 && x < camera.width && y < camera.height) {
          counted = true;
          sample.x = x;
          sample.y = y;
          hidden = !(biasedDepth01(camera, p, drapedDepthBiasM(camera, terrainOnly, x, y, bias, options.depthSlopeBiasPx)) <=
                     terrainDepthAt(terrainOnly, x, y));
        }
      }
    }
    if (list != nullptr) {
      sample.state = !counted ? SampleState::NotCounted : hidden ? SampleState::Hidden : SampleState::Visible;
      list->push_back(sample);
    }
    if (counted) {
      ++result.samples;
      if (!hidden) ++result.visible;
    }
    if (counted && hidden) {
      if (!inHiddenRun) ++result.hiddenStretches;
      if (result.firstHiddenDistanceM < 0) result.firstHiddenDistanceM = d - carDistanceM;
      inHiddenRun = true;
    } else {
      inHiddenRun = false;
    }
  }
  result.visibleFraction = result.samples > 0 ? static_cast<double>(result.visible) / result.samples : 1.0;
  return result;
}

}  // namespace

VisibilityResult measureRouteVisibility(const CameraView& camera, const FrameBuffers& terrainOnly, const Route& route,
                                        double carDistanceM, const VisibilityOptions& options) {
  return measure(camera, terrainOnly, route, carDistanceM, options, nullptr);
}

VisibilityResult measureRouteVisibility(const CameraView& camera, const FrameBuffers& terrainOnly, const Route& route,
                                        double carDistanceM, const VisibilityOptions& options,
                                        std::vector<RouteSample>& samples) {
  return measure(camera, terrainOnly, route, carDistanceM, options, &samples);
}

}  // namespace clearroute
