// The GL renderer (gl_renderer.h) on the real Andorra drive, held to the CPU reference: route 1 of
// routes.json (Encamp to Port d'Envalira) driven as clearroute-drive drives it, each frame with
// its own field (test_gl_drive.h).
//   * Vertex positions: the shader's output read back with transform feedback against
//     deformPositions on a keyframe, within 0.01 px over every vertex in front and on screen.
//   * Frames: 50 frames spread over the route, perspective and deformed: route-visible fractions
//     within 1 percentage point in every frame (the SAME measureRouteVisibility on either depth
//     buffer), and the mean absolute pixel difference at most 3/255 away from edges: pixels whose
//     3 x 3 neighbourhood crosses a depth discontinuity (the sky's edge, or neighbours more than 5 %
//     apart in eye depth) or the edge of a line or the car, in the CPU render.
// A few frames go to build/test-scratch/gl_andorra/ as CPU | GL | difference x 8 panels.
// Needs the andorra bake fixture (ctest runs it as one test); skips without the data or without
// an EGL display, fails for either under CI=true.
#include "test_gl_drive.h"
#include "test_gl_support.h"
#include "test_support.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <vector>

using namespace clearroute;

namespace {

std::filesystem::path tilesDir() {
  const char* d = std::getenv("CLEARROUTE_ANDORRA_OUT");
  return d ? std::filesystem::path(d) : std::filesystem::path(CLEARROUTE_TEST_SCRATCH) / "andorra";
}

std::filesystem::path routesPath() {
  return test::sharedDir() / "data/andorra/routes.json";
}

constexpr int kFrames = 50;

test::GlDrive& drive() {
  static test::GlDrive d = test::loadGlDrive(tilesDir(), routesPath(), 0);
  return d;
}

// One view of one frame from both renderers.
struct Rendered {
  FrameBuffers cpu, gl;
  Image cpuTerrain;  // the CPU's terrain before lines and the car: where they were drawn
  VisibilityResult cpuVisibility, glVisibility;
  double cpuMs = 0, glMs = 0;
};

double msSince(std::chrono::steady_clock::time_point t) {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t).count();
}

Rendered render(const test::GlDrive& d, const test::GlDriveFrame& f, bool deformed) {
  Rendered out;
  std::vector<std::vector<float>> xyz;
  auto t = std::chrono::steady_clock::now();
  out.cpuVisibility = test::renderCpuView(d, f, deformed, out.cpu, xyz, &out.cpuTerrain);
  out.cpuMs = msSince(t);
  t = std::chrono::steady_clock::now();
  const ErrorList e = test::renderGlView(*test::glRenderer(), d, f, deformed, out.gl);
  EXPECT_FALSE(e.hasErrors()) << e.joinedErrors();
  // The same metric on the GL's depth buffer.
  out.glVisibility =
      measureRouteVisibility(f.camera, out.gl, deformed ? f.deformedRoute : d.route, f.drive.distanceM, d.visibility);
  out.glMs = msSince(t);
  return out;
}

double fraction(const VisibilityResult& v) {
  return v.samples > 0 ? v.visibleFraction : 1.0;
}

// The edge mask (see the top of the file) and the mean absolute difference away from it.
struct Comparison {
  double meanDifference = 0;  // per channel, 0..255, over unmasked pixels
  double maskedShare = 0;
  std::size_t differing = 0;  // pixels with any channel apart, masked or not
  std::vector<std::uint8_t> mask;
};

Comparison compare(const CameraView& c, const Rendered& r) {
  Comparison out;
  const int w = c.width, h = c.height;
  const auto n = static_cast<std::size_t>(w) * static_cast<std::size_t>(h);
  std::vector<std::uint8_t> edge(n, 0);
  auto at = [&](int x, int y) {
    return static_cast<std::size_t>(y) * static_cast<std::size_t>(w) + static_cast<std::size_t>(x);
  };
  auto drawnOver = [&](std::size_t p) {
    return r.cpu.color.rgb[3 * p] != r.cpuTerrain.rgb[3 * p] ||
           r.cpu.color.rgb[3 * p + 1] != r.cpuTerrain.rgb[3 * p + 1] ||
           r.cpu.color.rgb[3 * p + 2] != r.cpuTerrain.rgb[3 * p + 2];
  };
  auto sky = [&](std::size_t p) { return r.cpu.depth[p] >= 1.0f; };
  auto depth = [&](std::size_t p) { return eyeDepthFromDepth01(c, r.cpu.depth[p]); };
  auto discontinuous = [&](std::size_t a, std::size_t b) {
    if (sky(a) != sky(b) || drawnOver(a) != drawnOver(b)) return true;
    if (sky(a)) return false;
    const double za = depth(a), zb = depth(b);
    return std::abs(za - zb) > 0.05 * std::min(za, zb);
  };
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      if (x + 1 < w && discontinuous(at(x, y), at(x + 1, y))) edge[at(x, y)] = edge[at(x + 1, y)] = 1;
      if (y + 1 < h && discontinuous(at(x, y), at(x, y + 1))) edge[at(x, y)] = edge[at(x, y + 1)] = 1;
    }
  out.mask.assign(n, 0);
  double sum = 0;
  std::size_t kept = 0;
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      bool masked = false;
      for (int dy = -1; dy <= 1 && !masked; ++dy)
        for (int dx = -1; dx <= 1 && !masked; ++dx) {
          const int xx = x + dx, yy = y + dy;
          masked = xx >= 0 && yy >= 0 && xx < w && yy < h && edge[at(xx, yy)] != 0;
        }
      const std::size_t p = at(x, y);
      out.mask[p] = masked;
      out.differing += r.cpu.color.rgb[3 * p] != r.gl.color.rgb[3 * p] ||
                       r.cpu.color.rgb[3 * p + 1] != r.gl.color.rgb[3 * p + 1] ||
                       r.cpu.color.rgb[3 * p + 2] != r.gl.color.rgb[3 * p + 2];
      if (masked) continue;
      for (int k = 0; k < 3; ++k) sum += std::abs(int{r.cpu.color.rgb[3 * p + k]} - int{r.gl.color.rgb[3 * p + k]});
      ++kept;
    }
  out.meanDifference = kept > 0 ? sum / (3.0 * static_cast<double>(kept)) : 0;
  out.maskedShare = 1 - static_cast<double>(kept) / static_cast<double>(n);
  return out;
}

// CPU | GL | the difference times 8 (masked pixels blue), side by side.
Image panels(const Rendered& r, const Comparison& cmp) {
  const Image& a = r.cpu.color;
  Image out{3 * a.width, a.height, std::vector<std::uint8_t>(static_cast<std::size_t>(a.width) * a.height * 9)};
  for (int y = 0; y < a.height; ++y)
    for (int x = 0; x < a.width; ++x) {
      const std::size_t p = static_cast<std::size_t>(y) * a.width + x;
      std::uint8_t* row = out.rgb.data() + static_cast<std::size_t>(y) * out.width * 3;
      for (int k = 0; k < 3; ++k) {
        row[3 * x + k] = a.rgb[3 * p + k];
        row[3 * (x + a.width) + k] = r.gl.color.rgb[3 * p + k];
        const int diff = std::min(255, 8 * std::abs(int{a.rgb[3 * p + k]} - int{r.gl.color.rgb[3 * p + k]}));
        row[3 * (x + 2 * a.width) + k] = cmp.mask[p] ? (k == 2 ? 96 : 0) : static_cast<std::uint8_t>(diff);
      }
    }
  return out;
}

#define CLEARROUTE_REQUIRE_ANDORRA()                      \
  do {                                                    \
    CLEARROUTE_REQUIRE_DATA(tilesDir() / "tileset.json"); \
    CLEARROUTE_REQUIRE_DATA(routesPath());                \
    CLEARROUTE_REQUIRE_GL();                              \
    ASSERT_TRUE(drive().error.empty()) << drive().error;  \
  } while (0)

// The keyframe at 8.1 km (the README's still: the perspective hides a third of the route ahead).
TEST(GlAndorra, ShaderPositionsEqualDeformPositionsOnAKeyframe) {
  CLEARROUTE_REQUIRE_ANDORRA();
  test::GlDrive& d = drive();
  std::size_t index = 0;
  while (index + 1 < d.frames.size() && d.frames[index].distanceM < 8100) ++index;
  const test::GlDriveFrame f = test::prepareGlDriveFrame(d, index, NavCameraOptions{}, true);
  ASSERT_TRUE(d.error.empty()) << d.error;
  ASSERT_TRUE(f.field);
  const CameraView& c = f.camera;
  double worst = 0, moved = 0;
  std::size_t compared = 0, deformedCount = 0;
  for (const auto& tile : f.visible) {
    std::vector<float> cpu(tile->positions.size()), clip;
    ASSERT_TRUE(deformPositions(*f.field, tile->positions, cpu));
    const ErrorList e = test::glRenderer()->clipPositions(c, &*f.field, tile->positions, clip);
    ASSERT_FALSE(e.hasErrors()) << e.joinedErrors();
    ASSERT_EQ(clip.size(), tile->vertexCount() * 4);
    for (std::size_t v = 0; v < tile->vertexCount(); ++v) {
      const ScreenPoint want = projectToScreen(c, Enu{cpu[3 * v], cpu[3 * v + 1], cpu[3 * v + 2]});
      if (!want.inFront || want.x < 0 || want.y < 0 || want.x > c.width || want.y > c.height) continue;
      const float* g = clip.data() + 4 * v;
      ASSERT_GT(g[3], 0) << "vertex " << v;
      const double x = (g[0] / static_cast<double>(g[3]) + 1) * 0.5 * c.width;
      const double y = (1 - g[1] / static_cast<double>(g[3])) * 0.5 * c.height;
      worst = std::max(worst, std::hypot(x - want.x, y - want.y));
      ++compared;
      const ScreenPoint p =
          projectToScreen(c, Enu{tile->positions[3 * v], tile->positions[3 * v + 1], tile->positions[3 * v + 2]});
      const double shift = std::hypot(p.x - want.x, p.y - want.y);
      moved = std::max(moved, shift);
      deformedCount += shift > 0.01;
    }
  }
  std::printf(
      "keyframe at %.0f m: %zu vertices on screen, %zu moved by the field (up to %.1f px); shader vs "
      "deformPositions: largest difference %.4f px\n",
      f.drive.distanceM, compared, deformedCount, moved, worst);
  EXPECT_GT(compared, 2000u);
  EXPECT_GT(deformedCount, compared / 10);
  EXPECT_GT(moved, 20.0);
  EXPECT_LT(worst, 0.01);
}

TEST(GlAndorra, FiftyFramesAgreeWithTheCpuRendererInBothViews) {
  CLEARROUTE_REQUIRE_ANDORRA();
  test::GlDrive& d = drive();
  const auto dir = test::scratchDir("gl_andorra");
  double worstVisibility = 0, worstMean = 0, sumMean = 0, sumMasked = 0, cpuMs = 0, glMs = 0;
  double deformedVisibleCpu = 0, perspectiveVisibleCpu = 0, differing = 0;
  int views = 0;
  for (int k = 0; k < kFrames; ++k) {
    const std::size_t index = static_cast<std::size_t>(k) * (d.frames.size() - 1) / (kFrames - 1);
    const test::GlDriveFrame f = test::prepareGlDriveFrame(d, index, NavCameraOptions{}, true);
    ASSERT_TRUE(d.error.empty()) << d.error;
    for (const bool deformed : {false, true}) {
      const Rendered r = render(d, f, deformed);
      ASSERT_EQ(r.gl.color.rgb.size(), r.cpu.color.rgb.size());
      const Comparison cmp = compare(f.camera, r);
      const double dv = std::abs(fraction(r.glVisibility) - fraction(r.cpuVisibility));
      EXPECT_LE(dv, 0.01) << "frame " << index << (deformed ? " deformed" : " perspective") << ": GL "
                          << fraction(r.glVisibility) << ", CPU " << fraction(r.cpuVisibility);
      EXPECT_LE(cmp.meanDifference, 3.0) << "frame " << index << (deformed ? " deformed" : " perspective");
      worstVisibility = std::max(worstVisibility, dv);
      worstMean = std::max(worstMean, cmp.meanDifference);
      sumMean += cmp.meanDifference;
      sumMasked += cmp.maskedShare;
      differing += static_cast<double>(cmp.differing) / static_cast<double>(f.camera.width * f.camera.height);
      cpuMs += r.cpuMs;
      glMs += r.glMs;
      (deformed ? deformedVisibleCpu : perspectiveVisibleCpu) += fraction(r.cpuVisibility) / kFrames;
      ++views;
      if (k % 12 == 0) {
        char name[64];
        std::snprintf(name, sizeof name, "%05zu_%s.png", index, deformed ? "deformed" : "perspective");
        writePng((dir / name).string(), panels(r, cmp));
      }
    }
  }
  std::printf(
      "%d frames x 2 views of route 1: route visible (CPU) perspective %.1f %%, deformed %.1f %%; GL vs CPU "
      "visible fraction: largest difference %.2f percentage points; mean pixel difference away from edges "
      "%.4f / 255 (worst view %.4f), %.1f %% of pixels masked, %.3f %% of all pixels differ at all; per view "
      "CPU %.1f ms, GL %.1f ms (with readback)\n",
      kFrames, 100 * perspectiveVisibleCpu, 100 * deformedVisibleCpu, 100 * worstVisibility, sumMean / views, worstMean,
      100 * sumMasked / views, 100 * differing / views, cpuMs / views, glMs / views);
}

}  // namespace
