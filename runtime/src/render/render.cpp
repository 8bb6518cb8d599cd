// Triangle rasterisation for the reference renderer (render.h): camera helpers, terrain, car.
//
// Pipeline per mesh: with MeshClusters, a run of triangles whose vertices' box lies outside one
// frustum plane is skipped whole (it holds only triangles the outcodes would reject). Every
// vertex still in play gets a clip-space outcode; triangles entirely outside one frustum plane
// are rejected by them. The vertices of the others are projected (once, lazily)
// and snapped to a 1/256-pixel fixed-point grid; triangles wholly in front of the near plane and
// inside a guard band go straight to the edge-function rasteriser, the rare rest (crossing the
// near plane or far off screen) are clipped in homogeneous space first. Integer edge functions on
// the snapped grid make the top-left rule exact, hence watertight meshes; depth and attributes
// are interpolated on the unsnapped triangle, so depth matches a ray cast through the pixel
// centre. Each row's covered pixels are solved from the integer edge functions (no per-pixel
// edge test), and depth is tested before anything else is interpolated. Every speed-up here keeps
// the output bit-identical (checked on all 766 sampled frames of the Andorra drive).
#include "render_internal.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>
#include <span>
#include <utility>
#include <vector>

namespace clearroute {

using detail::transformPoint;
using detail::Vec4;

namespace {


// Sub-pixel precision of snapped vertices: 8 bits, as in common GPUs. Edge-function products stay
// far below 2^63 for any position inside the guard band (|x|, |y| <= kGuard * w in clip space).
constexpr int kSubBits = 8;
constexpr std::int64_t kSub = 1 << kSubBits;
constexpr std::int64_t kHalf = kSub / 2;
constexpr double kGuard = 16;

// Outcodes. The six frustum bits reject triangles wholly outside one plane; kNeedsClip sends a
// triangle through homogeneous clipping; kInvalid (non-finite data) drops it.
enum : std::uint8_t {
  kNear = 1,
  kFar = 2,
  kLeft = 4,
  kRight = 8,
  kBottom = 16,
  kTop = 32,
  kOutsideGuard = 64,
  kInvalid = 128,
};
constexpr std::uint8_t kFrustumBits = kNear | kFar | kLeft | kRight | kBottom | kTop;
constexpr std::uint8_t kNeedsClip = kNear | kOutsideGuard;

std::uint8_t outcode(const Vec4& c) {
  if (!std::isfinite(c.x) || !std::isfinite(c.y) || !std::isfinite(c.z) || !std::isfinite(c.w)) return kInvalid;
  std::uint8_t code = 0;
  if (c.z < -c.w || !(c.w > 0)) code |= kNear;
  if (c.z > c.w) code |= kFar;
  if (c.x < -c.w) code |= kLeft;
  if (c.x > c.w) code |= kRight;
  if (c.y < -c.w) code |= kBottom;
  if (c.y > c.w) code |= kTop;
  if (std::abs(c.x) > kGuard * c.w || std::abs(c.y) > kGuard * c.w) code |= kOutsideGuard;
  return code;
}

// A vertex on the screen: snapped position (1/256 px), depth in [0, 1] (affine in screen space,
// so interpolated linearly) and 1/w with the perspective-divided attributes (interpolated
// linearly, then divided by the interpolated 1/w: perspective-correct).
struct ScreenVert {
  std::int32_t X = 0, Y = 0;
  double sx = 0, sy = 0;  // unsnapped, pixels: attributes are interpolated on the true triangle
  double z01 = 0;
  float invW = 0, uw = 0, vw = 0, sw = 0;
};

// A vertex in clip space with its attributes, for the clipping path.
struct ClipVert {
  Vec4 c;
  double u = 0, v = 0, s = 1;
};

// Round to nearest (halves away from zero on the positive side, up on the negative): inline,
// unlike std::llround, which is a libm call in the vertex loop. |v| stays far below 2^62 here.
std::int64_t roundToInt(double v) {
  const double r = v + 0.5;
  auto i = static_cast<std::int64_t>(r);
  if (static_cast<double>(i) > r) --i;
  return i;
}

ScreenVert toScreen(const ClipVert& v, int width, int height) {
  const double invW = 1 / v.c.w;
  const double sx = (v.c.x * invW + 1) * 0.5 * width;
  const double sy = (1 - v.c.y * invW) * 0.5 * height;
  ScreenVert out;
  out.X = static_cast<std::int32_t>(roundToInt(sx * kSub));
  out.Y = static_cast<std::int32_t>(roundToInt(sy * kSub));
  out.sx = sx;
  out.sy = sy;
  out.z01 = 0.5 * v.c.z * invW + 0.5;
  out.invW = static_cast<float>(invW);
  out.uw = static_cast<float>(v.u * invW);
  out.vw = static_cast<float>(v.v * invW);
  out.sw = static_cast<float>(v.s * invW);
  return out;
}

std::int64_t floorDiv(std::int64_t a, std::int64_t b) { return a >= 0 ? a / b : -((-a + b - 1) / b); }

// Top-left rule for the orientation used below (edge functions positive inside, screen y down):
// an edge owns the pixel centres exactly on it when it is a left edge (going up the screen) or a
// top edge (horizontal, going right). Swapping an edge's direction flips the answer, so of two
// triangles sharing an edge exactly one owns it.
bool ownsEdge(std::int64_t dx, std::int64_t dy) { return dy < 0 || (dy == 0 && dx > 0); }

// The perspective-divided attributes (1/w, u/w, v/w, shade/w) as planes over the screen:
// value = base + dx * (x - ax) + dy * (y - ay).
struct AttributePlanes {
  std::array<double, 4> base{}, dx{}, dy{};
};

// Calls fn(pixelIndex, planes, x - ax, y - ay) for every pixel centre covered by the triangle, in
// row-major order, that passes the depth test (when depth is not null: nearer than the stored
// value, which is then replaced). Coverage uses the snapped
// positions (exact fill rule); the weights use the unsnapped ones, because at grazing angles a
// 1/512-pixel snap moves the depth of a far triangle by metres. Returns without drawing for
// degenerate triangles and, when cull is set, back faces (clockwise on the screen).
template <typename Fn>
void rasterTriangle(const ScreenVert& v0, const ScreenVert& v1, const ScreenVert& v2, int width, int height,
                    bool cull, float* depth, Fn&& fn) {
  const std::int64_t area = (std::int64_t{v1.X} - v0.X) * (std::int64_t{v2.Y} - v0.Y) -
                            (std::int64_t{v2.X} - v0.X) * (std::int64_t{v1.Y} - v0.Y);
  if (area == 0) return;
  // With y down, a counter-clockwise (front) triangle has negative area in this formula.
  if (area > 0 && cull) return;
  // Order the vertices so that the edge functions below are positive inside.
  const ScreenVert& a = v0;
  const ScreenVert& b = area > 0 ? v1 : v2;
  const ScreenVert& c = area > 0 ? v2 : v1;
  const std::int64_t area2 = area < 0 ? -area : area;

  const std::int64_t minX = std::min({a.X, b.X, c.X}), maxX = std::max({a.X, b.X, c.X});
  const std::int64_t minY = std::min({a.Y, b.Y, c.Y}), maxY = std::max({a.Y, b.Y, c.Y});
  // Pixels whose centre (i * 256 + 128) lies in the box.
  const std::int64_t px0 = std::max<std::int64_t>(0, -floorDiv(-(minX - kHalf), kSub));
  const std::int64_t px1 = std::min<std::int64_t>(width - 1, floorDiv(maxX - kHalf, kSub));
  const std::int64_t py0 = std::max<std::int64_t>(0, -floorDiv(-(minY - kHalf), kSub));
  const std::int64_t py1 = std::min<std::int64_t>(height - 1, floorDiv(maxY - kHalf, kSub));
  if (px0 > px1 || py0 > py1) return;

  // Edge k is opposite vertex k: E(p) = (q.x - p0.x) * (p.y - p0.y) - (q.y - p0.y) * (p.x - p0.x)
  // for the edge p0 -> q, positive inside, so E_k / area2 is the barycentric weight of vertex k.
  struct Edge {
    std::int64_t stepX, stepY, row, bias;
  };
  const std::int64_t startX = px0 * kSub + kHalf, startY = py0 * kSub + kHalf;
  auto makeEdge = [&](const ScreenVert& p, const ScreenVert& q) {
    const std::int64_t dx = std::int64_t{q.X} - p.X, dy = std::int64_t{q.Y} - p.Y;
    return Edge{-dy * kSub, dx * kSub, dx * (startY - p.Y) - dy * (startX - p.X), ownsEdge(dx, dy) ? 0 : -1};
  };
  Edge e0 = makeEdge(b, c), e1 = makeEdge(c, a), e2 = makeEdge(a, b);
  // Barycentric planes l1(x, y), l2(x, y) of b and c, set up at the first covered pixel (most
  // far-away triangles cover none); from the snapped positions when the true triangle is
  // degenerate (the snapped one cannot be: its area is >= 1 unit).
  bool planes = false;
  double ax = 0, ay = 0, zdx = 0, zdy = 0;
  AttributePlanes attr;
  auto setupPlanes = [&] {
    ax = a.sx, ay = a.sy;
    double bx = b.sx, by = b.sy, cx = c.sx, cy = c.sy;
    double det = (bx - ax) * (cy - ay) - (cx - ax) * (by - ay);
    if (!(det > 1e-9)) {
      constexpr double s = 1.0 / kSub;
      ax = a.X * s, ay = a.Y * s, bx = b.X * s, by = b.Y * s, cx = c.X * s, cy = c.Y * s;
      det = static_cast<double>(area2) * s * s;
    }
    const double inv = 1 / det;
    const double l1dx = (cy - ay) * inv, l1dy = -(cx - ax) * inv;
    const double l2dx = -(by - ay) * inv, l2dy = (bx - ax) * inv;
    zdx = l1dx * (b.z01 - a.z01) + l2dx * (c.z01 - a.z01);
    zdy = l1dy * (b.z01 - a.z01) + l2dy * (c.z01 - a.z01);
    const std::array<double, 4> va{a.invW, a.uw, a.vw, a.sw}, vb{b.invW, b.uw, b.vw, b.sw}, vc{c.invW, c.uw, c.vw, c.sw};
    for (std::size_t k = 0; k < 4; ++k) {
      attr.base[k] = va[k];
      attr.dx[k] = l1dx * (vb[k] - va[k]) + l2dx * (vc[k] - va[k]);
      attr.dy[k] = l1dy * (vb[k] - va[k]) + l2dy * (vc[k] - va[k]);
    }
    planes = true;
  };
  // Each row's covered pixels form one run; it is solved exactly from the integer edge functions
  // (pixel px0 + i is inside edge k when row_k + bias_k + i * stepX_k >= 0), so the loop visits
  // only covered pixels, with no per-pixel edge test and no mispredicted branch at the run's ends.
  const std::int64_t lastI = px1 - px0;
  auto clampRun = [](const Edge& e, std::int64_t& lo, std::int64_t& hi) {
    const std::int64_t v = e.row + e.bias;
    if (e.stepX > 0) {
      if (v < 0) lo = std::max(lo, (-v + e.stepX - 1) / e.stepX);
    } else if (e.stepX < 0) {
      if (v < 0) hi = -1;
      else hi = std::min(hi, v / -e.stepX);
    } else if (v < 0) {
      hi = -1;
    }
  };
  for (std::int64_t py = py0; py <= py1; ++py) {
    std::int64_t lo = 0, hi = lastI;
    clampRun(e0, lo, hi);
    clampRun(e1, lo, hi);
    clampRun(e2, lo, hi);
    const std::size_t rowBase = static_cast<std::size_t>(py) * static_cast<std::size_t>(width);
    for (std::int64_t px = px0 + lo; px <= px0 + hi; ++px) {
      if (!planes) setupPlanes();
      const double xc = static_cast<double>(px) + 0.5 - ax, yc = static_cast<double>(py) + 0.5 - ay;
      const std::size_t idx = rowBase + static_cast<std::size_t>(px);
      // Depth first, from its own plane: most covered pixels that fail need nothing else.
      const float z = static_cast<float>(a.z01 + zdx * xc + zdy * yc);
      if (depth == nullptr || z < depth[idx]) {
        if (depth != nullptr) depth[idx] = z;
        fn(idx, attr, xc, yc);
      }
    }
    e0.row += e0.stepY;
    e1.row += e1.stepY;
    e2.row += e2.stepY;
  }
}

// Clips a clip-space polygon against the near plane (z >= -w) and the guard band, then draws it
// as a fan. Intersections are always computed from the inside vertex towards the outside one, so
// an edge shared by two triangles is cut at bit-identical points and stays watertight.
template <typename Fn>
void clipAndRaster(const ClipVert* in, int count, int width, int height, bool cull, float* depth, Fn&& fn) {
  constexpr int kMax = 16;
  ClipVert bufA[kMax], bufB[kMax];
  for (int i = 0; i < count; ++i) bufA[i] = in[i];
  ClipVert* cur = bufA;
  ClipVert* next = bufB;
  int n = count;
  auto planeDistance = [](int plane, const Vec4& c) {
    switch (plane) {
      case 0: return c.z + c.w;
      case 1: return kGuard * c.w - c.x;
      case 2: return kGuard * c.w + c.x;
      case 3: return kGuard * c.w - c.y;
      default: return kGuard * c.w + c.y;
    }
  };
  for (int plane = 0; plane < 5 && n > 0; ++plane) {
    int m = 0;
    for (int i = 0; i < n; ++i) {
      const ClipVert& p = cur[i];
      const ClipVert& q = cur[(i + 1) % n];
      const double dp = planeDistance(plane, p.c), dq = planeDistance(plane, q.c);
      const bool pin = dp >= 0, qin = dq >= 0;
      if (pin && m < kMax) next[m++] = p;
      if (pin != qin && m < kMax) {
        const ClipVert& inV = pin ? p : q;
        const ClipVert& outV = pin ? q : p;
        const double din = pin ? dp : dq, dout = pin ? dq : dp;
        const double t = din / (din - dout);
        ClipVert r;
        r.c = detail::lerp(inV.c, outV.c, t);
        r.u = inV.u + t * (outV.u - inV.u);
        r.v = inV.v + t * (outV.v - inV.v);
        r.s = inV.s + t * (outV.s - inV.s);
        next[m++] = r;
      }
    }
    std::swap(cur, next);
    n = m;
  }
  if (n < 3) return;
  // After the near clip w >= near > 0... except for degenerate projections; drop those.
  ScreenVert sv[kMax];
  for (int i = 0; i < n; ++i) {
    if (!(cur[i].c.w > 0)) return;
    sv[i] = toScreen(cur[i], width, height);
  }
  for (int i = 1; i + 1 < n; ++i) rasterTriangle(sv[0], sv[i], sv[i + 1], width, height, cull, depth, fn);
}

Rgb8 shadeColor(const Rgb8& c, double s) {
  Rgb8 out;
  for (int k = 0; k < 3; ++k) {
    const double v = c[static_cast<std::size_t>(k)] * s + 0.5;
    out[static_cast<std::size_t>(k)] = static_cast<std::uint8_t>(v >= 255 ? 255 : (v > 0 ? v : 0));
  }
  return out;
}

bool validImage(const Image* img) {
  return img != nullptr && img->width > 0 && img->height > 0 &&
         img->rgb.size() == static_cast<std::size_t>(img->width) * static_cast<std::size_t>(img->height) * 3;
}

// A texture's constants for the per-pixel sampler, copied out of the Image into plain values so
// the compiler keeps them in registers: the frame's byte stores may alias anything reached
// through a reference, which made it reload them for every pixel.
struct TextureView {
  const std::uint8_t* rgb = nullptr;
  int width = 0, height = 0;
  double w = 0, h = 0, maxX = 0, maxY = 0;  // width, height, width - 1, height - 1
};

TextureView viewOf(const Image& img) {
  return {img.rgb.data(), img.width, img.height, static_cast<double>(img.width), static_cast<double>(img.height),
          static_cast<double>(img.width - 1), static_cast<double>(img.height - 1)};
}

// Bilinear sample, clamped to the edge, u right and v down the image (glTF), texel centres at
// (i + 0.5) / size, in fixed point: 8-bit sub-texel weights, result scaled by 65536 (exact when
// the four texels agree). Integer arithmetic halves the cost of the float version, and the
// texture lookup is the single largest per-pixel cost. Non-finite coordinates clamp to texel 0.
inline void sampleBilinear(const TextureView& img, double u, double v, std::uint32_t out[3]) {
  double tx = u * img.w - 0.5, ty = v * img.h - 0.5;
  tx = tx > 0 ? (tx < img.maxX ? tx : img.maxX) : 0;
  ty = ty > 0 ? (ty < img.maxY ? ty : img.maxY) : 0;
  const int ix = static_cast<int>(tx * 256), iy = static_cast<int>(ty * 256);
  const int x0 = ix >> 8, y0 = iy >> 8;
  const int fx = ix & 255, fy = iy & 255;
  const std::size_t stride = static_cast<std::size_t>(img.width) * 3;
  const std::uint8_t* p00 = img.rgb + static_cast<std::size_t>(y0) * stride + static_cast<std::size_t>(x0) * 3;
  const std::uint8_t* p10 = x0 + 1 < img.width ? p00 + 3 : p00;
  const std::size_t down = y0 + 1 < img.height ? stride : 0;
  const std::uint8_t* p01 = p00 + down;
  const std::uint8_t* p11 = p10 + down;
  // top = p00 * 256 + (p10 - p00) * fx, bottom likewise, out = top * 256 + (bottom - top) * fy,
  // expanded into four texel weights (the same integers, fewer dependent steps).
  const int w00 = (256 - fx) * (256 - fy), w10 = fx * (256 - fy), w01 = (256 - fx) * fy, w11 = fx * fy;
  for (int k = 0; k < 3; ++k)
    out[k] = static_cast<std::uint32_t>(p00[k] * w00 + p10[k] * w10 + p01[k] * w01 + p11[k] * w11);
}

// The six frustum planes of a view-projection matrix as world-space half-spaces a . p + b >= 0
// (left, right, bottom, top, near, far): clip x + w, w - x, y + w, w - y, z + w, w - z.
struct FrustumPlanes {
  std::array<std::array<double, 4>, 6> p{};
};

FrustumPlanes frustumPlanes(const Mat4& m) {
  auto row = [&](int r) { return std::array<double, 4>{m[static_cast<std::size_t>(r)], m[static_cast<std::size_t>(4 + r)],
                                                       m[static_cast<std::size_t>(8 + r)], m[static_cast<std::size_t>(12 + r)]}; };
  const auto x = row(0), y = row(1), z = row(2), w = row(3);
  FrustumPlanes f;
  for (std::size_t k = 0; k < 4; ++k) {
    f.p[0][k] = w[k] + x[k];
    f.p[1][k] = w[k] - x[k];
    f.p[2][k] = w[k] + y[k];
    f.p[3][k] = w[k] - y[k];
    f.p[4][k] = w[k] + z[k];
    f.p[5][k] = w[k] - z[k];
  }
  return f;
}

// True when the axis-aligned box of the listed vertices lies wholly on the outside of one plane,
// by a margin far above the rounding of the per-vertex outcodes (1e-6 relative), so each of those
// vertices has that plane's outcode bit and every triangle made of them would be rejected anyway.
// A NaN coordinate is left out of the box (the comparisons below are false for it): its
// triangles are dropped per triangle anyway (kInvalid). An infinite one makes the box infinite,
// and the plane test then fails (NaN or -inf + inf), so the run is drawn triangle by triangle.
bool boxOutsideFrustum(const FrustumPlanes& f, std::span<const float> positions, std::span<const std::uint32_t> used,
                       std::size_t nv) {
  float lo[3] = {std::numeric_limits<float>::infinity(), std::numeric_limits<float>::infinity(),
                 std::numeric_limits<float>::infinity()};
  float hi[3] = {-lo[0], -lo[1], -lo[2]};
  for (const std::uint32_t i : used) {
    if (i >= nv) continue;
    const float* p = positions.data() + 3 * static_cast<std::size_t>(i);
    for (int a = 0; a < 3; ++a) {
      lo[a] = p[a] < lo[a] ? p[a] : lo[a];
      hi[a] = p[a] > hi[a] ? p[a] : hi[a];
    }
  }
  if (!(lo[0] <= hi[0] && lo[1] <= hi[1] && lo[2] <= hi[2])) return true;  // no finite vertex: nothing drawable
  const double c[3] = {0.5 * (static_cast<double>(lo[0]) + hi[0]), 0.5 * (static_cast<double>(lo[1]) + hi[1]),
                       0.5 * (static_cast<double>(lo[2]) + hi[2])};
  const double h[3] = {0.5 * (static_cast<double>(hi[0]) - lo[0]), 0.5 * (static_cast<double>(hi[1]) - lo[1]),
                       0.5 * (static_cast<double>(hi[2]) - lo[2])};
  for (const auto& q : f.p) {
    double centre = q[3], reach = 0, scale = std::abs(q[3]);
    for (std::size_t a = 0; a < 3; ++a) {
      centre += q[a] * c[a];
      reach += std::abs(q[a]) * h[a];
      scale += std::abs(q[a]) * (std::abs(c[a]) + h[a]);
    }
    if (centre + reach < -1e-6 * scale) return true;
  }
  return false;
}

void drawMesh(const CameraView& camera, const Mat4& viewProj, const RenderMesh& mesh, FrameBuffers& frame,
              const ShadingOptions& shading, std::vector<ScreenVert>& screen, std::vector<std::uint8_t>& codes,
              std::vector<std::uint8_t>& doneScratch) {
  const std::size_t nv = mesh.positions.size() / 3;
  const bool hasNormals = mesh.normals.size() >= nv * 3;
  const bool hasUv = mesh.texcoords.size() >= nv * 2;
  const Image* tex = hasUv && validImage(mesh.texture) ? mesh.texture : nullptr;
  const double ambient = std::clamp(shading.ambient, 0.0, 1.0);
  const auto& sun = shading.sunDirection;
  const int width = camera.width, height = camera.height;

  // Vertex stage. The per-vertex shade is Lambert on the mesh's original normal.
  auto vertex = [&](std::size_t i) {
    ClipVert v;
    v.c = transformPoint(viewProj, mesh.positions[3 * i], mesh.positions[3 * i + 1], mesh.positions[3 * i + 2]);
    if (hasUv) {
      v.u = mesh.texcoords[2 * i];
      v.v = mesh.texcoords[2 * i + 1];
    }
    if (hasNormals && ambient < 1) {
      const double d = mesh.normals[3 * i] * sun[0] + mesh.normals[3 * i + 1] * sun[1] + mesh.normals[3 * i + 2] * sun[2];
      v.s = ambient + (1 - ambient) * (d > 0 ? d : 0);
    }
    return v;
  };
  // Outcodes per vertex (lazily with clusters, else for all); screen positions and attributes only
  // for the vertices of triangles that survive frustum rejection.
  screen.resize(nv);
  codes.resize(nv);
  std::vector<std::uint8_t>& done = doneScratch;
  done.assign(nv, 0);  // bit 1: screen[i] is set; bit 2: codes[i] is set
  auto codeOf = [&](std::size_t i) {
    return outcode(transformPoint(viewProj, mesh.positions[3 * i], mesh.positions[3 * i + 1], mesh.positions[3 * i + 2]));
  };
  const MeshClusters* clusters = mesh.clusters;
  if (clusters != nullptr && (clusters->indexCount != mesh.indices.size() || clusters->firstTriangle.empty() ||
                              clusters->firstVertex.size() != clusters->firstTriangle.size()))
    clusters = nullptr;
  if (clusters == nullptr)
    for (std::size_t i = 0; i < nv; ++i) codes[i] = codeOf(i);
  auto screenOf = [&](std::uint32_t i) -> const ScreenVert& {
    if (!(done[i] & 1)) {
      screen[i] = toScreen(vertex(i), width, height);
      done[i] |= 1;
    }
    return screen[i];
  };

  float* depth = frame.depth.data();
  std::uint8_t* const rgb = frame.color.rgb.data();
  const Rgb8 base = shading.baseColor;
  const bool textured = tex != nullptr;
  const TextureView texture = textured ? viewOf(*tex) : TextureView{};
  // Captures by value: see TextureView.
  auto pixel = [rgb, base, textured, texture](std::size_t idx, const AttributePlanes& p, double xc, double yc) {
    auto at = [&](std::size_t k) { return p.base[k] + p.dx[k] * xc + p.dy[k] * yc; };
    const double w = 1 / at(0);
    const double s = at(3) * w;
    std::uint8_t* out = rgb + idx * 3;
    if (textured) {
      std::uint32_t t[3];
      sampleBilinear(texture, at(1) * w, at(2) * w, t);
      // Shade in 1/256 steps (below one 8-bit level of error), saturated.
      const double s256 = s * 256 + 0.5;
      const std::uint64_t shade = s256 > 0 ? (s256 < 1024 ? static_cast<std::uint64_t>(s256) : 1024) : 0;
      for (int k = 0; k < 3; ++k) {
        const std::uint64_t val = (t[k] * shade + (std::uint64_t{1} << 23)) >> 24;
        out[k] = static_cast<std::uint8_t>(val > 255 ? 255 : val);
      }
    } else {
      const Rgb8 col = shadeColor(base, s);
      out[0] = col[0];
      out[1] = col[1];
      out[2] = col[2];
    }
  };

  const std::size_t nt = mesh.indices.size() / 3;
  auto drawTriangles = [&](std::size_t first, std::size_t last) {
    for (std::size_t t = first; t < last; ++t) {
      const std::uint32_t i0 = mesh.indices[3 * t], i1 = mesh.indices[3 * t + 1], i2 = mesh.indices[3 * t + 2];
      if (i0 >= nv || i1 >= nv || i2 >= nv) continue;  // bad data: skip the triangle
      const std::uint8_t c0 = codes[i0], c1 = codes[i1], c2 = codes[i2];
      if ((c0 | c1 | c2) & kInvalid) continue;
      if (c0 & c1 & c2 & kFrustumBits) continue;
      if ((c0 | c1 | c2) & kNeedsClip) {
        const ClipVert poly[3] = {vertex(i0), vertex(i1), vertex(i2)};
        clipAndRaster(poly, 3, width, height, shading.cullBackFaces, depth, pixel);
      } else {
        rasterTriangle(screenOf(i0), screenOf(i1), screenOf(i2), width, height, shading.cullBackFaces, depth, pixel);
      }
    }
  };
  if (clusters == nullptr) {
    drawTriangles(0, nt);
    return;
  }
  const FrustumPlanes planes = frustumPlanes(viewProj);
  const std::size_t runs = clusters->firstTriangle.size();
  for (std::size_t c = 0; c < runs; ++c) {
    const std::size_t first = clusters->firstTriangle[c];
    const std::size_t last = c + 1 < runs ? clusters->firstTriangle[c + 1] : nt;
    const std::size_t v0 = clusters->firstVertex[c];
    const std::size_t v1 = c + 1 < runs ? clusters->firstVertex[c + 1] : clusters->vertices.size();
    if (first > last || last > nt || v0 > v1 || v1 > clusters->vertices.size()) {
      drawTriangles(first, nt);  // a malformed cluster list: draw the rest without it
      return;
    }
    const std::span<const std::uint32_t> used(clusters->vertices.data() + v0, v1 - v0);
    if (boxOutsideFrustum(planes, mesh.positions, used, nv)) continue;
    for (const std::uint32_t i : used)
      if (i < nv && !(done[i] & 2)) {
        codes[i] = codeOf(i);
        done[i] |= 2;
      }
    drawTriangles(first, last);
  }
}

}  // namespace

MeshClusters buildMeshClusters(std::span<const std::uint32_t> indices) {
  MeshClusters out;
  out.indexCount = indices.size();
  const std::size_t nt = indices.size() / 3;
  for (std::size_t first = 0; first < nt; first += kClusterTriangles) {
    const std::size_t last = std::min(nt, first + kClusterTriangles);
    out.firstTriangle.push_back(static_cast<std::uint32_t>(first));
    out.firstVertex.push_back(static_cast<std::uint32_t>(out.vertices.size()));
    const auto begin = out.vertices.end() - out.vertices.begin();
    out.vertices.insert(out.vertices.end(), indices.begin() + static_cast<std::ptrdiff_t>(3 * first),
                        indices.begin() + static_cast<std::ptrdiff_t>(3 * last));
    std::sort(out.vertices.begin() + begin, out.vertices.end());
    out.vertices.erase(std::unique(out.vertices.begin() + begin, out.vertices.end()), out.vertices.end());
  }
  return out;
}

double biasedDepth01(const CameraView& camera, const Enu& p, double biasM) {
  const Vec4 eye = transformPoint(camera.view, p.e, p.n, p.u);
  return detail::eyeToDepth01(camera.projection, detail::pullTowardsEye(camera.projection, eye, biasM));
}

void clearFrame(const CameraView& camera, FrameBuffers& frame, const ShadingOptions& shading) {
  const bool ok = detail::validViewport(camera);
  const std::size_t n = ok ? static_cast<std::size_t>(camera.width) * static_cast<std::size_t>(camera.height) : 0;
  frame.color.width = ok ? camera.width : 0;
  frame.color.height = ok ? camera.height : 0;
  frame.color.rgb.resize(n * 3);
  // One row of sky, then row copies: a byte loop through the vector reloads its data pointer
  // after every store (bytes may alias it).
  std::uint8_t* const rgb = frame.color.rgb.data();
  const std::size_t row = ok ? static_cast<std::size_t>(camera.width) * 3 : 0;
  const Rgb8 sky = shading.sky;
  for (std::size_t i = 0; i < row; i += 3) {
    rgb[i] = sky[0];
    rgb[i + 1] = sky[1];
    rgb[i + 2] = sky[2];
  }
  for (std::size_t r = 1; ok && r < static_cast<std::size_t>(camera.height); ++r) std::memcpy(rgb + r * row, rgb, row);
  frame.depth.assign(n, 1.0f);
}

void renderTerrain(const CameraView& camera, std::span<const RenderMesh> meshes, const DistantLayer& distant,
                   FrameBuffers& frame, const ShadingOptions& shading) {
  clearFrame(camera, frame, shading);
  if (!detail::validViewport(camera)) return;
  // Scratch reused across frames on the same thread: a frame of a few tiles transforms ~250k
  // vertices, and reallocating their screen positions every frame costs measurable time.
  thread_local std::vector<ScreenVert> screen;
  thread_local std::vector<std::uint8_t> codes;
  thread_local std::vector<std::uint8_t> done;
  if (!distant.meshes.empty() && distant.camera.width == camera.width && distant.camera.height == camera.height) {
    const Mat4 distantViewProj = multiply(distant.camera.projection, distant.camera.view);
    for (const RenderMesh& mesh : distant.meshes)
      drawMesh(distant.camera, distantViewProj, mesh, frame, shading, screen, codes, done);
    std::fill(frame.depth.begin(), frame.depth.end(), 1.0f);
  }
  const Mat4 viewProj = multiply(camera.projection, camera.view);
  for (const RenderMesh& mesh : meshes) drawMesh(camera, viewProj, mesh, frame, shading, screen, codes, done);
}

void renderTerrain(const CameraView& camera, std::span<const RenderMesh> meshes, FrameBuffers& frame,
                   const ShadingOptions& shading) {
  renderTerrain(camera, meshes, DistantLayer{camera, {}}, frame, shading);
}

void drawCar(const CameraView& camera, const Enu& position, double headingRad, FrameBuffers& frame) {
  if (!detail::validViewport(camera) || frame.color.width != camera.width ||
      frame.color.height != camera.height || frame.depth.size() * 3 != frame.color.rgb.size())
    return;
  if (!std::isfinite(position.e) || !std::isfinite(position.n) || !std::isfinite(position.u) ||
      !std::isfinite(headingRad))
    return;
  const Mat4 viewProj = multiply(camera.projection, camera.view);
  // Forward and right in the horizontal plane (heading from east towards north); the centroid of
  // the wedge is at the position.
  const double fe = std::cos(headingRad), fn = std::sin(headingRad);
  const double re = fn, rn = -fe;
  const double tip = kCarLengthM * 2 / 3, back = kCarLengthM / 3, half = kCarWidthM / 2;
  const double pts[3][2] = {{position.e + fe * tip, position.n + fn * tip},
                            {position.e - fe * back + re * half, position.n - fn * back + rn * half},
                            {position.e - fe * back - re * half, position.n - fn * back - rn * half}};
  ClipVert poly[3];
  for (int i = 0; i < 3; ++i) poly[i].c = transformPoint(viewProj, pts[i][0], pts[i][1], position.u);
  std::uint8_t* rgb = frame.color.rgb.data();
  auto pixel = [&](std::size_t idx, const AttributePlanes&, double, double) {
    rgb[idx * 3] = kCarColor[0];
    rgb[idx * 3 + 1] = kCarColor[1];
    rgb[idx * 3 + 2] = kCarColor[2];
  };
  for (const ClipVert& v : poly)
    if (outcode(v.c) & kInvalid) return;
  clipAndRaster(poly, 3, camera.width, camera.height, false, nullptr, pixel);
}

float terrainDepthAt(const FrameBuffers& frame, double x, double y) {
  const int w = frame.color.width, h = frame.color.height;
  if (!(x >= 0 && y >= 0 && x < w && y < h) ||
      frame.depth.size() != static_cast<std::size_t>(w) * static_cast<std::size_t>(h))
    return 1.0f;
  // Bilinear between the four pixel centres around (x, y), clamped at the border. NDC depth is
  // affine in screen space on a plane, so this is exact on planar terrain, where the value of the
  // nearest pixel alone would be off by half a pixel's depth gradient: hundreds of metres at
  // grazing angles a few kilometres away.
  const double fx = std::clamp(x - 0.5, 0.0, w - 1.0), fy = std::clamp(y - 0.5, 0.0, h - 1.0);
  const int x0 = static_cast<int>(fx), y0 = static_cast<int>(fy);
  const int x1 = std::min(x0 + 1, w - 1), y1 = std::min(y0 + 1, h - 1);
  const double ax = fx - x0, ay = fy - y0;
  auto at = [&](int px, int py) {
    return static_cast<double>(frame.depth[static_cast<std::size_t>(py) * static_cast<std::size_t>(w) +
                                           static_cast<std::size_t>(px)]);
  };
  const double top = at(x0, y0) + ax * (at(x1, y0) - at(x0, y0));
  const double bottom = at(x0, y1) + ax * (at(x1, y1) - at(x0, y1));
  return static_cast<float>(top + ay * (bottom - top));
}

double terrainDepthSlopeM(const CameraView& camera, const FrameBuffers& frame, double x, double y) {
  const int w = frame.color.width, h = frame.color.height;
  if (!(x >= 0 && y >= 0 && x < w && y < h) ||
      frame.depth.size() != static_cast<std::size_t>(w) * static_cast<std::size_t>(h))
    return 0;
  const int px = static_cast<int>(x), py = static_cast<int>(y);
  // Eye depth (metres) of a pixel's depth value; NaN for an empty pixel.
  const Mat4& m = camera.projection;
  auto eyeDepth = [&](int i, int j) {
    const double d01 = frame.depth[static_cast<std::size_t>(j) * static_cast<std::size_t>(w) + static_cast<std::size_t>(i)];
    if (!(d01 < 1)) return std::numeric_limits<double>::quiet_NaN();
    const double ndc = 2 * d01 - 1, den = ndc * m[11] - m[10];
    return std::abs(den) > 0 ? -(m[14] - ndc * m[15]) / den : std::numeric_limits<double>::quiet_NaN();
  };
  const double centre = eyeDepth(px, py);
  if (!std::isfinite(centre)) return 0;
  auto axis = [&](int dx, int dy) {
    double best = std::numeric_limits<double>::infinity();
    for (const int sign : {-1, 1}) {
      const int i = px + sign * dx, j = py + sign * dy;
      if (i < 0 || j < 0 || i >= w || j >= h) continue;
      const double z = eyeDepth(i, j);
      if (std::isfinite(z)) best = std::min(best, std::abs(z - centre));
    }
    return std::isfinite(best) ? best : 0.0;
  };
  return std::max(axis(1, 0), axis(0, 1));
}

double drapedDepthBiasM(const CameraView& camera, const FrameBuffers& frame, double x, double y, double biasM,
                        double slopeBiasPx) {
  const double slope = slopeBiasPx > 0 ? slopeBiasPx * terrainDepthSlopeM(camera, frame, x, y) : 0;
  return (std::isfinite(biasM) ? biasM : 0) + (std::isfinite(slope) ? slope : 0);
}

}  // namespace clearroute
