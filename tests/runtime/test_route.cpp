// Routing graph round trip and shortest paths on a small known graph (written with the bake's
// writer, read with the runtime's reader), and the reader's safety on bad bytes.
#include "build_road_network.h"
#include "write_routing_graph.h"

#include <clearroute/route.h>
#include <clearroute/routing_graph.h>

#include <gtest/gtest.h>

#include <bit>
#include "road_fixtures.h"

#include <cmath>
#include <cstring>
#include <map>

using namespace clearroute;
using namespace clearroute::bake;

namespace {


//   D(0,1200) -> C(1000,1000)     D -> C and B -> C are oneway; so is the diagonal C -> A.
//   |           /  ^              D - A is a tunnel. Heights rise 1 m per 100 m eastwards.
//   | tunnel  /    |
//   |       /      |
//   A(0,0) - 7 - 8 - B(1000,0)       E(5000,0) -- F(6000,0) (disconnected)
RoadSet squareSet() {
  test::RoadSetBuilder b;
  const std::vector<std::pair<std::int64_t, std::pair<double, double>>> nodes = {
      {1, {0, 0}}, {2, {1000, 0}}, {3, {1000, 1000}}, {4, {0, 1200}}, {5, {5000, 0}}, {6, {6000, 0}}, {7, {500, 0}}, {8, {750, 0}}};
  for (const auto& [id, p] : nodes) b.node(id, p.first, p.second);
  auto way = [&](std::int64_t id, const std::vector<std::int64_t>& ids, bool oneway, bool tunnel, const std::string& name) {
    RoadWay& w = b.way(id, ids, oneway, tunnel, RoadClass::Secondary, "secondary");
    w.name = name;
    w.ref = "CS-" + std::to_string(id);
  };
  way(100, {1, 7, 8, 2}, false, false, "Avinguda");
  way(101, {2, 3}, true, false, "Pujada");
  way(102, {4, 3}, true, false, "Carrer");
  way(103, {4, 1}, false, true, "Túnel");
  way(104, {3, 1}, true, false, "");
  way(105, {5, 6}, false, false, "Aïllat");
  return b.set;
}

Enu toEnu(double e, double n, double h) { return {e, n, h}; }

std::vector<std::uint8_t> squareBytes() {
  RoadNetwork net = buildRoadNetwork(squareSet(), test::identityProjection, ClipRect{-1e5, -1e5, 1e5, 1e5});
  drapeRoadNetwork(net, [](double e, double) { return 0.01 * e; });  // a gentle east-rising slope
  return encodeRoutingGraph(net, toEnu, Geodetic{42.5, 1.5, 0});
}

RoutingGraph squareGraph() {
  auto r = parseRoutingGraph(squareBytes());
  EXPECT_TRUE(r.ok()) << r.errors.joinedErrors();
  return *r.value;
}

double len3(double dx, double dy, double dz) { return std::sqrt(dx * dx + dy * dy + dz * dz); }

void putU32(std::vector<std::uint8_t>& b, std::size_t at, std::uint32_t v) {
  for (int k = 0; k < 4; ++k) b[at + static_cast<std::size_t>(k)] = static_cast<std::uint8_t>(v >> (8 * k));
}
void putU64(std::vector<std::uint8_t>& b, std::size_t at, std::uint64_t v) {
  for (int k = 0; k < 8; ++k) b[at + static_cast<std::size_t>(k)] = static_cast<std::uint8_t>(v >> (8 * k));
}
void reseal(std::vector<std::uint8_t>& b) {
  putU64(b, 88, routingGraphChecksum(std::span<const std::uint8_t>(b).subspan(kRoutingGraphHeaderBytes)));
}

}  // namespace

TEST(RoutingGraph, RoundTrip) {
  const RoutingGraph g = squareGraph();
  EXPECT_EQ(g.formatVersion, 1u);
  EXPECT_DOUBLE_EQ(g.frameOrigin.latDeg, 42.5);
  EXPECT_EQ(g.nodes.size(), 6u);  // nodes 7 and 8 are inside way 100
  // Directed edges: 100, 103, 105 two-way; 101, 102, 104 oneway.
  EXPECT_EQ(g.edges.size(), 3u * 2 + 3);
  const auto a = g.findNode(1);
  ASSERT_TRUE(a.has_value());
  EXPECT_EQ(g.nodes[*a].position.e, 0);
  EXPECT_FALSE(g.findNode(7).has_value());
  EXPECT_FALSE(g.findNode(99).has_value());
  int tunnels = 0;
  for (const auto& e : g.edges) {
    if (e.wayId == 103) {
      ++tunnels;
      EXPECT_TRUE(e.tunnel());
      EXPECT_EQ(g.name(e), "Túnel");
      EXPECT_EQ(g.ref(e), "CS-103");
    }
    if (e.wayId == 100) {
      EXPECT_EQ(e.pointCount, 4u);
      EXPECT_DOUBLE_EQ(e.lengthM, 2 * len3(500, 0, 5));
      EXPECT_EQ(e.roadClass, RoadClass::Secondary);
    }
    EXPECT_EQ(g.edgePoint(e, 0).e, g.nodes[e.from].position.e);
    EXPECT_EQ(g.edgePoint(e, e.pointCount - 1).n, g.nodes[e.to].position.n);
  }
  EXPECT_EQ(tunnels, 2);
}

TEST(Route, ShortestPathAndOnewayHonoured) {
  const RoutingGraph g = squareGraph();
  // A -> C: A-B-C (2000 m + climb) beats A-D-C (1200 + 1019.8); the diagonal runs only C -> A.
  auto r = findRoute(g, 1, 3);
  ASSERT_TRUE(r.ok()) << r.errors.joinedErrors();
  EXPECT_EQ(r.value->nodeIds, (std::vector<std::int64_t>{1, 2, 3}));
  EXPECT_NEAR(r.value->lengthM, 2 * len3(500, 0, 5) + 1000, 1e-9);
  EXPECT_EQ(r.value->points.size(), 5u);
  EXPECT_EQ(r.value->pointIds, (std::vector<std::int64_t>{1, 7, 8, 2, 3}));
  EXPECT_DOUBLE_EQ(r.value->distanceM.back(), r.value->lengthM);
  EXPECT_DOUBLE_EQ(r.value->distanceM[1], len3(500, 0, 5));

  // C -> B: B-C is oneway B -> C (and C-D is D -> C), so the route goes C-A (diagonal) then A-B.
  r = findRoute(g, 3, 2);
  ASSERT_TRUE(r.ok()) << r.errors.joinedErrors();
  EXPECT_EQ(r.value->nodeIds, (std::vector<std::int64_t>{3, 1, 2}));
  EXPECT_NEAR(r.value->lengthM, len3(1000, 1000, 10) + 2 * len3(500, 0, 5), 1e-9);

  // C -> A uses the diagonal; A -> D is the tunnel, flagged on every point.
  r = findRoute(g, 3, 1);
  ASSERT_TRUE(r.ok());
  EXPECT_EQ(r.value->nodeIds, (std::vector<std::int64_t>{3, 1}));
  r = findRoute(g, 1, 4);
  ASSERT_TRUE(r.ok());
  EXPECT_EQ(r.value->nodeIds, (std::vector<std::int64_t>{1, 4}));
  EXPECT_NEAR(r.value->lengthM, 1200, 1e-9);
  for (auto t : r.value->tunnel) EXPECT_EQ(t, 1);
  EXPECT_EQ(r.value->edgeFirstPoint, (std::vector<std::uint32_t>{0}));
  r = findRoute(g, 2, 4);  // B-A-D (C -> D is not allowed): A is a tunnel portal, B is not in a tunnel
  ASSERT_TRUE(r.ok());
  EXPECT_EQ(r.value->nodeIds, (std::vector<std::int64_t>{2, 1, 4}));
  EXPECT_EQ(r.value->tunnel, (std::vector<std::uint8_t>{0, 0, 0, 1, 1}));
  EXPECT_EQ(r.value->edgeFirstPoint, (std::vector<std::uint32_t>{0, 3}));
  r = findRoute(g, 4, 2);  // D-C-B is not allowed (B -> C): D-A-B
  ASSERT_TRUE(r.ok());
  EXPECT_EQ(r.value->nodeIds, (std::vector<std::int64_t>{4, 1, 2}));
  EXPECT_EQ(r.value->tunnel.front(), 1);
  EXPECT_EQ(r.value->tunnel.back(), 0);

  // Same node; unknown node; disconnected.
  r = findRoute(g, 2, 2);
  ASSERT_TRUE(r.ok());
  EXPECT_EQ(r.value->points.size(), 1u);
  EXPECT_EQ(r.value->lengthM, 0);
  EXPECT_FALSE(findRoute(g, 1, 99).ok());
  r = findRoute(g, 1, 5);
  EXPECT_FALSE(r.ok());
  EXPECT_NE(r.errors.joinedErrors().find("no route"), std::string::npos);
}

TEST(Route, FromAndToNodesInsideAnEdge) {
  const RoutingGraph g = squareGraph();
  // 7 -> C: along way 100 to B, then B -> C.
  auto r = findRoute(g, 7, 3);
  ASSERT_TRUE(r.ok()) << r.errors.joinedErrors();
  EXPECT_EQ(r.value->nodeIds, (std::vector<std::int64_t>{7, 2, 3}));
  EXPECT_EQ(r.value->pointIds, (std::vector<std::int64_t>{7, 8, 2, 3}));
  EXPECT_NEAR(r.value->lengthM, len3(500, 0, 5) + 1000, 1e-9);
  // C -> 7: the diagonal to A, then part of way 100.
  r = findRoute(g, 3, 7);
  ASSERT_TRUE(r.ok()) << r.errors.joinedErrors();
  EXPECT_EQ(r.value->nodeIds, (std::vector<std::int64_t>{3, 1, 7}));
  EXPECT_NEAR(r.value->lengthM, len3(1000, 1000, 10) + len3(500, 0, 5), 1e-9);
  // 7 -> 8 and 8 -> 7 stay on the one two-way edge.
  r = findRoute(g, 7, 8);
  ASSERT_TRUE(r.ok()) << r.errors.joinedErrors();
  EXPECT_EQ(r.value->pointIds, (std::vector<std::int64_t>{7, 8}));
  EXPECT_NEAR(r.value->lengthM, len3(250, 0, 2.5), 1e-9);
  EXPECT_EQ(r.value->edges.size(), 1u);
  r = findRoute(g, 8, 7);
  ASSERT_TRUE(r.ok()) << r.errors.joinedErrors();
  EXPECT_EQ(r.value->pointIds, (std::vector<std::int64_t>{8, 7}));
  EXPECT_NEAR(r.value->lengthM, len3(250, 0, 2.5), 1e-9);
  // 8 -> D: back past 7 to A, then the tunnel.
  r = findRoute(g, 8, 4);
  ASSERT_TRUE(r.ok()) << r.errors.joinedErrors();
  EXPECT_EQ(r.value->pointIds, (std::vector<std::int64_t>{8, 7, 1, 4}));
  EXPECT_EQ(r.value->tunnel, (std::vector<std::uint8_t>{0, 0, 1, 1}));
}

TEST(Route, OnewayInteriorPointIsOneWay) {
  // A oneway road 1 -> 2 -> 3 with 2 inside it: 3 -> 2 is impossible.
  RoadSet set;
  set.nodes = {{1, 0, 0}, {2, 50, 0}, {3, 100, 0}};
  RoadWay w;
  w.id = 1;
  w.oneway = true;
  w.nodes = {0, 1, 2};
  set.ways.push_back(w);
  const RoadNetwork net = buildRoadNetwork(set, test::identityProjection, ClipRect{-1e5, -1e5, 1e5, 1e5});
  auto parsed = parseRoutingGraph(encodeRoutingGraph(net, toEnu));
  ASSERT_TRUE(parsed.ok());
  EXPECT_TRUE(findRoute(*parsed.value, 1, 2).ok());
  EXPECT_TRUE(findRoute(*parsed.value, 2, 3).ok());
  EXPECT_FALSE(findRoute(*parsed.value, 3, 2).ok());
  EXPECT_FALSE(findRoute(*parsed.value, 2, 1).ok());
}

TEST(Route, NearestNode) {
  const RoutingGraph g = squareGraph();
  const auto k = nearestNode(g, Enu{990, 1020, 500});
  ASSERT_TRUE(k.has_value());
  EXPECT_EQ(g.nodes[*k].id, 3);
  EXPECT_FALSE(nearestNode(RoutingGraph{}, Enu{}).has_value());
}

TEST(Route, SliceByDistance) {
  Route r;
  r.points = {{0, 0, 0}, {10, 0, 0}, {20, 0, 0}, {30, 0, 0}};
  r.distanceM = {0, 10, 20, 30};
  r.lengthM = 30;
  const std::vector<Enu> middle = routeSlice(r, 5, 25);
  ASSERT_EQ(middle.size(), 2u);
  EXPECT_EQ(middle[0].e, 10);
  EXPECT_EQ(middle[1].e, 20);
  EXPECT_EQ(routeSlice(r, 0, 30).size(), 4u);  // both ends included
  EXPECT_TRUE(routeSlice(r, 5, 15).empty());   // one point is no line
  EXPECT_TRUE(routeSlice(Route{}, 0, 1).empty());
}

TEST(RoutingGraph, TruncatedBytesGiveErrors) {
  const auto bytes = squareBytes();
  for (std::size_t n = 0; n < bytes.size(); ++n) {
    const auto r = parseRoutingGraph(std::span<const std::uint8_t>(bytes.data(), n));
    EXPECT_FALSE(r.ok()) << "length " << n;
    EXPECT_TRUE(r.errors.hasErrors());
  }
  auto longer = bytes;
  longer.push_back(0);
  EXPECT_FALSE(parseRoutingGraph(longer).ok());
}

TEST(RoutingGraph, CorruptBytesGiveErrorsNotCrashes) {
  const auto bytes = squareBytes();
  // Any flipped byte after the header fails the checksum; flipped header bytes fail a check or
  // (origin, reserved) are harmless. None may crash.
  for (std::size_t k = 0; k < bytes.size(); ++k) {
    auto bad = bytes;
    bad[k] ^= 0x5A;
    const auto r = parseRoutingGraph(bad);
    if (k >= kRoutingGraphHeaderBytes || k < 16) {
      EXPECT_FALSE(r.ok()) << "byte " << k;
    }
  }
  auto version = bytes;
  putU32(version, 8, 2);
  auto r = parseRoutingGraph(version);
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.errors.joinedErrors().find("newer"), std::string::npos);

  // Resealed with a valid checksum, inconsistent content is still caught.
  const std::size_t edges = kRoutingGraphHeaderBytes + 6 * kRoutingGraphNodeBytes;
  auto badNode = bytes;
  putU32(badNode, edges + 16, 6);  // edge 0's from = node count
  reseal(badNode);
  r = parseRoutingGraph(badNode);
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.errors.joinedErrors().find("node index"), std::string::npos);
  auto badPoints = bytes;
  putU32(badPoints, edges + 24, 0xFFFFFFF0u);  // point offset
  reseal(badPoints);
  EXPECT_FALSE(parseRoutingGraph(badPoints).ok());
  auto badString = bytes;
  putU32(badString, edges + 36, 0xFFFFFFFFu);  // name length
  reseal(badString);
  EXPECT_FALSE(parseRoutingGraph(badString).ok());
  auto hugeCount = bytes;
  putU64(hugeCount, 32, 0xFFFFFFF0u);  // node count
  reseal(hugeCount);
  EXPECT_FALSE(parseRoutingGraph(hugeCount).ok());
  auto nanPoint = bytes;
  const std::size_t points = edges + 9 * kRoutingGraphEdgeBytes;
  putU64(nanPoint, points, std::bit_cast<std::uint64_t>(std::nan("")));
  reseal(nanPoint);
  EXPECT_FALSE(parseRoutingGraph(nanPoint).ok());
  auto dupId = bytes;
  std::memcpy(dupId.data() + kRoutingGraphHeaderBytes + kRoutingGraphNodeBytes, dupId.data() + kRoutingGraphHeaderBytes, 8);
  reseal(dupId);
  r = parseRoutingGraph(dupId);
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.errors.joinedErrors().find("duplicate"), std::string::npos);
}
