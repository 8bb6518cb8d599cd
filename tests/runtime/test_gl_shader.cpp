// The reference deformation shader (deform_shader.h): the packed uniform values, the embedded
// sources against runtime/shaders/, and the shader's output positions read back with transform
// feedback against closed forms and the CPU's deformPoint (deform.h). The GL cases skip without an
// EGL display (fail under CI=true).
#include <clearroute/deform.h>
#include <clearroute/deform_shader.h>
#include <clearroute/gl_renderer.h>

#include "test_gl_support.h"
#include "test_support.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <random>
#include <vector>

using namespace clearroute;

namespace {

CameraView cameraAt(Enu eye, Enu target, double fovy = 60, int w = 640, int h = 480) {
  CameraView c;
  c.view = lookAt(eye, target, Enu{0, 0, 1});
  c.projection = perspective(fovy, static_cast<double>(w) / h, 1, 20000);
  c.eye = {eye.e, eye.n, eye.u};
  c.width = w;
  c.height = h;
  c.fovyDeg = fovy;
  return c;
}

SampledField constantField(double x0, double y0, double step, int nx, int ny, float value) {
  SampledField f;
  f.x0 = x0, f.y0 = y0, f.step = step, f.nx = nx, f.ny = ny;
  f.v.assign(static_cast<std::size_t>(nx) * ny, value);
  return f;
}

// Screen pixels of clip-space (x, y, z, w).
ScreenPoint screenOfClip(const CameraView& c, const float* clip) {
  ScreenPoint s;
  s.inFront = clip[3] > 0;
  s.x = (clip[0] / static_cast<double>(clip[3]) + 1) * 0.5 * c.width;
  s.y = (1 - clip[1] / static_cast<double>(clip[3])) * 0.5 * c.height;
  return s;
}

// The largest screen distance between the GL's output and `expected` (world points projected
// with the camera) over points in front of the eye and on screen.
double maxScreenError(const CameraView& c, const std::vector<float>& clip, const std::vector<Enu>& expected,
                      int* compared = nullptr) {
  double worst = 0;
  int n = 0;
  for (std::size_t i = 0; i < expected.size(); ++i) {
    const ScreenPoint want = projectToScreen(c, expected[i]);
    if (!want.inFront || want.x < 0 || want.y < 0 || want.x > c.width || want.y > c.height) continue;
    const ScreenPoint got = screenOfClip(c, clip.data() + 4 * i);
    EXPECT_TRUE(got.inFront) << "vertex " << i;
    worst = std::max(worst, std::hypot(got.x - want.x, got.y - want.y));
    ++n;
  }
  if (compared != nullptr) *compared = n;
  return worst;
}

TEST(DeformShader, PackedCameraIsCameraRelativeAndExact) {
  const CameraView c = cameraAt({5123.456, -8765.4321, 2345.678}, {6000, -7000, 1500});
  const auto packed = packDeformation(c, nullptr);
  ASSERT_TRUE(packed.ok()) << packed.errors.joinedErrors();
  const DeformShaderValues& v = *packed.value;
  for (int a = 0; a < 3; ++a) {
    // The eye comes from the view matrix and splits into a float and its remainder.
    EXPECT_NEAR(static_cast<double>(v.eyeHigh[a]) + v.eyeLow[a], c.eye[a], 1e-9);
    EXPECT_NEAR(v.viewOffset[a], 0.0, 1e-9 * 1e4);
  }
  for (int col = 0; col < 3; ++col)
    for (int r = 0; r < 3; ++r) EXPECT_EQ(v.viewRotation[col * 3 + r], static_cast<float>(c.view[col * 4 + r]));
  EXPECT_EQ(v.fieldSize[0], 0);
  EXPECT_EQ(v.fieldSize[1], 0);
  ASSERT_EQ(v.texels.size(), 1u);
  EXPECT_EQ(v.texels[0], 0.0f);
  EXPECT_EQ(v.viewport[0], 640.0f);
  EXPECT_FALSE(v.affineProjection);
}

TEST(DeformShader, PackedFieldViewsTheSamplesRelativeToTheEye) {
  const CameraView c = cameraAt({100, 200, 900}, {100, 1200, 0});
  const ViewDeformation d{c, 250, constantField(-1000, -500, 25, 81, 61, 0.25f)};
  const auto packed = packDeformation(c, &d);
  ASSERT_TRUE(packed.ok()) << packed.errors.joinedErrors();
  const DeformShaderValues& v = *packed.value;
  EXPECT_EQ(v.fieldSize[0], 81);
  EXPECT_EQ(v.fieldSize[1], 61);
  EXPECT_EQ(v.textureWidth, 81);
  EXPECT_EQ(v.textureHeight, 61);
  EXPECT_EQ(v.texels.data(), d.flattening.v.data());  // uploaded as it is: no copy
  EXPECT_NEAR(v.fieldOrigin[0], -1100, 1e-3);
  EXPECT_NEAR(v.fieldOrigin[1], -700, 1e-3);
  EXPECT_EQ(v.fieldStep, 25.0f);
  EXPECT_NEAR(v.planeHeight, 250 - 900, 1e-3);
}

TEST(DeformShader, BadFieldsAreErrorsAndEmptyFieldsTheIdentity) {
  const CameraView c = cameraAt({0, 0, 500}, {0, 1000, 0});
  ViewDeformation d{c, 0, constantField(0, 0, 10, 4, 4, 0.5f)};
  d.flattening.v.pop_back();
  EXPECT_FALSE(packDeformation(c, &d).ok());  // 15 values for 4 x 4
  d.flattening = constantField(0, 0, 10, 4, 4, 0.5f);
  d.flattening.v[5] = std::nanf("");
  EXPECT_FALSE(packDeformation(c, &d).ok());
  d.flattening = constantField(0, 0, 0, 4, 4, 0.5f);
  EXPECT_FALSE(packDeformation(c, &d).ok());  // step 0
  d.flattening = constantField(0, 0, 10, kMaxFieldSamples + 1, 2, 0.5f);
  EXPECT_FALSE(packDeformation(c, &d).ok());
  d.flattening = constantField(0, 0, 10, 4, 4, 0.5f);
  CameraView other = c;
  other.view[12] += 1;
  EXPECT_FALSE(packDeformation(other, &d).ok());  // the field belongs to another view
  CameraView huge = c;
  huge.width = kMaxViewportPx + 1;
  EXPECT_FALSE(packDeformation(huge, nullptr).ok());
  CameraView broken = c;
  broken.projection[0] = std::nan("");
  EXPECT_FALSE(packDeformation(broken, nullptr).ok());
  // A single row of samples is no field, as sampleAt reads it.
  d.flattening = constantField(0, 0, 10, 4, 1, 0.5f);
  const auto one = packDeformation(c, &d);
  ASSERT_TRUE(one.ok());
  EXPECT_EQ(one.value->fieldSize[0], 0);
}

TEST(DeformShader, OrthographicCameraIsAffine) {
  CameraView c = cameraAt({0, 0, 500}, {0, 1000, 0});
  c.projection = orthographic(-400, 400, -300, 300, 1, 5000);
  const auto packed = packDeformation(c, nullptr);
  ASSERT_TRUE(packed.ok());
  EXPECT_TRUE(packed.value->affineProjection);
}

TEST(DeformShader, EmbeddedSourcesAreTheShaderFiles) {
  const std::string library =
      test::readText(std::filesystem::path(CLEARROUTE_SOURCE_DIR) / "runtime/shaders/deform.glsl");
  EXPECT_EQ(std::string(deformShaderLibrary()), library);
  for (const GlslProgram& p : {terrainProgram(), lineProgram(), carProgram()}) {
    EXPECT_EQ(p.vertex.rfind("#version 300 es\n", 0), 0u);
    EXPECT_EQ(p.fragment.rfind("#version 300 es\n", 0), 0u);
    EXPECT_NE(p.vertex.find(library), std::string::npos);
  }
  const std::string terrain =
      test::readText(std::filesystem::path(CLEARROUTE_SOURCE_DIR) / "runtime/shaders/terrain.vert");
  EXPECT_NE(terrainProgram().vertex.find(terrain), std::string::npos);
}

// Looking horizontally north, q has the same eye depth as p and lies straight below it, so
// r = p + phi (q - p) unprojected at that depth is s lowered by phi times its height above the
// car's plane: (e, n, u + phi (plane - u)). A flat plane at 100 m, the car's plane at 0 and
// phi = 0.5 over the field put every vertex inside the field at 50 m, exactly.
TEST(DeformShaderGl, FlatPlaneWithConstantFieldMovesHalfwayToTheCarPlane) {
  CLEARROUTE_REQUIRE_GL();
  const CameraView c = cameraAt({0, -300, 150}, {0, 1000, 150}, 60);
  const ViewDeformation d{c, 0.0, constantField(-400, 100, 50, 17, 21, 0.5f)};  // e -400..400, n 100..1100
  std::vector<float> xyz;
  std::vector<Enu> expected, undeformed;
  for (double n = 150; n <= 1400; n += 12.5)
    for (double e = -350; e <= 350; e += 12.5) {
      xyz.insert(xyz.end(), {static_cast<float>(e), static_cast<float>(n), 100.0f});
      const bool inside = n <= 1100;  // the last row of samples is still inside
      expected.push_back({e, n, inside ? 50.0 : 100.0});
      undeformed.push_back({e, n, 100.0});
    }
  std::vector<float> clip;
  const ErrorList e = test::glRenderer()->clipPositions(c, &d, xyz, clip);
  ASSERT_FALSE(e.hasErrors()) << e.joinedErrors();
  ASSERT_EQ(clip.size(), expected.size() * 4);
  int compared = 0;
  const double closedForm = maxScreenError(c, clip, expected, &compared);
  std::printf("flat plane: %d vertices on screen, largest error against the closed form %.2g px\n", compared,
              closedForm);
  EXPECT_LT(closedForm, 0.01);
  EXPECT_GT(compared, 1000);
  // The CPU reference says the same.
  std::vector<Enu> cpu;
  for (const Enu& s : undeformed) cpu.push_back(deformPoint(d, s));
  EXPECT_LT(maxScreenError(c, clip, cpu), 0.01);
}

TEST(DeformShaderGl, EmptyAndNegligibleFieldsAreTheIdentity) {
  CLEARROUTE_REQUIRE_GL();
  const CameraView c = cameraAt({2000, -3000, 1500}, {2500, -2000, 600}, 45);
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> east(1500, 3500), north(-2500, -500), up(300, 900);
  std::vector<float> xyz;
  std::vector<Enu> points;
  for (int i = 0; i < 5000; ++i) {
    const Enu p{east(rng), north(rng), up(rng)};
    const Enu f{static_cast<float>(p.e), static_cast<float>(p.n), static_cast<float>(p.u)};
    points.push_back(f);
    xyz.insert(xyz.end(), {static_cast<float>(f.e), static_cast<float>(f.n), static_cast<float>(f.u)});
  }
  std::vector<float> clip;
  ASSERT_FALSE(test::glRenderer()->clipPositions(c, nullptr, xyz, clip).hasErrors());
  EXPECT_LT(maxScreenError(c, clip, points), 1e-3);
  const ViewDeformation empty{c, 0, SampledField{}};
  ASSERT_FALSE(test::glRenderer()->clipPositions(c, &empty, xyz, clip).hasErrors());
  EXPECT_LT(maxScreenError(c, clip, points), 1e-3);
  // phi below 1e-4 moves nothing (deformPoint's skip), even with q hundreds of pixels from p.
  const ViewDeformation tiny{c, 0, constantField(1000, -3000, 100, 31, 31, 0.9e-4f)};
  ASSERT_FALSE(test::glRenderer()->clipPositions(c, &tiny, xyz, clip).hasErrors());
  EXPECT_LT(maxScreenError(c, clip, points), 1e-3);
}

// A tilted camera and a field varying from sample to sample: the shader and deformPoint agree
// within 0.01 px on every vertex in front and on screen, and points behind the eye stay.
TEST(DeformShaderGl, RandomFieldAgreesWithDeformPoint) {
  CLEARROUTE_REQUIRE_GL();
  const CameraView c = cameraAt({-4200, 6100, 1700}, {-3500, 7200, 1000}, 45);
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> unit(0, 1);
  SampledField f = constantField(-6000, 4500, 26.7, 301, 301, 0);
  for (float& v : f.v) v = static_cast<float>(unit(rng));
  const ViewDeformation d{c, 1000, f};
  std::vector<float> xyz;
  std::vector<Enu> cpu;
  for (int i = 0; i < 20000; ++i) {
    const Enu s{static_cast<float>(-6500 + 8000 * unit(rng)), static_cast<float>(4000 + 8000 * unit(rng)),
                static_cast<float>(900 + 1500 * unit(rng))};
    xyz.insert(xyz.end(), {static_cast<float>(s.e), static_cast<float>(s.n), static_cast<float>(s.u)});
    cpu.push_back(deformPoint(d, s));
  }
  std::vector<float> clip;
  const ErrorList e = test::glRenderer()->clipPositions(c, &d, xyz, clip);
  ASSERT_FALSE(e.hasErrors()) << e.joinedErrors();
  int compared = 0;
  const double error = maxScreenError(c, clip, cpu, &compared);
  std::printf("random field: %d vertices on screen, largest error against deformPoint %.2g px\n", compared, error);
  EXPECT_LT(error, 0.01);
  EXPECT_GT(compared, 2000);
  // Behind the eye: the clip position is the undeformed one.
  const float behind[3] = {-4900.0f, 5000.0f, 2200.0f};
  ASSERT_FALSE(test::glRenderer()->clipPositions(c, &d, behind, clip).hasErrors());
  const Mat4 vp = multiply(c.projection, c.view);
  const double w = vp[3] * behind[0] + vp[7] * behind[1] + vp[11] * behind[2] + vp[15];
  EXPECT_LT(w, 0);
  EXPECT_NEAR(clip[3], w, 1e-3 * std::abs(w));
}

TEST(DeformShaderGl, ClipPositionsNeedsWholeVertices) {
  CLEARROUTE_REQUIRE_GL();
  const CameraView c = cameraAt({0, 0, 500}, {0, 1000, 0});
  const float xyz[4] = {0, 0, 0, 1};
  std::vector<float> clip;
  EXPECT_TRUE(test::glRenderer()->clipPositions(c, nullptr, xyz, clip).hasErrors());
  EXPECT_TRUE(clip.empty());
}

}  // namespace
