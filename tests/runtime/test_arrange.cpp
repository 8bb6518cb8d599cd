// The landmark arrangement (arrange_landmarks.h, Takahashi et al. 2006, Sec. 5) on configurations with
// answers computed by hand, the public fold-over and side counters on hand-made shapes, crossing
// roads, duplicates, a seeded random stress and bad input. Screen pixels, y down.
#include "deform/arrange_landmarks.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <random>
#include <vector>

using namespace clearroute;
using namespace clearroute::detail;  // the deformation's private steps (runtime/src/deform/)

namespace {

ArrangeLandmark road(double qx, double qy, double px, double py) {
  return {{px, py}, {qx, qy}, LandmarkKind::Road};
}
ArrangeLandmark terrain(double qx, double qy, double px, double py) {
  return {{px, py}, {qx, qy}, LandmarkKind::Terrain};
}

std::vector<ScreenXY> qOf(const std::vector<ArrangeLandmark>& ls) {
  std::vector<ScreenXY> q;
  for (const auto& l : ls) q.push_back(l.q);
  return q;
}

ArrangeOptions exactOptions() {  // converge to machine precision for the known answers
  ArrangeOptions o;
  o.tolerancePx = 1e-12;
  o.maxRoadIterations = 2000;
  o.maxTerrainIterations = 2000;
  return o;
}

// With ka = kc = 0 only the pull towards p acts: every landmark reaches t = 1, r = p, in both steps.
TEST(Arrange, KbOnlyReachesPerspectivePosition) {
  for (const LandmarkKind kind : {LandmarkKind::Road, LandmarkKind::Terrain}) {
    std::vector<ArrangeLandmark> ls = {{{12, 8}, {10, 10}, kind}, {{95, 20}, {100, 10}, kind}, {{40, 70}, {50, 90}, kind}};
    ArrangeOptions o = exactOptions();
    o.ka = 0;
    o.kc = 0;
    const auto res = arrangeLandmarks(ls, {}, o);
    ASSERT_TRUE(res.ok()) << res.errors.joinedErrors();
    ASSERT_EQ(res.value->triangles.size(), 1u);
    for (std::size_t i = 0; i < ls.size(); ++i) {
      EXPECT_NEAR(res.value->t[i], 1.0, 1e-12);
      EXPECT_NEAR(res.value->r[i].x, ls[i].p.x, 1e-9);
      EXPECT_NEAR(res.value->r[i].y, ls[i].p.y, 1e-9);
    }
    EXPECT_EQ(res.value->fallbacks, 0u);
  }
}

// A (0,0) and B (10,0) are degenerate road landmarks (p = q) joined by a road edge; terrain T has
// q = (5,5) and moves on x = 5. Only kc acts: it pulls T towards the neighbours' mean (5,0).
TEST(Arrange, ClampsAtBothEndsOfTheRange) {
  ArrangeOptions o = exactOptions();
  o.ka = 0;
  o.kb = 0;
  // p below q (d = (0, 1)): the pull up to y = 0 means t -> -5, clamped at -delta = -0.2.
  {
    std::vector<ArrangeLandmark> ls = {road(0, 0, 0, 0), road(10, 0, 10, 0), terrain(5, 5, 5, 6)};
    const auto res = arrangeLandmarks(ls, std::vector<RoadEdge>{{0, 1}}, o);
    ASSERT_TRUE(res.ok()) << res.errors.joinedErrors();
    EXPECT_DOUBLE_EQ(res.value->t[2], -kArrangeDelta);
    EXPECT_NEAR(res.value->r[2].y, 4.8, 1e-12);
    EXPECT_EQ(res.value->t[0], 0.0);  // degenerate: t irrelevant, reported 0, r = p = q
  }
  // p above q (d = (0, -1)): t -> 5, clamped at 1 + delta.
  {
    std::vector<ArrangeLandmark> ls = {road(0, 0, 0, 0), road(10, 0, 10, 0), terrain(5, 5, 5, 4)};
    const auto res = arrangeLandmarks(ls, std::vector<RoadEdge>{{0, 1}}, o);
    ASSERT_TRUE(res.ok());
    EXPECT_DOUBLE_EQ(res.value->t[2], 1 + kArrangeDelta);
  }
  // kb and kc together: along y, 0.5 (4 - y) + 0.1 (0 - y) = 0 gives y = 10/3, t = 5/3 -> 1.2.
  {
    ArrangeOptions o2 = exactOptions();
    o2.ka = 0;
    std::vector<ArrangeLandmark> ls = {road(0, 0, 0, 0), road(10, 0, 10, 0), terrain(5, 5, 5, 4)};
    const auto res = arrangeLandmarks(ls, std::vector<RoadEdge>{{0, 1}}, o2);
    ASSERT_TRUE(res.ok());
    EXPECT_DOUBLE_EQ(res.value->t[2], 1 + kArrangeDelta);
  }
}

// ka active, by hand. A at (0,0) is fixed (p = q); T has q = (10,0), p = (30,0); they are the CDT's
// one edge (rest length 10). At r_T = (x,0), with the restoring sign the force along x is
//   -ka (x - 10) + kb (30 - x) + kc (0 - x) = 16 - 0.7 x   ->   x = 16 / 0.7,  t = (x - 10) / 20.
// (The paper's literal sign would give 0.1 (x - 10) + 15 - 0.6 x = 0, x = 28, t = 0.9.)
TEST(Arrange, SpringEquilibriumByHand) {
  std::vector<ArrangeLandmark> ls = {road(0, 0, 0, 0), terrain(10, 0, 30, 0)};
  const auto res = arrangeLandmarks(ls, {}, exactOptions());
  ASSERT_TRUE(res.ok()) << res.errors.joinedErrors();
  EXPECT_EQ(res.value->neighbourPairs, 1u);
  EXPECT_NEAR(res.value->r[1].x, 16 / 0.7, 1e-9);
  EXPECT_NEAR(res.value->t[1], (16 / 0.7 - 10) / 20, 1e-10);
  EXPECT_NEAR(res.value->r[1].y, 0, 1e-12);
}

// The same in 2D: A (0,0), B (10,0) fixed, T from q = (5,5) towards p = (5,15), default constants.
// On x = 5 the springs to A and B have length s = sqrt(25 + y^2), rest sqrt(50); the y balance
//   -2 ka y (1 - sqrt(50)/s) + kb (15 - y) + kc (0 - y) = 0
// is solved here by bisection, independently of the library.
TEST(Arrange, SpringEquilibriumInTwoDimensions) {
  std::vector<ArrangeLandmark> ls = {road(0, 0, 0, 0), road(10, 0, 10, 0), terrain(5, 5, 5, 15)};
  const auto res = arrangeLandmarks(ls, std::vector<RoadEdge>{{0, 1}}, exactOptions());
  ASSERT_TRUE(res.ok());
  auto balance = [](double y) {
    const double s = std::sqrt(25 + y * y);
    return -2 * kArrangeKa * y * (1 - std::sqrt(50.0) / s) + kArrangeKb * (15 - y) - kArrangeKc * y;
  };
  double lo = 5, hi = 15;  // balance(5) > 0 > balance(15)
  for (int k = 0; k < 200; ++k) ((balance(0.5 * (lo + hi)) > 0) ? lo : hi) = 0.5 * (lo + hi);
  EXPECT_NEAR(res.value->r[2].y, lo, 1e-7);
  EXPECT_NEAR(res.value->r[2].x, 5, 1e-12);
  EXPECT_NEAR(res.value->t[2], (lo - 5) / 10, 1e-8);
}

// Terrain T's p lies across the road edge A-B from its q: y = 10 - 40 t crosses the road at t = 0.25.
// The free relaxation takes it across; the repair samples t back to its side (the valid sample
// nearest the relaxed t is 0.2) and the checked relaxation may approach the road but never reach it.
TEST(Arrange, TerrainLandmarkIsKeptOnItsSideOfTheRoad) {
  std::vector<ArrangeLandmark> ls = {road(0, 0, 0, 0), road(100, 0, 100, 0), terrain(50, 10, 50, -30)};
  const std::vector<RoadEdge> edges = {{0, 1}};
  const auto res = arrangeLandmarks(ls, edges);
  ASSERT_TRUE(res.ok());
  const ArrangeResult& a = *res.value;
  ASSERT_EQ(a.sideChecks.size(), 1u);
  EXPECT_EQ(a.sideChecks[0].landmark, 2u);
  EXPECT_EQ(a.restoredBySampling, 1u);
  EXPECT_GE(a.t[2], 0.2);
  EXPECT_LT(a.t[2], 0.25);
  EXPECT_GT(a.r[2].y, 0);
  EXPECT_EQ(a.sideViolations, 0u);
  EXPECT_EQ(countSideViolations(qOf(ls), a.r, edges, a.sideChecks), 0u);
  // The perspective positions themselves would be a violation.
  const std::vector<ScreenXY> atP = {ls[0].p, ls[1].p, ls[2].p};
  EXPECT_EQ(countSideViolations(qOf(ls), atP, edges, a.sideChecks), 1u);
}

// Step one moves the road up past terrain T (still at q, y = -10); step two then relaxes T along
// y = -10 - 30 t with the road fixed, and T ends up above the road again, as in q.
TEST(Arrange, TerrainFollowsTheRoadInStepTwo) {
  std::vector<ArrangeLandmark> ls = {road(0, 0, 0, -20), road(100, 0, 100, -20), terrain(50, -10, 50, -40)};
  const std::vector<RoadEdge> edges = {{0, 1}};
  const auto res = arrangeLandmarks(ls, edges);
  ASSERT_TRUE(res.ok());
  const ArrangeResult& a = *res.value;
  EXPECT_LT(a.r[0].y, -10);  // the road did pass T's q
  EXPECT_EQ(a.heldBack, 0u);
  const double roadY = 0.5 * (a.r[0].y + a.r[1].y);  // the road's y at x = 50 (A and B are symmetric)
  EXPECT_LT(a.r[2].y, roadY);
  EXPECT_EQ(a.sideViolations, 0u);
  EXPECT_EQ(a.foldOvers, 0u);
}

// The road moves up (to about y = -45) past a terrain landmark whose line (y = -10 - 20 t, at most
// -34) cannot follow: no sample is valid, so all three are pulled back to q and move from there
// towards their relaxed positions only as far as T stays above the road.
TEST(Arrange, RoadIsHeldBackWhenNoSampleIsValid) {
  std::vector<ArrangeLandmark> ls = {road(0, 0, 0, -50), road(100, 0, 100, -50), terrain(50, -10, 50, -30)};
  const std::vector<RoadEdge> edges = {{0, 1}};
  const auto res = arrangeLandmarks(ls, edges);
  ASSERT_TRUE(res.ok());
  const ArrangeResult& a = *res.value;
  EXPECT_EQ(a.restoredBySampling, 0u);
  EXPECT_GE(a.heldBack, 1u);
  EXPECT_LT(a.r[2].y, 0.5 * (a.r[0].y + a.r[1].y));  // T above the road at x = 50, as in q
  // T's y >= -34 and the road's y at x = 50 is -25 (t_A + t_B): the road stops short of its relaxed
  // t (about 0.9 each) with t_A + t_B < 34 / 25.
  EXPECT_LT(a.t[0] + a.t[1], 34.0 / 25.0);
  EXPECT_GT(a.t[2], 0);
  EXPECT_EQ(a.sideViolations, 0u);
  EXPECT_EQ(a.foldOvers, 0u);
}

TEST(Arrange, CountSideViolationsOnHandMadeConfigurations) {
  const std::vector<ScreenXY> q = {{0, 0}, {10, 0}, {5, 1}, {5, -1}, {5, 0}};
  const std::vector<RoadEdge> edges = {{0, 1}};
  const std::vector<SideCheck> checks = {{2, 0}, {3, 0}, {4, 0}, {7, 0}, {2, 3}};  // the last two out of range
  EXPECT_EQ(countSideViolations(q, q, edges, checks), 0u);
  std::vector<ScreenXY> r = q;
  r[2] = {5, -0.5};  // crossed
  EXPECT_EQ(countSideViolations(q, r, edges, checks), 1u);
  r[3] = {50, 0};  // onto the line (beyond the segment: the line counts)
  EXPECT_EQ(countSideViolations(q, r, edges, checks), 2u);
  r[4] = {5, 30};  // on the line in q: never tested
  EXPECT_EQ(countSideViolations(q, r, edges, checks), 2u);
  std::vector<ScreenXY> moved = q;  // moving the road instead of the landmark counts the same
  moved[0] = {0, 2};
  moved[1] = {10, 2};
  EXPECT_EQ(countSideViolations(q, moved, edges, checks), 1u);
}

TEST(Arrange, CountFoldOversOnHandMadeTriangles) {
  const std::vector<ScreenXY> q = {{0, 0}, {10, 0}, {0, 10}, {10, 10}};
  const std::vector<ArrangeTriangle> tris = {{0, 1, 2}, {1, 3, 2}, {0, 1, 9}};
  EXPECT_EQ(countFoldOvers(q, q, tris), 0u);
  std::vector<ScreenXY> r = q;
  r[3] = {-5, -5};  // flips (1, 3, 2) only
  EXPECT_EQ(countFoldOvers(q, r, tris), 1u);
  r[0] = {5, 5};  // 0 on the segment 1-2: (0, 1, 2) degenerate
  EXPECT_EQ(countFoldOvers(q, r, tris), 2u);
  // A sliver that stays positive by 1e-300 in area is not a fold-over (exact predicates).
  const std::vector<ScreenXY> sq = {{0, 0}, {1, 0}, {0.5, 1}};
  const std::vector<ScreenXY> sr = {{0, 0}, {1, 0}, {0.5, 1e-300}};
  EXPECT_EQ(countFoldOvers(sq, sr, std::vector<ArrangeTriangle>{{0, 1, 2}}), 0u);
}

// Two road edges crossing as an X: the CDT inserts one Steiner vertex; the arrangement is valid.
TEST(Arrange, CrossingRoadsGiveAValidArrangement) {
  std::vector<ArrangeLandmark> ls = {road(0, 0, 5, -20), road(100, 100, 110, 60), road(0, 100, -5, 70),
                                     road(100, 0, 95, -30), terrain(50, 20, 50, -10), terrain(50, 80, 60, 30),
                                     terrain(20, 50, 10, 20), terrain(80, 50, 85, 10), terrain(-30, 50, -40, 0),
                                     terrain(130, 50, 140, 0)};
  const std::vector<RoadEdge> edges = {{0, 1}, {2, 3}};
  const auto res = arrangeLandmarks(ls, edges);
  ASSERT_TRUE(res.ok()) << res.errors.joinedErrors();
  const ArrangeResult& a = *res.value;
  EXPECT_EQ(a.steinerVertices, 1u);
  EXPECT_EQ(a.foldOvers, 0u);
  EXPECT_EQ(a.sideViolations, 0u);
  EXPECT_EQ(countFoldOvers(qOf(ls), a.r, a.triangles), 0u);
  EXPECT_EQ(countSideViolations(qOf(ls), a.r, edges, a.sideChecks), 0u);
  // The four terrain landmarks inside the X touch the Steiner vertex: each is tested against both roads.
  for (std::uint32_t i = 4; i < 8; ++i) {
    int count = 0;
    for (const SideCheck& c : a.sideChecks) count += c.landmark == i ? 1 : 0;
    EXPECT_EQ(count, 2) << "terrain landmark " << i;
  }
  for (const ArrangeTriangle& tri : a.triangles) {
    for (const std::uint32_t i : tri) EXPECT_LT(i, ls.size());
  }
}

// A warm start from the previous result: the same equilibrium, fewer sweeps.
TEST(Arrange, WarmStartReachesTheSameEquilibrium) {
  std::vector<ArrangeLandmark> ls = {road(0, 0, 0, 0), road(10, 0, 10, 0), terrain(5, 5, 5, 15)};
  const std::vector<RoadEdge> edges = {{0, 1}};
  const auto cold = arrangeLandmarks(ls, edges, exactOptions());
  ASSERT_TRUE(cold.ok());
  const auto warm = arrangeLandmarks(ls, edges, exactOptions(), cold.value->t);
  ASSERT_TRUE(warm.ok());
  EXPECT_NEAR(warm.value->t[2], cold.value->t[2], 1e-10);
  EXPECT_LT(warm.value->terrainIterations, cold.value->terrainIterations);
}

// Two landmarks at the same q share a vertex and a t.
TEST(Arrange, DuplicatePositionsAreMerged) {
  std::vector<ArrangeLandmark> ls = {road(0, 0, 0, -5), road(50, 0, 50, -5), terrain(25, 30, 25, 10),
                                     terrain(25, 30, 26, 10), terrain(25, -30, 25, -40)};
  const auto res = arrangeLandmarks(ls, std::vector<RoadEdge>{{0, 1}});
  ASSERT_TRUE(res.ok());
  EXPECT_EQ(res.value->mergedDuplicates, 1u);
  EXPECT_EQ(res.value->t[2], res.value->t[3]);
  EXPECT_EQ(res.value->foldOvers, 0u);
  EXPECT_EQ(res.value->sideViolations, 0u);
  EXPECT_FALSE(res.errors.warnings.empty());
}

// Degenerate layouts: everything on one pixel, everything on one line (a 1D triangulation).
TEST(Arrange, DegenerateLayouts) {
  {
    std::vector<ArrangeLandmark> ls = {road(5, 5, 5, 0), road(5, 5, 9, 1), terrain(5, 5, 0, 0), terrain(5, 5, 5, 5)};
    const auto res = arrangeLandmarks(ls, std::vector<RoadEdge>{{0, 1}});
    ASSERT_TRUE(res.ok()) << res.errors.joinedErrors();
    EXPECT_EQ(res.value->mergedDuplicates, 3u);
    EXPECT_TRUE(res.value->triangles.empty());
    EXPECT_EQ(res.value->neighbourPairs, 0u);
  }
  {
    std::vector<ArrangeLandmark> ls = {road(0, 0, 0, -10), road(10, 10, 10, 0), terrain(20, 20, 25, 5),
                                       road(30, 30, 30, 20), terrain(40, 40, 40, 35)};
    const auto res = arrangeLandmarks(ls, std::vector<RoadEdge>{{0, 1}, {1, 3}});
    ASSERT_TRUE(res.ok()) << res.errors.joinedErrors();
    EXPECT_TRUE(res.value->triangles.empty());
    EXPECT_EQ(res.value->neighbourPairs, 5u);  // the 4 CDT edges along the line and the road edge 1-3
    EXPECT_EQ(res.value->foldOvers + res.value->sideViolations, 0u);
  }
}

// Seeded random frames, some adversarial (p far from q in random directions, crossing roads,
// duplicates): every result is valid and every t in range.
TEST(Arrange, RandomStressIsAlwaysValid) {
  std::mt19937 rng(20061204);
  std::uniform_real_distribution<double> ux(0, 640), uy(0, 480), unit(0, 1);
  std::size_t restored = 0, fellBack = 0, steiner = 0;
  for (int frame = 0; frame < 300; ++frame) {
    const int n = 3 + static_cast<int>(unit(rng) * 120);
    const double spread = frame % 3 == 0 ? 300 : 60;
    std::vector<ArrangeLandmark> ls;
    std::vector<std::uint32_t> roads;
    for (int i = 0; i < n; ++i) {
      ArrangeLandmark l;
      l.q = {ux(rng), uy(rng)};
      if (i > 0 && unit(rng) < 0.05) l.q = ls[static_cast<std::size_t>(unit(rng) * i)].q;  // duplicate
      l.q = {std::round(l.q.x * 4) / 4, std::round(l.q.y * 4) / 4};  // collinear triples happen
      l.p = {l.q.x + spread * (unit(rng) - 0.5), l.q.y - spread * unit(rng)};
      if (unit(rng) < 0.05) l.p = l.q;
      l.kind = unit(rng) < 0.3 ? LandmarkKind::Road : LandmarkKind::Terrain;
      if (l.kind == LandmarkKind::Road) roads.push_back(static_cast<std::uint32_t>(i));
      ls.push_back(l);
    }
    std::vector<RoadEdge> edges;
    for (std::size_t k = 1; k < roads.size(); ++k) {
      edges.push_back({roads[k - 1], roads[k]});  // a random polyline: crosses itself
      if (unit(rng) < 0.1) edges.push_back({roads[k], roads[static_cast<std::size_t>(unit(rng) * static_cast<double>(k))]});
    }
    std::vector<double> warm;  // every other frame starts from random t (clamped to the range)
    if (frame % 2 == 1) {
      for (int i = 0; i < n; ++i) warm.push_back(-1 + 3 * unit(rng));
    }
    const auto res = arrangeLandmarks(ls, edges, {}, warm);
    ASSERT_TRUE(res.ok()) << "frame " << frame << ": " << res.errors.joinedErrors();
    const ArrangeResult& a = *res.value;
    ASSERT_EQ(a.r.size(), ls.size());
    EXPECT_EQ(a.foldOvers, 0u) << "frame " << frame;
    EXPECT_EQ(a.sideViolations, 0u) << "frame " << frame;
    EXPECT_EQ(countFoldOvers(qOf(ls), a.r, a.triangles), 0u) << "frame " << frame;
    EXPECT_EQ(countSideViolations(qOf(ls), a.r, edges, a.sideChecks), 0u) << "frame " << frame;
    for (std::size_t i = 0; i < ls.size(); ++i) {
      EXPECT_GE(a.t[i], -kArrangeDelta);
      EXPECT_LE(a.t[i], 1 + kArrangeDelta);
      EXPECT_NEAR(a.r[i].x, ls[i].q.x + a.t[i] * (ls[i].p.x - ls[i].q.x), 1e-9);
      EXPECT_NEAR(a.r[i].y, ls[i].q.y + a.t[i] * (ls[i].p.y - ls[i].q.y), 1e-9);
    }
    restored += a.restoredBySampling;
    fellBack += a.fallbacks;
    steiner += a.steinerVertices;
  }
  // The stress reaches the sampling, the fallback and the Steiner paths.
  EXPECT_GT(restored, 0u);
  EXPECT_GT(fellBack, 0u);
  EXPECT_GT(steiner, 0u);
}

TEST(Arrange, BadInputGivesErrors) {
  const std::vector<ArrangeLandmark> good = {road(0, 0, 0, -5), road(50, 0, 50, -5), terrain(25, 30, 25, 10)};
  {
    auto ls = good;
    ls[2].p.x = std::nan("");
    const auto res = arrangeLandmarks(ls, {});
    EXPECT_FALSE(res.ok());
    EXPECT_TRUE(res.errors.hasErrors());
  }
  {
    auto ls = good;
    ls[1].q.y = INFINITY;
    EXPECT_FALSE(arrangeLandmarks(ls, {}).ok());
  }
  EXPECT_FALSE(arrangeLandmarks(good, std::vector<RoadEdge>{{0, 3}}).ok());  // index out of range
  EXPECT_FALSE(arrangeLandmarks(good, std::vector<RoadEdge>{{0, 2}}).ok());  // names a terrain landmark
  ArrangeOptions o;
  o.sideSamples = 1;
  EXPECT_FALSE(arrangeLandmarks(good, {}, o).ok());
  o = {};
  o.stepScale = 2;
  EXPECT_FALSE(arrangeLandmarks(good, {}, o).ok());
  o = {};
  o.delta = -0.1;
  EXPECT_FALSE(arrangeLandmarks(good, {}, o).ok());
  EXPECT_FALSE(arrangeLandmarks(good, {}, {}, std::vector<double>{0, 0}).ok());  // initialT of the wrong size
  EXPECT_FALSE(arrangeLandmarks(good, {}, {}, std::vector<double>{0, NAN, 0}).ok());
  // A zero-length road edge is skipped with a warning; no landmarks at all is a valid empty frame.
  const auto selfLoop = arrangeLandmarks(good, std::vector<RoadEdge>{{1, 1}});
  ASSERT_TRUE(selfLoop.ok());
  EXPECT_FALSE(selfLoop.errors.warnings.empty());
  const auto empty = arrangeLandmarks({}, {});
  ASSERT_TRUE(empty.ok());
  EXPECT_TRUE(empty.value->r.empty());
}

}  // namespace
