// Real data: checks on the Andorra bake made by the ctest fixture `andorra_bake`
// (../shared/data/andorra/N42E001.hgt, SRTM3 with 7,652 voids).
//  - every tile is present and decodes; the extras count the DEM's voids;
//  - border vertices of every pair of neighbouring tiles are the same ECEF points and normals, to
//    the bit, in the tiles' own frames and again after the move into one ENU frame;
//  - the georeference: a vertex's exact ECEF point lies within 1 cm of the point computed here from
//    the grid node and the DEM posts (1 m of GDAL's own bilinear warp), and the tileset's
//    transforms put it within 1 mm of that;
//  - a bake of a --bbox gives the same bytes for every tile it shares with the whole bake.
#include "test_support.h"

#include "bake.h"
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

#include <clearroute/glb.h>

#include <cmath>
#include <cstring>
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
  std::map<std::pair<int, int>, TileMesh> raw;    ///< as decoded: ECEF offsets in each tile's frame
  std::map<std::pair<int, int>, TileMesh> tiles;  ///< in the tileset's ENU frame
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
      x.raw.emplace(std::make_pair(t.address.x, t.address.y), *tile.value);
      toLocalFrame(*tile.value, x.tileset.frame, x.tileset.frame);
      x.tiles.emplace(std::make_pair(t.address.x, t.address.y), std::move(*tile.value));
    }
    return x;
  }();
  return f;
}

// The exact ECEF point of vertex v: the tile's lattice origin plus the stored offset.
Ecef exactEcef(const TileMesh& raw, std::size_t v) {
  const Ecef& o = raw.frame.ecefOrigin;
  return {o.x + raw.positions[v * 3], o.y + raw.positions[v * 3 + 1], o.z + raw.positions[v * 3 + 2]};
}

// A point through TilesetTile::transform (the tile's ENU frame to ECEF).
Ecef throughTransform(const ColumnMajor4& m, const Enu& p) {
  const auto x = transformPoint(m, {p.e, p.n, p.u});
  return {x[0], x[1], x[2]};
}

}  // namespace

TEST(BakeAndorra, AllTilesAndStatistics) {
  CLEARROUTE_REQUIRE_DATA(demPath());
  const Fixture& f = fixture();
  EXPECT_EQ(f.tileset.crsName, "EPSG:32631");  // UTM zone of 1.5 E
  EXPECT_EQ(f.tileset.formatVersion, 4);       // a Draco bake (format 5 is meshopt bakes only)
  EXPECT_EQ(f.tiles.size(), f.tileset.tiles.size());
  EXPECT_EQ(f.tiles.size(), 63u);  // 7 x 9 tiles of 12.8 km at multiples of 12.8 km from the CRS origin
  EXPECT_EQ(f.extras["statistics"]["source_void_posts"].get<int>(), 7652);
  EXPECT_EQ(f.extras["statistics"]["source_posts"].get<int>(), 1201 * 1201);
  EXPECT_GT(f.extras["statistics"]["filled_vertices"].get<int>(), 7652);
  EXPECT_DOUBLE_EQ(f.extras["statistics"]["height_max_m"].get<double>(), 3100.0);
  EXPECT_LE(f.extras["quantization"]["position_step_m"].get<double>(), 1.0 / 128);
  // Names are their place in the grid anchored to the CRS origin.
  for (const auto& t : f.tileset.tiles) {
    EXPECT_EQ(t.uri, "tiles/" + tileName(t.address) + ".glb");
    const auto r = tileGridRange(f.tileset, t.address);
    EXPECT_EQ(f.raw.at({t.address.x, t.address.y}).gridRange, r) << t.uri;
    EXPECT_GE(r[0], t.address.x * 256);
    EXPECT_LE(r[2], t.address.x * 256 + 256);
  }
  // Tiles on the DEM's edge are partial, the inner ones are not.
  int partial = 0;
  for (const auto& t : f.tileset.tiles) partial += t.partial;
  EXPECT_GT(partial, 0);
  EXPECT_LT(partial, 63);
}

TEST(BakeAndorra, NeighbourBordersAreIdentical) {
  CLEARROUTE_REQUIRE_DATA(demPath());
  const Fixture& f = fixture();
  int pairs = 0;
  for (const auto& [key, raw] : f.raw)
    for (const auto& [dx, dy] : {std::pair{1, 0}, std::pair{0, 1}}) {
      const auto other = f.raw.find({key.first + dx, key.second + dy});
      if (other == f.raw.end()) continue;
      // In the tiles' own frames: the exact ECEF points (origin + offset) and the normals.
      std::map<std::array<double, 3>, std::array<float, 3>> theirs;
      const TileMesh& o = other->second;
      for (std::size_t v = 0; v < o.vertexCount(); ++v) {
        const Ecef p = exactEcef(o, v);
        theirs[{p.x, p.y, p.z}] = {o.normals[v * 3], o.normals[v * 3 + 1], o.normals[v * 3 + 2]};
      }
      int common = 0, mismatched = 0;
      for (std::size_t v = 0; v < raw.vertexCount(); ++v) {
        const Ecef p = exactEcef(raw, v);
        const auto it = theirs.find({p.x, p.y, p.z});
        if (it == theirs.end()) continue;
        ++common;
        mismatched += it->second != std::array<float, 3>{raw.normals[v * 3], raw.normals[v * 3 + 1], raw.normals[v * 3 + 2]};
      }
      const auto& g = raw.gridRange;
      EXPECT_EQ(common, dx == 1 ? g[3] - g[1] + 1 : g[2] - g[0] + 1) << "tiles " << key.first << "," << key.second;
      EXPECT_EQ(mismatched, 0) << "tiles " << key.first << "," << key.second << " +(" << dx << "," << dy << ")";

      // Moved into the tileset's ENU frame: the same floats.
      const TileMesh& a = f.tiles.at(key);
      const TileMesh& b = f.tiles.at({key.first + dx, key.second + dy});
      std::map<std::pair<float, float>, std::array<float, 4>> moved;
      for (std::size_t v = 0; v < b.vertexCount(); ++v)
        moved[{b.positions[v * 3], b.positions[v * 3 + 1]}] = {b.positions[v * 3 + 2], b.normals[v * 3],
                                                               b.normals[v * 3 + 1], b.normals[v * 3 + 2]};
      int movedCommon = 0, movedMismatched = 0;
      for (std::size_t v = 0; v < a.vertexCount(); ++v) {
        const auto it = moved.find({a.positions[v * 3], a.positions[v * 3 + 1]});
        if (it == moved.end()) continue;
        ++movedCommon;
        movedMismatched += it->second != std::array<float, 4>{a.positions[v * 3 + 2], a.normals[v * 3],
                                                              a.normals[v * 3 + 1], a.normals[v * 3 + 2]};
      }
      EXPECT_EQ(movedCommon, common);
      EXPECT_EQ(movedMismatched, 0);
      ++pairs;
    }
  EXPECT_GT(pairs, 100);
}

TEST(BakeAndorra, GeoreferenceWithinOneCentimetre) {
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
  auto* toGeo = OGRCreateCoordinateTransformation(&utm, &geo);
  const double g = f.tileset.gridSpacingM;
  int checked = 0;
  double worstHorizontal = 0, worstVertical = 0, worstTransform = 0, worstPrecision = 0;
  for (std::size_t k = 0; k < f.tileset.tiles.size(); k += 13) {
    const TilesetTile& entry = f.tileset.tiles[k];
    const TileMesh& tile = f.raw.at({entry.address.x, entry.address.y});
    const LocalFrame own(ecefToGeodetic(tile.frame.ecefOrigin));
    for (std::size_t v = 0; v < tile.vertexCount(); v += 613) {
      const Ecef exact = exactEcef(tile, v);
      // The tileset's transforms (nested, as 3D Tiles composes them) take the tile's upright ENU
      // point (what its glTF root node makes of the offsets) to the same ECEF point.
      const Enu local = own.rotateFromEcef({tile.positions[v * 3], tile.positions[v * 3 + 1], tile.positions[v * 3 + 2]});
      const Ecef viaTileset = throughTransform(entry.transform, local);
      worstTransform = std::max(worstTransform, std::hypot(viaTileset.x - exact.x, viaTileset.y - exact.y, viaTileset.z - exact.z));
      const Geodetic p = ecefToGeodetic(exact);
      double x = p.lonDeg, y = p.latDeg;
      toUtm->Transform(1, &x, &y);
      const double nodeE = std::round(x / g) * g, nodeN = std::round(y / g) * g;  // the grid is anchored at 0
      const double horizontal = std::hypot(x - nodeE, y - nodeN);
      worstHorizontal = std::max(worstHorizontal, horizontal);
      EXPECT_LT(horizontal, 0.01);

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
      EXPECT_LT(vertical, 1.0) << "at node " << nodeE << ", " << nodeN;  // GDAL's kernel is not quite ours

      // Our own bilinear interpolation of the posts around the node, done here: the exact point
      // is within 1 cm of the decoded one (the lattice rounds by half a step, 7 mm at most).
      double nodeX = nodeE, nodeY = nodeN;
      toGeo->Transform(1, &nodeX, &nodeY);
      const double fx = (nodeX - gt[0]) / gt[1] - 0.5 - c0, fy = (nodeY - gt[3]) / gt[5] - 0.5 - r0;
      const int cx = static_cast<int>(std::floor(fx)), cy = static_cast<int>(std::floor(fy));
      const double tx = fx - cx, ty = fy - cy;
      auto post = [&](int c, int r) { return posts[r * 4 + c]; };
      const double h = (post(cx, cy) * (1 - tx) + post(cx + 1, cy) * tx) * (1 - ty) +
                       (post(cx, cy + 1) * (1 - tx) + post(cx + 1, cy + 1) * tx) * ty;
      const Ecef truth = geodeticToEcef({nodeY, nodeX, h});
      const double off = std::hypot(truth.x - exact.x, truth.y - exact.y, truth.z - exact.z);
      worstPrecision = std::max(worstPrecision, off);
      EXPECT_LT(off, 0.01) << "at node " << nodeE << ", " << nodeN;
      ++checked;
    }
  }
  OGRCoordinateTransformation::DestroyCT(toUtm);
  OGRCoordinateTransformation::DestroyCT(toGeo);
  GDALClose(dem);
  EXPECT_GT(checked, 300);
  EXPECT_LT(worstTransform, 1e-3);
  std::printf(
      "georeference: %d vertices checked, worst horizontal %.4f m from the grid node, %.4f m from the exact point, "
      "%.3f m from GDAL's bilinear height, tileset transforms %.2g m\n",
      checked, worstHorizontal, worstPrecision, worstVertical, worstTransform);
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
  explicit MeshHeights(const std::map<std::pair<int, int>, TileMesh>& tiles, double cellM = 50) : cellM_(cellM) {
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
  [[nodiscard]] std::int64_t cell(double x) const { return static_cast<std::int64_t>(std::floor(x / cellM_)); }
  double cellM_;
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

TEST(BakeAndorra, BakeOfABboxGivesTheSameTiles) {
  // A second bake of a small box around Encamp, with the roads: every level-0 tile it makes is a
  // tile of the whole bake, byte for byte (heights, fills, normals, landmarks and roads do not
  // depend on the box), including the ones on the box's edge.
  CLEARROUTE_REQUIRE_DATA(demPath());
  const auto dir = test::scratchDir("andorra_bbox");
  bake::BakeSettings s;
  s.demPaths = {demPath()};
  s.roadsPath = test::sharedDir() / "data/andorra/andorra.osm.pbf";
  s.outDir = dir;
  s.bboxDeg = std::array<double, 4>{1.55, 42.50, 1.60, 42.55};
  s.progressBar = false;
  const bake::BakeReport report = bake::runBake(s);
  EXPECT_GE(report.levelZeroTiles, 2);
  EXPECT_LT(report.levelZeroTiles, 10);
  const auto ts = parseTileset(test::readText(dir / "tileset.json"));
  ASSERT_TRUE(ts.ok()) << ts.errors.joinedErrors();
  int roads = 0;
  for (const auto& t : ts.value->tiles) {
    EXPECT_TRUE(fixture().tiles.count({t.address.x, t.address.y})) << t.uri;
    EXPECT_EQ(test::readBytes(dir / t.uri), test::readBytes(outDir() / t.uri)) << t.uri << " differs from the whole bake's";
    roads += static_cast<int>(fixture().tiles.at({t.address.x, t.address.y}).roads.size());
  }
  EXPECT_GT(roads, 0);
  // Its coarse tiles miss the children outside the box: partial, as reported.
  for (const auto& t : ts.value->coarseTiles) EXPECT_TRUE(t.partial) << t.uri;
}

TEST(BakeAndorra, PyramidErrorsHoldAgainstLevelZero) {
  // Every coarse tile's surface lies within its geometricError (vertically) of the level-0
  // vertices under it: checked on every 5th level-0 vertex, through the decoded tiles alone.
  CLEARROUTE_REQUIRE_DATA(demPath());
  const Fixture& f = fixture();
  ASSERT_GE(f.tileset.levels, 3);
  ASSERT_FALSE(f.tileset.coarseTiles.empty());
  std::map<int, int> perLevel;
  for (const auto& t : f.tileset.coarseTiles) ++perLevel[t.address.level];
  EXPECT_EQ(perLevel[f.tileset.levels - 1], 1) << "one tile on top";
  std::map<int, double> worstRatio, worstError;
  for (const TilesetTile& entry : f.tileset.coarseTiles) {
    if (entry.address.level > 4) continue;
    auto tile = decodeTile(test::readBytes(outDir() / entry.uri));
    ASSERT_TRUE(tile.ok()) << entry.uri << ": " << tile.errors.joinedErrors();
    EXPECT_EQ(tile.value->address, entry.address);
    EXPECT_TRUE(tile.value->terrainLandmarks.empty() && tile.value->roads.empty()) << "landmarks and roads stay at level 0";
    EXPECT_GT(entry.geometricError, 0);
    toLocalFrame(*tile.value, f.tileset.frame, f.tileset.frame);
    std::map<std::pair<int, int>, TileMesh> one;
    one.emplace(std::make_pair(0, 0), std::move(*tile.value));
    const MeshHeights surface(one, 100.0 * (1 << entry.address.level));
    const int span = 1 << entry.address.level;
    double worst = 0;
    int checked = 0;
    for (int dy = 0; dy < span; ++dy)
      for (int dx = 0; dx < span; ++dx) {
        const auto it = f.tiles.find({entry.address.x * span + dx, entry.address.y * span + dy});
        if (it == f.tiles.end()) continue;
        const TileMesh& fine = it->second;
        for (std::size_t v = 0; v < fine.vertexCount(); v += 5) {
          const double h = surface.at(fine.positions[v * 3], fine.positions[v * 3 + 1]);
          if (std::isnan(h)) continue;  // beyond the coarse tile's own edge (partial tiles)
          worst = std::max(worst, std::abs(h - fine.positions[v * 3 + 2]));
          ++checked;
        }
      }
    EXPECT_GT(checked, 1000) << entry.uri;
    // Vertical in the tileset's frame and in the tile's own differ by under 0.5 degrees here.
    EXPECT_LE(worst, entry.geometricError * 1.01 + 1.0) << entry.uri;
    const int level = entry.address.level;
    worstRatio[level] = std::max(worstRatio[level], worst / entry.geometricError);
    worstError[level] = std::max(worstError[level], worst);
  }
  for (const auto& [level, ratio] : worstRatio)
    std::printf("level %d: worst distance from level 0 %.1f m, at most %.2f of the tile's geometricError\n", level,
                worstError[level], ratio);
}

TEST(BakeAndorra, TilesCarrySkirtsAndTheirEdges) {
  // Every tile's terrain mesh has a second, double-sided primitive (the skirt), and
  // CESIUM_tile_edges lists exactly the vertices on its four edges, in order along each.
  CLEARROUTE_REQUIRE_DATA(demPath());
  const Fixture& f = fixture();
  std::vector<const TilesetTile*> sample = {&f.tileset.tiles[10], &f.tileset.tiles[30]};
  for (const auto& t : f.tileset.coarseTiles)
    if (t.address.level <= 2 && sample.size() < 5) sample.push_back(&t);
  for (const TilesetTile* entry : sample) {
    const auto bytes = test::readBytes(outDir() / entry->uri);
    const auto glb = parseGlb(bytes);
    ASSERT_TRUE(glb.ok());
    const auto doc = nlohmann::json::parse(glb.value->json);
    const auto& primitives = doc["meshes"][0]["primitives"];
    ASSERT_EQ(primitives.size(), 2u) << entry->uri;
    EXPECT_TRUE(doc["materials"][primitives[1]["material"].get<std::size_t>()].value("doubleSided", false));
    auto tile = decodeTile(bytes);
    ASSERT_TRUE(tile.ok());
    const auto& r = tile.value->gridRange;
    const int w = r[2] - r[0] + 1, h = r[3] - r[1] + 1;
    // The grid index of each vertex, from its texel-centre texture coordinate.
    auto gridOf = [&](std::uint32_t v) {
      return std::pair<int, int>{r[0] + static_cast<int>(std::lround(double(tile.value->texcoords[v * 2]) * w - 0.5)),
                                 r[3] - static_cast<int>(std::lround(double(tile.value->texcoords[v * 2 + 1]) * h - 0.5))};
    };
    const auto& edges = primitives[0]["extensions"]["CESIUM_tile_edges"];
    const char* sides[4] = {"left", "bottom", "right", "top"};
    for (int side = 0; side < 4; ++side) {
      const auto& accessor = doc["accessors"][edges[sides[side]].get<std::size_t>()];
      const auto& view = doc["bufferViews"][accessor["bufferView"].get<std::size_t>()];
      std::vector<std::uint32_t> idx(accessor["count"].get<std::size_t>());
      std::memcpy(idx.data(), glb.value->bin.data() + view["byteOffset"].get<std::size_t>(), idx.size() * 4);
      std::set<std::uint32_t> listed(idx.begin(), idx.end());
      std::set<std::uint32_t> onEdge;
      for (std::uint32_t v = 0; v < tile.value->vertexCount(); ++v) {
        const auto [i, j] = gridOf(v);
        if ((side == 0 && i == r[0]) || (side == 1 && j == r[1]) || (side == 2 && i == r[2]) || (side == 3 && j == r[3])) onEdge.insert(v);
      }
      EXPECT_EQ(listed, onEdge) << entry->uri << " " << sides[side];
      for (std::size_t k = 1; k < idx.size(); ++k) {
        const auto a = gridOf(idx[k - 1]), b = gridOf(idx[k]);
        EXPECT_TRUE(side % 2 == 0 ? a.second < b.second : a.first < b.first) << entry->uri << " " << sides[side];
      }
    }
  }
}
