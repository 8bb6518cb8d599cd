// Thick polylines for the reference renderer (render.h): the route, other roads, past positions.
//
// Per segment: clip against the near plane in homogeneous space, project, and paint every pixel
// whose centre lies within widthPx / 2 of the projected segment (a per-pixel distance test, so
// ends and joins come out round and widths are exact). Depth is NDC z, which is affine in screen
// space; the tested depth is that of the segment's 3D point at the pixel's nearest point of the
// centre line (found perspective-correctly), moved depthBiasM metres towards the eye, compared
// with the terrain depth there (terrainDepthAt), as the visibility metric does.
#include "render_internal.h"

#include <algorithm>
#include <cmath>

namespace clearroute {

using detail::Vec4;

namespace {

struct LineEnd {
  double x = 0, y = 0;  // screen pixels
  double invW = 0;      // 1 / clip w: linear in screen space, for perspective-correct lookups
  Vec4 eye;             // eye-space position, metres
};

void paintSegment(const CameraView& camera, const LineEnd& p, const LineEnd& q, const RenderLine& line, double biasM,
                  FrameBuffers& frame) {
  const int width = frame.color.width, height = frame.color.height;
  const double r = line.widthPx * 0.5;
  const double minX = std::min(p.x, q.x) - r, maxX = std::max(p.x, q.x) + r;
  const double minY = std::min(p.y, q.y) - r, maxY = std::max(p.y, q.y) + r;
  // Pixel i is touched when its centre i + 0.5 is in [min, max]; clamp before converting so
  // far-away ends cannot overflow.
  const double fx0 = std::ceil(std::clamp(minX - 0.5, -1.0, static_cast<double>(width)));
  const double fx1 = std::floor(std::clamp(maxX - 0.5, -1.0, static_cast<double>(width)));
  const double fy0 = std::ceil(std::clamp(minY - 0.5, -1.0, static_cast<double>(height)));
  const double fy1 = std::floor(std::clamp(maxY - 0.5, -1.0, static_cast<double>(height)));
  const int x0 = std::max(0, static_cast<int>(fx0)), x1 = std::min(width - 1, static_cast<int>(fx1));
  const int y0 = std::max(0, static_cast<int>(fy0)), y1 = std::min(height - 1, static_cast<int>(fy1));
  if (x0 > x1 || y0 > y1) return;
  const double dx = q.x - p.x, dy = q.y - p.y;
  const double len2 = dx * dx + dy * dy;
  const double r2 = r * r;
  for (int py = y0; py <= y1; ++py) {
    const double cy = py + 0.5;
    for (int px = x0; px <= x1; ++px) {
      const double cx = px + 0.5;
      double t = len2 > 0 ? ((cx - p.x) * dx + (cy - p.y) * dy) / len2 : 0;
      t = std::clamp(t, 0.0, 1.0);
      const double ex = p.x + t * dx - cx, ey = p.y + t * dy - cy;
      if (ex * ex + ey * ey > r2) continue;
      const std::size_t idx = static_cast<std::size_t>(py) * static_cast<std::size_t>(width) + static_cast<std::size_t>(px);
      if (line.depthTested) {
        // At the centre line's nearest point, so a line's full width shows or hides together. The
        // 3D point there is found perspective-correctly and biased exactly: interpolating the
        // ends' biased depths would under-bias the middle of segments spanning wide angles.
        const double iw = p.invW + t * (q.invW - p.invW);
        const double s = iw > 0 ? t * q.invW / iw : t;
        const Vec4 eye = detail::lerp(p.eye, q.eye, s);
        const double x = p.x + t * dx, y = p.y + t * dy;
        const double bias = drapedDepthBiasM(camera, frame, x, y, biasM, line.depthSlopeBiasPx);
        const double d = detail::eyeToDepth01(camera.projection, detail::pullTowardsEye(camera.projection, eye, bias));
        if (!(d <= terrainDepthAt(frame, x, y))) continue;
      }
      frame.color.rgb[idx * 3] = line.rgb[0];
      frame.color.rgb[idx * 3 + 1] = line.rgb[1];
      frame.color.rgb[idx * 3 + 2] = line.rgb[2];
    }
  }
}

// Ends of a segment after near-plane clipping, as screen points with biased depth. False when
// the segment is wholly behind the near plane.
bool projectSegment(const CameraView& camera, const Enu& a, const Enu& b, LineEnd& pa, LineEnd& pb) {
  Vec4 ea = detail::transformPoint(camera.view, a.e, a.n, a.u);
  Vec4 eb = detail::transformPoint(camera.view, b.e, b.n, b.u);
  const Vec4 ca = detail::transform(camera.projection, ea);
  const Vec4 cb = detail::transform(camera.projection, eb);
  const double da = ca.z + ca.w, db = cb.z + cb.w;  // >= 0: in front of the near plane
  if (!(da >= 0) && !(db >= 0)) return false;
  if (!(da >= 0) || !(db >= 0)) {
    // Cut from the inside end towards the outside one (eye space is linear in clip space).
    const bool aIn = da >= 0;
    const double t = aIn ? da / (da - db) : db / (db - da);
    if (aIn)
      eb = detail::lerp(ea, eb, t);
    else
      ea = detail::lerp(eb, ea, t);
  }
  auto toEnd = [&](const Vec4& eye, LineEnd& out) {
    const Vec4 c = detail::transform(camera.projection, eye);
    if (!(c.w > 0)) return false;
    out.x = (c.x / c.w + 1) * 0.5 * camera.width;
    out.y = (1 - c.y / c.w) * 0.5 * camera.height;
    out.invW = 1 / c.w;
    out.eye = eye;
    return std::isfinite(out.x) && std::isfinite(out.y);
  };
  return toEnd(ea, pa) && toEnd(eb, pb);
}

}  // namespace

void drawLines(const CameraView& camera, std::span<const RenderLine> lines, FrameBuffers& frame) {
  if (!detail::validViewport(camera) || frame.color.width != camera.width ||
      frame.color.height != camera.height || frame.depth.size() * 3 != frame.color.rgb.size() ||
      frame.depth.size() != static_cast<std::size_t>(camera.width) * static_cast<std::size_t>(camera.height))
    return;
  for (const RenderLine& line : lines) {
    if (!(line.widthPx > 0) || !std::isfinite(line.widthPx)) continue;
    const double bias = std::isfinite(line.depthBiasM) ? line.depthBiasM : 0;
    if (line.points.size() == 1) {
      LineEnd p;
      if (projectSegment(camera, line.points[0], line.points[0], p, p)) paintSegment(camera, p, p, line, bias, frame);
      continue;
    }
    for (std::size_t i = 0; i + 1 < line.points.size(); ++i) {
      LineEnd p, q;
      if (projectSegment(camera, line.points[i], line.points[i + 1], p, q))
        paintSegment(camera, p, q, line, bias, frame);
    }
  }
}

}  // namespace clearroute
