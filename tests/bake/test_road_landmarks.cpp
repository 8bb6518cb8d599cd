// Road curvature landmarks (Takahashi et al. 2006, Sec. 4.3) on analytic roads built from straights
// and circular arcs: constant curvature has no extremum, an S-curve one inflection at its join, a
// hairpin one extremum at its apex, also under digitising noise and uneven vertex spacing; and the
// route-level hairpin count.
#include "extract_road_landmarks.h"

#include <gtest/gtest.h>

#include "test_random.h"

#include <array>
#include <cmath>
#include <cstdint>
#include <numbers>
#include <vector>

using namespace clearroute::bake;

namespace {

using Point = std::array<double, 2>;
constexpr double kPi = std::numbers::pi;

/// Builds a road like a turtle: straights and circular arcs with vertices at most `spacing` apart,
/// exactly on the analytic curve. Starts at (0, 0) heading +x; `length` is the exact arc length.
struct Road {
  std::vector<Point> pts{{0, 0}};
  double heading = 0, length = 0, spacing;
  explicit Road(double vertexSpacing) : spacing(vertexSpacing) {}
  Road& straight(double len) {
    const Point p = pts.back();
    const int n = std::max(1, static_cast<int>(std::ceil(len / spacing - 1e-9)));
    for (int i = 1; i <= n; ++i) {
      const double t = len * i / n;
      pts.push_back({p[0] + t * std::cos(heading), p[1] + t * std::sin(heading)});
    }
    length += len;
    return *this;
  }
  /// `angle` > 0 turns left (counter-clockwise).
  Road& arc(double radius, double angle) {
    const Point p = pts.back();
    const double sgn = angle > 0 ? 1 : -1, h = heading;
    const int n = std::max(1, static_cast<int>(std::ceil(radius * std::abs(angle) / spacing - 1e-9)));
    for (int i = 1; i <= n; ++i) {
      const double phi = angle * i / n;
      pts.push_back({p[0] + sgn * radius * (-std::sin(h) + std::sin(h + phi)),
                     p[1] + sgn * radius * (std::cos(h) - std::cos(h + phi))});
    }
    heading += angle;
    length += radius * std::abs(angle);
    return *this;
  }
};

/// Deterministic jitter in [-amp, amp] on both coordinates of every vertex (test_random.h).
std::vector<Point> jitter(std::vector<Point> pts, double amp, std::uint64_t seed) {
  clearroute::test::Random rng(seed);
  for (Point& p : pts) {
    p[0] += amp * (2 * rng.next() - 1);
    p[1] += amp * (2 * rng.next() - 1);
  }
  return pts;
}

int countKind(const std::vector<CurvatureLandmark>& v, RoadLandmarkKind kind) {
  int n = 0;
  for (const auto& l : v) n += l.kind == kind ? 1 : 0;
  return n;
}

const CurvatureLandmark* firstOf(const std::vector<CurvatureLandmark>& v, RoadLandmarkKind kind) {
  for (const auto& l : v)
    if (l.kind == kind) return &l;
  return nullptr;
}

double dist(const Point& a, const Point& b) { return std::hypot(a[0] - b[0], a[1] - b[1]); }

/// 300 m straight, 180 degree left turn of radius 30 m, 300 m straight; apex at (330, 30).
Road hairpin(double spacing) { return Road(spacing).straight(300).arc(30, kPi).straight(300); }
constexpr double kHairpinApexS = 300 + 15 * kPi;
constexpr Point kHairpinApex{330, 30};

}  // namespace

TEST(RoadLandmarks, KindValuesAreStable) {
  EXPECT_EQ(static_cast<int>(RoadLandmarkKind::CurvatureExtremum), 1);
  EXPECT_EQ(static_cast<int>(RoadLandmarkKind::Inflection), 2);
  EXPECT_EQ(static_cast<int>(RoadLandmarkKind::DeadEnd), 3);
  EXPECT_EQ(static_cast<int>(RoadLandmarkKind::Junction), 4);
}

TEST(RoadLandmarks, DegenerateInputGivesNothing) {
  const std::vector<Point> none, one{{1, 2}}, same{{1, 2}, {1, 2}, {1, 2}}, two{{0, 0}, {500, 0}};
  EXPECT_TRUE(findCurvatureLandmarks(none).empty());
  EXPECT_TRUE(findCurvatureLandmarks(one).empty());
  EXPECT_TRUE(findCurvatureLandmarks(same).empty());
  EXPECT_TRUE(findCurvatureLandmarks(two).empty());
  // Shorter than the two end margins: nothing, though it is a whole hairpin.
  EXPECT_TRUE(findCurvatureLandmarks(Road(5).arc(10, kPi).pts).empty());
}

TEST(RoadLandmarks, StraightLineHasNothing) {
  EXPECT_TRUE(findCurvatureLandmarks(Road(20).straight(1000).pts).empty());
  // Oblique, far from the origin (projected coordinates), uneven vertices and a repeated one.
  std::vector<Point> pts;
  double t = 0;
  for (double step : {0.5, 40.0, 3.0, 0.0, 77.0, 12.0, 150.0, 1.0, 60.0, 200.0, 8.0}) {
    t += step;
    pts.push_back({380000 + 0.6 * t, 4710000 - 0.8 * t});
  }
  EXPECT_TRUE(findCurvatureLandmarks(pts).empty());
  EXPECT_EQ(countHairpins(pts), 0);
}

TEST(RoadLandmarks, ConstantCurvatureArcHasNoLandmark) {
  // Above the extremum threshold (R 100 m < 120 m) and below it (R 200 m); both far above the
  // inflection hysteresis, and long (300 degrees), so the curvature is constant over many sigma.
  for (double radius : {30.0, 100.0, 200.0})
    for (double sign : {1.0, -1.0}) {
      const auto found = findCurvatureLandmarks(Road(10).arc(radius, sign * 5 * kPi / 3).pts);
      EXPECT_TRUE(found.empty()) << "radius " << radius << " sign " << sign << ": " << found.size();
    }
}

TEST(RoadLandmarks, ClosedCircleHasNoLandmark) {
  for (double radius : {25.0, 100.0, 300.0}) {
    Road c(10);
    c.arc(radius, 2 * kPi);
    c.pts.back() = c.pts.front();  // closed exactly, as an OSM closed way repeats its first node
    EXPECT_TRUE(findCurvatureLandmarks(c.pts).empty()) << "radius " << radius;
    // R 25 m: 360 degrees in 157 m is two reversals; R 100 m turns 86 degrees in 150 m.
    EXPECT_EQ(countHairpins(c.pts), radius < 40 ? 2 : 0) << "radius " << radius;
  }
}

TEST(RoadLandmarks, ClosedLoopIsPeriodicWhereverItStarts) {
  // A peanut: left 240, right 60, left 240, right 60 degrees, all R 40 m; the second half is the
  // first turned by 180 degrees, so it closes. Four turns and four inflections, at the joins.
  Road r(5);
  for (int i = 0; i < 2; ++i) r.arc(40, 4 * kPi / 3).arc(40, -kPi / 3);
  r.pts.back() = r.pts.front();
  const double quarter = r.length / 2;  // arc length of one left + right pair
  std::vector<double> joins;
  for (int i = 0; i < 2; ++i) {
    joins.push_back(i * quarter + 40 * 4 * kPi / 3);
    joins.push_back((i + 1) * quarter);
  }
  // The same loop starting at each of several vertices, some inside a turn, so that a turn or a
  // swing straddles the seam.
  const std::size_t n = r.pts.size() - 1;
  for (std::size_t shift : {std::size_t{0}, std::size_t{7}, n / 3, n / 2 + 3, n - 2}) {
    std::vector<Point> pts(r.pts.begin() + static_cast<std::ptrdiff_t>(shift), r.pts.end() - 1);
    pts.insert(pts.end(), r.pts.begin(), r.pts.begin() + static_cast<std::ptrdiff_t>(shift));
    pts.push_back(pts.front());
    double offset = 0;  // arc length of the original loop at the new start
    for (std::size_t i = 0; i < shift; ++i) offset += dist(r.pts[i], r.pts[i + 1]);
    const auto found = findCurvatureLandmarks(pts);
    ASSERT_EQ(found.size(), 8U) << "shift " << shift;
    int left = 0, right = 0;
    for (const auto& l : found) {
      EXPECT_GE(l.arcLengthM, 0);
      EXPECT_LT(l.arcLengthM, r.length);
      EXPECT_LT(l.nearestVertex, n);
      if (l.kind == RoadLandmarkKind::CurvatureExtremum) {
        (l.curvature > 0 ? left : right) += 1;
        continue;
      }
      // Back to the original loop's arc length; within a step of a join.
      const double s = std::fmod(l.arcLengthM + offset, r.length);
      double gap = 1e300;
      for (double j : joins) gap = std::min({gap, std::abs(s - j), r.length - std::abs(s - j)});
      EXPECT_LT(gap, 10) << "shift " << shift << " at " << s;
    }
    EXPECT_EQ(left, 2) << "shift " << shift;
    EXPECT_EQ(right, 2) << "shift " << shift;
  }
}

TEST(RoadLandmarks, SCurveHasOneInflectionAtTheJoin) {
  const RoadLandmarkOptions o;
  for (double radius : {100.0, 300.0}) {
    const Road r = Road(10).straight(200).arc(radius, kPi / 2).arc(radius, -kPi / 2).straight(200);
    const double join = 200 + radius * kPi / 2;
    const auto found = findCurvatureLandmarks(r.pts, o);
    ASSERT_EQ(countKind(found, RoadLandmarkKind::Inflection), 1) << "radius " << radius;
    const CurvatureLandmark& inf = *firstOf(found, RoadLandmarkKind::Inflection);
    EXPECT_NEAR(inf.arcLengthM, join, o.resampleStepM) << "radius " << radius;
    EXPECT_NEAR(inf.curvature, 0.0, 1e-12);
    // Each arc is one turn: above the threshold it has its extremum, left then right.
    if (radius < 120) {
      ASSERT_EQ(countKind(found, RoadLandmarkKind::CurvatureExtremum), 2);
      ASSERT_EQ(found.size(), 3U);
      EXPECT_GT(found[0].curvature, 0);
      EXPECT_LT(found[2].curvature, 0);
      EXPECT_EQ(found[1].kind, RoadLandmarkKind::Inflection);
    } else {
      EXPECT_EQ(found.size(), 1U);
    }
  }
  // Unequal radii still put the smoothed zero crossing within a step of the join.
  const Road r = Road(10).straight(200).arc(100, kPi / 2).arc(200, -kPi / 3).straight(200);
  const auto found = findCurvatureLandmarks(r.pts, o);
  ASSERT_EQ(countKind(found, RoadLandmarkKind::Inflection), 1);
  EXPECT_NEAR(firstOf(found, RoadLandmarkKind::Inflection)->arcLengthM, 200 + 50 * kPi, o.resampleStepM);
}

TEST(RoadLandmarks, HairpinHasOneExtremumAtItsApex) {
  for (double spacing : {2.0, 10.0, 20.0}) {
    const Road r = hairpin(spacing);
    const auto found = findCurvatureLandmarks(r.pts);
    ASSERT_EQ(found.size(), 1U) << "spacing " << spacing;
    const CurvatureLandmark& e = found[0];
    EXPECT_EQ(e.kind, RoadLandmarkKind::CurvatureExtremum);
    EXPECT_NEAR(e.arcLengthM, kHairpinApexS, 10);
    EXPECT_LT(dist(e.xy, kHairpinApex), 10);
    // Left turn. The smoothing shrinks the bend: a circle of radius 30 m by exp(-20^2 / 2 30^2),
    // curvature 1/30 * 1.25; the 94 m hairpin a little less, its 20 m chords a little more.
    EXPECT_GT(e.curvature, 1.15 / 30);
    EXPECT_LT(e.curvature, 1.35 / 30);
    EXPECT_EQ(countHairpins(r.pts), 1);
  }
}

TEST(RoadLandmarks, RightHairpinHasNegativeCurvature) {
  const Road r = Road(10).straight(300).arc(30, -kPi).straight(300);
  const auto found = findCurvatureLandmarks(r.pts);
  ASSERT_EQ(found.size(), 1U);
  EXPECT_LT(found[0].curvature, -1.15 / 30);
  EXPECT_LT(dist(found[0].xy, {330, -30}), 10);
}

TEST(RoadLandmarks, LandmarkPositionIsOnTheInputPolylineWithItsNearestVertex) {
  // Vertices every 20 m: the landmark lies on a chord, not on the smoothed curve.
  const Road r = hairpin(20);
  const auto found = findCurvatureLandmarks(r.pts);
  ASSERT_EQ(found.size(), 1U);
  const CurvatureLandmark& e = found[0];
  double s = 0, bestGap = 1e300;
  std::size_t best = 0;
  bool onChord = false;
  for (std::size_t i = 0; i < r.pts.size(); ++i) {
    if (i > 0) {
      const double seg = dist(r.pts[i - 1], r.pts[i]);
      if (e.arcLengthM >= s && e.arcLengthM <= s + seg) {
        const double t = (e.arcLengthM - s) / seg;
        const Point q{r.pts[i - 1][0] + t * (r.pts[i][0] - r.pts[i - 1][0]),
                      r.pts[i - 1][1] + t * (r.pts[i][1] - r.pts[i - 1][1])};
        onChord = onChord || dist(q, e.xy) < 1e-9;
      }
      s += seg;
    }
    if (std::abs(s - e.arcLengthM) < bestGap) {
      bestGap = std::abs(s - e.arcLengthM);
      best = i;
    }
  }
  EXPECT_TRUE(onChord);
  EXPECT_EQ(e.nearestVertex, best);
}

TEST(RoadLandmarks, NoisyHairpinStillHasOneExtremumAndNoInflection) {
  // +-2 m of digitising noise on every vertex, vertices every 20 m, many noise patterns.
  for (std::uint64_t seed = 1; seed <= 50; ++seed) {
    const auto pts = jitter(hairpin(20).pts, 2.0, seed);
    const auto found = findCurvatureLandmarks(pts);
    ASSERT_EQ(countKind(found, RoadLandmarkKind::CurvatureExtremum), 1) << "seed " << seed;
    EXPECT_EQ(countKind(found, RoadLandmarkKind::Inflection), 0) << "seed " << seed;
    const CurvatureLandmark& e = *firstOf(found, RoadLandmarkKind::CurvatureExtremum);
    EXPECT_NEAR(e.arcLengthM, kHairpinApexS, 10) << "seed " << seed;
    EXPECT_LT(dist(e.xy, kHairpinApex), 10) << "seed " << seed;
    EXPECT_EQ(countHairpins(pts), 1) << "seed " << seed;
  }
}

TEST(RoadLandmarks, NoisyStraightAndGentleArcHaveNothing) {
  for (std::uint64_t seed = 1; seed <= 50; ++seed) {
    EXPECT_TRUE(findCurvatureLandmarks(jitter(Road(20).straight(2000).pts, 2.0, seed)).empty()) << seed;
    EXPECT_TRUE(findCurvatureLandmarks(jitter(Road(20).arc(300, kPi).pts, 2.0, seed)).empty()) << seed;
  }
}

TEST(RoadLandmarks, UnevenVertexSpacingGivesTheSameLandmarks) {
  // The S-curve with hairpins, once evenly (2 m) and once with vertices 0..100 m apart (some
  // repeated) on the same analytic curve: resampling by arc length makes them agree.
  auto build = [](bool uneven) {
    Road r(2);
    const double spacings[] = {100, 0.3, 35, 1, 60, 4, 0.05, 17};
    int which = 0;
    auto next = [&] {
      if (uneven) r.spacing = spacings[which++ % 8];
    };
    next();
    r.straight(300);
    for (int i = 0; i < 8; ++i) {  // 8 arcs of 22.5 degrees: vertices unevenly placed on the arc
      next();
      r.arc(30, kPi / 8);
    }
    next();
    r.straight(200);
    for (int i = 0; i < 8; ++i) {
      next();
      r.arc(40, -kPi / 8);
    }
    next();
    r.straight(300);
    if (uneven) r.pts.insert(r.pts.begin() + 5, r.pts[5]);  // a repeated vertex
    return r;
  };
  const Road even = build(false), uneven = build(true);
  EXPECT_NEAR(even.length, uneven.length, 1e-9);
  const auto a = findCurvatureLandmarks(even.pts), b = findCurvatureLandmarks(uneven.pts);
  ASSERT_EQ(countKind(a, RoadLandmarkKind::CurvatureExtremum), 2);
  ASSERT_EQ(countKind(a, RoadLandmarkKind::Inflection), 1);
  ASSERT_EQ(a.size(), b.size());
  for (std::size_t i = 0; i < a.size(); ++i) {
    EXPECT_EQ(a[i].kind, b[i].kind);
    // Chords of up to 35 m on a 30 m arc cut its corners; the smoothing hides most of that.
    EXPECT_NEAR(a[i].arcLengthM, b[i].arcLengthM, 10) << i;
  }
  EXPECT_EQ(countHairpins(even.pts), 2);
  EXPECT_EQ(countHairpins(uneven.pts), 2);
}

TEST(RoadLandmarks, LandmarksAreSortedAlongAZigzag) {
  Road r(15);
  r.straight(200);
  for (int i = 0; i < 6; ++i) r.arc(30, i % 2 == 0 ? kPi : -kPi).straight(250);
  const auto found = findCurvatureLandmarks(r.pts);
  ASSERT_EQ(countKind(found, RoadLandmarkKind::CurvatureExtremum), 6);
  ASSERT_EQ(countKind(found, RoadLandmarkKind::Inflection), 5);  // one on each leg between them
  for (std::size_t i = 0; i < found.size(); ++i) {
    EXPECT_EQ(found[i].kind, i % 2 == 0 ? RoadLandmarkKind::CurvatureExtremum : RoadLandmarkKind::Inflection);
    if (i > 0) {
      EXPECT_LT(found[i - 1].arcLengthM, found[i].arcLengthM);
    }
  }
}

TEST(CountHairpins, AnalyticRoads) {
  EXPECT_EQ(countHairpins(hairpin(10).pts), 1);
  EXPECT_EQ(countHairpins(Road(10).straight(200).arc(100, kPi / 2).arc(100, -kPi / 2).straight(200).pts), 0);
  EXPECT_EQ(countHairpins(Road(10).straight(1000).pts), 0);
  // Six switchbacks, alternating, 250 m apart.
  Road z(10);
  z.straight(200);
  for (int i = 0; i < 6; ++i) z.arc(30, i % 2 == 0 ? kPi : -kPi).straight(250);
  EXPECT_EQ(countHairpins(z.pts), 6);
  // Six switchbacks only 20 m apart: a 150 m window always reaches into the next, opposite bend,
  // but each bend alone reverses the heading within 150 m.
  Road tight(10);
  tight.straight(200);
  for (int i = 0; i < 6; ++i) tight.arc(25, i % 2 == 0 ? kPi : -kPi).straight(20);
  EXPECT_EQ(countHairpins(tight.pts), 6);
  // 145 degrees is not more than 150; 160 is. A gentle 180 (R 100 m: 314 m of road) is none.
  EXPECT_EQ(countHairpins(Road(5).straight(200).arc(20, kPi * 145 / 180).straight(200).pts), 0);
  EXPECT_EQ(countHairpins(Road(5).straight(200).arc(20, kPi * 160 / 180).straight(200).pts), 1);
  EXPECT_EQ(countHairpins(Road(10).straight(200).arc(100, kPi).straight(200).pts), 0);
  // Shorter than a window: the whole road is the window.
  EXPECT_EQ(countHairpins(Road(5).arc(20, kPi).pts), 1);
}
