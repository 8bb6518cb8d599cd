// Grid planning: grid extent and tile addressing on a raster whose answer is known exactly,
// border sharing between neighbouring tiles, the shared quantisation grid, and bad options.
#include "bake_error.h"
#include "open_dem.h"
#include "plan_grid.h"
#include "test_support.h"

#include <gdal_priv.h>
#include <gtest/gtest.h>

#include <cmath>

using namespace clearroute;
using namespace clearroute::bake;

namespace {

// 100 x 80 pixels of 30 m in UTM 31N; post centres span E 380015..382985, N 4707615..4709985.
std::filesystem::path makeRaster() {
  const auto dir = test::scratchDirForThisTest("plan_grid");
  const auto path = dir / "dem.tif";
  test::writeRaster(path, 100, 80, {380000, 30, 0, 4710000, 0, -30}, 32631, [](int c, int r) { return 1000.0 + c + r; });
  return path;
}

}  // namespace

TEST(PlanGrid, UtmZoneChoice) {
  EXPECT_EQ(utmEpsgFor(42.5, 1.5), 32631);
  EXPECT_EQ(utmEpsgFor(-33.9, 18.4), 32734);  // Cape Town, southern hemisphere
  EXPECT_EQ(utmEpsgFor(60.0, 5.0), 32632);    // the Norway exception widens zone 32
  EXPECT_EQ(utmEpsgFor(85.0, 0.0), 32661);    // UPS north
}

TEST(PlanGrid, QuantizationBits) {
  EXPECT_EQ(quantizationBits(100.0, 0.25), 9);  // 0.25 * 511 = 127.75 >= 100 > 0.25 * 255
  EXPECT_EQ(quantizationBits(127.75, 0.25), 9);
  EXPECT_EQ(quantizationBits(127.76, 0.25), 10);
}

TEST(PlanGrid, GridExtentAndTilesAreExact) {
  GDALAllRegister();
  const DemSource dem = openDem({makeRaster()});
  const DemStats stats = scanDem(dem);
  EXPECT_EQ(stats.posts, 8000);
  EXPECT_EQ(stats.voidPosts, 0);
  EXPECT_DOUBLE_EQ(stats.minM, 1000.0);
  EXPECT_DOUBLE_EQ(stats.maxM, 1000.0 + 99 + 79);
  BakeSettings s;
  s.tileCells = 16;
  const GridPlan plan = planGrid(dem, stats, s);
  EXPECT_EQ(plan.crsName, "EPSG:32631");
  EXPECT_DOUBLE_EQ(plan.originE, 380050.0);
  EXPECT_DOUBLE_EQ(plan.originN, 4707650.0);
  EXPECT_EQ(plan.verticesX, 59);  // 380050 .. 382950
  EXPECT_EQ(plan.verticesY, 47);  // 4707650 .. 4709950
  EXPECT_EQ(plan.tilesX, 4);      // 58 cells = 16 + 16 + 16 + 10
  EXPECT_EQ(plan.tilesY, 3);      // 46 cells = 16 + 16 + 14

  // Addressing and border sharing.
  const VertexRange t00 = tileVertices(plan, {0, 0});
  const VertexRange t10 = tileVertices(plan, {1, 0});
  const VertexRange t30 = tileVertices(plan, {3, 0});
  const VertexRange t32 = tileVertices(plan, {3, 2});
  EXPECT_EQ(t00.i0, 0);
  EXPECT_EQ(t00.i1, 16);
  EXPECT_EQ(t10.i0, t00.i1);  // the shared column
  EXPECT_EQ(t30.i0, 48);
  EXPECT_EQ(t30.i1, 58);      // last tile clipped to the grid
  EXPECT_EQ(t32.j0, 32);
  EXPECT_EQ(t32.j1, 46);
  const VertexRange grown = grownRange(plan, t00, 5);
  EXPECT_EQ(grown.i0, 0);     // clipped at the grid edge
  EXPECT_EQ(grown.i1, 21);

  // The quantisation grid: origin on the step, range = step * (2^bits - 1), and every vertex
  // position inside it.
  const Quantization& q = plan.quantization;
  EXPECT_DOUBLE_EQ(q.stepM, 0.25);
  EXPECT_DOUBLE_EQ(q.rangeM, 0.25 * (std::ldexp(1.0, q.bits) - 1));
  for (double o : q.origin) EXPECT_DOUBLE_EQ(std::fmod(o, 0.25), 0.0);
  EXPECT_EQ(q.bits, quantizationBits(2900.0 + 2 * 16, 0.25));  // the east-west extent dominates
}

TEST(PlanGrid, BadOptionsAndEmptyIntersection) {
  GDALAllRegister();
  const DemSource dem = openDem({makeRaster()});
  const DemStats stats = scanDem(dem);
  BakeSettings s;
  s.crs = "EPSG:4326";
  try {
    planGrid(dem, stats, s);
    FAIL() << "a geographic --crs was accepted";
  } catch (const BakeError& e) {
    EXPECT_EQ(e.code(), ExitCode::Usage);
  }
  s.crs = "";
  s.bboxDeg = std::array<double, 4>{10.0, 10.0, 11.0, 11.0};
  try {
    planGrid(dem, stats, s);
    FAIL() << "a disjoint --bbox was accepted";
  } catch (const BakeError& e) {
    EXPECT_EQ(e.code(), ExitCode::EmptyIntersection);
  }
}
