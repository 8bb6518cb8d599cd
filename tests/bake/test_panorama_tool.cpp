// clearroute-panorama end to end on an analytic DEM: an east-west ridge hides a feature line
// behind it from a camera in the south. The panorama must make it visible, write its four files,
// and refuse bad input with one clear message and nothing written.
#include "panorama_tool.h"

#include <clearroute/glb.h>

#include "test_support.h"

#include <cmath>
#include <fstream>

namespace clearroute::panorama {
namespace {

constexpr double kWest = 1.50, kNorth = 42.50, kPixelDeg = 0.0005;
constexpr int kPixels = 200;  // 0.1 degrees square
constexpr double kRidgeLat = 42.44, kLineLat = 42.452;

struct Fixture {
  std::filesystem::path dir, dem, line;
  Fixture() {
    dir = test::scratchDirForThisTest("panorama_tool");
    dem = dir / "ridge.tif";
    test::writeRaster(dem, kPixels, kPixels, {kWest, kPixelDeg, 0, kNorth, 0, -kPixelDeg}, 4326, [](int, int row) {
      const double lat = kNorth - (row + 0.5) * kPixelDeg;
      const double d = (lat - kRidgeLat) / 0.0025;  // ~280 m
      return 1000 + 500 * std::exp(-d * d);
    });
    line = dir / "line.geojson";
    std::ofstream(line) << R"({"type":"FeatureCollection","features":[{"type":"Feature","properties":{"name":"hidden trail"},
      "geometry":{"type":"LineString","coordinates":[[1.535,42.452],[1.565,42.452]]}}]})";
  }
  PanoramaToolOptions options(const std::string& out) const {
    PanoramaToolOptions o;
    o.dem = dem;
    o.eye = {42.415, 1.55, 1350};  // below the ridge crest (1500 m), 2.8 km south of it
    o.lookAtLatDeg = kLineLat;
    o.lookAtLonDeg = 1.55;
    o.features = {line.string()};
    o.regionVertices = 96;
    o.width = 320;
    o.height = 240;
    o.outDir = dir / out;
    return o;
  }
};

TEST(PanoramaTool, RidgeStopsHidingTheLine) {
  const Fixture fx;
  const auto r = runPanorama(fx.options("out"));
  ASSERT_TRUE(r.ok()) << r.errors.joinedErrors();
  const PanoramaToolSummary& s = *r.value;
  EXPECT_GT(s.before.samples, 50);
  EXPECT_LT(s.before.fraction(), 0.2) << "the ridge must hide the line in the ordinary view";
  EXPECT_GT(s.after.fraction(), s.before.fraction() + 0.5);
  EXPECT_GT(s.energiesBefore.occlusion, s.energiesAfter.occlusion);
  EXPECT_EQ(s.energiesBefore.tangential, 0);
  EXPECT_GT(s.energiesAfter.tangential, 0);
  for (const char* name : {"before.png", "after.png", "panorama.glb", "metrics.json"})
    EXPECT_TRUE(std::filesystem::is_regular_file(fx.dir / "out" / name)) << name;
  EXPECT_FALSE(std::filesystem::exists(fx.dir / "out.partial"));
  const auto glb = test::readBytes(fx.dir / "out" / "panorama.glb");
  const auto chunks = parseGlb(glb);
  ASSERT_TRUE(chunks.ok());
  EXPECT_NE(chunks.value->json.find("\"cameras\""), std::string_view::npos);
  const std::string metrics = test::readText(fx.dir / "out" / "metrics.json");
  EXPECT_NE(metrics.find("\"visible_fraction\""), std::string::npos);
  EXPECT_NE(metrics.find("\"tangential\""), std::string::npos);
}

void expectError(const PanoramaToolOptions& o, const std::string& needle) {
  const auto r = runPanorama(o);
  ASSERT_FALSE(r.ok()) << "expected an error containing: " << needle;
  EXPECT_NE(r.errors.joinedErrors().find(needle), std::string::npos) << r.errors.joinedErrors();
  EXPECT_EQ(r.errors.joinedErrors().find('\n'), std::string::npos);  // one line
  EXPECT_FALSE(std::filesystem::exists(o.outDir)) << "nothing may be written on error";
  std::filesystem::path partial = o.outDir;
  partial += ".partial";
  EXPECT_FALSE(std::filesystem::exists(partial));
}

TEST(PanoramaTool, BadInputGivesOneClearErrorAndNoOutput) {
  const Fixture fx;
  {  // the camera looks at a point outside the region it is given
    auto o = fx.options("away");
    o.regionCentreLatLon = std::array<double, 2>{42.47, 1.52};
    o.regionVertices = 24;
    o.lookAtLatDeg = 42.41;
    expectError(o, "looks away");
  }
  {  // features outside the DEM
    auto o = fx.options("outside");
    const auto far = fx.dir / "far.geojson";
    std::ofstream(far) << R"({"type":"FeatureCollection","features":[{"type":"Feature","properties":{},
      "geometry":{"type":"LineString","coordinates":[[5.0,45.0],[5.1,45.1]]}}]})";
    o.features = {far.string()};
    expectError(o, "outside the DEM");
  }
  {  // no features of the requested kinds in the region
    auto o = fx.options("empty");
    const auto osm = fx.dir / "elsewhere.osm";
    std::ofstream(osm) << R"(<?xml version="1.0" encoding="UTF-8"?><osm version="0.6">
      <node id="1" lat="42.30" lon="1.50"/><node id="2" lat="42.31" lon="1.50"/>
      <way id="10"><nd ref="1"/><nd ref="2"/><tag k="piste:type" v="downhill"/></way></osm>)";
    o.osm = osm;
    o.features = {"pistes"};
    expectError(o, "empty feature set");
  }
  {  // not a feature kind nor a file
    auto o = fx.options("kind");
    o.features = {"slopes"};
    expectError(o, "neither route, roads, pistes, lifts nor an existing file");
  }
  {  // route needs a baked routing graph
    auto o = fx.options("route");
    o.features = {"route"};
    expectError(o, "needs --tiles");
  }
  {  // a missing DEM
    auto o = fx.options("nodem");
    o.dem = fx.dir / "missing.tif";
    expectError(o, "missing.tif");
  }
}

}  // namespace
}  // namespace clearroute::panorama
