// Road input and topology, with analytic answers: junctions and dead ends of small hand-made
// networks, a way crossing itself, clipping at the grid rectangle, oneway directions (through the
// graph writer and reader), OSM XML and GeoJSON input, input errors, and exact tunnel heights.
#include "bake_error.h"
#include "build_road_network.h"
#include "place_roads.h"
#include "read_roads.h"
#include "test_support.h"
#include "write_routing_graph.h"

#include <clearroute/routing_graph.h>

#include <gdal_priv.h>
#include <gtest/gtest.h>
#include <ogrsf_frmts.h>

#include "road_fixtures.h"

#include <cmath>
#include <fstream>
#include <map>

using namespace clearroute;
using namespace clearroute::bake;

namespace {

using test::identityProjection;
using SetBuilder = test::RoadSetBuilder;


const ClipRect kBig{-1e8, -1e8, 1e8, 1e8};  // no clipping, in metres or UTM

const NetworkNode* nodeById(const RoadNetwork& net, std::int64_t id) {
  for (const auto& n : net.nodes)
    if (n.id == id) return &n;
  return nullptr;
}

Enu identityEnu(double e, double n, double h) { return {e, n, std::isfinite(h) ? h : 0.0}; }

RoutingGraph roundTrip(const RoadNetwork& net) {
  const auto bytes = encodeRoutingGraph(net, identityEnu);
  auto parsed = parseRoutingGraph(bytes);
  EXPECT_TRUE(parsed.ok()) << parsed.errors.joinedErrors();
  return parsed.ok() ? *parsed.value : RoutingGraph{};
}

void writeText(const std::filesystem::path& p, const std::string& text) {
  std::ofstream(p, std::ios::binary) << text;
}

}  // namespace

TEST(RoadNetwork, TJunctionAndStub) {
  SetBuilder b;
  b.node(1, 0, 0);
  b.node(2, 100, 0);
  b.node(3, 200, 0);
  b.node(4, 100, 80);
  b.way(10, {1, 2, 3});
  b.way(11, {2, 4});  // the stub
  const RoadNetwork net = buildRoadNetwork(b.set, identityProjection, kBig);
  EXPECT_EQ(net.counts.junctions, 1);
  EXPECT_EQ(net.counts.deadEnds, 3);
  EXPECT_EQ(net.counts.edges, 3);
  ASSERT_NE(nodeById(net, 2), nullptr);
  EXPECT_EQ(nodeById(net, 2)->kind, NodeKind::Junction);
  EXPECT_EQ(nodeById(net, 2)->degree, 3);
  EXPECT_EQ(nodeById(net, 4)->kind, NodeKind::DeadEnd);
  double total = 0;
  for (const auto& e : net.edges) total += length2d(e);
  EXPECT_DOUBLE_EQ(total, 280.0);
}

TEST(RoadNetwork, InteriorDegreeTwoNodesStayInsideEdges) {
  SetBuilder b;
  b.node(1, 0, 0);
  b.node(2, 10, 0);
  b.node(3, 20, 5);
  b.node(4, 30, 0);
  b.node(5, 40, 0);
  b.way(10, {1, 2, 3});
  b.way(11, {3, 4, 5});  // continues the first: node 3 is a Joint
  const RoadNetwork net = buildRoadNetwork(b.set, identityProjection, kBig);
  EXPECT_EQ(net.counts.nodes, 3);
  EXPECT_EQ(net.counts.junctions, 0);
  EXPECT_EQ(net.counts.deadEnds, 2);
  EXPECT_EQ(net.counts.joints, 1);
  ASSERT_EQ(net.edges.size(), 2u);
  EXPECT_EQ(net.edges[0].points.size(), 3u);
  EXPECT_EQ(net.edges[0].points[1].nodeId, 2);
}

TEST(RoadNetwork, WayCrossingItself) {
  // 1 - 2 - 3 - 4 - 2 - 5: node 2 is used twice by one way.
  SetBuilder b;
  b.node(1, 0, 0);
  b.node(2, 100, 0);
  b.node(3, 150, 50);
  b.node(4, 150, -50);
  b.node(5, 200, 0);
  b.way(10, {1, 2, 3, 4, 2, 5});
  const RoadNetwork net = buildRoadNetwork(b.set, identityProjection, kBig);
  EXPECT_EQ(net.counts.junctions, 1);
  EXPECT_EQ(nodeById(net, 2)->degree, 4);
  EXPECT_EQ(net.counts.deadEnds, 2);
  ASSERT_EQ(net.counts.edges, 3);
  int loops = 0;
  for (const auto& e : net.edges) loops += e.from == e.to;
  EXPECT_EQ(loops, 1);  // 2 - 3 - 4 - 2
}

TEST(RoadNetwork, ClosedWayAlone) {
  SetBuilder b;
  b.node(1, 0, 0);
  b.node(2, 10, 0);
  b.node(3, 10, 10);
  b.way(10, {1, 2, 3, 1}, true);
  const RoadNetwork net = buildRoadNetwork(b.set, identityProjection, kBig);
  ASSERT_EQ(net.counts.nodes, 1);
  EXPECT_EQ(net.nodes[0].kind, NodeKind::Joint);
  EXPECT_EQ(net.nodes[0].degree, 2);
  ASSERT_EQ(net.counts.edges, 1);
  EXPECT_EQ(net.edges[0].points.size(), 4u);
}

TEST(RoadNetwork, ClippingAtTheGridBoundary) {
  SetBuilder b;
  const ClipRect rect{0, 0, 100, 100};
  b.node(1, -50, 50);
  b.node(2, 50, 50);
  b.node(3, 150, 50);
  b.way(10, {1, 2, 3});  // crosses both sides
  b.node(4, -20, 50);
  b.node(5, 50, -20);
  b.way(11, {4, 5});     // one segment, both ends outside, cuts the corner
  b.node(6, -50, 50.5);
  b.node(7, 50, 150.5);
  b.way(12, {6, 7});     // passes outside the corner
  b.node(8, 200, 200);
  b.node(9, 300, 300);
  b.way(13, {8, 9});     // wholly outside
  b.way(14, {2, 3});     // shares the segment 2-3 with way 10: one boundary node
  const RoadNetwork net = buildRoadNetwork(b.set, identityProjection, rect);
  EXPECT_EQ(net.counts.waysIn, 5);
  EXPECT_EQ(net.counts.waysKept, 3);
  EXPECT_EQ(net.counts.waysClipped, 3);
  EXPECT_EQ(net.counts.waysOutside, 2);
  EXPECT_EQ(net.counts.boundaryPoints, 4);  // (0,50), (100,50), (0,30), (30,0)
  // Kept: 100 + 50 (way 14) + 30*sqrt(2); in: 200 + 100 + 70*sqrt(2) + 100*sqrt(2) + 100*sqrt(2).
  EXPECT_NEAR(net.counts.kmKept * 1000, 150 + 30 * std::sqrt(2.0), 1e-9);
  EXPECT_NEAR(net.counts.kmClipped * 1000, 150 + 240 * std::sqrt(2.0), 1e-9);
  for (const auto& n : net.nodes) {
    EXPECT_GE(n.easting, 0);
    EXPECT_LE(n.easting, 100);
    EXPECT_GE(n.northing, 0);
    EXPECT_LE(n.northing, 100);
  }
  int boundary = 0;
  for (const auto& n : net.nodes)
    if (n.kind == NodeKind::Boundary) {
      ++boundary;
      EXPECT_LT(n.id, 0);
    }
  EXPECT_EQ(boundary, 4);
  // (100, 50) ends ways 10 and 14 on the boundary: degree 2, kind Boundary, one node for both.
  const NetworkNode* east = nullptr;
  for (const auto& n : net.nodes)
    if (n.easting == 100 && n.northing == 50) east = &n;
  ASSERT_NE(east, nullptr);
  EXPECT_EQ(east->degree, 2);
  // Node 2 has ways 10 (interior) and 14 (end): degree 3.
  EXPECT_EQ(nodeById(net, 2)->kind, NodeKind::Junction);
  // The corner cut is one edge of length 30 sqrt 2.
  bool corner = false;
  for (const auto& e : net.edges)
    if (e.wayId == 11) {
      corner = true;
      EXPECT_NEAR(length2d(e), 30 * std::sqrt(2.0), 1e-9);
      EXPECT_EQ(e.points.size(), 2u);
    }
  EXPECT_TRUE(corner);
}

TEST(RoadNetwork, OnewayGivesOneDirectedEdgeTwoWayGivesTwo) {
  SetBuilder b;
  b.node(1, 0, 0);
  b.node(2, 100, 0);
  b.node(3, 200, 0);
  b.way(10, {1, 2}, /*oneway=*/true);
  b.way(11, {2, 3}, /*oneway=*/false);
  const RoadNetwork net = buildRoadNetwork(b.set, identityProjection, kBig);
  const RoutingGraph g = roundTrip(net);
  int way10 = 0, way11 = 0;
  for (const auto& e : g.edges) {
    if (e.wayId == 10) {
      ++way10;
      EXPECT_EQ(g.nodes[e.from].id, 1);
      EXPECT_EQ(g.nodes[e.to].id, 2);
      EXPECT_TRUE(e.oneway());
    }
    if (e.wayId == 11) ++way11;
  }
  EXPECT_EQ(way10, 1);
  EXPECT_EQ(way11, 2);
}

TEST(ReadRoads, OsmXmlTagsOnewayReversalAndFilter) {
  const auto dir = test::scratchDir("read_roads_xml");
  writeText(dir / "t.osm", R"(<?xml version="1.0" encoding="UTF-8"?>
<osm version="0.6" generator="test">
  <node id="1" lat="42.50" lon="1.50"/>
  <node id="2" lat="42.50" lon="1.51"/>
  <node id="3" lat="42.50" lon="1.52"/>
  <node id="4" lat="42.51" lon="1.51"/>
  <node id="5" lat="42.49" lon="1.51"/>
  <way id="100"><nd ref="1"/><nd ref="2"/><nd ref="3"/>
    <tag k="highway" v="primary"/><tag k="name" v="Carretera"/><tag k="ref" v="CG-1"/></way>
  <way id="101"><nd ref="2"/><nd ref="4"/>
    <tag k="highway" v="residential"/><tag k="oneway" v="-1"/><tag k="tunnel" v="building_passage"/></way>
  <way id="102"><nd ref="2"/><nd ref="5"/><tag k="highway" v="footway"/></way>
  <way id="103"><nd ref="3"/><nd ref="3"/><nd ref="4"/><tag k="highway" v="motorway"/><tag k="bridge" v="viaduct"/></way>
  <way id="104"><nd ref="4"/><nd ref="999"/><nd ref="1"/><tag k="highway" v="service"/><tag k="oneway" v="no"/>
    <tag k="junction" v="roundabout"/></way>
</osm>
)");
  const RoadSet set = readRoads(dir / "t.osm");
  EXPECT_TRUE(set.hasOsmNodeIds);
  EXPECT_EQ(set.stats.waysRead, 5);
  ASSERT_EQ(set.ways.size(), 4u);  // the footway is dropped
  EXPECT_EQ(set.stats.nodeRefsMissing, 1);
  std::map<std::int64_t, const RoadWay*> ways;
  for (const auto& w : set.ways) ways[w.id] = &w;
  ASSERT_TRUE(ways.count(100) && ways.count(101) && ways.count(103) && ways.count(104));
  EXPECT_EQ(ways[100]->name, "Carretera");
  EXPECT_EQ(ways[100]->ref, "CG-1");
  EXPECT_FALSE(ways[100]->oneway);
  EXPECT_TRUE(ways[101]->oneway);
  EXPECT_TRUE(ways[101]->reversed);
  EXPECT_TRUE(ways[101]->tunnel);
  EXPECT_EQ(set.nodes[ways[101]->nodes.front()].id, 4);  // reversed: 4 -> 2
  EXPECT_EQ(set.nodes[ways[101]->nodes.back()].id, 2);
  EXPECT_TRUE(ways[103]->oneway);  // implied by motorway
  EXPECT_TRUE(ways[103]->bridge);
  EXPECT_EQ(ways[103]->nodes.size(), 2u);  // the repeated node 3 is removed
  EXPECT_FALSE(ways[104]->oneway);         // oneway=no beats the roundabout
  EXPECT_EQ(ways[104]->nodes.size(), 2u);  // node 999 is missing
  EXPECT_EQ(ways[100]->roadClass, RoadClass::Primary);
  EXPECT_EQ(ways[103]->roadClass, RoadClass::Motorway);
  for (const auto& n : set.nodes)
    if (n.id == 2) {
      EXPECT_DOUBLE_EQ(n.lonDeg, 1.51);
      EXPECT_DOUBLE_EQ(n.latDeg, 42.50);
    }

  // The -1 way gives one directed edge 4 -> 2 in the graph.
  const RoadNetwork net = buildRoadNetwork(set, "EPSG:32631", kBig);
  ASSERT_NE(nodeById(net, 2), nullptr);
  EXPECT_EQ(nodeById(net, 2)->kind, NodeKind::Junction);
  const RoutingGraph g = roundTrip(net);
  int count = 0;
  for (const auto& e : g.edges)
    if (e.wayId == 101) {
      ++count;
      EXPECT_EQ(g.nodes[e.from].id, 4);
      EXPECT_EQ(g.nodes[e.to].id, 2);
      EXPECT_TRUE(e.tunnel());
    }
  EXPECT_EQ(count, 1);
}

TEST(ReadRoads, TagRules) {
  EXPECT_EQ(onewayDirection("yes", "primary", ""), 1);
  EXPECT_EQ(onewayDirection("1", "primary", ""), 1);
  EXPECT_EQ(onewayDirection("true", "primary", ""), 1);
  EXPECT_EQ(onewayDirection("-1", "primary", ""), -1);
  EXPECT_EQ(onewayDirection("", "primary", ""), 0);
  EXPECT_EQ(onewayDirection("", "motorway", ""), 1);
  EXPECT_EQ(onewayDirection("", "primary", "roundabout"), 1);
  EXPECT_EQ(onewayDirection("no", "motorway", ""), 0);
  EXPECT_EQ(onewayDirection("reversible", "primary", ""), 0);
  EXPECT_TRUE(tagIsTrue("yes"));
  EXPECT_TRUE(tagIsTrue("building_passage"));
  EXPECT_FALSE(tagIsTrue("no"));
  EXPECT_FALSE(tagIsTrue(""));
}

TEST(ReadRoads, GeoJsonCoincidentEndPointsFormAJunction) {
  GDALAllRegister();
  const auto dir = test::scratchDir("read_roads_geojson");
  // Three lines meet at (1.501, 42.5); the third's end is 1e-8 deg (0.8 mm) off. A fourth line's
  // interior vertex touches the first line's start (an un-noded T). A fifth crosses line 1 at an
  // interior vertex of its own only (no shared node: an overpass).
  writeText(dir / "roads.geojson", R"({"type":"FeatureCollection","features":[
 {"type":"Feature","properties":{"highway":"primary","name":"A","osm_id":7},
  "geometry":{"type":"LineString","coordinates":[[1.500,42.5],[1.501,42.5]]}},
 {"type":"Feature","properties":{"highway":"primary","name":"B"},
  "geometry":{"type":"LineString","coordinates":[[1.501,42.5],[1.502,42.5]]}},
 {"type":"Feature","properties":{"highway":"residential","oneway":"yes","tunnel":"yes"},
  "geometry":{"type":"LineString","coordinates":[[1.50100001,42.5],[1.501,42.501]]}},
 {"type":"Feature","properties":{"highway":"service"},
  "geometry":{"type":"LineString","coordinates":[[1.500,42.499],[1.500,42.5],[1.500,42.501]]}},
 {"type":"Feature","properties":{"highway":"tertiary"},
  "geometry":{"type":"MultiLineString","coordinates":[[[1.5005,42.4995],[1.5005,42.5],[1.5005,42.5005]]]}},
 {"type":"Feature","properties":{"highway":"footway"},
  "geometry":{"type":"LineString","coordinates":[[1.501,42.5],[1.503,42.503]]}}
]})");
  const RoadSet set = readRoads(dir / "roads.geojson");
  EXPECT_FALSE(set.hasOsmNodeIds);
  EXPECT_EQ(set.format, "ogr:GeoJSON");
  ASSERT_EQ(set.ways.size(), 5u);
  EXPECT_EQ(set.ways[0].id, 7);
  EXPECT_TRUE(set.ways[2].oneway);
  EXPECT_TRUE(set.ways[2].tunnel);
  for (const auto& n : set.nodes) EXPECT_LT(n.id, 0);

  OGRSpatialReference utm;
  utm.importFromEPSG(32631);
  char* wkt = nullptr;
  utm.exportToWkt(&wkt);
  const RoadNetwork net = buildRoadNetwork(set, std::string(wkt), kBig);
  CPLFree(wkt);
  // Junctions: the three-line meeting point (degree 3) and the T on line 4 (degree 3).
  EXPECT_EQ(net.counts.junctions, 2);
  // Dead ends: B's east end, line 3's north end, line 4's two ends, line 5's two ends.
  EXPECT_EQ(net.counts.deadEnds, 6);
  // Line 4 is split at the T; line 5 crosses line 1 without a shared node, so it stays one edge.
  EXPECT_EQ(net.counts.edges, 1 + 1 + 1 + 2 + 1);
}

TEST(ReadRoads, Errors) {
  GDALAllRegister();
  const auto dir = test::scratchDir("read_roads_errors");
  auto codeOf = [](const std::filesystem::path& p) {
    try {
      (void)readRoads(p);
    } catch (const BakeError& e) {
      EXPECT_EQ(e.stage(), "read_roads");
      EXPECT_EQ(e.file(), p.string());
      return e.code();
    }
    return ExitCode::Ok;
  };
  EXPECT_EQ(codeOf(dir / "missing.osm.pbf"), ExitCode::InputMissing);
  writeText(dir / "empty.osm.pbf", "");
  EXPECT_EQ(codeOf(dir / "empty.osm.pbf"), ExitCode::RoadsEmpty);
  std::string junk(4096, '\0');
  for (std::size_t k = 0; k < junk.size(); ++k) junk[k] = static_cast<char>((k * 7919u + 13u) % 251u);
  writeText(dir / "corrupt.osm.pbf", junk);
  EXPECT_EQ(codeOf(dir / "corrupt.osm.pbf"), ExitCode::RoadsUnreadable);
  writeText(dir / "corrupt.osm", "<osm><node id=\"1\" lat=");
  EXPECT_EQ(codeOf(dir / "corrupt.osm"), ExitCode::RoadsUnreadable);
  writeText(dir / "junk.geojson", "this is not json");
  EXPECT_EQ(codeOf(dir / "junk.geojson"), ExitCode::RoadsUnreadable);
  writeText(dir / "footways.osm", R"(<osm version="0.6"><node id="1" lat="1" lon="1"/><node id="2" lat="1" lon="1.1"/>
<way id="1"><nd ref="1"/><nd ref="2"/><tag k="highway" v="footway"/></way></osm>)");
  EXPECT_EQ(codeOf(dir / "footways.osm"), ExitCode::RoadsEmpty);
  EXPECT_TRUE(isRoadInputError(ExitCode::RoadsEmpty));
  EXPECT_FALSE(isRoadInputError(ExitCode::BadData));

  // A Shapefile without .prj: no CRS.
  {
    GDALDriver* drv = GetGDALDriverManager()->GetDriverByName("ESRI Shapefile");
    ASSERT_NE(drv, nullptr);
    GDALDataset* ds = drv->Create((dir / "nocrs.shp").c_str(), 0, 0, 0, GDT_Unknown, nullptr);
    ASSERT_NE(ds, nullptr);
    OGRLayer* layer = ds->CreateLayer("nocrs", nullptr, wkbLineString, nullptr);
    OGRFieldDefn field("highway", OFTString);
    layer->CreateField(&field);
    OGRFeature* f = OGRFeature::CreateFeature(layer->GetLayerDefn());
    f->SetField("highway", "primary");
    OGRLineString line;
    line.addPoint(0, 0);
    line.addPoint(100, 0);
    f->SetGeometry(&line);
    EXPECT_EQ(layer->CreateFeature(f), OGRERR_NONE);
    OGRFeature::DestroyFeature(f);
    GDALClose(ds);
  }
  EXPECT_EQ(codeOf(dir / "nocrs.shp"), ExitCode::RoadsNoCrs);

  const RoadReadOutcome outcome = tryReadRoads(dir / "corrupt.osm.pbf");
  EXPECT_FALSE(outcome.roads.has_value());
  ASSERT_TRUE(outcome.error.has_value());
  EXPECT_EQ(outcome.error->code(), ExitCode::RoadsUnreadable);
}

TEST(RoadNetwork, TunnelHeightsInterpolateExactlyOnAStraightTunnel) {
  // A tunnel of two ways (joined at node 3, inside the mountain) from x = 0 to x = 1000, with
  // approach roads; the DEM is a mountain on top of a 10 % grade.
  SetBuilder b;
  b.node(1, -200, 0);
  b.node(2, 0, 0);
  for (int k = 1; k < 10; ++k) b.node(100 + k, 100.0 * k, 0);
  b.node(3, 400, 0);
  b.node(4, 1000, 0);
  b.node(5, 1200, 0);
  b.way(10, {1, 2});
  b.way(11, {2, 101, 102, 103, 3}, false, true);
  b.way(12, {3, 105, 106, 107, 108, 109, 4}, false, true);
  b.way(13, {4, 5});
  RoadNetwork net = buildRoadNetwork(b.set, identityProjection, kBig);
  auto grade = [](double x) { return 1000.0 + 0.1 * x; };
  auto dem = [&](double x, double) { return grade(x) + 400.0 * std::max(0.0, std::sin(3.14159265358979 * x / 1000.0)); };
  EXPECT_EQ(drapeRoadNetwork(net, dem), 0);
  interpolateTunnelHeights(net);
  for (const auto& e : net.edges)
    for (const auto& p : e.points) {
      if (e.tunnel) {
        EXPECT_NEAR(p.heightM, grade(p.easting), 1e-9) << "x = " << p.easting;
      } else {
        EXPECT_DOUBLE_EQ(p.heightM, dem(p.easting, 0));
      }
    }
  EXPECT_NEAR(nodeById(net, 3)->heightM, grade(400), 1e-9);
  for (const auto& e : net.edges)
    if (e.wayId == 12) {
      EXPECT_NEAR(length3d(e), std::hypot(600.0, 60.0), 1e-9);
    }
}

namespace {

GridPlan unitGrid() {
  GridPlan plan;
  plan.spacingM = 50;
  plan.originE = 1000;
  plan.originN = 2000;
  return plan;
}

// A straight two-point edge between grid coordinates (i, j) of unitGrid().
NetworkEdge edgeBetween(std::array<double, 2> a, std::array<double, 2> b) {
  NetworkEdge e;
  e.points.push_back({1000 + 50 * a[0], 2000 + 50 * a[1], kNoHeight, 7});
  e.points.push_back({1000 + 50 * b[0], 2000 + 50 * b[1], kNoHeight, 8});
  return e;
}

// The mesh triangle holding grid coordinates (i, j): cell (c, r), lower (0) or upper (1) half.
std::array<long, 3> triangleAt(double i, double j) {
  const double c = std::floor(i), r = std::floor(j);
  return {static_cast<long>(c), static_cast<long>(r), (i - c) + (j - r) > 1 ? 1L : 0L};
}

}  // namespace

TEST(DrapeRoads, MeshCrossingsOfASegmentAreItsGridLineAndDiagonalCrossings) {
  // i runs 0.5 .. 2.5 (crosses 1 and 2), j 0.25 .. 0.75 (none), i + j 0.75 .. 3.25 (1, 2 and 3).
  NetworkEdge e = edgeBetween({0.5, 0.25}, {2.5, 0.75});
  insertMeshCrossings(e, unitGrid());
  const std::vector<double> expected{0.1, 0.25, 0.5, 0.75, 0.9};
  ASSERT_EQ(e.points.size(), expected.size() + 2);
  EXPECT_EQ(e.points.front().nodeId, 7);
  EXPECT_EQ(e.points.back().nodeId, 8);
  EXPECT_FALSE(e.points.front().meshCrossing);
  EXPECT_FALSE(e.points.back().meshCrossing);
  for (std::size_t k = 0; k < expected.size(); ++k) {
    const NetworkPoint& p = e.points[k + 1];
    EXPECT_TRUE(p.meshCrossing);
    EXPECT_EQ(p.nodeId, 0);
    EXPECT_TRUE(std::isnan(p.heightM));
    EXPECT_NEAR(p.easting, 1000 + 50 * (0.5 + 2.0 * expected[k]), 1e-9);
    EXPECT_NEAR(p.northing, 2000 + 50 * (0.25 + 0.5 * expected[k]), 1e-9);
  }
}

TEST(DrapeRoads, ACrossingThroughAGridVertexIsInsertedOnce) {
  NetworkEdge e = edgeBetween({0.5, 0.5}, {1.5, 1.5});  // through vertex (1, 1): three lines at once
  insertMeshCrossings(e, unitGrid());
  ASSERT_EQ(e.points.size(), 3u);
  EXPECT_NEAR(e.points[1].easting, 1050, 1e-9);
  EXPECT_NEAR(e.points[1].northing, 2050, 1e-9);
}

TEST(DrapeRoads, TunnelsAndBridgesKeepTheirSourceVertices) {
  for (const bool tunnel : {true, false}) {
    NetworkEdge e = edgeBetween({0.5, 0.5}, {9.5, 3.5});
    e.tunnel = tunnel;
    e.bridge = !tunnel;
    insertMeshCrossings(e, unitGrid());
    EXPECT_EQ(e.points.size(), 2u);
  }
}

TEST(DrapeRoads, EverySegmentAfterInsertionLiesInOneMeshTriangle) {
  // Deterministic pseudo-random polylines; between consecutive points the road must not leave a
  // triangle, so linear interpolation of the draped ends is the mesh height all along.
  std::uint64_t state = 12345;
  auto next = [&] {
    state = state * 6364136223846793005ULL + 1442695040888963407ULL;
    return static_cast<double>(state >> 11) / static_cast<double>(1ULL << 53);
  };
  for (int trial = 0; trial < 200; ++trial) {
    NetworkEdge e = edgeBetween({20 * next(), 20 * next()}, {20 * next(), 20 * next()});
    e.points.insert(e.points.begin() + 1, NetworkPoint{1000 + 50 * 20 * next(), 2000 + 50 * 20 * next(), kNoHeight, 9});
    insertMeshCrossings(e, unitGrid());
    for (std::size_t k = 1; k < e.points.size(); ++k) {
      const double i0 = (e.points[k - 1].easting - 1000) / 50, j0 = (e.points[k - 1].northing - 2000) / 50;
      const double i1 = (e.points[k].easting - 1000) / 50, j1 = (e.points[k].northing - 2000) / 50;
      const auto at = [&](double t) { return triangleAt(i0 + t * (i1 - i0), j0 + t * (j1 - j0)); };
      EXPECT_EQ(at(1e-6), at(0.5));
      EXPECT_EQ(at(1 - 1e-6), at(0.5));
    }
  }
}
