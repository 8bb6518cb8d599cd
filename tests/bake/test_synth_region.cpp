// Tests of the synthetic region (bake/synth_region.h): the DEM file, the road network's design
// promises (hairpins, grades, junctions, occlusion), and byte-identical reruns.
#include "synth_region.h"

#include <cpl_error.h>
#include <gdal_priv.h>
#include <ogr_spatialref.h>
#include <ogrsf_frmts.h>

#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <map>
#include <memory>
#include <set>
#include <string>
#include <vector>

namespace {

using namespace clearroute::synth;
namespace fs = std::filesystem;
using Pt = std::array<double, 2>;

struct DatasetCloser {
  void operator()(GDALDataset* ds) const { GDALClose(ds); }
};
using DatasetPtr = std::unique_ptr<GDALDataset, DatasetCloser>;

// A fresh directory under the test temp dir, removed at the end of the test.
class TempDir {
 public:
  // The process id keeps concurrent test runs (ctest -j, two build trees) apart.
  explicit TempDir(const std::string& name)
      : path_(fs::path(testing::TempDir()) / ("clearroute-synth-" + std::to_string(::getpid()) + "-" + name)) {
    fs::remove_all(path_);
    fs::create_directories(path_);
  }
  ~TempDir() {
    std::error_code ec;
    fs::remove_all(path_, ec);
  }
  const fs::path& path() const { return path_; }

 private:
  fs::path path_;
};

std::string readFile(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

// Writes what clearroute-synth writes with default options.
void writeRegion(const fs::path& dir, const SynthOptions& options = {}) {
  writeDem(options, dir / "dem.tif");
  writeTextFile(dir / "roads.osm", osmXml(roadNetwork()));
  writeTextFile(dir / "routes.json", routesJson(roadNetwork()));
}

const RoadWay* wayWithTag(const RoadNetwork& net, const std::string& key, const std::string& value) {
  for (const RoadWay& w : net.ways)
    for (const auto& [k, v] : w.tags)
      if (k == key && v == value) return &w;
  return nullptr;
}

std::string tag(const RoadWay& w, const std::string& key) {
  for (const auto& [k, v] : w.tags)
    if (k == key) return v;
  return {};
}

// Cumulative 2D path length at each point, metres.
std::vector<double> pathLengths(const std::vector<Pt>& p) {
  std::vector<double> s(p.size(), 0.0);
  for (std::size_t i = 1; i < p.size(); ++i) s[i] = s[i - 1] + std::hypot(p[i][0] - p[i - 1][0], p[i][1] - p[i - 1][1]);
  return s;
}

TEST(SynthRegion, DemOpensInUtm31nWithTheRequestedSizeAndLayout) {
  TempDir dir("dem");
  const DemSummary sum = writeDem({}, dir.path() / "dem.tif");
  EXPECT_EQ(sum.width, 640);
  EXPECT_TRUE(sum.compressed);
  EXPECT_FALSE(fs::exists(dir.path() / "dem.tif.partial"));

  GDALAllRegister();
  DatasetPtr ds(GDALDataset::Open((dir.path() / "dem.tif").c_str(), GDAL_OF_RASTER | GDAL_OF_READONLY));
  ASSERT_TRUE(ds);
  EXPECT_STREQ(ds->GetDriver()->GetDescription(), "GTiff");
  EXPECT_EQ(ds->GetRasterXSize(), 640);
  EXPECT_EQ(ds->GetRasterYSize(), 640);
  ASSERT_EQ(ds->GetRasterCount(), 1);
  const OGRSpatialReference* srs = ds->GetSpatialRef();
  ASSERT_NE(srs, nullptr);
  ASSERT_NE(srs->GetAuthorityCode(nullptr), nullptr);
  EXPECT_STREQ(srs->GetAuthorityCode(nullptr), "32631");
  double gt[6];
  ASSERT_EQ(ds->GetGeoTransform(gt), CE_None);
  EXPECT_EQ(gt[0], kOriginEastingM);
  EXPECT_EQ(gt[1], 50.0);
  EXPECT_EQ(gt[2], 0.0);
  EXPECT_EQ(gt[3], kOriginNorthingM);
  EXPECT_EQ(gt[4], 0.0);
  EXPECT_EQ(gt[5], -50.0);
  GDALRasterBand* band = ds->GetRasterBand(1);
  EXPECT_EQ(band->GetRasterDataType(), GDT_Float32);
  int bx = 0, by = 0;
  band->GetBlockSize(&bx, &by);
  EXPECT_EQ(bx, 256);
  EXPECT_EQ(by, 256);
  const char* compression = ds->GetMetadataItem("COMPRESSION", "IMAGE_STRUCTURE");
  ASSERT_NE(compression, nullptr);
  EXPECT_STREQ(compression, "DEFLATE");
  // No timestamp, so reruns are byte-identical.
  EXPECT_EQ(ds->GetMetadataItem("TIFFTAG_DATETIME"), nullptr);

  std::vector<float> h(640 * 640);
  ASSERT_EQ(band->RasterIO(GF_Read, 0, 0, 640, 640, h.data(), 640, 640, GDT_Float32, 0, 0, nullptr), CE_None);
  const auto [lo, hi] = std::minmax_element(h.begin(), h.end());
  EXPECT_GE(*lo, 800.0f);
  EXPECT_LE(*hi, 2900.0f);
  EXPECT_GT(*hi - *lo, 1500.0f) << "a mountain region, not a plain";
  EXPECT_FLOAT_EQ(*lo, static_cast<float>(sum.minM));
  EXPECT_FLOAT_EQ(*hi, static_cast<float>(sum.maxM));
  // Each cell holds the height at its centre.
  EXPECT_EQ(h[3 * 640 + 7], static_cast<float>(terrainHeight(kOriginEastingM + 7.5 * 50, kOriginNorthingM - 3.5 * 50)));
}

TEST(SynthRegion, TwoRunsWriteByteIdenticalFiles) {
  TempDir a("run-a"), b("run-b");
  writeRegion(a.path());
  writeRegion(b.path());
  for (const char* name : {"dem.tif", "roads.osm", "routes.json"}) {
    const std::string x = readFile(a.path() / name), y = readFile(b.path() / name);
    EXPECT_FALSE(x.empty()) << name;
    EXPECT_TRUE(x == y) << name << " differs between two runs";
  }
}

TEST(SynthRegion, TerrainIsAPeriodicFunctionOfPosition) {
  // A smaller DEM is the same pattern: its cells equal the corresponding cells of the big one.
  TempDir dir("small");
  SynthOptions small;
  small.cells = 40;
  writeDem(small, dir.path() / "dem.tif");
  DatasetPtr ds(GDALDataset::Open((dir.path() / "dem.tif").c_str(), GDAL_OF_RASTER | GDAL_OF_READONLY));
  ASSERT_TRUE(ds);
  std::vector<float> h(40 * 40);
  ASSERT_EQ(ds->GetRasterBand(1)->RasterIO(GF_Read, 0, 0, 40, 40, h.data(), 40, 40, GDT_Float32, 0, 0, nullptr),
            CE_None);
  for (int r = 0; r < 40; r += 13)
    for (int c = 0; c < 40; c += 11)
      EXPECT_EQ(h[static_cast<std::size_t>(r * 40 + c)],
                static_cast<float>(terrainHeight(kOriginEastingM + (c + 0.5) * 50, kOriginNorthingM - (r + 0.5) * 50)));
  // The pattern repeats every tile in both directions, so a large DEM continues it seamlessly.
  for (double e : {381234.5, 395000.0, 411999.0})
    for (double n : {4671000.0, 4684321.0, 4699999.0}) {
      const double h0 = terrainHeight(e, n);
      EXPECT_NEAR(terrainHeight(e + kTileSizeM, n), h0, 1e-6);
      EXPECT_NEAR(terrainHeight(e, n - 7 * kTileSizeM), h0, 1e-6);
      EXPECT_NEAR(terrainHeight(e + 15 * kTileSizeM, n - 15 * kTileSizeM), h0, 1e-6);
    }
}

TEST(SynthRegion, HairpinCountFollowsTheDefinition) {
  // East along y = 20, a U-turn of radius 20 m (sampled every 10 degrees), back west: one hairpin.
  std::vector<Pt> u{{-200, 20}, {-100, 20}};
  for (int a = 90; a >= -90; a -= 10) {
    const double r = a * 3.14159265358979323846 / 180;
    u.push_back({20 * std::cos(r), 20 * std::sin(r)});
  }
  u.push_back({-100, -20});
  u.push_back({-200, -20});
  EXPECT_EQ(countHairpins(u), 1);
  // A 90-degree bend is no hairpin, and neither is a reversal spread over 400 m.
  EXPECT_EQ(countHairpins(std::vector<Pt>{{0, 0}, {100, 0}, {100, 100}}), 0);
  std::vector<Pt> wide;
  for (int a = 0; a <= 180; a += 10) {
    const double r = a * 3.14159265358979323846 / 180;
    wide.push_back({130 * std::sin(r), 130 * std::cos(r)});  // radius 130 m: 408 m of arc
  }
  EXPECT_EQ(countHairpins(wide), 0);
}

TEST(SynthRegion, PassRouteHasSwitchbacksAndAPlausibleGrade) {
  const RoadNetwork& net = roadNetwork();
  const std::vector<Pt> p = routePoints(net, net.passRoute);
  ASSERT_GT(p.size(), 100u);
  EXPECT_GE(countHairpins(p), 6);
  const std::vector<double> s = pathLengths(p);
  EXPECT_GT(s.back(), 15000.0);
  // Grade over every 100 m stretch at most 12 %; the climb reaches the col at about 2000 m.
  double maxGrade = 0, top = 0;
  for (std::size_t i = 0; i < p.size(); ++i) {
    top = std::max(top, net.nodes[net.passRoute.nodes[i]].elevationM);
    std::size_t j = i;
    while (j + 1 < p.size() && s[j] - s[i] < 100) ++j;
    if (s[j] - s[i] < 90) continue;
    const double dz = net.nodes[net.passRoute.nodes[j]].elevationM - net.nodes[net.passRoute.nodes[i]].elevationM;
    maxGrade = std::max(maxGrade, std::abs(dz) / (s[j] - s[i]));
  }
  EXPECT_LE(maxGrade, 0.12);
  EXPECT_NEAR(top, 2000.0, 50.0);
}

TEST(SynthRegion, RoadsLieOnTheTerrainInsideTheDem) {
  const RoadNetwork& net = roadNetwork();
  std::set<std::size_t> tunnelInterior;
  for (const RoadWay& w : net.ways)
    if (w.tunnel)
      for (std::size_t k = 1; k + 1 < w.nodes.size(); ++k) tunnelInterior.insert(w.nodes[k]);
  ASSERT_FALSE(tunnelInterior.empty());
  const double size = 640 * 50.0;
  for (std::size_t i = 0; i < net.nodes.size(); ++i) {
    const RoadNode& n = net.nodes[i];
    EXPECT_EQ(n.id, static_cast<std::int64_t>(i) + 1);
    EXPECT_GT(n.eastingM, kOriginEastingM);
    EXPECT_LT(n.eastingM, kOriginEastingM + size);
    EXPECT_LT(n.northingM, kOriginNorthingM);
    EXPECT_GT(n.northingM, kOriginNorthingM - size);
    const double ground = terrainHeight(n.eastingM, n.northingM);
    if (tunnelInterior.count(i))
      EXPECT_GT(ground, n.elevationM + 20) << "node " << n.id << " is in the tunnel";
    else
      EXPECT_NEAR(ground, n.elevationM, 2.0) << "node " << n.id << " should lie on its carved bench";
  }
  for (const RoadWay& w : net.ways)
    for (std::size_t k = 1; k < w.nodes.size(); ++k) {
      const RoadNode& a = net.nodes[w.nodes[k - 1]];
      const RoadNode& b = net.nodes[w.nodes[k]];
      const double d = std::hypot(b.eastingM - a.eastingM, b.northingM - a.northingM);
      EXPECT_GE(d, 20.0) << "way " << w.id;
      EXPECT_LE(d, 40.0) << "way " << w.id;
    }
  EXPECT_NO_THROW(checkRoadsInsideDem({}, "roads.osm"));
  SynthOptions tooSmall;
  tooSmall.cells = 100;
  EXPECT_THROW(checkRoadsInsideDem(tooSmall, "roads.osm"), SynthError);
}

TEST(SynthRegion, NetworkHasTheJunctionsAndWayKindsTheDemoNeeds) {
  const RoadNetwork& net = roadNetwork();
  std::map<std::size_t, int> waysAtNode;
  for (const RoadWay& w : net.ways)
    for (std::size_t n : std::set<std::size_t>(w.nodes.begin(), w.nodes.end())) ++waysAtNode[n];

  const RoadWay* pass = wayWithTag(net, "ref", "SP-1");
  ASSERT_NE(pass, nullptr);
  EXPECT_EQ(tag(*pass, "highway"), "secondary");
  EXPECT_EQ(tag(*pass, "name"), "Synthetic Pass Road");
  EXPECT_EQ(pass->nodes, net.passRoute.nodes);

  // T junction: the pass road starts at an interior node of a primary valley road way.
  bool tJunction = false;
  for (const RoadWay& w : net.ways) {
    if (tag(w, "highway") != "primary") continue;
    const auto it = std::find(w.nodes.begin(), w.nodes.end(), pass->nodes.front());
    tJunction |= it != w.nodes.end() && it != w.nodes.begin() && it + 1 != w.nodes.end();
  }
  EXPECT_TRUE(tJunction);

  const RoadWay* tunnel = wayWithTag(net, "tunnel", "yes");
  ASSERT_NE(tunnel, nullptr);
  EXPECT_EQ(tag(*tunnel, "layer"), "-1");
  EXPECT_EQ(tag(*tunnel, "highway"), "primary");
  EXPECT_EQ(waysAtNode[tunnel->nodes.front()], 2) << "the tunnel continues the valley road at both portals";
  EXPECT_EQ(waysAtNode[tunnel->nodes.back()], 2);

  const RoadWay* link = wayWithTag(net, "oneway", "yes");
  ASSERT_NE(link, nullptr);
  EXPECT_GE(waysAtNode[link->nodes.front()], 2);
  EXPECT_GE(waysAtNode[link->nodes.back()], 2);
  EXPECT_LT(polylineLengthM(routePoints(net, {0, "", link->nodes})), 600.0);

  const RoadWay* stub = wayWithTag(net, "highway", "residential");
  ASSERT_NE(stub, nullptr);
  EXPECT_GE(waysAtNode[stub->nodes.front()], 2);
  EXPECT_EQ(waysAtNode[stub->nodes.back()], 1) << "a dead end";

  int colNodes = 0;
  for (const auto& [node, tags] : net.nodeTags)
    for (const auto& [k, v] : tags) colNodes += k == "mountain_pass" && v == "yes" && waysAtNode[node] == 1;
  EXPECT_EQ(colNodes, 1);
}

// True when terrain rises above the straight line from a to b anywhere between them (10 m steps).
bool sightBlocked(const std::array<double, 3>& a, const std::array<double, 3>& b) {
  const double dist = std::hypot(b[0] - a[0], b[1] - a[1]);
  const int steps = static_cast<int>(dist / 10);
  for (int k = 1; k < steps; ++k) {
    const double t = static_cast<double>(k) / steps;
    if (terrainHeight(a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1])) > a[2] + t * (b[2] - a[2])) return true;
  }
  return false;
}

TEST(SynthRegion, ChaseCameraLosesSightOfTheRoadAheadBehindTheRidge) {
  // Approximate chase camera: 700 m behind the car along its heading, 400 m above the road.
  // From some point before the col it must lose sight of road beyond the col (the descent runs
  // behind the ridge), and in the gorge of spurs below the switchbacks too.
  const RoadNetwork& net = roadNetwork();
  const std::vector<Pt> p = routePoints(net, net.passRoute);
  const std::vector<double> s = pathLengths(p);
  std::size_t col = 0;
  for (std::size_t i = 0; i < p.size(); ++i)
    if (net.nodes[net.passRoute.nodes[i]].elevationM > net.nodes[net.passRoute.nodes[col]].elevationM) col = i;
  auto z = [&](std::size_t i) { return net.nodes[net.passRoute.nodes[i]].elevationM; };

  int cameras = 0, camerasAboveGround = 0, hiddenBeyondCol = 0, hiddenBeforeCol = 0;
  for (std::size_t i = 2; i + 2 < p.size(); i += 2) {  // every 2nd vertex and target: fast enough
    const double hx = p[i + 2][0] - p[i - 2][0], hy = p[i + 2][1] - p[i - 2][1];
    const double hl = std::hypot(hx, hy);
    const std::array<double, 3> cam{p[i][0] - 700 * hx / hl, p[i][1] - 700 * hy / hl, z(i) + 400};
    ++cameras;
    if (terrainHeight(cam[0], cam[1]) > cam[2] - 10) continue;  // the camera would be in the rock
    ++camerasAboveGround;
    if (hiddenBeyondCol > 0 && hiddenBeforeCol > 0) continue;
    for (std::size_t j = i + 1; j < p.size() && s[j] - s[i] < 2500; j += 2) {
      if (!sightBlocked(cam, {p[j][0], p[j][1], z(j) + 1.5})) continue;
      if (i < col && j > col)
        ++hiddenBeyondCol;
      else if (j < col)
        ++hiddenBeforeCol;
    }
  }
  EXPECT_GT(camerasAboveGround, cameras / 2);
  EXPECT_GT(hiddenBeyondCol, 0) << "the road beyond the col should be hidden behind the ridge";
  EXPECT_GT(hiddenBeforeCol, 0) << "the road ahead should be hidden behind spurs on the climb";
}

TEST(SynthRegion, OsmAndRoutesFilesDescribeTheNetwork) {
  TempDir dir("osm");
  writeRegion(dir.path());
  const RoadNetwork& net = roadNetwork();
  const std::string xml = readFile(dir.path() / "roads.osm");
  EXPECT_NE(xml.find("<osm version=\"0.6\" generator=\"clearroute-synth\">"), std::string::npos);
  EXPECT_NE(xml.find("<tag k=\"tunnel\" v=\"yes\"/>"), std::string::npos);

  // GDAL's OSM driver reads it: every way is a line with its highway tag.
  DatasetPtr ds(GDALDataset::Open((dir.path() / "roads.osm").c_str(), GDAL_OF_VECTOR | GDAL_OF_READONLY));
  ASSERT_TRUE(ds);
  OGRLayer* lines = ds->GetLayerByName("lines");
  ASSERT_NE(lines, nullptr);
  int ways = 0;
  for (auto& f : *lines) {
    ++ways;
    EXPECT_NE(f->GetFieldAsString("highway"), std::string());
  }
  EXPECT_EQ(ways, static_cast<int>(net.ways.size()));

  // Node 1's lat/lon (7 decimals) maps back to its UTM position within a few centimetres.
  const std::size_t at = xml.find("<node id=\"1\" ");
  ASSERT_NE(at, std::string::npos);
  const double lat = std::stod(xml.substr(xml.find("lat=\"", at) + 5));
  const double lon = std::stod(xml.substr(xml.find("lon=\"", at) + 5));
  OGRSpatialReference utm, wgs;
  utm.importFromEPSG(kEpsg);
  wgs.importFromEPSG(4326);
  utm.SetAxisMappingStrategy(OAMS_TRADITIONAL_GIS_ORDER);
  wgs.SetAxisMappingStrategy(OAMS_TRADITIONAL_GIS_ORDER);
  std::unique_ptr<OGRCoordinateTransformation> back(OGRCreateCoordinateTransformation(&wgs, &utm));
  ASSERT_TRUE(back);
  double x = lon, y = lat;
  ASSERT_TRUE(back->Transform(1, &x, &y));
  EXPECT_NEAR(x, net.nodes[0].eastingM, 0.05);
  EXPECT_NEAR(y, net.nodes[0].northingM, 0.05);
  EXPECT_NEAR(lat, 42.4, 0.5);  // the Pyrenees
  EXPECT_NEAR(lon, 1.6, 0.5);

  const std::vector<Pt> p = routePoints(net, net.passRoute);
  char expected[256];
  std::snprintf(expected, sizeof expected,
                "{\"routes\":[{\"id\":1,\"name\":\"Synthetic pass\",\"start_node\":%lld,\"end_node\":%lld,"
                "\"length_m\":%.1f,\"hairpins\":%d}]}\n",
                static_cast<long long>(net.nodes[p.empty() ? 0 : net.passRoute.nodes.front()].id),
                static_cast<long long>(net.nodes[net.passRoute.nodes.back()].id), polylineLengthM(p), countHairpins(p));
  EXPECT_EQ(readFile(dir.path() / "routes.json"), expected);
}

TEST(SynthRegion, WriteFailuresNameTheFile) {
  CPLPushErrorHandler(CPLQuietErrorHandler);
  const fs::path missing = fs::path(testing::TempDir()) / "clearroute-synth-no-such-dir" / "dem.tif";
  try {
    writeDem({}, missing);
    ADD_FAILURE() << "writeDem into a missing directory should throw";
  } catch (const SynthError& e) {
    EXPECT_EQ(e.file(), missing);
    EXPECT_NE(std::string(e.what()).find(missing.string()), std::string::npos);
  }
  CPLPopErrorHandler();
  EXPECT_THROW(writeTextFile(missing.parent_path() / "roads.osm", "x"), SynthError);
  SynthOptions bad;
  bad.cells = 0;
  EXPECT_THROW(writeDem(bad, fs::path(testing::TempDir()) / "dem.tif"), SynthError);
}

}  // namespace
