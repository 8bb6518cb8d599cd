// Multilevel B-spline approximation (mba.h; Lee, Wolberg & Shin 1997; Takahashi et al. 2006,
// Sec. 6.1 and 7.2) against analytic answers: affine fields exactly, interpolation when the
// points' supports are disjoint, convergence on a smooth field as levels are added, zero
// boundaries, channel independence, linearity of the fit and of addScaled, and bad input.
#include "deform/mba.h"

#include <gtest/gtest.h>

#include "test_random.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <vector>

using namespace clearroute;
using namespace clearroute::detail;  // the deformation's private steps (runtime/src/deform/)

namespace {

using test::Random;

std::vector<MbaPoint> randomPoints(Random& rng, int n, double x0, double y0, double w, double h) {
  std::vector<MbaPoint> p;
  for (int i = 0; i < n; ++i) p.push_back({rng.in(x0, x0 + w), rng.in(y0, y0 + h)});
  return p;
}

double evaluate1(const MbaLattice& l, const MbaPoint& p) { return evaluateMba(l, p.x, p.y)[0]; }

double smoothField(double x, double y) {
  return std::sin(x / 9.0) * std::cos(y / 13.0) + 0.5 * std::sin((x + 2 * y) / 17.0) + 0.3 * std::cos((x - y) / 23.0);
}

}  // namespace

// f = a + b x + c y. Lee's BA alone is not exact even for a constant: one point's proposals
// w_kl z / sum w^2 interpolate the point but are not constant, and the residual levels only
// drive the error AT the points down, never make the field linear BETWEEN them. The default
// affine trend (mba.h) removes the plane first and writes it into the lattice exactly (cubic
// B-splines reproduce linear functions from knot samples), so the levels fit zeros.
TEST(Mba, ReproducesAffineFieldEverywhere) {
  Random rng(1);
  const double x0 = 4200, y0 = -1300, h = 12.5;
  const int cells = 64;
  const double side = cells * h;
  const auto pts = randomPoints(rng, 400, x0, y0, side, side);
  auto f = [&](double x, double y) { return 250 + 0.8 * (x - x0) - 1.7 * (y - y0); };
  std::vector<double> z;
  for (const auto& p : pts) z.push_back(f(p.x, p.y));
  double range = 0;
  for (const double v : z) range = std::max(range, std::abs(v));
  const auto fit = fitMba(pts, z, 1, x0, y0, h, cells, cells);
  ASSERT_TRUE(fit.ok()) << fit.errors.joinedErrors();
  EXPECT_EQ(fit.value->stats.pointsUsed, 400);
  EXPECT_LE(fit.value->stats.maxResidual, 1e-11 * range);
  for (const auto& p : pts) EXPECT_NEAR(evaluate1(fit.value->lattice, p), f(p.x, p.y), 1e-11 * range);
  // Between the points, and on the domain's corners and edges.
  auto between = randomPoints(rng, 500, x0, y0, side, side);
  between.push_back({x0, y0});
  between.push_back({x0 + side, y0 + side});
  between.push_back({x0 + side, y0 + 0.3 * side});
  for (const auto& p : between) EXPECT_NEAR(evaluate1(fit.value->lattice, p), f(p.x, p.y), 1e-11 * range);

  // Without the trend (Lee et al. exactly) the field between the points is not the plane.
  MbaOptions lee;
  lee.fitAffineTrend = false;
  const auto pure = fitMba(pts, z, 1, x0, y0, h, cells, cells, lee);
  ASSERT_TRUE(pure.ok());
  double worst = 0;
  for (const auto& p : between) worst = std::max(worst, std::abs(evaluate1(pure.value->lattice, p) - f(p.x, p.y)));
  EXPECT_GT(worst, 1e-6 * range);
}

// With one point, or points on a line, the plane is undetermined: the trend is the mean, so one
// point gives a constant field (the least-squares answer) and a line of points stays finite.
TEST(Mba, TrendFallsBackToTheMeanForOneOrCollinearPoints) {
  const std::vector<MbaPoint> one = {{30, 40}};
  const auto single = fitMba(one, std::vector<double>{7.5}, 1, 0, 0, 4, 32, 32);
  ASSERT_TRUE(single.ok());
  for (const MbaPoint& p : {MbaPoint{0, 0}, MbaPoint{128, 128}, MbaPoint{77.7, 3.3}})
    EXPECT_NEAR(evaluate1(single.value->lattice, p), 7.5, 1e-12);

  // Along x = y, 8 cells apart: the finest BA interpolates each (disjoint supports).
  std::vector<MbaPoint> line;
  std::vector<double> z;
  for (int k = 0; k < 4; ++k) {
    line.push_back({10 + 32.0 * k, 10 + 32.0 * k});
    z.push_back(3.0 * k);
  }
  const auto fit = fitMba(line, z, 1, 0, 0, 4, 32, 32);
  ASSERT_TRUE(fit.ok());
  for (const double c : fit.value->lattice.control) ASSERT_TRUE(std::isfinite(c));
  for (std::size_t k = 0; k < line.size(); ++k) EXPECT_NEAR(evaluate1(fit.value->lattice, line[k]), z[k], 1e-10);
}

// Lee et al. Sec. 3: when no two points share a control point, each point's proposals are the
// only ones at its 16 nodes and BA interpolates it exactly. So with points 4 or more cells apart,
// the finest level leaves zero residual whatever the coarser levels did, and the one refined
// lattice must show exactly that: this checks the subdivision as well as the BA.
TEST(Mba, InterpolatesPointsWithDisjointSupports) {
  const double x0 = -200, y0 = 300, h = 5;
  const int cells = 64;
  std::vector<MbaPoint> pts;
  std::vector<double> z;
  Random rng(2);
  for (int j = 0; j < 16; ++j)
    for (int i = 0; i < 16; ++i) {
      // One point per block of 4 x 4 cells, in its cell (1, 1): the 4 x 4 node supports are disjoint.
      const double x = x0 + (4 * i + 1 + rng.next()) * h, y = y0 + (4 * j + 1 + rng.next()) * h;
      pts.push_back({x, y});
      z.push_back(rng.in(-50, 50));
    }
  for (const bool trend : {true, false}) {
    MbaOptions o;
    o.fitAffineTrend = trend;
    const auto fit = fitMba(pts, z, 1, x0, y0, h, cells, cells, o);
    ASSERT_TRUE(fit.ok()) << fit.errors.joinedErrors();
    EXPECT_LE(fit.value->stats.maxResidual, 1e-10);
    for (std::size_t p = 0; p < pts.size(); ++p) EXPECT_NEAR(evaluate1(fit.value->lattice, pts[p]), z[p], 1e-10);
    // The coarser levels only approximate the random values: before the last level the residual
    // is still large, so the exactness comes from the finest BA carried through the subdivisions.
    const auto& perLevel = fit.value->stats.maxResidualPerLevel;
    ASSERT_EQ(perLevel.size(), 6u);
    EXPECT_GT(perLevel[4], 1.0);
  }
}

// The tracked residual in the stats is the residual of the returned lattice at the points.
TEST(Mba, StatsMatchEvaluatedResiduals) {
  Random rng(3);
  const double x0 = 0, y0 = 0, h = 2;
  const auto pts = randomPoints(rng, 2000, x0, y0, 256, 256);
  std::vector<double> z;
  for (const auto& p : pts) z.push_back(100 * smoothField(p.x, p.y));
  const auto fit = fitMba(pts, z, 1, x0, y0, h, 128, 128);
  ASSERT_TRUE(fit.ok());
  double worst = 0, sumSq = 0;
  for (std::size_t p = 0; p < pts.size(); ++p) {
    const double e = z[p] - evaluate1(fit.value->lattice, pts[p]);
    worst = std::max(worst, std::abs(e));
    sumSq += e * e;
  }
  EXPECT_NEAR(fit.value->stats.maxResidual, worst, 1e-9 * 100);
  EXPECT_NEAR(fit.value->stats.rmsResidual, std::sqrt(sumSq / 2000), 1e-9 * 100);
  EXPECT_GT(worst, 0.0);  // 2000 points on 131 x 131 nodes overlap: an approximation, not exact
}

// Adding levels under a fixed coarsest lattice (2 x 2 cells of 64 m) halves the finest spacing
// each time; on a smooth field (wavelengths 112 to 188 m over the 128 m domain) sampled densely,
// the error at held-out points must fall by a margin each time. Stops at 4 m: beyond it the
// finest lattice has about as many nodes as there are points and the error levels off at the
// sampling's own limit (measured ratios: 0.38, 0.14, 0.37, 0.43, then about 0.85 at 2 m).
TEST(Mba, HeldOutErrorFallsAsLevelsAreAdded) {
  Random rng(4);
  const double x0 = 1000, y0 = 2000, coarsest = 64, side = 128;
  auto f = [](double x, double y) { return std::sin(x / 30.0) * std::cos(y / 25.0) + 0.5 * std::sin((x + 2 * y) / 40.0); };
  const auto pts = randomPoints(rng, 2000, x0, y0, side, side);
  const auto held = randomPoints(rng, 500, x0, y0, side, side);
  std::vector<double> z;
  for (const auto& p : pts) z.push_back(f(p.x, p.y));
  for (const bool trend : {true, false}) {
    double previous = std::numeric_limits<double>::infinity();
    for (int levels = 1; levels <= 5; ++levels) {
      MbaOptions o;
      o.levels = levels;
      o.fitAffineTrend = trend;
      const int factor = 1 << (levels - 1);
      const auto fit = fitMba(pts, z, 1, x0, y0, coarsest / factor, 2 * factor, 2 * factor, o);
      ASSERT_TRUE(fit.ok()) << fit.errors.joinedErrors();
      double sumSq = 0;
      for (const auto& p : held) {
        const double e = evaluate1(fit.value->lattice, p) - f(p.x, p.y);
        sumSq += e * e;
      }
      const double rms = std::sqrt(sumSq / static_cast<double>(held.size()));
      EXPECT_LT(rms, 0.7 * previous) << "levels " << levels << " trend " << trend;
      previous = rms;
    }
    EXPECT_LT(previous, 0.01);  // the field's amplitude is about 1.5
  }
}

// Takahashi Sec. 6.2: zero constraints on the domain boundary and a bump inside; the field is
// ~0 all along the boundary (also between the constraints) and outside it is exactly 0.
TEST(Mba, ZeroBoundaryAndOneBump) {
  const double x0 = 500, y0 = 500, h = 10;
  const int cells = 64;
  const double side = cells * h;
  std::vector<MbaPoint> pts;
  std::vector<double> z;
  for (int k = 0; k <= 2 * cells; ++k) {  // every half knot along each edge
    const double t = k * h / 2;
    pts.insert(pts.end(), {{x0 + t, y0}, {x0 + t, y0 + side}, {x0, y0 + t}, {x0 + side, y0 + t}});
    z.insert(z.end(), {0, 0, 0, 0});
  }
  const MbaPoint centre{x0 + 0.4 * side, y0 + 0.55 * side};
  pts.push_back(centre);
  z.push_back(100);
  const auto fit = fitMba(pts, z, 1, x0, y0, h, cells, cells);
  ASSERT_TRUE(fit.ok()) << fit.errors.joinedErrors();
  const MbaLattice& l = fit.value->lattice;
  // The bump's finest-level support reaches no boundary point, so it is interpolated exactly.
  EXPECT_NEAR(evaluate1(l, centre), 100, 1e-9);
  double worst = 0;
  for (int k = 0; k <= 64 * cells; ++k) {  // 1/64 knot steps along all four edges
    const double t = k * h / 64;
    for (const MbaPoint& p : {MbaPoint{x0 + t, y0}, MbaPoint{x0 + t, y0 + side}, MbaPoint{x0, y0 + t},
                              MbaPoint{x0 + side, y0 + t}})
      worst = std::max(worst, std::abs(evaluate1(l, p)));
  }
  EXPECT_LT(worst, 0.01);  // 1e-4 of the bump (measured 0.0019)
  EXPECT_EQ(evaluate1(l, {x0 - 0.01, y0 + 100}), 0.0);
  EXPECT_EQ(evaluate1(l, {x0 + 100, y0 + side + 0.01}), 0.0);
  EXPECT_EQ(evaluate1(l, {1e9, -1e9}), 0.0);
}

TEST(Mba, ChannelsAreIndependent) {
  Random rng(5);
  const double x0 = -64, y0 = 32, h = 4;
  const int cells = 32;
  const auto pts = randomPoints(rng, 700, x0 - 20, y0 - 20, cells * h + 40, cells * h + 40);  // some outside
  std::vector<double> z3, single[3];
  for (const auto& p : pts) {
    const double v[3] = {smoothField(p.x, p.y), 30 * std::sin(p.y / 7), 0.01 * p.x * p.y};
    for (int c = 0; c < 3; ++c) {
      z3.push_back(v[c]);
      single[c].push_back(v[c]);
    }
  }
  MbaOptions o;
  o.levels = 4;
  const auto all = fitMba(pts, z3, 3, x0, y0, h, cells, cells, o);
  ASSERT_TRUE(all.ok()) << all.errors.joinedErrors();
  EXPECT_GT(all.value->stats.pointsIgnored, 0);
  EXPECT_EQ(all.value->stats.pointsUsed + all.value->stats.pointsIgnored, 700);
  const auto& control3 = all.value->lattice.control;
  double maxResidual = 0;
  for (int c = 0; c < 3; ++c) {
    const auto one = fitMba(pts, single[c], 1, x0, y0, h, cells, cells, o);
    ASSERT_TRUE(one.ok());
    const auto& control1 = one.value->lattice.control;
    ASSERT_EQ(control1.size() * 3, control3.size());
    for (std::size_t i = 0; i < control1.size(); ++i) ASSERT_NEAR(control3[3 * i + c], control1[i], 1e-12 * (1 + std::abs(control1[i])));
    maxResidual = std::max(maxResidual, one.value->stats.maxResidual);
  }
  EXPECT_NEAR(all.value->stats.maxResidual, maxResidual, 1e-12);
}

// Point, span and grid evaluation agree; outside the domain all three give 0.
TEST(Mba, PointSpanAndGridEvaluationAgree) {
  Random rng(6);
  const double x0 = 10, y0 = 20, h = 3;
  const auto pts = randomPoints(rng, 300, x0, y0, 96, 48);
  std::vector<double> z;
  for (const auto& p : pts) z.insert(z.end(), {smoothField(p.x, p.y), p.x - p.y});
  MbaOptions o;
  o.levels = 3;
  const auto fit = fitMba(pts, z, 2, x0, y0, h, 32, 16, o);
  ASSERT_TRUE(fit.ok()) << fit.errors.joinedErrors();
  const MbaLattice& l = fit.value->lattice;
  // A grid reaching past the domain on every side, with a negative y step.
  const MbaGrid grid{x0 - 7, y0 + 60, 0.77, -0.61, 140, 100};
  std::vector<double> out(140 * 100 * 2, -1.0);
  ASSERT_FALSE(evaluateMbaGrid(l, grid, out).hasErrors());
  std::vector<MbaPoint> where;
  for (int j = 0; j < grid.ny; ++j)
    for (int i = 0; i < grid.nx; ++i) where.push_back({grid.x0 + i * grid.dx, grid.y0 + j * grid.dy});
  std::vector<double> span(where.size() * 2, -1.0);
  ASSERT_FALSE(evaluateMba(l, where, span).hasErrors());
  int outside = 0;
  for (std::size_t p = 0; p < where.size(); ++p) {
    const auto one = evaluateMba(l, where[p].x, where[p].y);
    EXPECT_EQ(one[2], 0.0);
    EXPECT_EQ(one[3], 0.0);
    for (int c = 0; c < 2; ++c) {
      EXPECT_NEAR(out[2 * p + c], one[c], 1e-12 * (1 + std::abs(one[c])));
      EXPECT_EQ(span[2 * p + c], one[c]);
    }
    const bool in = where[p].x >= x0 && where[p].x <= x0 + 96 && where[p].y >= y0 && where[p].y <= y0 + 48;
    if (!in) {
      ++outside;
      EXPECT_EQ(out[2 * p], 0.0);
      EXPECT_EQ(out[2 * p + 1], 0.0);
    }
  }
  EXPECT_GT(outside, 1000);
}

// The whole fit is linear in the values (BA, residuals, subdivision and trend all are), and
// B-splines are linear in their control points: blending two fits with weights 1 - w and w
// equals fitting the blended values, and evaluates to the blend of the two fields.
TEST(Mba, AddScaledBlendsFieldsExactly) {
  Random rng(7);
  const double x0 = 640, y0 = -320, h = 5;
  const int cells = 32;
  const auto pts = randomPoints(rng, 500, x0, y0, cells * h, cells * h);
  std::vector<double> a, b, blendValues;
  const double w = 0.3;
  for (const auto& p : pts) {
    a.push_back(20 * smoothField(p.x, p.y));
    b.push_back(std::cos(p.x / 11) * 15 + 0.02 * p.y);
    blendValues.push_back((1 - w) * a.back() + w * b.back());
  }
  MbaOptions o;
  o.levels = 4;
  const auto fa = fitMba(pts, a, 1, x0, y0, h, cells, cells, o);
  const auto fb = fitMba(pts, b, 1, x0, y0, h, cells, cells, o);
  const auto fab = fitMba(pts, blendValues, 1, x0, y0, h, cells, cells, o);
  ASSERT_TRUE(fa.ok() && fb.ok() && fab.ok());
  MbaLattice acc = fa.value->lattice;
  std::fill(acc.control.begin(), acc.control.end(), 0.0);
  ASSERT_FALSE(addScaled(acc, fa.value->lattice, 1 - w).hasErrors());
  ASSERT_FALSE(addScaled(acc, fb.value->lattice, w).hasErrors());
  for (std::size_t i = 0; i < acc.control.size(); ++i) EXPECT_NEAR(acc.control[i], fab.value->lattice.control[i], 1e-9);
  for (const auto& p : randomPoints(rng, 200, x0, y0, cells * h, cells * h)) {
    const double expected = (1 - w) * evaluate1(fa.value->lattice, p) + w * evaluate1(fb.value->lattice, p);
    EXPECT_NEAR(evaluate1(acc, p), expected, 1e-10);
  }
}

// The next frame's lattice, shifted by whole knots and of another size: inside both domains the
// blend is exactly acc + weight * other; outside acc's domain nothing is evaluated.
TEST(Mba, AddScaledWithIntegerKnotOffset) {
  Random rng(8);
  const double h = 8;
  const double ax = 800, ay = 1600, bx = ax + 5 * h, by = ay - 3 * h;  // other: 5 knots east, 3 south
  const auto pa = randomPoints(rng, 400, ax, ay, 32 * h, 32 * h);
  const auto pb = randomPoints(rng, 400, bx, by, 40 * h, 24 * h);
  std::vector<double> za, zb;
  for (const auto& p : pa) za.insert(za.end(), {smoothField(p.x, p.y), 1, -p.x / 100});
  for (const auto& p : pb) zb.insert(zb.end(), {std::sin(p.y / 30), 2, p.y / 50});
  MbaOptions o;
  o.levels = 3;
  const auto fa = fitMba(pa, za, 3, ax, ay, h, 32, 32, o);
  const auto fb = fitMba(pb, zb, 3, bx, by, h, 40, 24, o);
  ASSERT_TRUE(fa.ok() && fb.ok());
  const double weight = -0.45;
  MbaLattice acc = fa.value->lattice;
  ASSERT_FALSE(addScaled(acc, fb.value->lattice, weight).hasErrors());
  int checked = 0;
  for (const auto& p : randomPoints(rng, 400, bx, ay, 27 * h, 21 * h)) {  // the overlap of the two domains
    const auto blended = evaluateMba(acc, p.x, p.y);
    const auto ea = evaluateMba(fa.value->lattice, p.x, p.y), eb = evaluateMba(fb.value->lattice, p.x, p.y);
    for (int c = 0; c < 3; ++c) EXPECT_NEAR(blended[c], ea[c] + weight * eb[c], 1e-10 * (1 + std::abs(ea[c])));
    ++checked;
  }
  EXPECT_EQ(checked, 400);
  // More than 3 knots from other's domain (its edge control points sit 1 knot outside it and
  // reach 2 knots further), acc's field is unchanged.
  const MbaPoint far{ax + 10 * h, ay + 28 * h};
  EXPECT_EQ(evaluateMba(acc, far.x, far.y), evaluateMba(fa.value->lattice, far.x, far.y));
  // A lattice with no overlap changes nothing and is not an error.
  MbaLattice away = fb.value->lattice;
  away.x0 += 1000 * h;
  const auto before = acc.control;
  EXPECT_FALSE(addScaled(acc, away, 1).hasErrors());
  EXPECT_EQ(acc.control, before);
}

TEST(Mba, AddScaledRejectsMismatchedLattices) {
  Random rng(9);
  const auto pts = randomPoints(rng, 50, 0, 0, 64, 64);
  std::vector<double> z(50, 1.0);
  MbaOptions o;
  o.levels = 2;
  const auto f = fitMba(pts, z, 1, 0, 0, 4, 16, 16, o);
  ASSERT_TRUE(f.ok());
  MbaLattice acc = f.value->lattice;
  const auto before = acc.control;

  MbaLattice spacing = f.value->lattice;
  spacing.spacing = 4.001;
  EXPECT_TRUE(addScaled(acc, spacing, 0.5).hasErrors());
  MbaLattice halfKnot = f.value->lattice;
  halfKnot.x0 += 2;  // half a knot
  EXPECT_TRUE(addScaled(acc, halfKnot, 0.5).hasErrors());
  MbaLattice offY = f.value->lattice;
  offY.y0 -= 4 * 3.01;
  EXPECT_TRUE(addScaled(acc, offY, 0.5).hasErrors());
  MbaLattice channels = f.value->lattice;
  channels.channels = 2;
  channels.control.resize(channels.control.size() * 2);
  EXPECT_TRUE(addScaled(acc, channels, 0.5).hasErrors());
  MbaLattice broken = f.value->lattice;
  broken.control.pop_back();
  EXPECT_TRUE(addScaled(acc, broken, 0.5).hasErrors());
  EXPECT_TRUE(addScaled(acc, f.value->lattice, std::numeric_limits<double>::quiet_NaN()).hasErrors());
  EXPECT_EQ(acc.control, before);
}

TEST(Mba, BoundaryPointsAreInsideAndOutsidePointsIgnored) {
  const double x0 = 0.1, y0 = 0.3, h = 0.7;
  const int cells = 8;
  const double x1 = x0 + cells * h, y1 = y0 + cells * h;
  const std::vector<MbaPoint> pts = {{x0, y0}, {x1, y1}, {x1, y0}, {x0, y1}, {x1 + 1e-6, y0}, {x0, y0 - 0.5}};
  const std::vector<double> z = {1, 2, 3, 4, 100, 200};
  MbaOptions o;
  o.levels = 1;
  const auto fit = fitMba(pts, z, 1, x0, y0, h, cells, cells, o);
  ASSERT_TRUE(fit.ok());
  EXPECT_EQ(fit.value->stats.pointsUsed, 4);
  EXPECT_EQ(fit.value->stats.pointsIgnored, 2);
  // The four corners have disjoint supports (8 cells): interpolated exactly.
  for (int i = 0; i < 4; ++i) EXPECT_NEAR(evaluate1(fit.value->lattice, pts[i]), z[i], 1e-12);
}

TEST(Mba, BadInputGivesErrors) {
  const std::vector<MbaPoint> pts = {{1, 1}, {2, 3}, {5, 5}};
  const std::vector<double> z = {1, 2, 3};
  const double nan = std::numeric_limits<double>::quiet_NaN(), inf = std::numeric_limits<double>::infinity();
  MbaOptions o;
  o.levels = 2;
  auto failsWith = [](const Result<MbaFit>& r) { return !r.ok() && r.errors.hasErrors(); };
  EXPECT_TRUE(fitMba(pts, z, 1, 0, 0, 1, 8, 8, o).ok());

  std::vector<MbaPoint> nanPoint = pts;
  nanPoint[1].y = nan;
  EXPECT_TRUE(failsWith(fitMba(nanPoint, z, 1, 0, 0, 1, 8, 8, o)));
  std::vector<double> infValue = z;
  infValue[2] = -inf;
  EXPECT_TRUE(failsWith(fitMba(pts, infValue, 1, 0, 0, 1, 8, 8, o)));
  EXPECT_TRUE(failsWith(fitMba(pts, z, 1, nan, 0, 1, 8, 8, o)));
  EXPECT_TRUE(failsWith(fitMba(pts, z, 1, 0, 0, inf, 8, 8, o)));
  EXPECT_TRUE(failsWith(fitMba(pts, z, 1, 0, 0, 0, 8, 8, o)));
  EXPECT_TRUE(failsWith(fitMba(pts, z, 1, 0, 0, -1, 8, 8, o)));
  EXPECT_TRUE(failsWith(fitMba(pts, z, 1, 0, 0, 1, 0, 8, o)));
  EXPECT_TRUE(failsWith(fitMba(pts, z, 1, 0, 0, 1, 100000, 100000, o)));
  EXPECT_TRUE(failsWith(fitMba(pts, z, 2, 0, 0, 1, 8, 8, o)));  // 3 values for 3 points of 2 channels
  EXPECT_TRUE(failsWith(fitMba(pts, z, 0, 0, 0, 1, 8, 8, o)));
  EXPECT_TRUE(failsWith(fitMba(pts, std::vector<double>(15, 0.0), 5, 0, 0, 1, 8, 8, o)));
  MbaOptions six;  // default 6 levels: cells must be divisible by 32
  EXPECT_TRUE(failsWith(fitMba(pts, z, 1, 0, 0, 1, 100, 64, six)));
  EXPECT_TRUE(failsWith(fitMba(pts, z, 1, 0, 0, 1, 64, 48, six)));
  EXPECT_TRUE(fitMba(pts, z, 1, 0, 0, 1, 64, 96, six).ok());
  for (const int levels : {0, -1, 17}) {
    MbaOptions bad;
    bad.levels = levels;
    EXPECT_TRUE(failsWith(fitMba(pts, z, 1, 0, 0, 1, 64, 64, bad)));
  }

  MbaLattice broken = fitMba(pts, z, 1, 0, 0, 1, 8, 8, o).value->lattice;
  broken.control.resize(10);
  std::vector<double> out(3);
  EXPECT_TRUE(evaluateMba(broken, pts, out).hasErrors());
  EXPECT_EQ(evaluateMba(broken, 2, 2), (std::array<double, 4>{}));
  EXPECT_TRUE(evaluateMbaGrid(broken, {0, 0, 1, 1, 3, 1}, out).hasErrors());
  const MbaLattice good = fitMba(pts, z, 1, 0, 0, 1, 8, 8, o).value->lattice;
  std::vector<double> wrongSize(2);
  EXPECT_TRUE(evaluateMba(good, pts, wrongSize).hasErrors());
  EXPECT_TRUE(evaluateMbaGrid(good, {0, 0, 1, 1, 3, 1}, wrongSize).hasErrors());
  EXPECT_TRUE(evaluateMbaGrid(good, {0, nan, 1, 1, 1, 2}, wrongSize).hasErrors());
  EXPECT_TRUE(evaluateMbaGrid(good, {0, 0, 1, 1, -1, 2}, wrongSize).hasErrors());
}

// No usable constraint is not an error: the fit of nothing is the zero field (documented in mba.h).
TEST(Mba, NoUsablePointGivesZeroLatticeWithWarning) {
  MbaOptions o;
  o.levels = 3;
  const auto empty = fitMba({}, {}, 3, 0, 0, 2, 16, 16, o);
  ASSERT_TRUE(empty.ok());
  EXPECT_FALSE(empty.errors.warnings.empty());
  EXPECT_EQ(empty.value->lattice.control.size(), 19u * 19u * 3u);
  for (const double c : empty.value->lattice.control) EXPECT_EQ(c, 0.0);
  EXPECT_EQ(empty.value->stats.pointsUsed, 0);

  const std::vector<MbaPoint> outside = {{-5, 5}, {100, 5}};
  const auto none = fitMba(outside, std::vector<double>{1, 2}, 1, 0, 0, 2, 16, 16, o);
  ASSERT_TRUE(none.ok());
  EXPECT_FALSE(none.errors.warnings.empty());
  EXPECT_EQ(none.value->stats.pointsIgnored, 2);
  EXPECT_EQ(evaluateMba(none.value->lattice, 8, 8)[0], 0.0);
}
