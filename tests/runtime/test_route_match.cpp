// Route matching (route_match.h): analytic graphs built in code (a straight road, a T junction,
// two parallel roads 40 m apart, a loop, a one-way road, a road with a gap) with exact answers,
// noisy polylines, every bad input, snapping with a limit; and on the Andorra bake (ctest fixture
// `andorra_bake`), routes 1 to 4 of routes.json matched back from their polylines (ENU, WGS84,
// simplified and jittered, GeoJSON and GPX files) to the same edges and points, with the same
// landmarks selected along route 1.
#include "build_road_network.h"
#include "road_fixtures.h"
#include "route_polylines.h"
#include "test_support.h"
#include "write_routing_graph.h"

#include <clearroute/camera.h>
#include <clearroute/drive.h>
#include "deform/select_landmarks.h"
#include <clearroute/route.h>
#include <clearroute/route_file.h>
#include <clearroute/route_match.h>
#include <clearroute/routing_graph.h>
#include <clearroute/tile.h>
#include <clearroute/tileset.h>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <map>
#include <set>

using namespace clearroute;
using namespace clearroute::detail;  // the deformation's private steps (runtime/src/deform/)
using namespace clearroute::bake;

namespace {

const EnuRect kWide{-1e5, -1e5, 1e5, 1e5};

Enu identityEnu(double e, double n, double h) {
  return {e, n, h};
}

/// A graph from a road set in plain metres, draped on the plane u = slope * e.
RoutingGraph makeGraph(const RoadSet& set, double slope = 0.01) {
  RoadNetwork net = buildRoadNetwork(set, test::identityProjection, ClipRect{-1e5, -1e5, 1e5, 1e5});
  drapeRoadNetwork(net, [slope](double e, double) { return slope * e; });
  auto parsed = parseRoutingGraph(encodeRoutingGraph(net, identityEnu, Geodetic{42.5, 1.5, 0}));
  EXPECT_TRUE(parsed.ok()) << parsed.errors.joinedErrors();
  return parsed.ok() ? *parsed.value : RoutingGraph{};
}

/// Nodes every `step` metres from (e0, n0) to (e1, n1), ids from `firstId`.
std::vector<std::int64_t> line(test::RoadSetBuilder& b, std::int64_t firstId, double e0, double n0, double e1,
                               double n1, int pieces) {
  std::vector<std::int64_t> ids;
  for (int k = 0; k <= pieces; ++k) {
    const double t = static_cast<double>(k) / pieces;
    b.node(firstId + k, e0 + t * (e1 - e0), n0 + t * (n1 - n0));
    ids.push_back(firstId + k);
  }
  return ids;
}

Route nodeRoute(const RoutingGraph& g, std::int64_t from, std::int64_t to) {
  auto r = findRoute(g, from, to);
  EXPECT_TRUE(r.ok()) << r.errors.joinedErrors();
  return r.ok() ? *r.value : Route{};
}

MatchedRoute matched(const RouteMatcher& m, std::span<const Enu> polyline, const MatchOptions& o = {},
                     const HeightFunction& h = {}) {
  auto r = m.match(polyline, o, h);
  EXPECT_TRUE(r.ok()) << r.errors.joinedErrors();
  return r.ok() ? *r.value : MatchedRoute{};
}

/// Every field of two routes equal (points bit for bit: both come from the graph's points).
void expectSameRoute(const Route& a, const Route& b) {
  EXPECT_EQ(a.edges, b.edges);
  EXPECT_EQ(a.pointIds, b.pointIds);
  EXPECT_EQ(a.edgeFirstPoint, b.edgeFirstPoint);
  EXPECT_EQ(a.tunnel, b.tunnel);
  EXPECT_EQ(a.nodeIds, b.nodeIds);
  ASSERT_EQ(a.points.size(), b.points.size());
  for (std::size_t k = 0; k < a.points.size(); ++k) {
    EXPECT_EQ(a.points[k].e, b.points[k].e) << k;
    EXPECT_EQ(a.points[k].n, b.points[k].n) << k;
    EXPECT_EQ(a.points[k].u, b.points[k].u) << k;
    EXPECT_DOUBLE_EQ(a.distanceM[k], b.distanceM[k]) << k;
  }
  EXPECT_DOUBLE_EQ(a.lengthM, b.lengthM);
}

std::vector<std::int64_t> wayIdsOf(const RoutingGraph& g, const Route& r) {
  std::vector<std::int64_t> ways;
  for (auto e : r.edges) ways.push_back(g.edges[e].wayId);
  return ways;
}

bool contains(const std::string& text, const std::string& part) {
  return text.find(part) != std::string::npos;
}

// --- analytic graphs ---

// A straight road east, nodes 1..11 every 100 m (one way, two directed edges: nodes 2..10 are
// inside it).
RoadSet straightRoad() {
  test::RoadSetBuilder b;
  b.way(1, line(b, 1, 0, 0, 1000, 0, 10));
  return b.set;
}

}  // namespace

TEST(RouteMatch, StraightRoadRoundTripIsExact) {
  const RoutingGraph g = makeGraph(straightRoad());
  const RouteMatcher m(g, kWide);
  for (const auto& [from, to] : std::vector<std::pair<std::int64_t, std::int64_t>>{{1, 11}, {11, 1}, {3, 8}, {9, 2}}) {
    const Route expected = nodeRoute(g, from, to);
    const MatchedRoute got = matched(m, expected.points);
    expectSameRoute(got.route, expected);
    EXPECT_TRUE(got.unmatched.empty());
  }
  // A polyline of two points only still follows the road's points.
  const std::vector<Enu> two = {{0, 0, 0}, {1000, 0, 10}};
  expectSameRoute(matched(m, two).route, nodeRoute(g, 1, 11));
}

TEST(RouteMatch, LongDiagonalSegmentIsFoundAllAlong) {
  // One 3.6 km segment across 30 x 20 index cells: every sample along it finds it.
  test::RoadSetBuilder b;
  b.node(1, 0, 0);
  b.node(2, 3000, 2000);
  b.way(1, {1, 2});
  const RoutingGraph g = makeGraph(b.set);
  const RouteMatcher m(g, kWide);
  const std::vector<Enu> p = {{0, 0, 0}, {1506, 991, 0}, {3000, 2000, 0}};  // the middle 10.8 m off
  const MatchedRoute got = matched(m, p);
  EXPECT_TRUE(got.unmatched.empty());
  EXPECT_EQ(got.route.pointIds, (std::vector<std::int64_t>{1, 2}));
  for (std::uint64_t seed = 1; seed <= 3; ++seed)
    EXPECT_EQ(matched(m, test::jitteredPolyline(p, 5, 10, seed)).route.pointIds, (std::vector<std::int64_t>{1, 2}));
}

TEST(RouteMatch, StartAndEndPartWayAlongASegment) {
  const RoutingGraph g = makeGraph(straightRoad());
  const RouteMatcher m(g, kWide);
  // 150 m to 849.7 m, 3 m off the road: projections (id 0) at both ends, nodes 3..9 between.
  const std::vector<Enu> p = {{150, 3, 0}, {849.7, -3, 0}};
  const MatchedRoute got = matched(m, p);
  const Route& r = got.route;
  ASSERT_EQ(r.points.size(), 9u);
  EXPECT_EQ(r.pointIds, (std::vector<std::int64_t>{0, 3, 4, 5, 6, 7, 8, 9, 0}));
  EXPECT_DOUBLE_EQ(r.points.front().e, 150);
  EXPECT_DOUBLE_EQ(r.points.front().n, 0);
  EXPECT_NEAR(r.points.front().u, 1.5, 1e-12);  // the road's height there (slope 0.01)
  EXPECT_NEAR(r.points.back().e, 849.7, 1e-9);
  EXPECT_NEAR(r.lengthM, 699.7 * std::sqrt(1 + 1e-4), 1e-9);
  EXPECT_EQ(r.nodeIds.front(), 0);
  EXPECT_EQ(r.nodeIds.back(), 0);
  EXPECT_TRUE(got.unmatched.empty());
  // Within vertexSnapM (0.5 m) of a node, the node itself.
  const std::vector<Enu> q = {{199.6, 1, 0}, {500.4, -1, 0}};
  EXPECT_EQ(matched(m, q).route.pointIds, (std::vector<std::int64_t>{3, 4, 5, 6}));
}

namespace {

//        N (0, 500)
//        |
// W -----J------ E       W (-500, 0), J (0, 0), E (500, 0); a side road J-N and J-S.
//        |
//        S (0, -500)
RoadSet crossing(bool withNorth) {
  test::RoadSetBuilder b;
  b.way(1, line(b, 100, -500, 0, 500, 0, 10));                         // W .. E through J (node 105)
  std::vector<std::int64_t> south = line(b, 200, 0, -50, 0, -500, 9);  // J-S, 50 m steps
  south.insert(south.begin(), 105);
  b.way(2, south);
  if (withNorth) {
    std::vector<std::int64_t> north = line(b, 300, 0, 50, 0, 500, 9);
    north.insert(north.begin(), 105);
    b.way(3, north);
  }
  return b.set;
}

}  // namespace

TEST(RouteMatch, TJunctionExactAndNoisy) {
  const RoutingGraph g = makeGraph(crossing(false));
  const RouteMatcher m(g, kWide);
  for (const auto& [from, to] :
       std::vector<std::pair<std::int64_t, std::int64_t>>{{100, 209}, {209, 100}, {110, 209}, {100, 110}, {203, 102}}) {
    const Route expected = nodeRoute(g, from, to);
    expectSameRoute(matched(m, expected.points).route, expected);
    // Noise: 3 m on every point but the ends, on the polyline resampled every 20 m.
    for (std::uint64_t seed = 1; seed <= 5; ++seed) {
      const MatchedRoute noisy = matched(m, test::jitteredPolyline(expected.points, 3, 20, seed));
      expectSameRoute(noisy.route, expected);
      EXPECT_TRUE(noisy.unmatched.empty());
    }
  }
}

TEST(RouteMatch, ParallelRoadsFortyMetresApartDoNotSwap) {
  // Road A along n = 0 (ids 1..11), road B along n = 40 (ids 21..31), joined at both ends by
  // 40 m links: the two parallels are one loop.
  test::RoadSetBuilder b;
  b.way(1, line(b, 1, 0, 0, 1000, 0, 10));
  b.way(2, line(b, 21, 0, 40, 1000, 40, 10));
  b.way(3, {1, 21});
  b.way(4, {11, 31});
  const RoutingGraph g = makeGraph(b.set);
  const RouteMatcher m(g, kWide);
  const Route alongA = nodeRoute(g, 2, 10), alongB = nodeRoute(g, 22, 30);
  MatchOptions wide;
  wide.toleranceM = 60;  // B within reach of every sample of A, and A of B's
  for (const MatchOptions& o : {MatchOptions{}, wide})
    for (std::uint64_t seed = 1; seed <= 5; ++seed) {
      // 5 m of noise, and the polyline pulled 10 m towards the other road.
      std::vector<Enu> pa = test::jitteredPolyline(alongA.points, 5, 20, seed),
                       pb = test::jitteredPolyline(alongB.points, 5, 20, seed);
      for (std::size_t k = 1; k + 1 < pa.size(); ++k) pa[k].n += 10;
      for (std::size_t k = 1; k + 1 < pb.size(); ++k) pb[k].n -= 10;
      expectSameRoute(matched(m, pa, o).route, alongA);
      expectSameRoute(matched(m, pb, o).route, alongB);
    }
  // The polyline's last point nearer B (10 m) than A (30 m): the chain of distances keeps A.
  std::vector<Enu> lateB = test::jitteredPolyline(alongA.points, 5, 20, 9);
  for (std::size_t k = 1; k + 1 < lateB.size(); ++k) lateB[k].n += 10;
  lateB.back().n = 30;
  expectSameRoute(matched(m, lateB, wide).route, alongA);
  // A polyline that steps sideways from A to B: the graph path between them (1,040 m round the
  // loop) is no match for 10 m of polyline, so the step is a gap, not a detour.
  const std::vector<Enu> step = {{200, 0, 0}, {500, 0, 0}, {500, 40, 0}, {800, 40, 0}};
  auto stepped = m.match(step);
  ASSERT_TRUE(stepped.ok()) << stepped.errors.joinedErrors();
  EXPECT_EQ(stepped.value->route.pointIds, (std::vector<std::int64_t>{3, 4, 5, 6, 26, 27, 28, 29}));
  ASSERT_EQ(stepped.value->unmatched.size(), 1u);
  EXPECT_DOUBLE_EQ(stepped.value->unmatched[0].lengthM, 40);
  // A route that really changes road: A to node 11, the link, back west on B.
  const std::vector<Enu> uTurn = {{200, 0, 0}, {1000, 0, 0}, {1000, 40, 0}, {200, 40, 0}};
  const Route r = matched(m, uTurn).route;
  EXPECT_EQ(wayIdsOf(g, r), (std::vector<std::int64_t>{1, 4, 2}));
  EXPECT_EQ(r.pointIds.front(), 3);
  EXPECT_EQ(r.pointIds.back(), 23);
  EXPECT_NEAR(r.lengthM, 800 + 40 + 800, 0.5);  // 3D: the slope adds 0.08 m
}

TEST(RouteMatch, HairpinLegsAreNotJoinedRoundTheApex) {
  // One way in a hairpin: east along n = 0 (ids 1..6 to x = 500), the apex (500, 40) (id 7), back
  // west along n = 40 (ids 8..12). A polyline that steps from one leg to the other at x = 300
  // did not drive the 440 m round the apex: the step is a 40 m gap, the legs are matched.
  test::RoadSetBuilder b;
  std::vector<std::int64_t> ids = line(b, 1, 0, 0, 500, 0, 5);
  for (const auto id : line(b, 7, 500, 40, 0, 40, 5)) ids.push_back(id);
  b.way(1, ids);
  const RoutingGraph g = makeGraph(b.set, 0);
  const RouteMatcher m(g, kWide);
  const std::vector<Enu> step = {{100, 0, 0}, {300, 0, 0}, {300, 40, 0}, {100, 40, 0}};
  auto r = m.match(step);
  ASSERT_TRUE(r.ok()) << r.errors.joinedErrors();
  EXPECT_EQ(r.value->route.pointIds, (std::vector<std::int64_t>{2, 3, 4, 9, 10, 11}));
  ASSERT_EQ(r.value->unmatched.size(), 1u);
  EXPECT_DOUBLE_EQ(r.value->unmatched[0].lengthM, 40);
  // Round the apex, it is one leg of 640 m.
  const std::vector<Enu> round = {{100, 0, 0}, {500, 0, 0}, {500, 40, 0}, {100, 40, 0}};
  const Route whole = matched(m, round).route;
  EXPECT_EQ(whole.pointIds, (std::vector<std::int64_t>{2, 3, 4, 5, 6, 7, 8, 9, 10, 11}));
  EXPECT_DOUBLE_EQ(whole.lengthM, 840);
}

TEST(RouteMatch, NoUTurnIntoADeadEndSpur) {
  // A road along n = 0 with an 8 m dead-end spur north at x = 500; the polyline bulges 7 m
  // towards the spur's end. Up the spur and back would fit the bulge better; the U-turn's cost
  // keeps the route on the road.
  test::RoadSetBuilder b;
  b.way(1, line(b, 1, 0, 0, 1000, 0, 10));
  b.node(20, 500, 8);
  b.way(2, {6, 20});
  const RoutingGraph g = makeGraph(b.set, 0);
  const RouteMatcher m(g, kWide);
  const std::vector<Enu> bulge = {{0, 0, 0}, {495, 0, 0}, {500, 7, 0}, {505, 0, 0}, {1000, 0, 0}};
  const Route r = matched(m, bulge).route;
  EXPECT_EQ(wayIdsOf(g, r), (std::vector<std::int64_t>{1, 1}));
  EXPECT_EQ(r.pointIds, nodeRoute(g, 1, 11).pointIds);
  MatchOptions noPenalty;
  noPenalty.uTurnPenaltyM = 0;
  EXPECT_EQ(wayIdsOf(g, matched(m, bulge, noPenalty).route), (std::vector<std::int64_t>{1, 2, 2, 1}));
}

TEST(RouteMatch, LoopRoadIsDrivenAroundAndBack) {
  // A stem S-J and a closed loop from J: J (0, 0) - (200, 100) - (400, 0) - (200, -100) - J.
  test::RoadSetBuilder b;
  b.node(1, -300, 0);
  b.node(2, 0, 0);
  b.node(3, 200, 100);
  b.node(4, 400, 0);
  b.node(5, 200, -100);
  b.way(1, {1, 2});
  b.way(2, {2, 3, 4, 5, 2});
  const RoutingGraph g = makeGraph(b.set);
  const RouteMatcher m(g, kWide);
  const std::vector<Enu> around = {{-300, 0, 0},   {0, 0, 0}, {200, 100, 0}, {400, 0, 0},
                                   {200, -100, 0}, {0, 0, 0}, {-300, 0, 0}};
  for (std::uint64_t seed = 0; seed <= 3; ++seed) {
    const MatchedRoute got = matched(m, seed == 0 ? around : test::jitteredPolyline(around, 3, 20, seed));
    const Route& r = got.route;
    EXPECT_EQ(r.pointIds, (std::vector<std::int64_t>{1, 2, 3, 4, 5, 2, 1}));
    EXPECT_EQ(wayIdsOf(g, r), (std::vector<std::int64_t>{1, 2, 1}));
    ASSERT_EQ(r.edges.size(), 3u);
    EXPECT_EQ(g.nodes[g.edges[r.edges[0]].from].id, 1);
    EXPECT_EQ(g.nodes[g.edges[r.edges[2]].to].id, 1);
    EXPECT_EQ(r.edgeFirstPoint, (std::vector<std::uint32_t>{0, 1, 5}));
    EXPECT_TRUE(got.unmatched.empty());
    // The other way round the loop.
    std::vector<Enu> other = around;
    std::swap(other[2], other[4]);
    EXPECT_EQ(matched(m, other).route.pointIds, (std::vector<std::int64_t>{1, 2, 5, 4, 3, 2, 1}));
  }
}

TEST(RouteMatch, OneWayRoadOnlyInItsDirection) {
  test::RoadSetBuilder b;
  b.way(1, line(b, 1, 0, 0, 1000, 0, 10), /*oneway=*/true);
  const RoutingGraph g = makeGraph(b.set);
  ASSERT_EQ(g.edges.size(), 1u);
  const RouteMatcher m(g, kWide);
  const Route forward = nodeRoute(g, 1, 11);
  expectSameRoute(matched(m, forward.points).route, forward);
  expectSameRoute(matched(m, test::jitteredPolyline(forward.points, 3, 20, 7)).route, forward);
  // Against it: no road to take, so the route is the polyline itself, with a warning.
  std::vector<Enu> backward(forward.points.rbegin(), forward.points.rend());
  auto r = m.match(backward);
  ASSERT_TRUE(r.ok()) << r.errors.joinedErrors();
  ASSERT_EQ(r.value->unmatched.size(), 1u);
  EXPECT_EQ(r.value->route.points.size(), backward.size());
  EXPECT_TRUE(r.value->route.edges.empty());
  for (auto id : r.value->route.pointIds) EXPECT_EQ(id, 0);
  EXPECT_NEAR(r.value->unmatched[0].lengthM, forward.lengthM, 1e-9);
  ASSERT_EQ(r.errors.warnings.size(), 1u);
  EXPECT_TRUE(contains(r.errors.warnings[0], "from 0.00 km to 1.00 km")) << r.errors.warnings[0];
}

namespace {

// Two pieces of one straight line with nothing between 400 and 600 m: dead ends there.
RoadSet gappedRoad() {
  test::RoadSetBuilder b;
  b.way(1, line(b, 1, 0, 0, 400, 0, 4));
  b.way(2, line(b, 11, 600, 0, 1000, 0, 4));
  return b.set;
}

}  // namespace

TEST(RouteMatch, GapOffTheRoadsIsReportedWithItsLength) {
  const RoutingGraph g = makeGraph(gappedRoad(), 0);  // flat: lengths are plain
  const RouteMatcher m(g, kWide);
  const std::vector<Enu> straight = {{0, 0, 0}, {1000, 0, 0}};
  auto r = m.match(straight);
  ASSERT_TRUE(r.ok()) << r.errors.joinedErrors();
  const Route& route = r.value->route;
  EXPECT_EQ(route.pointIds, (std::vector<std::int64_t>{1, 2, 3, 4, 5, 11, 12, 13, 14, 15}));
  EXPECT_EQ(wayIdsOf(g, route), (std::vector<std::int64_t>{1, 2}));
  EXPECT_EQ(route.edgeFirstPoint, (std::vector<std::uint32_t>{0, 5}));
  ASSERT_EQ(r.value->unmatched.size(), 1u);
  const UnmatchedStretch& s = r.value->unmatched[0];
  EXPECT_EQ(s.firstPoint, 4u);
  EXPECT_EQ(s.lastPoint, 5u);
  EXPECT_DOUBLE_EQ(s.fromM, 400);
  EXPECT_DOUBLE_EQ(s.toM, 600);
  EXPECT_DOUBLE_EQ(s.lengthM, 200);
  ASSERT_EQ(r.errors.warnings.size(), 1u);
  EXPECT_EQ(r.errors.warnings[0],
            "route: no baked road within 25 m from 0.40 km to 0.60 km along the route (200 m); the route follows "
            "the given polyline there");

  // The view still works in the gap: its route samples are landmarks there (no tiles needed).
  auto camera = navigationCamera(NavCameraOptions{}, Enu{300, 0, 0}, 0);
  ASSERT_TRUE(camera.ok());
  const SelectedLandmarks sel = selectLandmarks(SelectionOptions{}, *camera.value, Enu{300, 0, 0}, {}, {}, route, 300);
  int inGap = 0;
  for (const auto& l : sel.landmarks)
    inGap += l.source == LandmarkSource::RouteSample && l.onRoute && l.position.e > 400 && l.position.e < 600;
  EXPECT_EQ(inGap, 1);  // at 500 m (samples every 100 m)

  // A detour through (500, 60) with its own height: the gap takes the polyline's point.
  const std::vector<Enu> detour = {{0, 0, 0}, {400, 0, 0}, {500, 60, 12}, {600, 0, 0}, {1000, 0, 0}};
  auto d = m.match(detour);
  ASSERT_TRUE(d.ok());
  ASSERT_EQ(d.value->unmatched.size(), 1u);
  EXPECT_EQ(d.value->route.points[5].e, 500);
  EXPECT_EQ(d.value->route.points[5].u, 12);
  EXPECT_EQ(d.value->route.pointIds[5], 0);
  EXPECT_NEAR(d.value->unmatched[0].lengthM, 2 * std::sqrt(100.0 * 100 + 60 * 60 + 12 * 12), 1e-9);

  // A polyline point within reach of the dead end (17 m) but past it is the gap's, not lost.
  const std::vector<Enu> near = {{0, 0, 0}, {400, 0, 0}, {415, 8, 3}, {500, 60, 12}, {600, 0, 0}, {1000, 0, 0}};
  auto nr = m.match(near);
  ASSERT_TRUE(nr.ok());
  EXPECT_EQ(nr.value->route.points[5].e, 415);
  EXPECT_EQ(nr.value->route.points[6].e, 500);
  EXPECT_EQ(nr.value->route.pointIds[7], 11);

  // Without heights in the polyline, the gap's heights run linearly between the road's ends; a
  // height function wins where it answers, and the gap is resampled every 25 m.
  const RoutingGraph sloped = makeGraph(gappedRoad(), 0.01);
  const RouteMatcher ms(sloped, kWide);
  std::vector<Enu> noHeights = detour;
  for (Enu& p : noHeights) p.u = std::nan("");
  auto lin = ms.match(noHeights);
  ASSERT_TRUE(lin.ok()) << lin.errors.joinedErrors();
  EXPECT_NEAR(lin.value->route.points[5].u, 5.0, 1e-9);  // halfway between 4 m and 6 m
  auto withTerrain = ms.match(noHeights, {}, [](double, double n) { return n > 30 ? 100.0 : std::nan(""); });
  ASSERT_TRUE(withTerrain.ok());
  const Route& t = withTerrain.value->route;
  const UnmatchedStretch& ts = withTerrain.value->unmatched.at(0);
  EXPECT_EQ(ts.lastPoint - ts.firstPoint, 10u);  // 2 x 116.6 m in 25 m steps: 5 pieces each
  for (std::uint32_t k = ts.firstPoint + 1; k < ts.lastPoint; ++k) {
    const double expected = t.points[k].n > 30 ? 100.0 : std::nan("");
    if (std::isfinite(expected)) {
      EXPECT_EQ(t.points[k].u, expected) << k;
    }
    EXPECT_TRUE(std::isfinite(t.points[k].u)) << k;
  }
}

TEST(RouteMatch, CrossingARoadIsNotFollowingIt) {
  // A polyline off the roads that crosses road A at right angles: no match, one stretch.
  test::RoadSetBuilder b;
  b.way(1, line(b, 1, 0, 0, 1000, 0, 10));
  const RoutingGraph g = makeGraph(b.set, 0);
  const RouteMatcher m(g, kWide);
  const std::vector<Enu> across = {{500, -300, 0}, {500, 300, 0}};
  auto r = m.match(across);
  ASSERT_TRUE(r.ok()) << r.errors.joinedErrors();
  EXPECT_TRUE(r.value->route.edges.empty());
  ASSERT_EQ(r.value->unmatched.size(), 1u);
  EXPECT_DOUBLE_EQ(r.value->unmatched[0].lengthM, 600);
  // Crossing at 45 degrees: the road under the 71 m of polyline within reach is 50 m long.
  const std::vector<Enu> diagonal = {{200, -300, 0}, {800, 300, 0}};
  auto dg = m.match(diagonal);
  ASSERT_TRUE(dg.ok()) << dg.errors.joinedErrors();
  EXPECT_TRUE(dg.value->route.edges.empty());
  EXPECT_EQ(dg.value->unmatched.size(), 1u);
  // Leaving the road part-way: matched to 600 m, then the polyline's own way north.
  const std::vector<Enu> leave = {{0, 0, 0}, {600, 0, 0}, {600, 300, 0}};
  auto l = m.match(leave);
  ASSERT_TRUE(l.ok());
  ASSERT_EQ(l.value->unmatched.size(), 1u);
  EXPECT_EQ(l.value->route.pointIds, (std::vector<std::int64_t>{1, 2, 3, 4, 5, 6, 7, 0}));
  EXPECT_DOUBLE_EQ(l.value->unmatched[0].fromM, 600);
  EXPECT_DOUBLE_EQ(l.value->unmatched[0].lengthM, 300);
}

TEST(RouteMatch, Wgs84PolylineThroughTheFrame) {
  const RoutingGraph g = makeGraph(crossing(true));
  const RouteMatcher m(g, kWide);
  const LocalFrame frame(Geodetic{42.5, 1.5, 0});
  const Route expected = nodeRoute(g, 100, 309);
  std::vector<Geodetic> withHeights, without;
  for (const Enu& p : expected.points) {
    withHeights.push_back(frame.toGeodetic(p));
    without.push_back(withHeights.back());
    without.back().heightM = std::nan("");
  }
  for (const auto* pts : {&withHeights, &without}) {
    auto r = m.match(*pts, frame);
    ASSERT_TRUE(r.ok()) << r.errors.joinedErrors();
    expectSameRoute(r.value->route, expected);
  }
}

TEST(RouteMatch, BadInputGivesOneClearError) {
  const RoutingGraph g = makeGraph(straightRoad());
  const RouteMatcher m(g, EnuRect{-100, -100, 1100, 100});
  auto error = [&](std::vector<Enu> p, const MatchOptions& o = {}) {
    auto r = m.match(p, o);
    EXPECT_FALSE(r.ok());
    EXPECT_EQ(r.errors.errors.size(), 1u) << r.errors.joinedErrors();
    return r.errors.joinedErrors();
  };
  EXPECT_EQ(error({}), "route: 0 point(s); a route needs at least two");
  EXPECT_EQ(error({{1, 1, 0}}), "route: 1 point(s); a route needs at least two");
  EXPECT_EQ(error({{1, 1, 0}, {1, 1, 5}}), "route: fewer than two distinct points");
  EXPECT_EQ(error({{1, 1, 0}, {std::nan(""), 1, 0}}), "route: point 1 has a non-finite coordinate");
  EXPECT_EQ(error({{1, 1, 0}, {2, 1, INFINITY}}), "route: point 1 has a non-finite coordinate");
  // Heights beyond 1,000 km (a fuzzed 1e77 m made a route of 1e77 m, whose sample indices
  // overflowed), and heights that zigzag within that bound: 200 points alternating +-900 km
  // over 1 km of road make 180,000 km in 3D.
  EXPECT_EQ(error({{1, 1, 0}, {2, 1, 1e77}}), "route: point 1: height 1e+77 m beyond +-1e+06 m");
  EXPECT_EQ(error({{1, 1, -2e6}, {2, 1, 0}}), "route: point 0: height -2e+06 m beyond +-1e+06 m");
  std::vector<Enu> zigzag;
  for (int k = 0; k < 200; ++k) zigzag.push_back({k * 5.0, 50, k % 2 ? 9e5 : -9e5});
  EXPECT_TRUE(contains(error(zigzag), "m long in 3D (its heights); at most 2000.00 km are accepted"))
      << error(zigzag);
  EXPECT_TRUE(contains(error({{5000, 5000, 0}, {6000, 5000, 0}}), "lies entirely outside the tileset's extent"));
  EXPECT_EQ(error({{0, 0, 0}, {500, 0, 0}, {1500, 0, 0}}),
            "route: 1 of 3 points lie outside the tileset's extent (the first, point 2 (east 1500.0 m, north 0.0 m), "
            "by 400 m); clip the route to the baked area");
  MatchOptions few;
  few.maxPoints = 2;
  EXPECT_EQ(error({{0, 0, 0}, {1, 0, 0}, {2, 0, 0}}, few), "route: 3 points; at most 2 are accepted");
  MatchOptions shortOnly;
  shortOnly.maxLengthM = 100;
  EXPECT_EQ(error({{0, 0, 0}, {500, 0, 0}}, shortOnly), "route: 500 m long; at most 100 m are accepted");
  MatchOptions badTolerance;
  badTolerance.toleranceM = 0;
  EXPECT_EQ(error({{0, 0, 0}, {500, 0, 0}}, badTolerance), "match options: toleranceM must be > 0");
  // WGS84: ranges.
  const LocalFrame frame(Geodetic{42.5, 1.5, 0});
  auto r = m.match(std::vector<Geodetic>{{42.5, 1.5, 0}, {95, 1.5, 0}}, frame);
  EXPECT_EQ(r.errors.joinedErrors(), "route: point 1: latitude 95.000000 outside [-90, 90]");
  r = m.match(std::vector<Geodetic>{{42.5, 1.5, 0}, {42.5, 1.5001, 3e6}}, frame);
  EXPECT_EQ(r.errors.joinedErrors(), "route: point 1: height 3e+06 m beyond +-1e+06 m");
  r = m.match(std::vector<Geodetic>{{42.5, 1.5, 0}, {42.5, 181, 0}}, frame);
  EXPECT_EQ(r.errors.joinedErrors(), "route: point 1: longitude 181.000000 outside [-180, 180]");
  r = m.match(std::vector<Geodetic>{{42.5, 1.5, 0}, {10, 10, 0}}, frame);
  EXPECT_TRUE(contains(r.errors.joinedErrors(), "point 1 (10.000000 N, 10.000000 E)")) << r.errors.joinedErrors();
  // A graph that did not come from the reader, and one without roads.
  const RoutingGraph raw;
  EXPECT_TRUE(contains(RouteMatcher(raw, kWide).match(std::vector<Enu>{{0, 0, 0}, {1, 0, 0}}).errors.joinedErrors(),
                       "no indexes"));
  RoadSet none;
  none.nodes = {{1, 0, 0}};
  const RoutingGraph empty = makeGraph(none);
  EXPECT_EQ(RouteMatcher(empty, kWide).match(std::vector<Enu>{{0, 0, 0}, {1, 0, 0}}).errors.joinedErrors(),
            "route: the routing graph has no roads");
  // Nothing to take heights from: no road near, no heights, no function.
  std::vector<Enu> off = {{0, 80, std::nan("")}, {900, 80, std::nan("")}};
  EXPECT_TRUE(contains(error(off), "route: no heights"));
}

TEST(RouteMatch, SnapToRoadNodeWithALimit) {
  const RoutingGraph g = makeGraph(straightRoad());
  // Nearest road node: node 4 (interior, 300 m), 20 m away; findRoute accepts it.
  auto s = snapToRoadNode(g, Enu{310, 17.3, 0});
  ASSERT_TRUE(s.ok()) << s.errors.joinedErrors();
  EXPECT_EQ(s.value->nodeId, 4);
  EXPECT_NEAR(s.value->distanceM, std::hypot(10, 17.3), 1e-9);
  EXPECT_TRUE(findRoute(g, s.value->nodeId, 11).ok());
  s = snapToRoadNode(g, Enu{300, 600, 0});
  ASSERT_FALSE(s.ok());
  EXPECT_EQ(s.errors.joinedErrors(),
            "snap: the point (east 300.0 m, north 600.0 m) is 600 m from the nearest road node (node 4; the limit "
            "is 500 m)");
  EXPECT_TRUE(snapToRoadNode(g, Enu{300, 600, 0}, SnapOptions{1000}).ok());
  EXPECT_FALSE(snapToRoadNode(g, Enu{std::nan(""), 0, 0}).ok());
  // WGS84: the Africa point of the old silent snapping.
  const LocalFrame frame(Geodetic{42.5, 1.5, 0});
  s = snapToRoadNode(g, frame, Geodetic{10, 10, std::nan("")});
  ASSERT_FALSE(s.ok());
  EXPECT_TRUE(contains(s.errors.joinedErrors(), "snap: 10.000000,10.000000 (lat,lon) is ")) << s.errors.joinedErrors();
  EXPECT_TRUE(contains(s.errors.joinedErrors(), " km from the nearest road node"));
  s = snapToRoadNode(g, frame, frame.toGeodetic(Enu{1000, 3, 0}));
  ASSERT_TRUE(s.ok());
  EXPECT_EQ(s.value->nodeId, 11);
  EXPECT_FALSE(snapToRoadNode(g, frame, Geodetic{91, 0, 0}).ok());
  EXPECT_FALSE(snapToRoadNode(RoutingGraph{}, Enu{}).ok());
}

TEST(RouteMatch, TilesetExtentIsTheUnionOfTheTileBoxes) {
  TilesetInfo t;
  TilesetTile a, b;
  a.box = {100, 50, 10, 100, 0, 0, 0, 50, 0, 0, 0, 20};    // e 0..200, n 0..100
  b.box = {300, 150, 10, 100, 0, 0, 0, -50, 0, 0, 0, 20};  // e 200..400, n 100..200
  t.tiles = {a, b};
  const EnuRect r = tilesetExtent(t);
  EXPECT_EQ(r.minE, 0);
  EXPECT_EQ(r.maxE, 400);
  EXPECT_EQ(r.minN, 0);
  EXPECT_EQ(r.maxN, 200);
}

// --- Andorra (real data) ---

namespace {

std::filesystem::path andorraOut() {
  const char* d = std::getenv("CLEARROUTE_ANDORRA_OUT");
  return d ? std::filesystem::path(d) : std::filesystem::path(CLEARROUTE_TEST_SCRATCH) / "andorra";
}

struct Andorra {
  TilesetInfo tileset;
  RoutingGraph graph;
  std::vector<TileMesh> tiles;
  std::vector<Route> routes;  // routes 1 to 4 of routes.json, through findRoute
};

const Andorra& andorra() {
  static const Andorra a = [] {
    Andorra x;
    auto ts = parseTileset(test::readText(andorraOut() / "tileset.json"));
    if (!ts.ok()) throw std::runtime_error("tileset.json: " + ts.errors.joinedErrors());
    x.tileset = *ts.value;
    auto g = parseRoutingGraph(test::readBytes(andorraOut() / "routing_graph.bin"));
    if (!g.ok()) throw std::runtime_error("routing_graph.bin: " + g.errors.joinedErrors());
    x.graph = *g.value;
    for (const auto& t : x.tileset.tiles) {
      auto tile = decodeTile(test::readBytes(andorraOut() / t.uri));
      if (!tile.ok()) throw std::runtime_error(t.uri + ": " + tile.errors.joinedErrors());
      toLocalFrame(*tile.value, x.tileset.frame, x.tileset.frame);  // the graph's frame
      x.tiles.push_back(std::move(*tile.value));
    }
    const auto routes = nlohmann::json::parse(test::readText(test::sharedDir() / "data/andorra/routes.json"));
    for (const auto& r : routes["routes"]) {
      auto route = findRoute(x.graph, r["start"]["node"].get<std::int64_t>(), r["end"]["node"].get<std::int64_t>());
      if (!route.ok()) throw std::runtime_error("routes.json: " + route.errors.joinedErrors());
      x.routes.push_back(std::move(*route.value));
    }
    return x;
  }();
  return a;
}

std::vector<Geodetic> toWgs84(const LocalFrame& frame, std::span<const Enu> points) {
  std::vector<Geodetic> out;
  for (const Enu& p : points) out.push_back(frame.toGeodetic(p));
  return out;
}

void writeGeoJson(const std::filesystem::path& path, std::span<const Geodetic> points) {
  std::ofstream out(path);
  out << "{\"type\": \"Feature\", \"properties\": {\"name\": \"route\"}, \"geometry\": {\"type\": \"LineString\", "
         "\"coordinates\": [";
  char buf[96];
  for (std::size_t k = 0; k < points.size(); ++k) {
    std::snprintf(buf, sizeof buf, "%s[%.7f, %.7f, %.2f]", k ? ", " : "", points[k].lonDeg, points[k].latDeg,
                  points[k].heightM);
    out << buf;
  }
  out << "]}}\n";
}

void writeGpx(const std::filesystem::path& path, std::span<const Geodetic> points) {
  std::ofstream out(path);
  out << "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n<gpx version=\"1.1\" creator=\"clearroute test\" "
         "xmlns=\"http://www.topografix.com/GPX/1/1\">\n <trk><name>route</name><trkseg>\n";
  char buf[128];
  for (const Geodetic& p : points) {
    std::snprintf(buf, sizeof buf, "  <trkpt lat=\"%.7f\" lon=\"%.7f\"><ele>%.2f</ele></trkpt>\n", p.latDeg, p.lonDeg,
                  p.heightM);
    out << buf;
  }
  out << " </trkseg></trk>\n</gpx>\n";
}

std::vector<std::tuple<int, std::uint64_t, bool>> landmarkKeys(const SelectedLandmarks& s, bool roadsOnly) {
  std::vector<std::tuple<int, std::uint64_t, bool>> keys;
  for (const auto& l : s.landmarks)
    if (!roadsOnly || l.source == LandmarkSource::Road) keys.emplace_back(static_cast<int>(l.source), l.id, l.onRoute);
  return keys;
}

}  // namespace

TEST(AndorraRouteMatch, Routes1To4MatchBackExactly) {
  CLEARROUTE_REQUIRE_DATA(test::sharedDir() / "data/andorra/routes.json");
  const Andorra& a = andorra();
  const auto t0 = std::chrono::steady_clock::now();
  const RouteMatcher m(a.graph, tilesetExtent(a.tileset));
  const double indexMs = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  const LocalFrame& frame = a.tileset.frame;
  for (std::size_t k = 0; k < a.routes.size(); ++k) {
    SCOPED_TRACE("route " + std::to_string(k + 1));
    const Route& expected = a.routes[k];
    // ENU, exactly the route's points.
    auto enu = m.match(expected.points);
    ASSERT_TRUE(enu.ok()) << enu.errors.joinedErrors();
    expectSameRoute(enu.value->route, expected);
    EXPECT_TRUE(enu.errors.warnings.empty());
    // WGS84 as a GeoJSON file would carry them, with and without heights.
    const std::vector<Geodetic> wgs = toWgs84(frame, expected.points);
    const auto t1 = std::chrono::steady_clock::now();
    auto geo = m.match(wgs, frame);
    const double matchMs = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t1).count();
    ASSERT_TRUE(geo.ok()) << geo.errors.joinedErrors();
    expectSameRoute(geo.value->route, expected);
    std::vector<Geodetic> flat = wgs;
    for (Geodetic& p : flat) p.heightM = std::nan("");
    auto noHeights = m.match(flat, frame);
    ASSERT_TRUE(noHeights.ok());
    expectSameRoute(noHeights.value->route, expected);
    // A head unit's polyline: simplified to 5 m, resampled every 25 m, 3 m of noise (ends kept).
    const std::vector<Enu> simple = test::simplifiedPolyline(expected.points, 5);
    for (std::uint64_t seed = 1; seed <= 3; ++seed) {
      const std::vector<Enu> noisy = test::jitteredPolyline(simple, 3, 25, seed);
      auto n = m.match(toWgs84(frame, noisy), frame);
      ASSERT_TRUE(n.ok()) << n.errors.joinedErrors();
      expectSameRoute(n.value->route, expected);
      EXPECT_TRUE(n.errors.warnings.empty()) << n.errors.warnings.front();
    }
    std::printf(
        "[andorra] route %zu: %zu points, %.2f km; %zu points simplified; WGS84 match %.1f ms (index %.1f ms)\n", k + 1,
        expected.points.size(), expected.lengthM / 1000, simple.size(), matchMs, indexMs);
  }
}

TEST(AndorraRouteMatch, GeoJsonAndGpxFilesGiveTheSameRoute) {
  CLEARROUTE_REQUIRE_DATA(test::sharedDir() / "data/andorra/routes.json");
  const Andorra& a = andorra();
  const RouteMatcher m(a.graph, tilesetExtent(a.tileset));
  const auto dir = test::scratchDir("route_match_files");
  for (std::size_t k = 0; k < a.routes.size(); ++k) {
    SCOPED_TRACE("route " + std::to_string(k + 1));
    const std::vector<Geodetic> wgs = toWgs84(a.tileset.frame, a.routes[k].points);
    const auto geojson = dir / ("route" + std::to_string(k + 1) + ".geojson");
    const auto gpx = dir / ("route" + std::to_string(k + 1) + ".gpx");
    writeGeoJson(geojson, wgs);
    writeGpx(gpx, wgs);
    for (const auto& file : {geojson, gpx}) {
      auto points = readRouteFile(file);
      ASSERT_TRUE(points.ok()) << points.errors.joinedErrors();
      ASSERT_EQ(points.value->size(), wgs.size());
      auto r = m.match(*points.value, a.tileset.frame);
      ASSERT_TRUE(r.ok()) << r.errors.joinedErrors();
      expectSameRoute(r.value->route, a.routes[k]);
    }
  }
}

TEST(AndorraRouteMatch, Route1LandmarksEqualTheNodeRoutes) {
  CLEARROUTE_REQUIRE_DATA(test::sharedDir() / "data/andorra/routes.json");
  const Andorra& a = andorra();
  const RouteMatcher m(a.graph, tilesetExtent(a.tileset));
  const Route& nodes = a.routes[0];
  const auto dir = test::scratchDir("route_match_landmarks");
  writeGeoJson(dir / "route1.geojson", toWgs84(a.tileset.frame, nodes.points));
  auto file = readRouteFile(dir / "route1.geojson");
  ASSERT_TRUE(file.ok());
  auto fromFile = m.match(*file.value, a.tileset.frame);
  ASSERT_TRUE(fromFile.ok());
  // A route that leaves the graph's points near the car: ends projected part-way along a segment.
  std::vector<Enu> cut(nodes.points.begin() + 3, nodes.points.end() - 3);
  cut.front().e += 0.5 * (nodes.points[2].e - cut.front().e);
  cut.front().n += 0.5 * (nodes.points[2].n - cut.front().n);
  auto partial = m.match(cut);
  ASSERT_TRUE(partial.ok());
  std::vector<const TileMesh*> tiles;
  for (const TileMesh& t : a.tiles) tiles.push_back(&t);
  const SelectionOptions options;
  int compared = 0, cutCompared = 0;
  for (const double km : {6.0, 9.0, 12.0, 15.0}) {
    const double s = km * 1000;
    auto camera = navigationCameraOnRoute(NavCameraOptions{}, nodes, s);
    ASSERT_TRUE(camera.ok());
    const Enu car = pointAtDistance(nodes, s);
    const SelectedLandmarks expected =
        selectLandmarks(options, *camera.value, car, tiles, a.tileset.viewDirections, nodes, s);
    const SelectedLandmarks got =
        selectLandmarks(options, *camera.value, car, tiles, a.tileset.viewDirections, fromFile.value->route, s);
    EXPECT_EQ(landmarkKeys(got, false), landmarkKeys(expected, false)) << km << " km";
    EXPECT_EQ(got.edges, expected.edges) << km << " km";
    // The cut route starts later: the same car point lies at another distance along it, and its
    // route samples sit elsewhere; where the points it lacks are beyond the deformation area, its
    // road landmarks are the node route's.
    const Route& pr = partial.value->route;
    std::size_t same = 0;  // where the cut route passes the node route's point 10
    while (same < pr.points.size() &&
           (pr.points[same].e != nodes.points[10].e || pr.points[same].n != nodes.points[10].n))
      ++same;
    ASSERT_LT(same, pr.points.size());
    const double offset = nodes.distanceM[10] - pr.distanceM[same];
    bool lackedOutside = true;
    for (std::size_t k = 0; k < nodes.points.size(); ++k)
      if (k < 3 || k + 3 >= nodes.points.size())
        lackedOutside &= std::hypot(nodes.points[k].e - car.e, nodes.points[k].n - car.n) > options.region.radiusM;
    if (lackedOutside) {
      const SelectedLandmarks cutSel =
          selectLandmarks(options, *camera.value, car, tiles, a.tileset.viewDirections, pr, s - offset);
      EXPECT_EQ(landmarkKeys(cutSel, true), landmarkKeys(expected, true)) << km << " km";
      ++cutCompared;
    }
    int onRoute = 0;
    for (const auto& l : expected.landmarks) onRoute += l.source == LandmarkSource::Road && l.onRoute;
    EXPECT_GT(onRoute, 0) << km << " km";
    compared += static_cast<int>(expected.landmarks.size());
  }
  EXPECT_GE(cutCompared, 2);
  std::printf("[andorra] route 1: %d landmarks compared at 4 frames (%d for the cut route)\n", compared, cutCompared);
}

TEST(AndorraRouteMatch, PointsFarFromTheRoadsAreErrors) {
  CLEARROUTE_REQUIRE_DATA(test::sharedDir() / "data/andorra/routes.json");
  const Andorra& a = andorra();
  const RouteMatcher m(a.graph, tilesetExtent(a.tileset));
  const LocalFrame& frame = a.tileset.frame;
  // --from 10,10 (in Africa): an error, not a 31 km drive from the nearest node in Andorra.
  auto s = snapToRoadNode(a.graph, frame, Geodetic{10, 10, std::nan("")});
  ASSERT_FALSE(s.ok());
  EXPECT_TRUE(contains(s.errors.joinedErrors(), "km from the nearest road node")) << s.errors.joinedErrors();
  // Route 1's start as routes.json gives it snaps to its node.
  s = snapToRoadNode(a.graph, frame, Geodetic{42.5339922, 1.5859666, std::nan("")});
  ASSERT_TRUE(s.ok()) << s.errors.joinedErrors();
  EXPECT_EQ(s.value->nodeId, 51363250);
  EXPECT_LT(s.value->distanceM, 5.0);
  // A route in Africa is outside the tileset.
  auto r = m.match(std::vector<Geodetic>{{10, 10, 0}, {10.01, 10.01, 0}}, frame);
  ASSERT_FALSE(r.ok());
  EXPECT_TRUE(contains(r.errors.joinedErrors(), "lies entirely outside the tileset's extent"))
      << r.errors.joinedErrors();
}
