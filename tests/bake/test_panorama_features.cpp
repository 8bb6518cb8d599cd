// clearroute-panorama's feature map and region helpers: rasterisation with falloff and max
// combination, clipping to the grid, the triangulated surface point, the grid georeference, and
// reading pistes / lifts from OSM and lines from GeoJSON.
#include "panorama_features.h"
#include "panorama_region.h"

#include "test_support.h"

#include <ogr_spatialref.h>

#include <cmath>
#include <fstream>

namespace clearroute::panorama {
namespace {

float at(const std::vector<float>& f, int nx, int i, int j) {
  return f[static_cast<std::size_t>(j) * static_cast<std::size_t>(nx) + static_cast<std::size_t>(i)];
}

TEST(PanoramaFeatures, RasterisedLineHasLinearFalloffOverTwoCells) {
  const std::vector<GridFeature> line = {{FeatureKind::Piste, 0.8, "p", {{2, 5}, {8, 5}}}};
  const auto f = rasterizeFeatures(11, 11, line, 2.0);
  EXPECT_FLOAT_EQ(at(f, 11, 5, 5), 0.8f);   // on the line
  EXPECT_FLOAT_EQ(at(f, 11, 5, 6), 0.4f);   // one cell off: half
  EXPECT_FLOAT_EQ(at(f, 11, 5, 7), 0.0f);   // two cells off: zero
  EXPECT_FLOAT_EQ(at(f, 11, 1, 5), 0.4f);   // one cell beyond the end
  EXPECT_FLOAT_EQ(at(f, 11, 0, 5), 0.0f);
  EXPECT_NEAR(at(f, 11, 9, 6), 0.8 * (1 - std::sqrt(2.0) / 2), 1e-6);  // diagonal from the end
  EXPECT_FLOAT_EQ(at(f, 11, 5, 0), 0.0f);
}

TEST(PanoramaFeatures, OverlappingFeaturesCombineByMaximum) {
  const std::vector<GridFeature> lines = {{FeatureKind::Road, 0.3, "road", {{0, 4}, {10, 4}}},
                                          {FeatureKind::Route, 1.0, "route", {{4, 0}, {4, 10}}}};
  const auto f = rasterizeFeatures(11, 11, lines, 2.0);
  EXPECT_FLOAT_EQ(at(f, 11, 4, 4), 1.0f);    // the crossing takes the larger weight
  EXPECT_FLOAT_EQ(at(f, 11, 8, 4), 0.3f);    // the road alone
  EXPECT_FLOAT_EQ(at(f, 11, 5, 4), 0.5f);    // max(0.3, 1 * (1 - 1/2))
  for (float v : f) {
    EXPECT_GE(v, 0.0f);
    EXPECT_LE(v, 1.0f);
  }
}

TEST(PanoramaFeatures, LinesAreClippedWhereTheyLeaveTheGrid) {
  const std::vector<GridFeature> lines = {
      {FeatureKind::File, 1, "across", {{-2, 5}, {12, 5}}},
      {FeatureKind::File, 1, "out and back", {{2, 2}, {2, -4}, {6, -4}, {6, 2}}},
      {FeatureKind::File, 1, "outside", {{20, 20}, {30, 30}}}};
  const auto clipped = clipToGrid(lines, 11, 11);
  ASSERT_EQ(clipped.size(), 3u);
  EXPECT_EQ(clipped[0].ij, (std::vector<std::array<double, 2>>{{0, 5}, {10, 5}}));
  EXPECT_EQ(clipped[1].ij, (std::vector<std::array<double, 2>>{{2, 2}, {2, 0}}));
  EXPECT_EQ(clipped[2].ij, (std::vector<std::array<double, 2>>{{6, 0}, {6, 2}}));
}

TEST(PanoramaRegion, SurfacePointIsLinearOnTheGridTriangles) {
  // A plane z = 3 e + 2 n (ENU metres) sampled on a 4 x 3 grid of 10 m: exact everywhere.
  const int nx = 4, ny = 3;
  std::vector<float> pos;
  for (int j = 0; j < ny; ++j)
    for (int i = 0; i < nx; ++i) pos.insert(pos.end(), {10.0f * float(i), 10.0f * float(j), 30.0f * float(i) + 20.0f * float(j)});
  for (const auto& ij : {std::array<double, 2>{0.3, 0.7}, {2.9, 1.1}, {1.5, 1.5}, {3, 2}}) {
    const SurfacePoint p = surfacePoint(pos, nx, ny, ij[0], ij[1]);
    EXPECT_NEAR(p.position.e, 10 * ij[0], 1e-9);
    EXPECT_NEAR(p.position.n, 10 * ij[1], 1e-9);
    EXPECT_NEAR(p.position.u, 300 * ij[0] / 10 + 200 * ij[1] / 10, 1e-4);
    const double len = std::sqrt(9 + 4 + 1);
    EXPECT_NEAR(p.normal[0], -3 / len, 1e-6);
    EXPECT_NEAR(p.normal[1], -2 / len, 1e-6);
    EXPECT_NEAR(p.normal[2], 1 / len, 1e-6);
  }
  // A bent cell: the two triangles of (0,0)-(1,1) are not coplanar, and the split follows them.
  std::vector<float> bent = {0, 0, 0, 10, 0, 10, 0, 10, 0, 10, 10, 0};  // only vertex (1, 0) raised
  EXPECT_NEAR(surfacePoint(bent, 2, 2, 0.75, 0.25).position.u, 5.0, 1e-9);  // triangle (a, b, c)
  EXPECT_NEAR(surfacePoint(bent, 2, 2, 0.25, 0.75).position.u, 0.0, 1e-9);  // triangle (a, c, d)
}

TEST(PanoramaRegion, GridIndicesAreCounterClockwiseFromAbove) {
  const auto idx = gridIndices(3, 2);
  ASSERT_EQ(idx.size(), 12u);
  for (std::size_t t = 0; t < idx.size(); t += 3) {
    auto xy = [](std::uint32_t v) { return std::array<double, 2>{double(v % 3), double(v / 3)}; };
    const auto a = xy(idx[t]), b = xy(idx[t + 1]), c = xy(idx[t + 2]);
    EXPECT_GT((b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0]), 0);
  }
}

TEST(PanoramaRegion, GeorefPlacesPointsOnTheBakeGrid) {
  OGRSpatialReference utm;
  utm.importFromEPSG(32631);
  char* wkt = nullptr;
  utm.exportToWkt(&wkt);
  const std::string crs = wkt;
  CPLFree(wkt);
  // Grid vertex (0, 0) at UTM 31N (400000, 4700000), 50 m spacing.
  const LocalFrame frame(Geodetic{42.44, 1.80, 0});
  auto georef = GridGeoref::make(frame, crs, 400000, 4700000, 50);
  ASSERT_TRUE(georef.ok()) << georef.errors.joinedErrors();
  OGRSpatialReference geo;
  geo.importFromEPSG(4326);
  geo.SetAxisMappingStrategy(OAMS_TRADITIONAL_GIS_ORDER);
  utm.SetAxisMappingStrategy(OAMS_TRADITIONAL_GIS_ORDER);
  auto* toGeo = OGRCreateCoordinateTransformation(&utm, &geo);
  double x = 400000 + 3 * 50, y = 4700000 + 7 * 50;
  ASSERT_TRUE(toGeo->Transform(1, &x, &y));
  OGRCoordinateTransformation::DestroyCT(toGeo);
  const auto ij = georef.value->geodeticToGrid(y, x);
  EXPECT_NEAR(ij[0], 3, 1e-6);
  EXPECT_NEAR(ij[1], 7, 1e-6);
  const auto fromEnu = georef.value->enuToGrid(frame.toEnu(Geodetic{y, x, 1234}));
  EXPECT_NEAR(fromEnu[0], 3, 1e-6);
  EXPECT_NEAR(fromEnu[1], 7, 1e-6);
  EXPECT_FALSE(GridGeoref::make(frame, "not a crs", 0, 0, 50).ok());
}

TEST(PanoramaFeatures, OsmPistesAndLiftsAreRead) {
  const auto dir = test::scratchDir("panorama_osm");
  std::ofstream(dir / "ski.osm") << R"(<?xml version="1.0" encoding="UTF-8"?>
<osm version="0.6">
 <node id="1" lat="42.50" lon="1.50"/><node id="2" lat="42.51" lon="1.50"/>
 <node id="3" lat="42.52" lon="1.51"/><node id="4" lat="42.50" lon="1.52"/>
 <way id="10"><nd ref="1"/><nd ref="2"/><nd ref="3"/><tag k="piste:type" v="downhill"/><tag k="name" v="Blue run"/></way>
 <way id="11"><nd ref="1"/><nd ref="4"/><tag k="aerialway" v="chair_lift"/></way>
 <way id="12"><nd ref="2"/><nd ref="4"/><tag k="aerialway" v="station"/></way>
 <way id="13"><nd ref="3"/><nd ref="4"/><tag k="highway" v="track"/></way>
 <way id="14"><nd ref="3"/><nd ref="99"/><nd ref="4"/><tag k="piste:type" v="nordic"/></way>
</osm>
)";
  FeatureWeights w;
  w.lift = 0.7;
  const auto both = readOsmFeatures(dir / "ski.osm", true, true, w);
  ASSERT_EQ(both.size(), 3u);
  EXPECT_EQ(both[0].kind, FeatureKind::Piste);
  EXPECT_EQ(both[0].name, "Blue run");
  EXPECT_EQ(both[0].lonLat.size(), 3u);
  EXPECT_DOUBLE_EQ(both[0].lonLat[2][0], 1.51);
  EXPECT_DOUBLE_EQ(both[0].lonLat[2][1], 42.52);
  EXPECT_EQ(both[1].kind, FeatureKind::Lift);
  EXPECT_DOUBLE_EQ(both[1].weight, 0.7);
  EXPECT_EQ(both[2].lonLat.size(), 2u);  // node 99 is not in the file
  EXPECT_EQ(readOsmFeatures(dir / "ski.osm", false, true, w).size(), 1u);
  EXPECT_THROW(readOsmFeatures(dir / "missing.osm", true, true, w), std::runtime_error);
}

TEST(PanoramaFeatures, GeoJsonLinesAndPolygonOutlinesAreRead) {
  const auto dir = test::scratchDir("panorama_geojson");
  std::ofstream(dir / "f.geojson") << R"({"type":"FeatureCollection","features":[
 {"type":"Feature","properties":{"name":"trail","importance":0.5},
  "geometry":{"type":"LineString","coordinates":[[1.5,42.5],[1.6,42.6]]}},
 {"type":"Feature","properties":{},
  "geometry":{"type":"Polygon","coordinates":[[[1.5,42.5],[1.6,42.5],[1.6,42.6],[1.5,42.5]]]}},
 {"type":"Feature","properties":{},"geometry":{"type":"Point","coordinates":[1.5,42.5]}}]})";
  const auto f = readVectorFeatures(dir / "f.geojson", FeatureWeights{});
  ASSERT_EQ(f.size(), 2u);
  EXPECT_EQ(f[0].name, "trail");
  EXPECT_DOUBLE_EQ(f[0].weight, 0.5);
  EXPECT_DOUBLE_EQ(f[1].weight, 1.0);
  EXPECT_EQ(f[1].lonLat.size(), 4u);
  std::ofstream(dir / "bad.geojson") << "this is not json";
  EXPECT_THROW(readVectorFeatures(dir / "bad.geojson", FeatureWeights{}), std::runtime_error);
}

}  // namespace
}  // namespace clearroute::panorama
