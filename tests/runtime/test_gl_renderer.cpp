// The GL renderer (gl_renderer.h) on analytic scenes, held to the CPU reference renderer
// (render.h) as the oracle: the same terrain colours and depth, the same line and car pixels,
// the same route visibility through the same metric (visibility.h), the deformed view against
// deformPositions, bad data skipped as the CPU skips it, and the mesh cache. Skips without an EGL
// display (fails under CI=true).
#include <clearroute/camera.h>
#include <clearroute/deform.h>
#include <clearroute/gl_renderer.h>
#include <clearroute/render.h>
#include <clearroute/visibility.h>

#include "test_gl_support.h"
#include "test_support.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <vector>

using namespace clearroute;

namespace {

struct OwnedMesh {
  std::vector<float> positions, normals, texcoords;
  std::vector<std::uint32_t> indices;
  RenderMesh view(const Image* texture) const { return {positions, normals, texcoords, indices, texture}; }
};

// A square of n x n cells, `size` metres across, centred at the origin, heights h(e, n) with
// analytic normals; texture coordinates span the square (v down the image = southwards).
template <typename Height, typename Gradient>
OwnedMesh terrain(int cells, double size, Height h, Gradient grad) {
  OwnedMesh m;
  const double step = size / cells;
  for (int j = 0; j <= cells; ++j)
    for (int i = 0; i <= cells; ++i) {
      const double e = -size / 2 + i * step, n = -size / 2 + j * step;
      m.positions.insert(m.positions.end(),
                         {static_cast<float>(e), static_cast<float>(n), static_cast<float>(h(e, n))});
      const auto [gx, gy] = grad(e, n);
      const double len = std::sqrt(gx * gx + gy * gy + 1);
      m.normals.insert(m.normals.end(),
                       {static_cast<float>(-gx / len), static_cast<float>(-gy / len), static_cast<float>(1 / len)});
      m.texcoords.insert(m.texcoords.end(), {static_cast<float>(i) / static_cast<float>(cells),
                                             1.0f - static_cast<float>(j) / static_cast<float>(cells)});
    }
  const auto at = [&](int i, int j) { return static_cast<std::uint32_t>(j * (cells + 1) + i); };
  for (int j = 0; j < cells; ++j)
    for (int i = 0; i < cells; ++i) {
      m.indices.insert(m.indices.end(), {at(i, j), at(i + 1, j), at(i + 1, j + 1)});
      m.indices.insert(m.indices.end(), {at(i, j), at(i + 1, j + 1), at(i, j + 1)});
    }
  return m;
}

// A Gaussian hill of 300 m, 600 m wide, north-east of the origin.
double hill(double e, double n) {
  return 300 * std::exp(-((e - 300) * (e - 300) + (n - 400) * (n - 400)) / (2 * 300.0 * 300));
}
std::pair<double, double> hillGradient(double e, double n) {
  const double h = hill(e, n);
  return {-h * (e - 300) / (300.0 * 300), -h * (n - 400) / (300.0 * 300)};
}

OwnedMesh hillTerrain() {
  return terrain(96, 4000, hill, hillGradient);
}

// A texture with structure at every scale: smooth gradients and a fine checker.
Image texture(int w, int h) {
  Image img{w, h, std::vector<std::uint8_t>(static_cast<std::size_t>(w) * h * 3)};
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      std::uint8_t* p = img.rgb.data() + (static_cast<std::size_t>(y) * w + x) * 3;
      const bool check = ((x / 4) + (y / 4)) % 2 == 0;
      p[0] = static_cast<std::uint8_t>(40 + 180 * x / w);
      p[1] = static_cast<std::uint8_t>(60 + 150 * y / h);
      p[2] = static_cast<std::uint8_t>(check ? 200 : 90);
    }
  return img;
}

CameraView navCamera(Enu car, double headingRad) {
  auto c = navigationCamera(NavCameraOptions{}, car, headingRad);
  EXPECT_TRUE(c.ok());
  return *c.value;
}

struct Difference {
  double mean = 0;   // mean absolute difference per channel, 0..255
  double share = 0;  // share of pixels with any channel more than `tolerance` apart
};

Difference difference(const Image& a, const Image& b, int tolerance) {
  Difference d;
  if (a.rgb.size() != b.rgb.size() || a.rgb.empty()) return {255, 1};
  std::size_t off = 0;
  double sum = 0;
  for (std::size_t p = 0; p < a.rgb.size(); p += 3) {
    int worst = 0;
    for (int k = 0; k < 3; ++k) {
      const int v = std::abs(int{a.rgb[p + k]} - int{b.rgb[p + k]});
      sum += v;
      worst = std::max(worst, v);
    }
    off += worst > tolerance;
  }
  d.mean = sum / static_cast<double>(a.rgb.size());
  d.share = static_cast<double>(off) / static_cast<double>(a.rgb.size() / 3);
  return d;
}

std::size_t countColor(const Image& img, Rgb8 c) {
  std::size_t n = 0;
  for (std::size_t p = 0; p < img.rgb.size(); p += 3)
    n += img.rgb[p] == c[0] && img.rgb[p + 1] == c[1] && img.rgb[p + 2] == c[2];
  return n;
}

std::size_t countColorMismatch(const Image& a, const Image& b, Rgb8 c) {
  std::size_t n = 0;
  for (std::size_t p = 0; p < a.rgb.size() && p < b.rgb.size(); p += 3) {
    const bool ia = a.rgb[p] == c[0] && a.rgb[p + 1] == c[1] && a.rgb[p + 2] == c[2];
    const bool ib = b.rgb[p] == c[0] && b.rgb[p + 1] == c[1] && b.rgb[p + 2] == c[2];
    n += ia != ib;
  }
  return n;
}

// Meshes only: no lines, no car.
GlScene meshesOnly(std::span<const GlMesh> meshes) {
  GlScene s;
  s.meshes = meshes;
  s.drawCar = false;
  return s;
}

ShadingOptions driveShading() {
  ShadingOptions s;
  s.ambient = 0.65;  // as clearroute-drive
  return s;
}

TEST(GlRenderer, TexturedTerrainMatchesTheCpuRenderer) {
  CLEARROUTE_REQUIRE_GL();
  const OwnedMesh m = hillTerrain();
  const Image tex = texture(256, 256);
  const CameraView c = navCamera({0, -1200, 0}, M_PI / 2);
  const ShadingOptions shading = driveShading();
  FrameBuffers cpu, gl;
  const RenderMesh mesh = m.view(&tex);
  renderTerrain(c, {&mesh, 1}, cpu, shading);
  const GlMesh glMesh{1, mesh};
  const ErrorList e = test::glRenderer()->draw(c, meshesOnly({&glMesh, 1}), shading, nullptr, gl);
  ASSERT_FALSE(e.hasErrors()) << e.joinedErrors();
  ASSERT_EQ(gl.color.width, c.width);
  ASSERT_EQ(gl.depth.size(), cpu.depth.size());
  const Difference d = difference(cpu.color, gl.color, 2);
  std::printf("textured terrain: mean difference %.3f / 255, %.3f %% of pixels more than 2 levels apart\n", d.mean,
              100 * d.share);
  EXPECT_LT(d.mean, 0.25);
  EXPECT_LT(d.share, 0.005);
  // Depth: the same surface at every pixel but a few along silhouettes, to float precision.
  std::size_t same = 0, terrainPixels = 0;
  for (std::size_t i = 0; i < cpu.depth.size(); ++i) {
    if (cpu.depth[i] >= 1 && gl.depth[i] >= 1) continue;
    ++terrainPixels;
    const double zc = eyeDepthFromDepth01(c, cpu.depth[i]), zg = eyeDepthFromDepth01(c, gl.depth[i]);
    same += std::abs(zc - zg) < 1e-3 * zc;
  }
  EXPECT_GT(terrainPixels, 200000u);
  EXPECT_GT(static_cast<double>(same) / static_cast<double>(terrainPixels), 0.999);
}

TEST(GlRenderer, UntexturedAndUnlitMeshesTakeTheBaseColour) {
  CLEARROUTE_REQUIRE_GL();
  const OwnedMesh m = terrain(
      8, 4000, [](double, double) { return 0.0; },
      [](double, double) {
        return std::pair{0.0, 0.0};
      });
  const CameraView c = navCamera({0, -1200, 0}, M_PI / 2);
  for (const double ambient : {0.3, 1.0}) {
    ShadingOptions shading;
    shading.ambient = ambient;
    FrameBuffers cpu, gl;
    const RenderMesh mesh = m.view(nullptr);
    renderTerrain(c, {&mesh, 1}, cpu, shading);
    const GlMesh glMesh{2, mesh};
    ASSERT_FALSE(test::glRenderer()->draw(c, meshesOnly({&glMesh, 1}), shading, nullptr, gl).hasErrors());
    EXPECT_EQ(difference(cpu.color, gl.color, 0).share, 0.0) << "ambient " << ambient;
  }
}

// A flat plane, a straight route across it with a wall in front of part of it, roads and the car.
struct RouteScene {
  OwnedMesh ground, wall;
  Route route;
  std::vector<RenderLine> roads, routeLines;
  Enu car{0, -600, 0};
  double heading = M_PI / 2;
  double carDistance = 0;

  RouteScene() {
    ground = terrain(
        40, 8000, [](double, double) { return 0.0; },
        [](double, double) {
          return std::pair{0.0, 0.0};
        });
    // A wall 120 m high across the road 1 km ahead, 600 m wide, facing the car.
    wall.positions = {-300, 400, 0, 300, 400, 0, 300, 400, 120, -300, 400, 120};
    wall.normals = {0, -1, 0, 0, -1, 0, 0, -1, 0, 0, -1, 0};
    wall.indices = {0, 1, 2, 0, 2, 3};
    for (double n = -600; n <= 3000; n += 10) {
      route.points.push_back({0.0, n, 0.0});
      route.distanceM.push_back(n + 600);
    }
    route.lengthM = route.distanceM.back();
    route.tunnel.assign(route.points.size(), 0);
    routeLines.push_back({{route.points.front(), route.points[30]}, {150, 200, 255}, 4.0, true, 2.0});
    std::vector<Enu> ahead(route.points.begin() + 30, route.points.end());
    routeLines.push_back({ahead, {220, 0, 0}, 6.0, true, 2.0});
    for (double e = -1500; e <= 1500; e += 500)
      roads.push_back({{{e, -800, 0}, {e + 200, 2500, 0}}, {150, 150, 150}, 1.5, true, 2.0});
    roads.push_back({{{-2000, 1500, 0}, {2000, 1400, 0}, {2500, 2500, 0}}, {150, 150, 150}, 1.5, true, 2.0});
    roads.push_back({{{800, 800, 0}}, {150, 150, 150}, 5.0, true, 2.0});  // a single point: a dot
  }
};

TEST(GlRenderer, LinesCarAndRouteVisibilityMatchTheCpuRenderer) {
  CLEARROUTE_REQUIRE_GL();
  const RouteScene s;
  const CameraView c = navCamera(s.car, s.heading);
  const ShadingOptions shading = driveShading();
  const RenderMesh meshes[] = {s.ground.view(nullptr), s.wall.view(nullptr)};
  FrameBuffers cpu;
  renderTerrain(c, meshes, cpu, shading);
  const VisibilityResult cpuVis = measureRouteVisibility(c, cpu, s.route, s.carDistance);
  std::vector<RenderLine> all = s.roads;
  all.insert(all.end(), s.routeLines.begin(), s.routeLines.end());
  drawLines(c, all, cpu);
  drawCar(c, s.car, s.heading, cpu);

  const GlMesh glMeshes[] = {{10, meshes[0]}, {11, meshes[1]}};
  GlScene scene{glMeshes, s.roads, s.routeLines, true, s.car, s.heading};
  FrameBuffers gl;
  const ErrorList e = test::glRenderer()->draw(c, scene, shading, nullptr, gl);
  ASSERT_FALSE(e.hasErrors()) << e.joinedErrors();
  const VisibilityResult glVis = measureRouteVisibility(c, gl, s.route, s.carDistance);
  // The wall hides a stretch: both renderers see it the same, sample for sample.
  EXPECT_GT(cpuVis.samples, 200);
  EXPECT_LT(cpuVis.visibleFraction, 0.9);
  EXPECT_EQ(glVis.samples, cpuVis.samples);
  EXPECT_NEAR(glVis.visible, cpuVis.visible, 1);
  EXPECT_EQ(glVis.hiddenStretches, cpuVis.hiddenStretches);
  // Line and car pixels: the same sets up to pixels whose centres lie within float rounding of a
  // line's edge.
  for (const Rgb8 colour : {Rgb8{220, 0, 0}, Rgb8{150, 200, 255}, Rgb8{150, 150, 150}, kCarColor}) {
    const std::size_t n = countColor(cpu.color, colour), off = countColorMismatch(cpu.color, gl.color, colour);
    std::printf("colour (%d, %d, %d): %zu CPU pixels, %zu differ\n", colour[0], colour[1], colour[2], n, off);
    EXPECT_GT(n, 50u);
    EXPECT_LE(static_cast<double>(off), 0.01 * static_cast<double>(n) + 2);
  }
  const Difference d = difference(cpu.color, gl.color, 2);
  EXPECT_LT(d.share, 0.002);
  const auto dir = test::scratchDir("gl_renderer_lines");
  writePng((dir / "cpu.png").string(), cpu.color);
  writePng((dir / "gl.png").string(), gl.color);
}

// The deformed view: the CPU draws deformPositions' vertices and deformPoint's lines and car;
// the GL renderer draws the original scene with the field.
TEST(GlRenderer, DeformedViewMatchesTheCpuRenderer) {
  CLEARROUTE_REQUIRE_GL();
  const OwnedMesh m = hillTerrain();
  const Image tex = texture(256, 256);
  const Enu car{0, -1200, 0};
  const CameraView c = navCamera(car, M_PI / 2);
  // A smooth field: flattening the hill up to 0.8 at its top.
  SampledField f;
  f.x0 = -2000, f.y0 = -2000, f.step = 25, f.nx = 161, f.ny = 161;
  for (int j = 0; j < f.ny; ++j)
    for (int i = 0; i < f.nx; ++i)
      f.v.push_back(static_cast<float>(0.8 * hill(f.x0 + i * f.step, f.y0 + j * f.step) / 300));
  const ViewDeformation d{c, car.u, f};
  std::vector<float> deformed(m.positions.size());
  ASSERT_TRUE(deformPositions(d, m.positions, deformed));
  OwnedMesh moved = m;
  moved.positions = deformed;
  std::vector<RenderLine> roads = {
      {{{-1500, -500, 0}, {-500, 300, 120}, {600, 900, 200}}, {150, 150, 150}, 3.0, false, 2.0}};
  RenderLine draped{{}, {220, 0, 0}, 6.0, true, 2.0};  // over the hill's top, on its surface
  for (double n = -800; n <= 1600; n += 20) draped.points.push_back({300.0, n, hill(300, n)});
  roads.push_back(draped);
  std::vector<RenderLine> movedRoads = roads;
  for (RenderLine& l : movedRoads)
    for (Enu& p : l.points) p = deformPoint(d, p);
  const ShadingOptions shading = driveShading();
  FrameBuffers cpu, gl;
  const RenderMesh cpuMesh = moved.view(&tex);
  renderTerrain(c, {&cpuMesh, 1}, cpu, shading);
  drawLines(c, movedRoads, cpu);
  drawCar(c, deformPoint(d, car), M_PI / 2, cpu);
  const GlMesh glMesh{3, m.view(&tex)};
  const ErrorList e =
      test::glRenderer()->draw(c, GlScene{{&glMesh, 1}, roads, {}, true, car, M_PI / 2}, shading, &d, gl);
  ASSERT_FALSE(e.hasErrors()) << e.joinedErrors();
  // The deformation moved the picture (the hill is lower), and both renderers moved it alike.
  FrameBuffers flat;
  ASSERT_FALSE(test::glRenderer()
                   ->draw(c, GlScene{{&glMesh, 1}, roads, {}, true, car, M_PI / 2}, shading, nullptr, flat)
                   .hasErrors());
  EXPECT_GT(difference(flat.color, gl.color, 2).share, 0.05);
  const auto dir = test::scratchDir("gl_renderer_deformed");
  writePng((dir / "cpu.png").string(), cpu.color);
  writePng((dir / "gl.png").string(), gl.color);
  writePng((dir / "gl_undeformed.png").string(), flat.color);
  EXPECT_GT(countColor(gl.color, Rgb8{220, 0, 0}), 300u);
  const Difference diff = difference(cpu.color, gl.color, 2);
  std::printf("deformed view: mean difference %.3f / 255, %.3f %% of pixels more than 2 levels apart\n", diff.mean,
              100 * diff.share);
  EXPECT_LT(diff.mean, 0.3);
  EXPECT_LT(diff.share, 0.01);
  EXPECT_LE(static_cast<double>(countColorMismatch(cpu.color, gl.color, kCarColor)),
            0.02 * static_cast<double>(countColor(cpu.color, kCarColor)) + 2);
}

// Triangles with an index out of range or a non-finite vertex are skipped, as the CPU skips them.
TEST(GlRenderer, BadMeshDataIsSkippedLikeTheCpuRenderer) {
  CLEARROUTE_REQUIRE_GL();
  OwnedMesh m = hillTerrain();
  m.indices[30] = 1u << 30;
  m.positions[3 * m.indices[900] + 1] = std::nanf("");
  m.indices.push_back(0);  // a stray index: not a whole triangle
  const CameraView c = navCamera({0, -1200, 0}, M_PI / 2);
  const ShadingOptions shading = driveShading();
  FrameBuffers cpu, gl;
  const RenderMesh mesh = m.view(nullptr);
  renderTerrain(c, {&mesh, 1}, cpu, shading);
  const GlMesh glMesh{4, mesh};
  const ErrorList e = test::glRenderer()->draw(c, meshesOnly({&glMesh, 1}), shading, nullptr, gl);
  ASSERT_FALSE(e.hasErrors()) << e.joinedErrors();
  EXPECT_LT(difference(cpu.color, gl.color, 2).share, 0.005);
}

TEST(GlRenderer, BadFramesAreErrors) {
  CLEARROUTE_REQUIRE_GL();
  CameraView c = navCamera({0, -1200, 0}, M_PI / 2);
  FrameBuffers out;
  c.width = 0;
  EXPECT_TRUE(test::glRenderer()->draw(c, GlScene{}, ShadingOptions{}, nullptr, out).hasErrors());
  EXPECT_EQ(out.color.width, 0);
  EXPECT_TRUE(out.depth.empty());
  c.width = kMaxViewportPx + 1;
  EXPECT_TRUE(test::glRenderer()->draw(c, GlScene{}, ShadingOptions{}, nullptr, out).hasErrors());
  c.width = 640;
  const CameraView other = navCamera({0, -1000, 0}, M_PI / 2);
  const ViewDeformation d{other, 0, SampledField{}};
  EXPECT_TRUE(test::glRenderer()->draw(c, GlScene{}, ShadingOptions{}, &d, out).hasErrors());
  // And the renderer carries on: an empty scene is the sky, depth 1 everywhere.
  ASSERT_FALSE(test::glRenderer()->draw(c, meshesOnly({}), ShadingOptions{}, nullptr, out).hasErrors());
  ASSERT_EQ(out.depth.size(), 640u * 480u);
  EXPECT_EQ(countColor(out.color, ShadingOptions{}.sky), 640u * 480u);
  for (const float z : out.depth) ASSERT_EQ(z, 1.0f);
}

TEST(GlRenderer, ReadbackIsWhatWasAskedFor) {
  CLEARROUTE_REQUIRE_GL();
  const CameraView c = navCamera({0, -1200, 0}, M_PI / 2);
  FrameBuffers out;
  ASSERT_FALSE(test::glRenderer()->draw(c, GlScene{}, ShadingOptions{}, nullptr, out, {true, false}).hasErrors());
  EXPECT_TRUE(out.depth.empty());
  EXPECT_EQ(out.color.rgb.size(), 640u * 480u * 3);
  EXPECT_EQ(measureRouteVisibility(c, out, RouteScene().route, 0).samples, 0);
}

TEST(GlRenderer, MeshCacheUploadsOnceAndEvictsTheLeastRecentlyDrawn) {
  CLEARROUTE_REQUIRE_GL();
  GlRendererOptions options;
  options.meshBudgetBytes = 1;  // nothing stays beyond the frame that draws it
  auto made = GlRenderer::create(options);
  ASSERT_TRUE(made.ok()) << made.errors.joinedErrors();
  GlRenderer& r = **made.value;
  const OwnedMesh a = hillTerrain(), b = hillTerrain();
  const CameraView c = navCamera({0, -1200, 0}, M_PI / 2);
  FrameBuffers out;
  const GlMesh both[] = {{1, a.view(nullptr)}, {2, b.view(nullptr)}};
  ASSERT_FALSE(r.draw(c, meshesOnly(both), ShadingOptions{}, nullptr, out).hasErrors());
  EXPECT_EQ(r.cacheStats().uploads, 2u);
  EXPECT_EQ(r.cacheStats().meshes, 2u);  // both drawn this frame: kept until the next
  ASSERT_FALSE(r.draw(c, meshesOnly({both, 1}), ShadingOptions{}, nullptr, out).hasErrors());
  EXPECT_EQ(r.cacheStats().hits, 1u);
  EXPECT_EQ(r.cacheStats().evictions, 1u);  // mesh 2 was not drawn
  EXPECT_EQ(r.cacheStats().meshes, 1u);
  // The same key with other data is uploaded again.
  const GlMesh changed{1, b.view(nullptr)};
  ASSERT_FALSE(r.draw(c, meshesOnly({&changed, 1}), ShadingOptions{}, nullptr, out).hasErrors());
  EXPECT_EQ(r.cacheStats().uploads, 3u);
  EXPECT_EQ(r.cacheStats().meshes, 1u);
  EXPECT_GT(r.cacheStats().bytes, 0u);
}

TEST(GlRenderer, ReportsItsDevice) {
  CLEARROUTE_REQUIRE_GL();
  const GlDeviceInfo& d = test::glRenderer()->device();
  std::printf("GL: %s | %s | %s | platform %s%s\n", d.vendor.c_str(), d.renderer.c_str(), d.version.c_str(),
              d.platform.c_str(), d.software ? " (software)" : "");
  EXPECT_EQ(d.version.rfind("OpenGL ES 3", 0), 0u);
  EXPECT_FALSE(d.platform.empty());
}

}  // namespace

// The distant layer (GlScene::distantMeshes, render.h's DistantLayer): ground beyond the frame
// camera's far plane drawn with its own depth range, then the near ground over it with the depth
// cleared; as the CPU renderer draws it, and the depth read back is the near layer's alone.
TEST(GlRenderer, TheDistantLayerIsDrawnAsTheCpuDrawsIt) {
  CLEARROUTE_REQUIRE_GL();
  const auto flat = [](double, double) { return 0.0; };
  const auto level = [](double, double) { return std::pair{0.0, 0.0}; };
  const OwnedMesh nearGround = terrain(8, 1000, flat, level);  // 500 m around the origin
  OwnedMesh farGround = terrain(8, 58000, flat, level);        // moved to 2 .. 60 km north
  for (std::size_t k = 1; k < farGround.positions.size(); k += 3) farGround.positions[k] += 31000;
  CameraView c;
  c.eye = {0, -100, 300};
  c.view = lookAt(c.eye, {0, 1000, 0}, {0, 0, 1});
  c.projection = perspective(45, 160.0 / 120.0, 1, 1500);
  c.width = 160;
  c.height = 120;
  const CameraView distant = withDepthRange(c, 1000, 100000);
  ShadingOptions shading;
  shading.ambient = 1;
  const RenderMesh nearMesh = nearGround.view(nullptr), farMesh = farGround.view(nullptr);
  FrameBuffers cpu, gl, glNear;
  renderTerrain(c, {&nearMesh, 1}, DistantLayer{distant, {&farMesh, 1}}, cpu, shading);
  const GlMesh nearGl{11, nearMesh}, farGl{12, farMesh};
  GlScene scene = meshesOnly({&nearGl, 1});
  ASSERT_FALSE(test::glRenderer()->draw(c, scene, shading, nullptr, glNear).hasErrors());
  scene.distantMeshes = {&farGl, 1};
  scene.distantCamera = &distant;
  ASSERT_FALSE(test::glRenderer()->draw(c, scene, shading, nullptr, gl).hasErrors());
  // The distant ground shows (about 22 rows between 8.5 and 0.3 degrees below the horizontal).
  EXPECT_GT(countColor(gl.color, shading.baseColor), countColor(glNear.color, shading.baseColor) + 160 * 15);
  EXPECT_LT(difference(cpu.color, gl.color, 0).share, 0.002);
  ASSERT_EQ(gl.depth.size(), glNear.depth.size());
  EXPECT_EQ(gl.depth, glNear.depth) << "the depth read back is the near layer's";
}
