// clearroute-drive --export-web's field quantisation (drive_web.h): the 16-bit samples against the
// float field, exactly on analytic fields, and on Andorra what the quantisation does to the drawn
// vertices (route 1, keyframes of its own camera's field: test_gl_drive.h). The page itself is
// tested in headless chromium (tests/cli/drive_web_test.py).
#include "drive_web.h"
#include "test_gl_drive.h"
#include "test_support.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <limits>
#include <vector>

using namespace clearroute;
using tools::QuantisedField;
using tools::quantiseField;

namespace {

TEST(WebQuantisation, ExactAtTheEndsAndWithinHalfAStepBetween) {
  std::vector<float> v;
  for (int k = 0; k <= 1000; ++k) v.push_back(static_cast<float>(k) / 1000.0f);
  QuantisedField q;
  quantiseField(v, q);
  EXPECT_EQ(q.lo, 0.0f);
  EXPECT_EQ(q.hi, 1.0f);
  ASSERT_EQ(q.q.size(), v.size());
  EXPECT_EQ(q.q.front(), 0);
  EXPECT_EQ(q.q.back(), 65535);
  EXPECT_EQ(q.value(0), 0.0f);
  EXPECT_EQ(q.value(v.size() - 1), 1.0f);
  double worst = 0;
  for (std::size_t k = 0; k < v.size(); ++k) worst = std::max(worst, std::abs(static_cast<double>(q.value(k)) - v[k]));
  // Half a step, plus the float rounding of value() (a few ulp of 1).
  EXPECT_LE(worst, 0.5 / 65535 + 4e-7);
  EXPECT_GT(worst, 0.3 / 65535);  // the grid is not the samples' own: some land between steps
}

TEST(WebQuantisation, ZeroStaysExactNonFiniteIsZeroNegativeRangeKept) {
  const float nan = std::numeric_limits<float>::quiet_NaN();
  QuantisedField q;
  quantiseField(std::vector<float>{0.0f, 0.3f, nan, 0.0f, 0.7f}, q);
  EXPECT_EQ(q.value(0), 0.0f);
  EXPECT_EQ(q.value(2), 0.0f);
  EXPECT_EQ(q.value(3), 0.0f);
  EXPECT_NEAR(q.value(4), 0.7f, 1e-7);
  quantiseField(std::vector<float>{-0.5f, 0.25f}, q);  // a field below 0 (before clampFlattening)
  EXPECT_EQ(q.lo, -0.5f);
  EXPECT_EQ(q.value(0), -0.5f);
  EXPECT_NEAR(q.value(1), 0.25f, 0.75 / 131070 + 1e-7);
}

TEST(WebQuantisation, ConstantAndEmptyFields) {
  QuantisedField q;
  quantiseField(std::vector<float>(7, 0.0f), q);
  EXPECT_EQ(q.lo, 0.0f);
  EXPECT_EQ(q.hi, 0.0f);
  for (std::size_t k = 0; k < 7; ++k) EXPECT_EQ(q.value(k), 0.0f);
  quantiseField(std::vector<float>(3, 0.4f), q);
  for (std::size_t k = 0; k < 3; ++k) EXPECT_EQ(q.value(k), 0.4f);
  quantiseField({}, q);
  EXPECT_TRUE(q.q.empty());
}

// On Andorra route 1: the drawn vertices under the quantised field against the float field, in
// screen pixels, on keyframes spread over the route.
TEST(WebAndorra, TheQuantisedFieldMovesDrawnVerticesByLessThanAHundredthOfAPixel) {
  const char* out = std::getenv("CLEARROUTE_ANDORRA_OUT");
  const std::filesystem::path tiles = out ? out : std::filesystem::path(CLEARROUTE_TEST_SCRATCH) / "andorra";
  const std::filesystem::path routes = test::sharedDir() / "data/andorra/routes.json";
  CLEARROUTE_REQUIRE_DATA(routes);
  CLEARROUTE_REQUIRE_DATA(tiles / "tileset.json");
  test::GlDrive d = test::loadGlDrive(tiles, routes, 0);
  ASSERT_TRUE(d.error.empty()) << d.error;
  double worst = 0, worstMove = 0;
  std::size_t vertices = 0;
  for (const double km : {1.4, 8.1, 12.1, 17.0}) {
    std::size_t index = 0;
    while (index + 1 < d.frames.size() && d.frames[index].distanceM < 1000 * km) ++index;
    const test::GlDriveFrame f = test::prepareGlDriveFrame(d, index, NavCameraOptions{}, true);
    ASSERT_TRUE(d.error.empty()) << d.error;
    ASSERT_TRUE(f.field.has_value());
    QuantisedField q;
    quantiseField(f.field->flattening.v, q);
    ViewDeformation quantised = *f.field;
    for (std::size_t k = 0; k < quantised.flattening.v.size(); ++k) quantised.flattening.v[k] = q.value(k);
    std::vector<float> a, b;
    for (const auto& tile : f.visible) {
      a.resize(tile->positions.size());
      b.resize(tile->positions.size());
      deformPositions(*f.field, tile->positions, a);
      deformPositions(quantised, tile->positions, b);
      auto at = [](const std::vector<float>& xyz, std::size_t v) {
        return Enu{xyz[3 * v], xyz[3 * v + 1], xyz[3 * v + 2]};
      };
      for (std::size_t v = 0; v < tile->vertexCount(); ++v) {
        const ScreenPoint pa = projectToScreen(f.camera, at(a, v));
        const ScreenPoint pb = projectToScreen(f.camera, at(b, v));
        const ScreenPoint s = projectToScreen(f.camera, at(tile->positions, v));
        if (!pa.inFront || pa.x < 0 || pa.y < 0 || pa.x >= f.camera.width || pa.y >= f.camera.height) continue;
        ++vertices;
        worst = std::max(worst, std::hypot(pa.x - pb.x, pa.y - pb.y));
        if (s.inFront) worstMove = std::max(worstMove, std::hypot(pa.x - s.x, pa.y - s.y));
      }
    }
  }
  std::printf(
      "quantised field: %zu vertices on screen in 4 keyframes, moved up to %.1f px by the field; "
      "the 16-bit field draws them at most %.5f px from the float field's\n",
      vertices, worstMove, worst);
  EXPECT_GT(vertices, 1000u);
  EXPECT_LT(worst, 0.01);
}

}  // namespace
