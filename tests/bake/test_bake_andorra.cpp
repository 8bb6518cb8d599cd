// Real data: checks on the Andorra bake made by the ctest fixture `andorra_bake`
// (../shared/data/andorra/N42E001.hgt, SRTM3 with 7,652 voids).
//  - every tile is present and decodes; the extras count the DEM's voids;
//  - border vertices of every pair of neighbouring tiles decode to identical floats, normals too;
//  - the georeference: a vertex taken through the tileset transform to ECEF and WGS84 lies within
//    1 m of its grid node, and within 1 m vertically of GDAL's own bilinear sample there.
#include "test_support.h"

#include "extract_road_landmarks.h"

#include <clearroute/geodesy.h>
#include <clearroute/route.h>
#include <clearroute/routing_graph.h>
#include <clearroute/tile.h>
#include <clearroute/tileset.h>

#include <gdal_priv.h>
#include <gdal_utils.h>
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>
#include <ogr_spatialref.h>

#include <cmath>
#include <map>
#include <set>

using namespace clearroute;

namespace {

std::filesystem::path outDir() {
  const char* d = std::getenv("CLEARROUTE_ANDORRA_OUT");
  return d ? std::filesystem::path(d) : std::filesystem::path(CLEARROUTE_TEST_SCRATCH) / "andorra";
}

std::filesystem::path demPath() { return test::sharedDir() / "data/andorra/N42E001.hgt"; }

struct Fixture {
  TilesetInfo tileset;
  nlohmann::json extras;
  std::map<std::pair<int, int>, TileMesh> tiles;
};

const Fixture& fixture() {
  static Fixture f = [] {
    Fixture x;
    const std::string text = test::readText(outDir() / "tileset.json");
    auto ts = parseTileset(text);
    if (!ts.ok()) throw std::runtime_error("tileset.json: " + ts.errors.joinedErrors());
    x.tileset = *ts.value;
    x.extras = nlohmann::json::parse(text)["extras"]["clearroute"];
    for (const auto& t : x.tileset.tiles) {
      auto tile = decodeTile(test::readBytes(outDir() / t.uri));
      if (!tile.ok()) throw std::runtime_error(t.uri + ": " + tile.errors.joinedErrors());
      x.tiles.emplace(std::make_pair(t.address.x, t.address.y), std::move(*tile.value));
    }
    return x;
  }();
  return f;
}

// ENU -> ECEF through the tileset's own root transform (column-major), not through our frame code.
Ecef throughRootTransform(const std::array<double, 16>& m, const float* p) {
  return {m[0] * p[0] + m[4] * p[1] + m[8] * p[2] + m[12], m[1] * p[0] + m[5] * p[1] + m[9] * p[2] + m[13],
          m[2] * p[0] + m[6] * p[1] + m[10] * p[2] + m[14]};
}

}  // namespace

TEST(BakeAndorra, AllTilesAndStatistics) {
  CLEARROUTE_REQUIRE_DATA(demPath());
  const Fixture& f = fixture();
  EXPECT_EQ(f.tileset.crsName, "EPSG:32631");  // UTM zone of 1.5 E
  EXPECT_EQ(f.tileset.tiles.size(), static_cast<std::size_t>(f.tileset.tileCount[0] * f.tileset.tileCount[1]));
  EXPECT_EQ(f.tiles.size(), f.tileset.tiles.size());
  EXPECT_EQ(f.extras["statistics"]["source_void_posts"].get<int>(), 7652);
  EXPECT_EQ(f.extras["statistics"]["source_posts"].get<int>(), 1201 * 1201);
  EXPECT_GT(f.extras["statistics"]["filled_vertices"].get<int>(), 7652);
  EXPECT_DOUBLE_EQ(f.extras["statistics"]["height_max_m"].get<double>(), 3100.0);
  EXPECT_LE(f.extras["quantization"]["position_step_m"].get<double>(), 0.5);
}

TEST(BakeAndorra, NeighbourBordersAreIdentical) {
  CLEARROUTE_REQUIRE_DATA(demPath());
  const Fixture& f = fixture();
  int pairs = 0;
  for (const auto& [key, tile] : f.tiles)
    for (const auto& [dx, dy] : {std::pair{1, 0}, std::pair{0, 1}}) {
      const auto other = f.tiles.find({key.first + dx, key.second + dy});
      if (other == f.tiles.end()) continue;
      std::map<std::pair<float, float>, std::array<float, 4>> theirs;
      const TileMesh& o = other->second;
      for (std::size_t v = 0; v < o.vertexCount(); ++v)
        theirs[{o.positions[v * 3], o.positions[v * 3 + 1]}] = {o.positions[v * 3 + 2], o.normals[v * 3],
                                                                 o.normals[v * 3 + 1], o.normals[v * 3 + 2]};
      int common = 0, mismatched = 0;
      for (std::size_t v = 0; v < tile.vertexCount(); ++v) {
        const auto it = theirs.find({tile.positions[v * 3], tile.positions[v * 3 + 1]});
        if (it == theirs.end()) continue;
        ++common;
        const std::array<float, 4> mine = {tile.positions[v * 3 + 2], tile.normals[v * 3], tile.normals[v * 3 + 1],
                                           tile.normals[v * 3 + 2]};
        mismatched += mine != it->second;
      }
      EXPECT_GE(common, 2) << "tiles " << key.first << "," << key.second << " share no border";
      EXPECT_EQ(mismatched, 0) << "tiles " << key.first << "," << key.second << " +(" << dx << "," << dy << ")";
      ++pairs;
    }
  EXPECT_GT(pairs, 100);
}

TEST(BakeAndorra, GeoreferenceWithinOneMetre) {
  CLEARROUTE_REQUIRE_DATA(demPath());
  const Fixture& f = fixture();
  GDALAllRegister();
  GDALDataset* dem = GDALDataset::Open(demPath().c_str(), GDAL_OF_RASTER | GDAL_OF_READONLY);
  ASSERT_NE(dem, nullptr);
  double gt[6];
  dem->GetGeoTransform(gt);
  OGRSpatialReference geo, utm;
  geo.importFromEPSG(4326);
  utm.importFromEPSG(32631);
  geo.SetAxisMappingStrategy(OAMS_TRADITIONAL_GIS_ORDER);
  utm.SetAxisMappingStrategy(OAMS_TRADITIONAL_GIS_ORDER);
  auto* toUtm = OGRCreateCoordinateTransformation(&geo, &utm);
  const double g = f.tileset.gridSpacingM;
  int checked = 0;
  double worstHorizontal = 0, worstVertical = 0;
  for (const auto& key : {std::pair{0, 0}, std::pair{3, 4}, std::pair{6, 8}, std::pair{1, 7}, std::pair{5, 1}}) {
    const TileMesh& tile = f.tiles.at(key);
    for (std::size_t v = 0; v < tile.vertexCount(); v += 613) {
      const Geodetic p = ecefToGeodetic(throughRootTransform(f.tileset.rootTransform, &tile.positions[v * 3]));
      double x = p.lonDeg, y = p.latDeg;
      toUtm->Transform(1, &x, &y);
      const double nodeE = f.tileset.gridOriginM[0] + std::round((x - f.tileset.gridOriginM[0]) / g) * g;
      const double nodeN = f.tileset.gridOriginM[1] + std::round((y - f.tileset.gridOriginM[1]) / g) * g;
      const double horizontal = std::hypot(x - nodeE, y - nodeN);
      worstHorizontal = std::max(worstHorizontal, horizontal);
      EXPECT_LT(horizontal, 1.0);

      // Skip nodes near a void: there GDAL renormalises its weights while we fill.
      const double px = (p.lonDeg - gt[0]) / gt[1] - 0.5, py = (p.latDeg - gt[3]) / gt[5] - 0.5;
      double posts[16];
      const int c0 = static_cast<int>(std::floor(px)) - 1, r0 = static_cast<int>(std::floor(py)) - 1;
      if (dem->GetRasterBand(1)->RasterIO(GF_Read, c0, r0, 4, 4, posts, 4, 4, GDT_Float64, 0, 0) != CE_None) continue;
      bool nearVoid = false;
      for (double post : posts) nearVoid |= post == -32768;
      if (nearVoid) continue;

      // GDAL's bilinear sample at the node: warp a one-pixel grid centred on it, exactly (-et 0).
      const std::string te[4] = {std::to_string(nodeE - g / 2), std::to_string(nodeN - g / 2),
                                 std::to_string(nodeE + g / 2), std::to_string(nodeN + g / 2)};
      const std::string tr = std::to_string(g);
      const char* args[] = {"-of", "MEM", "-t_srs", "EPSG:32631", "-r", "bilinear", "-et", "0",
                            "-te", te[0].c_str(), te[1].c_str(), te[2].c_str(), te[3].c_str(),
                            "-tr", tr.c_str(), tr.c_str(), nullptr};
      GDALWarpAppOptions* options = GDALWarpAppOptionsNew(const_cast<char**>(args), nullptr);
      GDALDatasetH src = GDALDataset::ToHandle(dem);
      GDALDatasetH out = GDALWarp("", nullptr, 1, &src, options, nullptr);
      GDALWarpAppOptionsFree(options);
      ASSERT_NE(out, nullptr);
      double reference = 0;
      ASSERT_EQ(GDALRasterIO(GDALGetRasterBand(out, 1), GF_Read, 0, 0, 1, 1, &reference, 1, 1, GDT_Float64, 0, 0), CE_None);
      GDALClose(out);
      const double vertical = std::abs(p.heightM - reference);
      worstVertical = std::max(worstVertical, vertical);
      EXPECT_LT(vertical, 1.0) << "at node " << nodeE << ", " << nodeN;
      ++checked;
    }
  }
  OGRCoordinateTransformation::DestroyCT(toUtm);
  GDALClose(dem);
  EXPECT_GT(checked, 300);
  std::printf("georeference: %d vertices checked, worst horizontal %.3f m, worst vertical %.3f m\n", checked,
              worstHorizontal, worstVertical);
}

// --- Roads and landmarks (Takahashi et al. 2006, Sec. 4.2 and 4.3), baked with --roads andorra.osm.pbf.

namespace {

const RoutingGraph& graph() {
  static RoutingGraph g = [] {
    auto parsed = parseRoutingGraph(test::readBytes(outDir() / "routing_graph.bin"));
    if (!parsed.ok()) throw std::runtime_error("routing_graph.bin: " + parsed.errors.joinedErrors());
    return *parsed.value;
  }();
  return g;
}

nlohmann::json routesJson() { return nlohmann::json::parse(test::readText(test::sharedDir() / "data/andorra/routes.json")); }

}  // namespace

TEST(BakeAndorra, RoutesOnTheBakedGraphMatchTheirLengths) {
  CLEARROUTE_REQUIRE_DATA(demPath());
  for (const auto& r : routesJson()["routes"]) {
    const auto route = findRoute(graph(), r["start"]["node"].get<std::int64_t>(), r["end"]["node"].get<std::int64_t>());
    ASSERT_TRUE(route.ok()) << r["name"] << ": " << route.errors.joinedErrors();
    const double expected = r["length_km"].get<double>() * 1000;
    EXPECT_NEAR(route.value->lengthM, expected, 0.02 * expected) << r["name"];
    std::printf("%s: %.0f m (routes.json %.0f m)\n", r["name"].get<std::string>().c_str(), route.value->lengthM, expected);
  }
}

TEST(BakeAndorra, TunnelsAreFlagged) {
  CLEARROUTE_REQUIRE_DATA(demPath());
  std::set<std::int64_t> tunnelWays;
  for (const auto& e : graph().edges)
    if (e.tunnel()) tunnelWays.insert(e.wayId);
  EXPECT_EQ(tunnelWays.size(), 14u);  // the data set's 14 car-road tunnel ways
  EXPECT_TRUE(tunnelWays.count(6176755));  // Tunel d'Envalira
  // Tunnel pieces in the tiles carry the flag too.
  int tunnelPieces = 0;
  for (const auto& [key, tile] : fixture().tiles)
    for (const auto& road : tile.roads) tunnelPieces += (road.flags & kEdgeTunnel) != 0;
  EXPECT_GE(tunnelPieces, 14);  // every tunnel way is stored in at least one tile
}

TEST(BakeAndorra, LandmarksAreOwnedByExactlyOneTile) {
  CLEARROUTE_REQUIRE_DATA(demPath());
  std::set<std::uint64_t> terrain, road;
  std::int64_t junctions = 0, deadEnds = 0, terrainCount = 0;
  for (const auto& [key, tile] : fixture().tiles) {
    for (const auto& l : tile.terrainLandmarks) {
      EXPECT_TRUE(terrain.insert(l.id).second) << "terrain landmark " << l.id << " is in two tiles";
      ++terrainCount;
    }
    for (const auto& l : tile.roadLandmarks) {
      if (!l.owned) continue;
      EXPECT_TRUE(road.insert(l.id).second) << "road landmark " << l.id << " (kind " << int(l.kind) << ", way " << l.wayId
                                            << ", node " << l.osmNodeId << ") is owned twice";
      junctions += l.kind == RoadLandmarkKind::Junction;
      deadEnds += l.kind == RoadLandmarkKind::DeadEnd;
    }
    for (const auto& link : tile.landmarkLinks) EXPECT_TRUE(tile.roadLandmarks[link[0]].owned);
  }
  const auto& roads = fixture().extras["roads"];
  // Junction and dead-end landmarks are exactly the OSM topology's (test_roads_andorra checks
  // the network against an independent count over the OSM node references).
  EXPECT_EQ(junctions, roads["junctions"].get<std::int64_t>());
  EXPECT_EQ(deadEnds, roads["dead_ends"].get<std::int64_t>());
  EXPECT_EQ(terrainCount, fixture().extras["statistics"]["terrain_landmarks"].get<std::int64_t>());
  EXPECT_GT(terrainCount, 100000);
}

TEST(BakeAndorra, EnvaliraHairpinsCarryCurvatureExtrema) {
  CLEARROUTE_REQUIRE_DATA(demPath());
  const nlohmann::json r1 = routesJson()["routes"].at(0);
  const auto route = findRoute(graph(), r1["start"]["node"].get<std::int64_t>(), r1["end"]["node"].get<std::int64_t>());
  ASSERT_TRUE(route.ok());
  std::vector<std::array<double, 2>> xy;
  for (const auto& p : route.value->points) xy.push_back({p.e, p.n});
  const std::vector<double> hairpins = bake::findHairpins(xy);
  EXPECT_EQ(static_cast<int>(hairpins.size()), r1["hairpins"].get<int>());

  std::vector<std::array<float, 3>> extrema, junctions;
  for (const auto& [key, tile] : fixture().tiles)
    for (const auto& l : tile.roadLandmarks) {
      if (l.owned && l.kind == RoadLandmarkKind::CurvatureExtremum) extrema.push_back(l.position);
      if (l.owned && l.kind == RoadLandmarkKind::Junction) junctions.push_back(l.position);
    }
  auto nearest = [](const std::vector<std::array<float, 3>>& set, const std::array<double, 2>& p) {
    double best = 1e9;
    for (const auto& l : set) best = std::min(best, std::hypot(l[0] - p[0], l[1] - p[1]));
    return best;
  };
  std::vector<double> arc{0};
  for (std::size_t k = 1; k < xy.size(); ++k) arc.push_back(arc.back() + std::hypot(xy[k][0] - xy[k - 1][0], xy[k][1] - xy[k - 1][1]));
  int byExtremum = 0, byJunctionTurn = 0;
  for (double s : hairpins) {
    const std::size_t k = std::min(static_cast<std::size_t>(std::lower_bound(arc.begin(), arc.end(), s) - arc.begin()), xy.size() - 1);
    if (nearest(extrema, xy[k]) < 75.0) {
      ++byExtremum;
      continue;
    }
    // A reversal the route makes by turning at a junction from one road into another (route 1
    // leaves CG-2 through a residential loop near Encamp): no road curves there, so no road
    // has a curvature extremum; the junction landmark where the route changes way carries it.
    bool junctionTurn = false;
    for (std::size_t q = (k > 8 ? k - 8 : 0); q < std::min(k + 8, xy.size()); ++q)
      junctionTurn |= std::hypot(xy[q][0] - xy[k][0], xy[q][1] - xy[k][1]) < 75.0 && nearest(junctions, xy[q]) < 1.0;
    EXPECT_TRUE(junctionTurn) << "hairpin at " << s << " m along route 1 has no curvature extremum nearby";
    byJunctionTurn += junctionTurn;
  }
  std::printf("route 1: %zu hairpins, %d at a curvature extremum, %d turned at a junction\n", hairpins.size(), byExtremum,
              byJunctionTurn);
  EXPECT_GE(byExtremum, 12);
}

namespace {

// Height of the tile meshes at (e, n), linear on the triangle holding it; NaN where none does.
// Triangles are bucketed by bounding box on a 50 m grid, once.
class MeshHeights {
 public:
  explicit MeshHeights(const std::map<std::pair<int, int>, TileMesh>& tiles) {
    for (const auto& [key, tile] : tiles)
      for (std::size_t t = 0; t + 2 < tile.indices.size(); t += 3) {
        double lo[2] = {1e300, 1e300}, hi[2] = {-1e300, -1e300};
        for (int k = 0; k < 3; ++k)
          for (int a = 0; a < 2; ++a) {
            const double v = tile.positions[3 * tile.indices[t + k] + a];
            lo[a] = std::min(lo[a], v);
            hi[a] = std::max(hi[a], v);
          }
        for (auto i = cell(lo[0]); i <= cell(hi[0]); ++i)
          for (auto j = cell(lo[1]); j <= cell(hi[1]); ++j) buckets_[{i, j}].push_back({&tile, t});
      }
  }
  [[nodiscard]] double at(double e, double n) const {
    const auto it = buckets_.find({cell(e), cell(n)});
    if (it == buckets_.end()) return std::nan("");
    for (const auto& [tile, t] : it->second) {
      const float* p[3];
      for (int k = 0; k < 3; ++k) p[k] = &tile->positions[3 * tile->indices[t + k]];
      const double det = (p[1][0] - p[0][0]) * (p[2][1] - p[0][1]) - (p[2][0] - p[0][0]) * (p[1][1] - p[0][1]);
      const double l1 = ((e - p[0][0]) * (p[2][1] - p[0][1]) - (p[2][0] - p[0][0]) * (n - p[0][1])) / det;
      const double l2 = ((p[1][0] - p[0][0]) * (n - p[0][1]) - (e - p[0][0]) * (p[1][1] - p[0][1])) / det;
      if (l1 >= -1e-7 && l2 >= -1e-7 && l1 + l2 <= 1 + 1e-7)
        return p[0][2] + l1 * (p[1][2] - p[0][2]) + l2 * (p[2][2] - p[0][2]);
    }
    return std::nan("");
  }

 private:
  static std::int64_t cell(double x) { return static_cast<std::int64_t>(std::floor(x / 50)); }
  std::map<std::pair<std::int64_t, std::int64_t>, std::vector<std::pair<const TileMesh*, std::size_t>>> buckets_;
};

}  // namespace

TEST(BakeAndorra, RoadPolylinesLieOnTheMeshBetweenTheirPoints) {
  // Draping inserts a point wherever a road crosses a triangle edge (place_roads.h), so the
  // midpoint of every segment is on the mesh too; with source vertices alone, chords cut up to
  // 8 m under ridges. Tunnels and bridges do not follow the surface.
  CLEARROUTE_REQUIRE_DATA(demPath());
  const MeshHeights mesh(fixture().tiles);
  const RoutingGraph& g = graph();
  int checked = 0;
  double worst = 0;
  for (const GraphEdge& e : g.edges) {
    if (e.tunnel() || e.bridge() || e.reversed()) continue;
    for (std::uint32_t k = e.pointOffset; k + 1 < e.pointOffset + e.pointCount; ++k) {
      const Enu& a = g.points[k];
      const Enu& b = g.points[k + 1];
      const double h = mesh.at((a.e + b.e) / 2, (a.n + b.n) / 2);
      if (std::isnan(h)) continue;
      ++checked;
      worst = std::max(worst, std::abs((a.u + b.u) / 2 - h));
    }
  }
  // Roads are draped on the exact mesh; the tiles store it on the tileset's quantisation grid.
  const double step = fixture().extras["quantization"]["position_step_m"].get<double>();
  std::printf(
      "[andorra] road segment midpoints checked: %d, worst height off the decoded mesh %.3f m "
      "(quantisation step %.2f m; 8.0 m with source vertices only)\n",
      checked, worst, step);
  EXPECT_GT(checked, 30000);
  EXPECT_LT(worst, step);
}
