// Reference renderer (render.h): exact checks against analytic answers and an independent ray
// caster (Moller-Trumbore through pixel centres).
#include <clearroute/render.h>

#include "test_support.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <optional>
#include <random>
#include <tuple>
#include <vector>

using namespace clearroute;

namespace {

struct OwnedMesh {
  std::vector<float> positions, normals, texcoords;
  std::vector<std::uint32_t> indices;
  RenderMesh view(const Image* texture = nullptr) const { return {positions, normals, texcoords, indices, texture}; }
  void vertex(double e, double n, double u, double tu = 0, double tv = 0) {
    positions.insert(positions.end(), {static_cast<float>(e), static_cast<float>(n), static_cast<float>(u)});
    normals.insert(normals.end(), {0.f, 0.f, 1.f});
    texcoords.insert(texcoords.end(), {static_cast<float>(tu), static_cast<float>(tv)});
  }
  void tri(std::uint32_t a, std::uint32_t b, std::uint32_t c) { indices.insert(indices.end(), {a, b, c}); }
};

CameraView makeCamera(Enu eye, Enu target, Enu up, double fovy, int w, int h, double nearM, double farM) {
  CameraView c;
  c.view = lookAt(eye, target, up);
  c.projection = perspective(fovy, static_cast<double>(w) / h, nearM, farM);
  c.width = w;
  c.height = h;
  return c;
}

// Looking straight down from D = H / 2 m with a 90 degree square view: 1 m = 1 px,
// screen x = e + W / 2, y = H / 2 - n.
CameraView topDown(int size) {
  return makeCamera({0, 0, size / 2.0}, {0, 0, 0}, {0, 1, 0}, 90, size, size, 1, 1000);
}

std::optional<Mat4> invert(const Mat4& m) {
  // Gauss-Jordan on a row-major copy.
  double a[4][8];
  for (int r = 0; r < 4; ++r)
    for (int c = 0; c < 4; ++c) {
      a[r][c] = m[static_cast<std::size_t>(c * 4 + r)];
      a[r][c + 4] = r == c ? 1 : 0;
    }
  for (int col = 0; col < 4; ++col) {
    int piv = col;
    for (int r = col + 1; r < 4; ++r)
      if (std::abs(a[r][col]) > std::abs(a[piv][col])) piv = r;
    if (std::abs(a[piv][col]) < 1e-300) return std::nullopt;
    for (int c = 0; c < 8; ++c) std::swap(a[col][c], a[piv][c]);
    const double d = a[col][col];
    for (int c = 0; c < 8; ++c) a[col][c] /= d;
    for (int r = 0; r < 4; ++r)
      if (r != col) {
        const double f = a[r][col];
        for (int c = 0; c < 8; ++c) a[r][c] -= f * a[col][c];
      }
  }
  Mat4 out{};
  for (int r = 0; r < 4; ++r)
    for (int c = 0; c < 4; ++c) out[static_cast<std::size_t>(c * 4 + r)] = a[r][c + 4];
  return out;
}

struct Ray {
  std::array<double, 3> o, d;  // world ENU, d unit
};

// The ray from the eye through screen point (x, y).
Ray pixelRay(const CameraView& cam, double x, double y) {
  const Mat4 inv = *invert(multiply(cam.projection, cam.view));
  const double nx = x / cam.width * 2 - 1, ny = 1 - y / cam.height * 2;
  auto unproject = [&](double nz) {
    std::array<double, 4> r{};
    const double v[4] = {nx, ny, nz, 1};
    for (int row = 0; row < 4; ++row)
      for (int k = 0; k < 4; ++k) r[static_cast<std::size_t>(row)] += inv[static_cast<std::size_t>(k * 4 + row)] * v[k];
    return std::array<double, 3>{r[0] / r[3], r[1] / r[3], r[2] / r[3]};
  };
  const auto a = unproject(-1), b = unproject(1);
  std::array<double, 3> d{b[0] - a[0], b[1] - a[1], b[2] - a[2]};
  const double l = std::sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]);
  return {a, {d[0] / l, d[1] / l, d[2] / l}};
}

// Moller-Trumbore, two-sided; the ray parameter of the hit or nullopt.
std::optional<double> intersect(const Ray& r, const float* p0, const float* p1, const float* p2) {
  const double e1[3] = {double{p1[0]} - p0[0], double{p1[1]} - p0[1], double{p1[2]} - p0[2]};
  const double e2[3] = {double{p2[0]} - p0[0], double{p2[1]} - p0[1], double{p2[2]} - p0[2]};
  const double pv[3] = {r.d[1] * e2[2] - r.d[2] * e2[1], r.d[2] * e2[0] - r.d[0] * e2[2], r.d[0] * e2[1] - r.d[1] * e2[0]};
  const double det = e1[0] * pv[0] + e1[1] * pv[1] + e1[2] * pv[2];
  if (std::abs(det) < 1e-12) return std::nullopt;
  const double inv = 1 / det;
  const double tv[3] = {r.o[0] - p0[0], r.o[1] - p0[1], r.o[2] - p0[2]};
  const double u = (tv[0] * pv[0] + tv[1] * pv[1] + tv[2] * pv[2]) * inv;
  if (u < 0 || u > 1) return std::nullopt;
  const double q[3] = {tv[1] * e1[2] - tv[2] * e1[1], tv[2] * e1[0] - tv[0] * e1[2], tv[0] * e1[1] - tv[1] * e1[0]};
  const double v = (r.d[0] * q[0] + r.d[1] * q[1] + r.d[2] * q[2]) * inv;
  if (v < 0 || u + v > 1) return std::nullopt;
  const double t = (e2[0] * q[0] + e2[1] * q[1] + e2[2] * q[2]) * inv;
  return t > 0 ? std::optional<double>(t) : std::nullopt;
}

std::optional<double> castRay(const Ray& r, const OwnedMesh& m) {
  std::optional<double> best;
  for (std::size_t t = 0; t + 2 < m.indices.size(); t += 3) {
    const auto h = intersect(r, &m.positions[3 * m.indices[t]], &m.positions[3 * m.indices[t + 1]],
                             &m.positions[3 * m.indices[t + 2]]);
    if (h && (!best || *h < *best)) best = h;
  }
  return best;
}

double depth01Of(const CameraView& cam, const Ray& r, double t) {
  const ScreenPoint s = projectToScreen(cam, Enu{r.o[0] + t * r.d[0], r.o[1] + t * r.d[1], r.o[2] + t * r.d[2]});
  return 0.5 * s.depthNdc + 0.5;
}

// Eye distance (along -z) of a depth-buffer value for perspective(near, far).
double linearDepth(double d01, double n, double f) {
  const double z = 2 * d01 - 1;
  return 2 * f * n / ((f + n) - z * (f - n));
}

// A grid terrain with ridges, nx x ny vertices at `spacing` m, CCW from above.
OwnedMesh gridTerrain(int nx, int ny, double spacing, double amplitude) {
  OwnedMesh m;
  for (int j = 0; j < ny; ++j)
    for (int i = 0; i < nx; ++i) {
      const double e = i * spacing, n = j * spacing;
      const double h = amplitude * (std::sin(e / 97.0) * std::cos(n / 71.0) + 0.5 * std::sin((e + 2 * n) / 43.0));
      m.vertex(e, n, h, static_cast<double>(i) / (nx - 1), 1 - static_cast<double>(j) / (ny - 1));
    }
  for (int j = 0; j + 1 < ny; ++j)
    for (int i = 0; i + 1 < nx; ++i) {
      const auto v = static_cast<std::uint32_t>(j * nx + i);
      const auto w = static_cast<std::uint32_t>(nx);
      m.tri(v, v + 1, v + w + 1);
      m.tri(v, v + w + 1, v + w);
    }
  return m;
}

std::size_t px(const FrameBuffers& f, int x, int y) { return static_cast<std::size_t>(y) * f.color.width + x; }

}  // namespace

TEST(RenderCamera, LookAtPerspectiveAndProjection) {
  const CameraView cam = makeCamera({10, 20, 30}, {10, 120, 30}, {0, 0, 1}, 60, 640, 480, 1, 1000);
  // The target is straight ahead: the screen centre, at eye distance 100.
  const ScreenPoint t = projectToScreen(cam, Enu{10, 120, 30});
  EXPECT_TRUE(t.inFront);
  EXPECT_NEAR(t.x, 320, 1e-9);
  EXPECT_NEAR(t.y, 240, 1e-9);
  EXPECT_NEAR(linearDepth(0.5 * t.depthNdc + 0.5, 1, 1000), 100, 1e-6);
  // Near and far planes map to NDC -1 and +1; up is up, east is right.
  EXPECT_NEAR(projectToScreen(cam, Enu{10, 21, 30}).depthNdc, -1, 1e-12);
  EXPECT_NEAR(projectToScreen(cam, Enu{10, 1020, 30}).depthNdc, 1, 1e-12);
  EXPECT_LT(projectToScreen(cam, Enu{10, 120, 40}).y, 240);
  EXPECT_GT(projectToScreen(cam, Enu{20, 120, 30}).x, 320);
  // The top of the 60 degree view at distance 100 is 100 * tan(30 deg) up: screen row 0.
  EXPECT_NEAR(projectToScreen(cam, Enu{10, 120, 30 + 100 * std::tan(M_PI / 6)}).y, 0, 1e-9);
  EXPECT_FALSE(projectToScreen(cam, Enu{10, 0, 30}).inFront);
  EXPECT_FALSE(projectToScreen(cam, Enu{10, 20.5, 30}).beyondNear);  // before the near plane
  // biasedDepth01 moves along the line of sight by metres.
  EXPECT_NEAR(linearDepth(biasedDepth01(cam, {10, 120, 30}, 2), 1, 1000), 98, 1e-6);
  // Degenerate up: still a valid camera looking down.
  const CameraView down = makeCamera({0, 0, 100}, {0, 0, 0}, {0, 0, 1}, 60, 100, 100, 1, 1000);
  const ScreenPoint c = projectToScreen(down, Enu{0, 0, 0});
  EXPECT_NEAR(c.x, 50, 1e-9);
  EXPECT_NEAR(c.y, 50, 1e-9);
}

TEST(RenderTerrain, TopDownMappingIsOnePixelPerMetre) {
  const CameraView cam = topDown(64);
  const ScreenPoint p = projectToScreen(cam, Enu{3.5, -7.25, 0});
  EXPECT_NEAR(p.x, 35.5, 1e-9);
  EXPECT_NEAR(p.y, 39.25, 1e-9);
}

TEST(RenderTerrain, ZBufferMatchesRayCasting) {
  const OwnedMesh terrain = gridTerrain(48, 48, 20, 60);
  const double nearM = 1, farM = 5000;
  const CameraView cam = makeCamera({300, 80, 260}, {520, 700, 0}, {0, 0, 1}, 60, 160, 120, nearM, farM);
  const RenderMesh mesh = terrain.view();
  FrameBuffers f;
  renderTerrain(cam, std::span(&mesh, 1), f, {});
  std::mt19937 rng(12345);
  int compared = 0, hits = 0, silhouette = 0;
  auto agrees = [&](int x, int y, const std::optional<double>& hit, const Ray& r) {
    const float d = f.depth[px(f, x, y)];
    if (!hit) return d == 1.0f;
    if (d >= 1.0f) return false;
    const double expected = linearDepth(depth01Of(cam, r, *hit), nearM, farM);
    return std::abs(linearDepth(d, nearM, farM) - expected) <= 0.02 + 1e-4 * expected;
  };
  for (int k = 0; k < 200; ++k) {
    const int x = static_cast<int>(rng() % 160), y = static_cast<int>(rng() % 120);
    const Ray r = pixelRay(cam, x + 0.5, y + 0.5);
    const auto hit = castRay(r, terrain);
    ++compared;
    if (hit) ++hits;
    if (agrees(x, y, hit, r)) continue;
    // Only allowed within one pixel of a silhouette: a neighbour must then show what the ray hit.
    bool neighbour = false;
    for (int dy = -1; dy <= 1; ++dy)
      for (int dx = -1; dx <= 1; ++dx) {
        const int xx = x + dx, yy = y + dy;
        if ((dx || dy) && xx >= 0 && yy >= 0 && xx < 160 && yy < 120 && agrees(xx, yy, hit, r)) neighbour = true;
      }
    EXPECT_TRUE(neighbour) << "pixel " << x << "," << y;
    ++silhouette;
  }
  EXPECT_EQ(compared, 200);
  EXPECT_GT(hits, 100);        // the view is mostly terrain...
  EXPECT_LT(hits, 200);        // ...with some sky
  EXPECT_LE(silhouette, 4);    // snapping to 1/256 px moves edges by at most 1/512 px
}

TEST(RenderTerrain, FillRuleCoversEveryPixelExactlyOnce) {
  // A 10 x 10 grid of 4 m cells from -20 to 20 m (screen 12..52): interior vertices alternately
  // exactly on pixel centres (edges and vertices through centres: the tie cases) and jittered.
  const CameraView cam = topDown(64);
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> jitter(-1.2, 1.2);  // keeps every quad convex
  OwnedMesh m;
  const int n = 11;
  for (int j = 0; j < n; ++j)
    for (int i = 0; i < n; ++i) {
      double e = -20 + 4 * i, no = -20 + 4 * j;
      if (i > 0 && j > 0 && i < n - 1 && j < n - 1) {
        if ((i + j) % 2 == 0) {
          e += 0.5;
          no += 0.5;
        } else {
          e += jitter(rng);
          no += jitter(rng);
        }
      }
      m.vertex(e, no, 0);
    }
  for (int j = 0; j + 1 < n; ++j)
    for (int i = 0; i + 1 < n; ++i) {
      const auto v = static_cast<std::uint32_t>(j * n + i);
      const auto w = static_cast<std::uint32_t>(n);
      if ((i + j) % 2) {
        m.tri(v, v + 1, v + w + 1);
        m.tri(v, v + w + 1, v + w);
      } else {
        m.tri(v, v + 1, v + w);
        m.tri(v + 1, v + w + 1, v + w);
      }
    }
  // Render every triangle alone and count the pixels each covers.
  std::vector<int> count(64 * 64, 0);
  ShadingOptions opt;
  for (std::size_t t = 0; t < m.indices.size(); t += 3) {
    OwnedMesh one = m;
    one.indices = {m.indices[t], m.indices[t + 1], m.indices[t + 2]};
    const RenderMesh mesh = one.view();
    FrameBuffers f;
    renderTerrain(cam, std::span(&mesh, 1), f, opt);
    for (std::size_t i = 0; i < count.size(); ++i) count[i] += f.depth[i] < 1.0f ? 1 : 0;
  }
  int inside = 0;
  for (int y = 0; y < 64; ++y)
    for (int x = 0; x < 64; ++x) {
      const bool in = x >= 12 && x < 52 && y >= 12 && y < 52;  // centres strictly inside the square
      EXPECT_EQ(count[static_cast<std::size_t>(y * 64 + x)], in ? 1 : 0) << x << "," << y;
      inside += in;
    }
  EXPECT_EQ(inside, 1600);
  // The whole mesh in one call covers the same pixels.
  const RenderMesh whole = m.view();
  FrameBuffers f;
  renderTerrain(cam, std::span(&whole, 1), f, opt);
  int covered = 0;
  for (float d : f.depth) covered += d < 1.0f;
  EXPECT_EQ(covered, 1600);
}

TEST(RenderTerrain, BackFacesAreCulledUnlessAsked) {
  const CameraView cam = topDown(64);
  OwnedMesh m;
  m.vertex(-10, -10, 0);
  m.vertex(10, -10, 0);
  m.vertex(10, 10, 0);
  m.tri(0, 2, 1);  // clockwise from above: a back face for a camera above
  const RenderMesh mesh = m.view();
  FrameBuffers f;
  renderTerrain(cam, std::span(&mesh, 1), f, {});
  EXPECT_EQ(std::count(f.depth.begin(), f.depth.end(), 1.0f), 64 * 64);
  ShadingOptions both;
  both.cullBackFaces = false;
  renderTerrain(cam, std::span(&mesh, 1), f, both);
  EXPECT_GT(std::count_if(f.depth.begin(), f.depth.end(), [](float d) { return d < 1; }), 150);
}

namespace {
Image checker(int size, int cell, Rgb8 a, Rgb8 b) {
  Image img;
  img.width = img.height = size;
  img.rgb.resize(static_cast<std::size_t>(size * size * 3));
  for (int y = 0; y < size; ++y)
    for (int x = 0; x < size; ++x) {
      const Rgb8& c = ((x / cell + y / cell) % 2) ? b : a;
      for (int k = 0; k < 3; ++k) img.rgb[static_cast<std::size_t>((y * size + x) * 3 + k)] = c[static_cast<std::size_t>(k)];
    }
  return img;
}
constexpr Rgb8 kRed{255, 0, 0}, kBlue{0, 0, 255};
}  // namespace

TEST(RenderTerrain, CheckerboardTopDownIsExact) {
  // 64 x 64 texels, 16-texel cells, over a 32 m quad: 2 texels per pixel, 8-pixel cells; each pixel
  // centre samples halfway between two texels of one cell, so every pixel is exactly one colour.
  const Image tex = checker(64, 16, kRed, kBlue);
  OwnedMesh m;
  m.vertex(-16, -16, 0, 0, 1);
  m.vertex(16, -16, 0, 1, 1);
  m.vertex(16, 16, 0, 1, 0);
  m.vertex(-16, 16, 0, 0, 0);
  m.tri(0, 1, 2);
  m.tri(0, 2, 3);
  const RenderMesh mesh = m.view(&tex);
  ShadingOptions opt;
  opt.ambient = 1;
  FrameBuffers f;
  renderTerrain(topDown(64), std::span(&mesh, 1), f, opt);
  for (int y = 16; y < 48; ++y)
    for (int x = 16; x < 48; ++x) {
      const Rgb8& expect = (((x - 16) / 8 + (y - 16) / 8) % 2) ? kBlue : kRed;
      const std::size_t i = px(f, x, y) * 3;
      ASSERT_EQ(f.color.rgb[i], expect[0]) << x << "," << y;
      ASSERT_EQ(f.color.rgb[i + 1], expect[1]);
      ASSERT_EQ(f.color.rgb[i + 2], expect[2]);
    }
  EXPECT_EQ(f.color.rgb[px(f, 5, 5) * 3], ShadingOptions{}.sky[0]);
}

TEST(RenderTerrain, CheckerboardIsPerspectiveCorrectAndNearClipped) {
  // A tilted view of a textured ground quad that extends behind the camera (so it is clipped at
  // the near plane): every pixel's colour must be the checker cell of its ray's ground hit.
  const Image tex = checker(64, 8, kRed, kBlue);
  OwnedMesh m;
  const double s = 200;
  m.vertex(-s, -s, 0, 0, 1);
  m.vertex(s, -s, 0, 1, 1);
  m.vertex(s, s, 0, 1, 0);
  m.vertex(-s, s, 0, 0, 0);
  m.tri(0, 1, 2);
  m.tri(0, 2, 3);
  const RenderMesh mesh = m.view(&tex);
  ShadingOptions opt;
  opt.ambient = 1;
  const CameraView cam = makeCamera({3, -150, 40}, {0, 100, 0}, {0, 0, 1}, 70, 160, 120, 1, 2000);
  FrameBuffers f;
  renderTerrain(cam, std::span(&mesh, 1), f, opt);
  int checked = 0;
  for (int y = 0; y < 120; ++y)
    for (int x = 0; x < 160; ++x) {
      const Ray r = pixelRay(cam, x + 0.5, y + 0.5);
      if (!(r.d[2] < 0)) continue;
      const double t = -r.o[2] / r.d[2];
      const double e = r.o[0] + t * r.d[0], n = r.o[1] + t * r.d[1];
      if (std::abs(e) > s - 1 || std::abs(n) > s - 1) continue;
      const double tu = (e + s) / (2 * s) * 64, tv = (s - n) / (2 * s) * 64;
      // Bilinear blends within half a texel of a cell border; keep a full texel away.
      auto nearBorder = [](double v) { return std::abs(v / 8 - std::round(v / 8)) * 8 < 1.0; };
      if (nearBorder(tu) || nearBorder(tv)) continue;
      const Rgb8& expect = ((static_cast<int>(tu) / 8 + static_cast<int>(tv) / 8) % 2) ? kBlue : kRed;
      const std::size_t i = px(f, x, y) * 3;
      ASSERT_EQ(f.color.rgb[i], expect[0]) << x << "," << y;
      ASSERT_EQ(f.color.rgb[i + 2], expect[2]) << x << "," << y;
      ++checked;
    }
  EXPECT_GT(checked, 3000);
}

TEST(RenderTerrain, NearPlaneClippingMatchesAnalyticGroundPlane) {
  // Two huge triangles, most vertices behind the camera (negative w): depth at every pixel must be
  // that of the ray's hit on the plane, and the sky must stay sky.
  OwnedMesh m;
  const double s = 5000;
  m.vertex(-s, -s, 0);
  m.vertex(s, -s, 0);
  m.vertex(s, s, 0);
  m.vertex(-s, s, 0);
  m.tri(0, 1, 2);
  m.tri(0, 2, 3);
  const RenderMesh mesh = m.view();
  const double nearM = 1, farM = 20000;
  const CameraView cam = makeCamera({0, 0, 10}, {0, 100, 0}, {0, 0, 1}, 60, 160, 120, nearM, farM);
  FrameBuffers f;
  renderTerrain(cam, std::span(&mesh, 1), f, {});
  int ground = 0;
  for (int y = 0; y < 120; ++y)
    for (int x = 0; x < 160; ++x) {
      const Ray r = pixelRay(cam, x + 0.5, y + 0.5);
      const float d = f.depth[px(f, x, y)];
      const bool hits = r.d[2] < 0 && std::abs(r.o[1] - r.o[2] / r.d[2] * r.d[1]) < s &&
                        std::abs(r.o[0] - r.o[2] / r.d[2] * r.d[0]) < s;
      if (!hits) {
        // The far edge of the plane is a silhouette: allow one pixel row of disagreement there.
        const Ray below = pixelRay(cam, x + 0.5, y + 1.5);
        if (below.d[2] < 0 && std::abs(below.o[1] - below.o[2] / below.d[2] * below.d[1]) < s + 200) continue;
        EXPECT_EQ(d, 1.0f) << x << "," << y;
        continue;
      }
      const double t = -r.o[2] / r.d[2];
      if (t > 0.98 * s) continue;  // the silhouette row at the far edge
      ++ground;
      const double expect = linearDepth(depth01Of(cam, r, t), nearM, farM);
      ASSERT_LT(d, 1.0f) << x << "," << y;
      EXPECT_NEAR(linearDepth(d, nearM, farM), expect, 1e-3 * expect + 0.01) << x << "," << y;
    }
  EXPECT_GT(ground, 160 * 50);
}

TEST(RenderTerrain, TriangleCrossingNearPlaneHasNoWrapAround) {
  // One vertical triangle whose apex is behind the eye: only the part in front may be drawn,
  // and it must lie on the triangle's side of the screen.
  OwnedMesh m;
  m.vertex(-5, 50, 0);
  m.vertex(5, 50, 0);
  m.vertex(0, -50, 0);
  m.tri(0, 1, 2);
  const RenderMesh mesh = m.view();
  ShadingOptions opt;
  opt.cullBackFaces = false;
  const CameraView cam = makeCamera({0, 0, 3}, {0, 10, 3}, {0, 0, 1}, 90, 100, 100, 0.5, 1000);
  FrameBuffers f;
  renderTerrain(cam, std::span(&mesh, 1), f, opt);
  for (int y = 0; y < 100; ++y)
    for (int x = 0; x < 100; ++x) {
      const Ray r = pixelRay(cam, x + 0.5, y + 0.5);
      const bool hit = castRay(r, m).has_value();
      const bool drawn = f.depth[px(f, x, y)] < 1.0f;
      if (hit != drawn) {
        // Edge pixels only: the ray through a neighbouring centre must disagree.
        bool edge = false;
        for (int d = -1; d <= 1; d += 2) {
          edge |= castRay(pixelRay(cam, x + 0.5 + d, y + 0.5), m).has_value() != hit;
          edge |= castRay(pixelRay(cam, x + 0.5, y + 0.5 + d), m).has_value() != hit;
        }
        EXPECT_TRUE(edge) << x << "," << y;
      }
      if (y < 50) {
        EXPECT_FALSE(drawn) << "above the horizon: " << x << "," << y;  // ground is below the eye
      }
    }
}

TEST(RenderTerrain, LambertShadingFollowsTheSun) {
  OwnedMesh m;
  m.vertex(-16, -16, 0);
  m.vertex(16, -16, 0);
  m.vertex(16, 16, 0);
  m.tri(0, 1, 2);
  const RenderMesh mesh = m.view();
  ShadingOptions opt;
  opt.baseColor = {200, 100, 40};
  opt.ambient = 0.25;
  opt.sunDirection = {0, 0.6, 0.8};  // n . sun = 0.8: shade = 0.25 + 0.75 * 0.8 = 0.85
  FrameBuffers f;
  renderTerrain(topDown(64), std::span(&mesh, 1), f, opt);
  const std::size_t i = px(f, 40, 40) * 3;
  EXPECT_EQ(f.color.rgb[i], 170);
  EXPECT_EQ(f.color.rgb[i + 1], 85);
  EXPECT_EQ(f.color.rgb[i + 2], 34);
}

TEST(RenderTerrain, DeterministicAndRobustToBadData) {
  const OwnedMesh terrain = gridTerrain(40, 40, 25, 80);
  const RenderMesh mesh = terrain.view();
  const CameraView cam = makeCamera({500, -200, 400}, {500, 500, 0}, {0, 0, 1}, 60, 200, 150, 1, 5000);
  FrameBuffers a, b;
  renderTerrain(cam, std::span(&mesh, 1), a, {});
  renderTerrain(cam, std::span(&mesh, 1), b, {});
  EXPECT_EQ(a.color.rgb, b.color.rgb);
  EXPECT_EQ(a.depth, b.depth);

  OwnedMesh bad = terrain;
  bad.indices.push_back(999999);  // out of range, and a partial triple
  bad.indices.insert(bad.indices.end(), {0, 1, 999999});
  bad.positions[3] = std::nanf("");
  bad.normals.resize(5);  // too short: unshaded
  bad.texcoords.clear();
  Image broken;
  broken.width = 10;  // inconsistent size: ignored
  const RenderMesh badMesh = bad.view(&broken);
  renderTerrain(cam, std::span(&badMesh, 1), b, {});
  EXPECT_EQ(b.depth.size(), 200u * 150u);
  CameraView zero = cam;
  zero.width = 0;
  renderTerrain(zero, std::span(&mesh, 1), b, {});
  EXPECT_TRUE(b.depth.empty());
  drawCar(zero, {0, 0, 0}, 0, b);
  const RenderLine line{{{0, 0, 0}, {1, 1, 1}}, {255, 0, 0}, 5, true, 2};
  drawLines(cam, std::span(&line, 1), b);  // buffers do not match the camera: nothing drawn
  EXPECT_EQ(terrainDepthAt(b, 3, 3), 1.0f);
}

TEST(RenderLines, WidthDepthTestAndBias) {
  // Flat ground seen from above; a line across the screen at n = 2 (screen row y = 30.0).
  OwnedMesh m;
  m.vertex(-40, -40, 0);
  m.vertex(40, -40, 0);
  m.vertex(40, 40, 0);
  m.vertex(-40, 40, 0);
  m.tri(0, 1, 2);
  m.tri(0, 2, 3);
  const RenderMesh mesh = m.view();
  const CameraView cam = topDown(64);
  FrameBuffers f;
  renderTerrain(cam, std::span(&mesh, 1), f, {});
  const FrameBuffers terrain = f;
  auto redInColumn = [&](int x) {
    int c = 0;
    for (int y = 0; y < 64; ++y) c += f.color.rgb[px(f, x, y) * 3] == 220 && f.color.rgb[px(f, x, y) * 3 + 1] == 20;
    return c;
  };
  const RenderLine onGround{{{-20, 2, 0}, {20, 2, 0}}, {220, 20, 20}, 6, true, 2};
  drawLines(cam, std::span(&onGround, 1), f);
  // Centres within 3 px of y = 30: rows 27..32; the line runs from x = 12 to 52.
  EXPECT_EQ(redInColumn(20), 6);
  EXPECT_EQ(redInColumn(40), 6);
  EXPECT_EQ(redInColumn(12), 6);
  // Round cap: column 9 (centre 2.5 px before the end) has |dy| <= sqrt(9 - 6.25): 4 rows.
  EXPECT_EQ(redInColumn(9), 4);
  EXPECT_EQ(redInColumn(8), 0);
  // 5 m under the ground: hidden with a 2 m bias, shown with 6 m or without the depth test.
  f = terrain;
  RenderLine under{{{-30, 2, -5}, {30, 2, -5}}, {220, 20, 20}, 6, true, 2};
  drawLines(cam, std::span(&under, 1), f);
  EXPECT_EQ(redInColumn(20), 0);
  under.depthBiasM = 6;
  drawLines(cam, std::span(&under, 1), f);
  EXPECT_EQ(redInColumn(20), 6);
  f = terrain;
  under.depthBiasM = 2;
  under.depthTested = false;
  drawLines(cam, std::span(&under, 1), f);
  EXPECT_EQ(redInColumn(20), 6);
  // Lines never write depth.
  EXPECT_EQ(f.depth, terrain.depth);
}

TEST(RenderLines, SegmentCrossingNearPlaneIsClipped) {
  // A ground line from in front of the camera to far behind it draws only its front part.
  const CameraView cam = makeCamera({0, 0, 10}, {0, 100, 0}, {0, 0, 1}, 60, 160, 120, 1, 5000);
  FrameBuffers f;
  clearFrame(cam, f, {});
  const RenderLine line{{{0, 500, 0}, {0, -500, 0}}, {220, 20, 20}, 3, false, 0};
  drawLines(cam, std::span(&line, 1), f);
  int red = 0;
  for (int y = 0; y < 120; ++y)
    for (int x = 0; x < 160; ++x) {
      const bool isRed = f.color.rgb[px(f, x, y) * 3] == 220;
      red += isRed;
      if (isRed) {
        EXPECT_GE(y, 48) << "ground line above the horizon (row 49.6) and its 1.5 px half width";
        EXPECT_NEAR(x + 0.5, 80, 2.0);
      }
    }
  EXPECT_GT(red, 100);
}

TEST(RenderCar, GreenWedgeOnTopAlongHeading) {
  const CameraView cam = topDown(128);  // 1 m = 1 px, screen centre (64, 64)
  OwnedMesh m;  // terrain 10 m above the car
  m.vertex(-60, -60, 10);
  m.vertex(60, -60, 10);
  m.vertex(60, 60, 10);
  m.vertex(-60, 60, 10);
  m.tri(0, 1, 2);
  m.tri(0, 2, 3);
  const RenderMesh mesh = m.view();
  FrameBuffers f;
  renderTerrain(cam, std::span(&mesh, 1), f, {});
  auto green = [&](int x, int y) {
    const std::size_t i = px(f, x, y) * 3;
    return f.color.rgb[i] == kCarColor[0] && f.color.rgb[i + 1] == kCarColor[1] && f.color.rgb[i + 2] == kCarColor[2];
  };
  // Under the terrain: still drawn on top. Heading north (pi / 2): tip 26.7 m north (y = 37.3).
  drawCar(cam, {0, 0, 0}, M_PI / 2, f);
  EXPECT_TRUE(green(64, 64));
  EXPECT_TRUE(green(64, 40));
  EXPECT_FALSE(green(64, 35));
  EXPECT_TRUE(green(64 + 10, 76));   // near the back-right corner (12 m right, 13.3 m back)
  EXPECT_FALSE(green(64 + 10, 45));  // the wedge narrows towards the tip
  EXPECT_FALSE(green(64, 80));
  // Heading east (0): the tip points right.
  renderTerrain(cam, std::span(&mesh, 1), f, {});
  drawCar(cam, {0, 0, 0}, 0, f);
  EXPECT_TRUE(green(64 + 24, 64));
  EXPECT_FALSE(green(64 - 24, 64));
  EXPECT_FALSE(green(64 + 29, 64));
}

TEST(RenderPng, WriteAndDecodeRoundTrip) {
  Image img = checker(16, 4, kRed, {10, 200, 30});
  img.rgb[5] = 77;
  const auto dir = clearroute::test::scratchDir("render_png");
  const auto path = (dir / "frame.png").string();
  ASSERT_TRUE(writePng(path, img));
  const auto bytes = clearroute::test::readBytes(path);
  const Result<Image> back = decodePng(bytes);
  ASSERT_TRUE(back.ok()) << back.errors.joinedErrors();
  EXPECT_EQ(back.value->width, 16);
  EXPECT_EQ(back.value->height, 16);
  EXPECT_EQ(back.value->rgb, img.rgb);
  const std::vector<std::uint8_t> junk{1, 2, 3, 4, 5, 6, 7, 8, 9};
  EXPECT_FALSE(decodePng(junk).ok());
  EXPECT_FALSE(decodePng({}).ok());
  EXPECT_FALSE(writePng(path, Image{}));
}

// --- orthographic projections (clip w = 1), as the panorama tool uses -----------------------

namespace {

// OpenGL glOrtho(l, r, b, t, n, f), column-major: eye x in [l, r] -> NDC [-1, 1], eye distance
// (-z) in [n, f] -> NDC z [-1, 1], clip w = 1.
Mat4 orthographicMatrix(double l, double r, double b, double t, double n, double f) {
  Mat4 m{};
  m[0] = 2 / (r - l);
  m[5] = 2 / (t - b);
  m[10] = -2 / (f - n);
  m[12] = -(r + l) / (r - l);
  m[13] = -(t + b) / (t - b);
  m[14] = -(f + n) / (f - n);
  m[15] = 1;
  return m;
}

// Depth-buffer value of eye distance d under orthographicMatrix(..., n, f): linear in d.
double orthoDepth01(double d, double n, double f) { return 0.5 * ((2 * d - (f + n)) / (f - n)) + 0.5; }

}  // namespace

TEST(RenderTerrain, OrthographicFlatPlaneCoversExactlyItsSquare) {
  // Looking straight down from 1000 m at a plane at 100 m: 640 x 480 px over 640 x 480 m, so
  // 1 m = 1 px, screen x = e + 320, y = 240 - n. The plane is the square [-100, 100]^2 (two
  // triangles): its edges fall between pixel centres, so exactly 200 x 200 pixels are covered.
  const double n = 1, f = 2000;
  CameraView cam;
  cam.view = lookAt(Enu{0, 0, 1000}, Enu{0, 0, 0}, Enu{0, 1, 0});
  cam.projection = orthographicMatrix(-320, 320, -240, 240, n, f);
  cam.width = 640;
  cam.height = 480;
  OwnedMesh plane;
  plane.vertex(-100, -100, 100);
  plane.vertex(100, -100, 100);
  plane.vertex(100, 100, 100);
  plane.vertex(-100, 100, 100);
  plane.tri(0, 1, 2);
  plane.tri(0, 2, 3);
  const RenderMesh mesh = plane.view();
  ShadingOptions shading;
  shading.ambient = 1;  // unshaded: every covered pixel is exactly baseColor
  FrameBuffers fb;
  renderTerrain(cam, std::span(&mesh, 1), fb, shading);
  const double expected = orthoDepth01(900, n, f);
  int covered = 0;
  for (int y = 0; y < 480; ++y)
    for (int x = 0; x < 640; ++x) {
      const bool inside = x >= 220 && x < 420 && y >= 140 && y < 340;
      const float d = fb.depth[px(fb, x, y)];
      if (d < 1.0f) ++covered;
      ASSERT_EQ(d < 1.0f, inside) << x << "," << y;
      if (inside) {
        EXPECT_NEAR(d, expected, 1e-6);
        EXPECT_EQ(fb.color.rgb[px(fb, x, y) * 3], shading.baseColor[0]);
      }
    }
  EXPECT_EQ(covered, 200 * 200);
  // The depth bias runs along the (parallel) line of sight: a point on the plane pulled 50 m
  // towards the viewer has the depth of eye distance 850 m, wherever it is on the screen.
  EXPECT_NEAR(biasedDepth01(cam, {90, -60, 100}, 50), orthoDepth01(850, n, f), 1e-9);
  EXPECT_NEAR(biasedDepth01(cam, {0, 0, 100}, 50), orthoDepth01(850, n, f), 1e-9);
}

TEST(RenderTerrain, OrthographicZBufferMatchesRayCasting) {
  // An oblique orthographic view of a ridged grid: each pixel's depth equals a parallel ray
  // cast through its centre (pixelRay unprojects with w = 1 just as well).
  const OwnedMesh terrain = gridTerrain(48, 48, 20, 60);
  const double n = 1, f = 4000;
  CameraView cam;
  cam.view = lookAt(Enu{-600, -500, 900}, Enu{470, 470, 0}, Enu{0, 0, 1});
  cam.projection = orthographicMatrix(-500, 500, -375, 375, n, f);
  cam.width = 160;
  cam.height = 120;
  const RenderMesh mesh = terrain.view();
  FrameBuffers fb;
  renderTerrain(cam, std::span(&mesh, 1), fb, {});
  std::mt19937 rng(777);
  int hits = 0, mismatches = 0;
  for (int k = 0; k < 200; ++k) {
    const int x = static_cast<int>(rng() % 160), y = static_cast<int>(rng() % 120);
    const Ray r = pixelRay(cam, x + 0.5, y + 0.5);
    const auto hit = castRay(r, terrain);
    const float d = fb.depth[px(fb, x, y)];
    if (!hit) {
      mismatches += d != 1.0f;
      continue;
    }
    ++hits;
    // Depth is linear in eye distance here: 1e-6 of the [n, f] range is 4 mm.
    if (!(std::abs(d - depth01Of(cam, r, *hit)) <= 1e-6)) ++mismatches;
  }
  EXPECT_GT(hits, 100);
  EXPECT_LE(mismatches, 4);  // pixels on a silhouette, where the 1/256 px snap may decide
}

// --- triangle clusters (buildMeshClusters): a pure speed-up --------------------------------

TEST(RenderTerrain, ClustersHoldEveryTriangleAndItsVertices) {
  const OwnedMesh terrain = gridTerrain(30, 20, 10, 5);
  const MeshClusters c = buildMeshClusters(terrain.indices);
  const std::size_t nt = terrain.indices.size() / 3;
  ASSERT_EQ(c.indexCount, terrain.indices.size());
  ASSERT_EQ(c.firstTriangle.size(), (nt + kClusterTriangles - 1) / kClusterTriangles);
  ASSERT_EQ(c.firstVertex.size(), c.firstTriangle.size());
  for (std::size_t k = 0; k < c.firstTriangle.size(); ++k) {
    const std::size_t t0 = c.firstTriangle[k], t1 = k + 1 < c.firstTriangle.size() ? c.firstTriangle[k + 1] : nt;
    const std::size_t v0 = c.firstVertex[k], v1 = k + 1 < c.firstVertex.size() ? c.firstVertex[k + 1] : c.vertices.size();
    EXPECT_EQ(t0, k * kClusterTriangles);
    const std::vector<std::uint32_t> used(c.vertices.begin() + static_cast<std::ptrdiff_t>(v0),
                                          c.vertices.begin() + static_cast<std::ptrdiff_t>(v1));
    EXPECT_TRUE(std::is_sorted(used.begin(), used.end()));
    EXPECT_EQ(std::adjacent_find(used.begin(), used.end()), used.end());  // distinct
    for (std::size_t i = 3 * t0; i < 3 * t1; ++i)
      EXPECT_TRUE(std::binary_search(used.begin(), used.end(), terrain.indices[i]));
  }
}

TEST(RenderTerrain, ClustersGiveBitIdenticalFrames) {
  // Views that keep all, part or almost none of the mesh, one crossing the near plane; the
  // frames with and without clusters must be the same bytes (clusters only skip triangles that
  // per-triangle rejection would skip), and so must any metric read from them.
  OwnedMesh terrain = gridTerrain(64, 64, 20, 80);
  // Shuffle the triangles in runs, so clusters are not neat grid rows.
  std::mt19937 rng(99);
  std::vector<std::size_t> order(terrain.indices.size() / 3);
  for (std::size_t k = 0; k < order.size(); ++k) order[k] = k;
  std::shuffle(order.begin(), order.end(), rng);
  std::vector<std::uint32_t> shuffled;
  for (std::size_t k : order)
    shuffled.insert(shuffled.end(), terrain.indices.begin() + static_cast<std::ptrdiff_t>(3 * k),
                    terrain.indices.begin() + static_cast<std::ptrdiff_t>(3 * k + 3));
  terrain.indices = shuffled;
  const MeshClusters clusters = buildMeshClusters(terrain.indices);
  const MeshClusters stale = buildMeshClusters(std::span(terrain.indices).first(terrain.indices.size() - 3));
  Image texture;
  texture.width = texture.height = 16;
  for (int k = 0; k < 16 * 16 * 3; ++k) texture.rgb.push_back(static_cast<std::uint8_t>(k * 37));
  const std::vector<CameraView> cams = {
      makeCamera({640, 640, 3000}, {640, 640, 0}, {0, 1, 0}, 60, 160, 120, 1, 8000),   // all of it
      makeCamera({100, 100, 200}, {900, 700, 0}, {0, 0, 1}, 45, 160, 120, 1, 5000),    // part of it
      makeCamera({-50, 640, 40}, {-900, 640, 0}, {0, 0, 1}, 30, 160, 120, 1, 5000),    // looking away
      makeCamera({600, 600, 30}, {700, 650, -20}, {0, 0, 1}, 90, 160, 120, 5, 5000),   // near-plane cuts
  };
  int drawn = 0;
  for (const CameraView& cam : cams) {
    RenderMesh plain = terrain.view(&texture);
    RenderMesh withClusters = plain;
    withClusters.clusters = &clusters;
    RenderMesh withStale = plain;
    withStale.clusters = &stale;  // built from another index count: ignored
    FrameBuffers a, b, c;
    renderTerrain(cam, std::span(&plain, 1), a, {});
    renderTerrain(cam, std::span(&withClusters, 1), b, {});
    renderTerrain(cam, std::span(&withStale, 1), c, {});
    EXPECT_EQ(a.color.rgb, b.color.rgb);
    EXPECT_EQ(a.depth, b.depth);
    EXPECT_EQ(a.depth, c.depth);
    for (float d : a.depth) drawn += d < 1.0f;
  }
  EXPECT_GT(drawn, 10000);
}

TEST(RenderTerrain, TheDistantLayerFillsTheSkyAndLeavesTheNearFrameAsItIs) {
  // The near layer: a 1 km ground square around the eye, inside the frame camera's far plane
  // (1.5 km). The distant layer: ground from 2 km to 60 km north, beyond it.
  OwnedMesh nearGround, farGround;
  for (const auto& [m, n0, n1] : {std::tuple{&nearGround, -500.0, 500.0}, std::tuple{&farGround, 2000.0, 60000.0}}) {
    const double w = n1 - n0;
    m->vertex(-w, n0, 0);
    m->vertex(w, n0, 0);
    m->vertex(w, n1, 0);
    m->vertex(-w, n1, 0);
    m->tri(0, 1, 2);
    m->tri(0, 2, 3);
  }
  // 300 m up: the near ground fills the view from 26.6 degrees below the horizontal down, the
  // distant ground lies between 8.5 and 0.3 degrees below it (about 22 rows).
  const CameraView cam = makeCamera({0, -100, 300}, {0, 1000, 0}, {0, 0, 1}, 45, 160, 120, 1, 1500);
  const CameraView distant = withDepthRange(cam, 1000, 100000);
  const auto range = perspectiveDepthRange(distant);
  ASSERT_TRUE(range.has_value());
  EXPECT_NEAR((*range)[0], 1000, 1e-6);
  EXPECT_NEAR((*range)[1], 100000, 1e-3);
  EXPECT_NEAR((*perspectiveDepthRange(cam))[1], 1500, 1e-9);
  for (const Enu p : {Enu{0, 200, 0}, Enu{300, 30000, 50}}) {  // the same pixels, other depths
    const ScreenPoint a = projectToScreen(cam, p), b = projectToScreen(distant, p);
    EXPECT_NEAR(a.x, b.x, 1e-9);
    EXPECT_NEAR(a.y, b.y, 1e-9);
  }
  EXPECT_EQ(withDepthRange(cam, 10, 5).projection, cam.projection);  // planes out of order: unchanged

  ShadingOptions shading;
  shading.ambient = 1;  // unshaded: every drawn pixel is baseColor
  const RenderMesh nearMesh = nearGround.view(), farMesh = farGround.view();
  FrameBuffers plain, layered, clipped;
  renderTerrain(cam, std::span(&nearMesh, 1), plain, shading);
  renderTerrain(cam, std::span(&nearMesh, 1), DistantLayer{distant, std::span(&farMesh, 1)}, layered, shading);
  renderTerrain(cam, std::span(&farMesh, 1), clipped, shading);
  EXPECT_EQ(std::count(clipped.depth.begin(), clipped.depth.end(), 1.0f), static_cast<long>(clipped.depth.size()))
      << "the frame camera alone clips the distant ground";
  int nearPixels = 0, filled = 0;
  for (std::size_t p = 0; p < plain.depth.size(); ++p) {
    const bool sky = plain.depth[p] == 1.0f;
    if (!sky) {
      ++nearPixels;
      EXPECT_EQ(layered.depth[p], plain.depth[p]) << p;
      for (int k = 0; k < 3; ++k) EXPECT_EQ(layered.color.rgb[3 * p + k], plain.color.rgb[3 * p + k]) << p;
      continue;
    }
    EXPECT_EQ(layered.depth[p], 1.0f) << "the distant layer leaves no depth";
    const bool ground = layered.color.rgb[3 * p] == shading.baseColor[0] && layered.color.rgb[3 * p + 1] == shading.baseColor[1] &&
                        layered.color.rgb[3 * p + 2] == shading.baseColor[2];
    filled += ground ? 1 : 0;
  }
  EXPECT_GT(nearPixels, 160 * 20);
  EXPECT_GT(filled, 160 * 15);
}
