// Resampling: bilinear interpolation reproduces a plane exactly, whether the DEM is in the bake
// CRS (UTM) or geographic (like SRTM); voids make their four neighbours invalid; the window
// read does not change any value.
#include "fill_voids.h"
#include "open_dem.h"
#include "plan_grid.h"
#include "sample_dem.h"
#include "test_support.h"

#include <gdal_priv.h>
#include <gtest/gtest.h>
#include <ogr_spatialref.h>

#include <cmath>
#include <string>

using namespace clearroute;
using namespace clearroute::bake;

TEST(SampleDem, PlaneInSameCrsIsExact) {
  GDALAllRegister();
  const auto dir = test::scratchDir("sample_plane_utm");
  // Pixel centres at E = 380000 + 30 (c + 0.5), N = 4710000 - 30 (r + 0.5).
  auto planeAt = [](double e, double n) { return 500.0 + 0.01 * (e - 380000) + 0.02 * (n - 4700000); };
  test::writeRaster(dir / "dem.tif", 100, 80, {380000, 30, 0, 4710000, 0, -30}, 32631,
                    [&](int c, int r) { return planeAt(380000 + 30 * (c + 0.5), 4710000 - 30 * (r + 0.5)); });
  const DemSource dem = openDem({dir / "dem.tif"});
  BakeSettings s;
  s.tileCells = 16;
  const GridPlan plan = planGrid(dem, scanDem(dem), s);
  DemSampler sampler(dem, plan);
  const VertexWindow w = sampler.sample(plan.data);
  for (int j = plan.data.j0; j <= plan.data.j1; ++j)
    for (int i = plan.data.i0; i <= plan.data.i1; ++i) {
      const std::size_t k = w.index(i, j);
      ASSERT_EQ(w.state[k], kValidCell);
      EXPECT_NEAR(w.heightM[k], planeAt(i * 50.0, j * 50.0), 1e-9);  // vertex (i, j) at CRS (i, j) * 50 m
    }
  // A sub-window gives bit-identical values: heights do not depend on the tile asking.
  const int i0 = plan.data.i0, j0 = plan.data.j0;
  const VertexWindow sub = sampler.sample({i0 + 7, j0 + 5, i0 + 20, j0 + 30});
  for (int j = j0 + 5; j <= j0 + 30; ++j)
    for (int i = i0 + 7; i <= i0 + 20; ++i) EXPECT_EQ(sub.heightM[sub.index(i, j)], w.heightM[w.index(i, j)]);
}

TEST(SampleDem, PlaneInGeographicDemIsExactAtProjectedVertices) {
  GDALAllRegister();
  const auto dir = test::scratchDir("sample_plane_geo");
  // A 3-arc-second geographic grid like SRTM: height linear in lon and lat.
  const double step = 1.0 / 1200;
  auto planeAt = [](double lon, double lat) { return 1000.0 + 2000.0 * (lon - 1.5) + 500.0 * (lat - 42.5); };
  test::writeRaster(dir / "dem.tif", 121, 121, {1.5 - step / 2, step, 0, 42.6 + step / 2, 0, -step}, 4326,
                    [&](int c, int r) { return planeAt(1.5 + c * step, 42.6 - r * step); });
  const DemSource dem = openDem({dir / "dem.tif"});
  BakeSettings s;
  const GridPlan plan = planGrid(dem, scanDem(dem), s);
  EXPECT_EQ(plan.crsName, "EPSG:32631");
  DemSampler sampler(dem, plan);
  const VertexWindow w = sampler.sample(plan.data);
  for (std::size_t k = 0; k < w.heightM.size(); ++k) {
    ASSERT_EQ(w.state[k], kValidCell);
    EXPECT_NEAR(w.heightM[k], planeAt(w.lonDeg[k], w.latDeg[k]), 1e-7);
  }
}

TEST(SampleDem, VoidInvalidatesItsNeighbourhoodOnly) {
  GDALAllRegister();
  const auto dir = test::scratchDir("sample_void");
  // 50 m pixels aligned so that grid vertices fall exactly between post centres.
  test::writeRaster(
      dir / "dem.tif", 40, 40, {380000, 50, 0, 4702000, 0, -50}, 32631,
      [](int c, int r) { return (c == 20 && r == 20) ? -32768.0 : 700.0; }, -32768.0);
  const DemSource dem = openDem({dir / "dem.tif"});
  const DemStats stats = scanDem(dem);
  EXPECT_EQ(stats.voidPosts, 1);
  BakeSettings s;
  const GridPlan plan = planGrid(dem, stats, s);
  DemSampler sampler(dem, plan);
  const VertexWindow w = sampler.sample(plan.data);
  int invalid = 0;
  for (std::size_t k = 0; k < w.state.size(); ++k) invalid += w.state[k] == kVoidCell;
  EXPECT_EQ(invalid, 4);  // the four vertices whose bilinear cell touches the void post
}

// The workspace overload: into a reused window, WGS84 positions only on the asked sub-range (NaN
// elsewhere), heights, states and positions bit-identical to sample(range), for a DEM in the grid's
// CRS (no projection needed for the heights) and a geographic one (the projection is the DEM's
// coordinates, so every vertex has its position).
TEST(SampleDem, WorkspaceOverloadMatchesPlainSampleToTheBit) {
  GDALAllRegister();
  const auto dir = test::scratchDir("sample_workspace");
  const double step = 1.0 / 1200;
  test::writeRaster(dir / "geo.tif", 121, 121, {1.5 - step / 2, step, 0, 42.6 + step / 2, 0, -step}, 4326,
                    [&](int c, int r) { return 1000.0 + 3.0 * c + 0.5 * r * r; });
  test::writeRaster(dir / "utm.tif", 100, 80, {380000, 30, 0, 4710000, 0, -30}, 32631,
                    [&](int c, int r) { return 800.0 + 0.7 * c * c - 2.0 * r; });
  for (const char* name : {"geo.tif", "utm.tif"}) {
    SCOPED_TRACE(name);
    const DemSource dem = openDem({dir / name});
    BakeSettings s;
    s.tileCells = 16;
    const GridPlan plan = planGrid(dem, scanDem(dem), s);
    const bool geographic = std::string(name) == "geo.tif";
    DemSampler sampler(dem, plan);
    VertexWindow reused;
    const int i0 = plan.data.i0, j0 = plan.data.j0;
    // A large window first, then a smaller one into the same storage.
    for (const VertexRange range : {plan.data, VertexRange{i0 + 3, j0 + 2, i0 + 25, j0 + 20}}) {
      const VertexRange asked{range.i0 + 4, range.j0 + 3, range.i1 - 5, range.j1 - 2};
      const VertexWindow plain = sampler.sample(range);
      sampler.sample(range, asked, reused);
      ASSERT_EQ(reused.heightM.size(), plain.heightM.size());
      for (int j = range.j0; j <= range.j1; ++j)
        for (int i = range.i0; i <= range.i1; ++i) {
          const std::size_t k = plain.index(i, j);
          ASSERT_EQ(reused.index(i, j), k);
          EXPECT_EQ(reused.state[k], plain.state[k]);
          EXPECT_EQ(reused.heightM[k], plain.heightM[k]);
          if (geographic || asked.contains(i, j)) {
            EXPECT_EQ(reused.lonDeg[k], plain.lonDeg[k]);
            EXPECT_EQ(reused.latDeg[k], plain.latDeg[k]);
          } else {
            EXPECT_TRUE(std::isnan(reused.lonDeg[k]) && std::isnan(reused.latDeg[k]));
          }
        }
    }
    // No positions asked: heights alone, the same.
    const VertexWindow plain = sampler.sample(plan.data);
    sampler.sample(plan.data, VertexRange{0, 0, -1, -1}, reused);
    EXPECT_EQ(reused.heightM, plain.heightM);
    EXPECT_EQ(reused.state, plain.state);
  }
}
