// Grid planning: the grid anchored to the CRS origin and tile addressing on a raster whose
// answer is known exactly, border sharing, --bbox selecting whole tiles, the tile lattices
// (exact and shared by neighbours), and bad options.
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

TEST(PlanGrid, GridIsAnchoredToTheCrsOrigin) {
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
  // Vertex (i, j) is at CRS (i, j) * 50 m: the data range is every such vertex inside the posts.
  EXPECT_EQ(plan.data.i0, 7601);   // 380050 m
  EXPECT_EQ(plan.data.i1, 7659);   // 382950 m
  EXPECT_EQ(plan.data.j0, 94153);  // 4707650 m
  EXPECT_EQ(plan.data.j1, 94199);  // 4709950 m
  EXPECT_DOUBLE_EQ(plan.originE, 380050.0);
  EXPECT_EQ(plan.verticesX, 59);
  EXPECT_EQ(plan.verticesY, 47);
  // Tile x holds vertices [16 x, 16 x + 16]: 7600 .. 7664 need tiles 475 .. 478.
  EXPECT_EQ(plan.tileRange.x0, 475);
  EXPECT_EQ(plan.tileRange.x1, 478);
  EXPECT_EQ(plan.tileRange.y0, 5884);
  EXPECT_EQ(plan.tileRange.y1, 5887);
  EXPECT_EQ(plan.tiles.size(), 16u);

  // Addressing and border sharing, clipped to the data.
  const VertexRange a = tileVertices(plan, {475, 5884});
  const VertexRange b = tileVertices(plan, {476, 5884});
  const VertexRange c = tileVertices(plan, {478, 5887});
  EXPECT_EQ(a.i0, 7601);  // clipped: the nominal square starts at 7600
  EXPECT_EQ(a.i1, 7616);
  EXPECT_EQ(b.i0, a.i1);  // the shared column
  EXPECT_EQ(c.i1, 7659);
  EXPECT_EQ(c.j1, 94199);
  const OwnedRange own = ownedRange(plan, {476, 5884});
  EXPECT_EQ(own.i0, 7616);
  EXPECT_EQ(own.i1, 7632);  // half-open: the east border belongs to the next tile
  EXPECT_EQ(ownedRange(plan, {478, 5884}).i1, 7660);  // closed on the data's east edge
  EXPECT_EQ(owningTile(plan, 7616 * 50.0, 94160 * 50.0), (TileAddress{476, 5885}));
  EXPECT_EQ(owningTile(plan, 7659 * 50.0, 94170 * 50.0), (TileAddress{478, 5885}));
  const VertexRange grown = grownRange(plan, a, 5);
  EXPECT_EQ(grown.i0, 7601);  // clipped at the data's edge
  EXPECT_EQ(grown.i1, 7621);
  // An inner tile is partial once its read margin passes the data's edge; a clipped one always.
  EXPECT_FALSE(isPartial(plan, {476, 5885}, 7));   // 7616 - 7 = 7609 >= 7601
  EXPECT_TRUE(isPartial(plan, {476, 5885}, 16));   // 7616 - 16 = 7600 < 7601
  EXPECT_TRUE(isPartial(plan, {475, 5885}, 0));

  // Levels: level-L vertex i is level-0 vertex i * 2^L.
  const VertexRange l1 = levelData(plan, 1);
  EXPECT_EQ(l1.i0, 3801);  // 7602 / 2: the first even vertex inside
  EXPECT_EQ(l1.i1, 3829);  // 7658 / 2
  EXPECT_EQ(floorDiv(-1, 16), -1);
  EXPECT_EQ(floorDiv(-16, 16), -1);
  EXPECT_EQ(floorDiv(-17, 16), -2);
}

TEST(PlanGrid, BboxSelectsWholeTilesAndChangesNothingElse) {
  GDALAllRegister();
  const DemSource dem = openDem({makeRaster()});
  const DemStats stats = scanDem(dem);
  BakeSettings s;
  s.tileCells = 16;
  const GridPlan whole = planGrid(dem, stats, s);
  // A box around CRS (381000, 4708500): tile (476, 5885) spans 380800..381600 x 4708000..4708800.
  GridProjection projection(whole);
  const Geodetic sw = projection.geodetic(380900, 4708300, 0), ne = projection.geodetic(381100, 4708600, 0);
  s.bboxDeg = std::array<double, 4>{sw.lonDeg, sw.latDeg, ne.lonDeg, ne.latDeg};
  const GridPlan boxed = planGrid(dem, stats, s);
  ASSERT_EQ(boxed.tiles.size(), 1u);
  EXPECT_EQ(boxed.tiles[0], (TileAddress{476, 5885}));
  // The same data range, frame and tile ranges: a tile is the same whatever the box.
  EXPECT_EQ(boxed.data.i0, whole.data.i0);
  EXPECT_EQ(boxed.data.j1, whole.data.j1);
  EXPECT_EQ(boxed.frame.origin().latDeg, whole.frame.origin().latDeg);
  EXPECT_EQ(tileVertices(boxed, {476, 5885}).i0, tileVertices(whole, {476, 5885}).i0);
}

TEST(PlanGrid, LatticeOffsetsAreExactAndSharedByNeighbours) {
  GDALAllRegister();
  const DemSource dem = openDem({makeRaster()});
  BakeSettings s;
  s.tileCells = 16;
  const GridPlan plan = planGrid(dem, scanDem(dem), s);
  EXPECT_DOUBLE_EQ(plan.positionStepM, 1.0 / 128);
  GridProjection projection(plan);
  const TileLattice a = tileLattice(plan, {476, 5885}, projection), b = tileLattice(plan, {477, 5885}, projection);
  EXPECT_DOUBLE_EQ(a.stepM, 1.0 / 128);
  EXPECT_EQ(tileLattice(plan, {238, 2942, 1}, projection).stepM, 1.0 / 64);  // doubles with each level
  for (const double o : {a.origin.x, a.origin.y, a.origin.z}) EXPECT_EQ(o, std::round(o));  // whole metres
  // The origin lies on the ellipsoid under the tile's centre (within the metre rounding).
  const Geodetic centre = ecefToGeodetic(a.origin);
  const Geodetic expected = projection.geodetic(476.5 * 800, 5885.5 * 800, 0);
  EXPECT_NEAR(centre.heightM, 0, 1.0);
  EXPECT_NEAR(centre.latDeg, expected.latDeg, 1e-5);
  // Points near the shared border: the same ECEF point, to the bit, through either tile, and
  // within half a step of the exact point along each axis.
  for (int k = 0; k < 200; ++k) {
    const Ecef p = projection.ecef(477 * 800.0, 4708000 + 3.7 * k, 1000 + 0.123 * k);
    const auto qa = latticeOffset(a, p), qb = latticeOffset(b, p);
    const double xa = a.origin.x + qa[0], ya = a.origin.y + qa[1], za = a.origin.z + qa[2];
    EXPECT_EQ(xa, b.origin.x + qb[0]);
    EXPECT_EQ(ya, b.origin.y + qb[1]);
    EXPECT_EQ(za, b.origin.z + qb[2]);
    EXPECT_LE(std::abs(xa - p.x), a.stepM / 2);
    EXPECT_LE(std::abs(ya - p.y), a.stepM / 2);
    EXPECT_LE(std::abs(za - p.z), a.stepM / 2);
    for (int c = 0; c < 3; ++c) EXPECT_EQ(std::fmod(static_cast<double>(qa[c]), a.stepM), 0.0);  // on the lattice
  }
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
  s.positionStepM = 0.01;
  try {
    planGrid(dem, stats, s);
    FAIL() << "a position step that is not a power of two was accepted";
  } catch (const BakeError& e) {
    EXPECT_EQ(e.code(), ExitCode::Usage);
  }
  s.positionStepM = 1.0 / 128;
  s.bboxDeg = std::array<double, 4>{10.0, 10.0, 11.0, 11.0};
  try {
    planGrid(dem, stats, s);
    FAIL() << "a disjoint --bbox was accepted";
  } catch (const BakeError& e) {
    EXPECT_EQ(e.code(), ExitCode::EmptyIntersection);
  }
}
