// The exact predicates (runtime/src/deform/predicates.h, after Shewchuk 1997): exact signs on
// hand-made near-degenerate cases whose answer is known in closed form or from an independent
// exact integer evaluation, at huge and small magnitudes, and agreement with CGAL's exact
// predicates on many random near-degenerate inputs (where plain floating point is often wrong).
#include "deform/predicates.h"

#include "cdt_cgal.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <cstdio>
#include <limits>
#include <random>
#include <vector>

using clearroute::detail::incircle;
using clearroute::detail::orient2d;
using clearroute::detail::orient2dValue;
using clearroute::detail::Point2;
using clearroute::test::cgalIncircle;
using clearroute::test::cgalOrientation;

namespace {

__extension__ typedef __int128 Int128;

int signOf(Int128 v) {
  return (v > 0) - (v < 0);
}
int signOf(double v) {
  return (v > 0) - (v < 0);
}

double up(double v, int ulps = 1) {
  for (int k = 0; k < ulps; ++k) v = std::nextafter(v, std::numeric_limits<double>::infinity());
  return v;
}
double down(double v, int ulps = 1) {
  for (int k = 0; k < ulps; ++k) v = std::nextafter(v, -std::numeric_limits<double>::infinity());
  return v;
}

// The independent oracle: coordinates that are integer multiples of 2^-shift become integers, and
// the determinants are evaluated exactly in 128-bit integers (the caller keeps them in range).
std::int64_t scaled(double v, int shift) {
  const double s = std::ldexp(v, shift);
  EXPECT_EQ(s, std::trunc(s)) << v << " is not a multiple of 2^-" << shift;
  EXPECT_LT(std::fabs(s), 0x1p62);
  return static_cast<std::int64_t>(s);
}

int orientExactInt(Point2 a, Point2 b, Point2 c, int shift) {
  const Int128 acx = scaled(a.x, shift) - scaled(c.x, shift), bcx = scaled(b.x, shift) - scaled(c.x, shift);
  const Int128 acy = scaled(a.y, shift) - scaled(c.y, shift), bcy = scaled(b.y, shift) - scaled(c.y, shift);
  return signOf(acx * bcy - acy * bcx);
}

int incircleExactInt(Point2 a, Point2 b, Point2 c, Point2 d) {  // integer coordinates, differences < 2^29
  const Int128 adx = scaled(a.x, 0) - scaled(d.x, 0), ady = scaled(a.y, 0) - scaled(d.y, 0);
  const Int128 bdx = scaled(b.x, 0) - scaled(d.x, 0), bdy = scaled(b.y, 0) - scaled(d.y, 0);
  const Int128 cdx = scaled(c.x, 0) - scaled(d.x, 0), cdy = scaled(c.y, 0) - scaled(d.y, 0);
  const Int128 det = (adx * adx + ady * ady) * (bdx * cdy - cdx * bdy) +
                     (bdx * bdx + bdy * bdy) * (cdx * ady - adx * cdy) +
                     (cdx * cdx + cdy * cdy) * (adx * bdy - bdx * ady);
  return signOf(det);
}

// Plain floating point, to show the cases are hard.
int orientNaive(Point2 a, Point2 b, Point2 c) {
  return signOf((a.x - c.x) * (b.y - c.y) - (a.y - c.y) * (b.x - c.x));
}
int incircleNaive(Point2 a, Point2 b, Point2 c, Point2 d) {
  const double adx = a.x - d.x, ady = a.y - d.y, bdx = b.x - d.x, bdy = b.y - d.y, cdx = c.x - d.x, cdy = c.y - d.y;
  return signOf((adx * adx + ady * ady) * (bdx * cdy - cdx * bdy) + (bdx * bdx + bdy * bdy) * (cdx * ady - adx * cdy) +
                (cdx * cdx + cdy * cdy) * (adx * bdy - bdx * ady));
}

Point2 scale(Point2 p, double s) {
  return {p.x * s, p.y * s};
}

// The classic failure of floating-point orientation (Kettner et al. 2008): a = (12, 12),
// b = (24, 24) and c on a 256 x 256 grid of neighbouring doubles around (0.5, 0.5). Exactly,
// orient = 12 (c.y - c.x), so its sign is that of c.y - c.x.
TEST(Predicates, OrientationOnTheUlpGridNearALine) {
  const Point2 a{12, 12}, b{24, 24};
  int naiveWrong = 0;
  double cx = 0.5;
  for (int i = 0; i < 256; ++i, cx = up(cx)) {
    double cy = 0.5;
    for (int j = 0; j < 256; ++j, cy = up(cy)) {
      const Point2 c{cx, cy};
      const int expected = signOf(cy - cx);  // an exact difference (Sterbenz)
      ASSERT_EQ(orient2d(a, b, c), expected) << i << " " << j;
      ASSERT_EQ(orient2d(b, c, a), expected);
      ASSERT_EQ(orient2d(c, b, a), -expected);
      naiveWrong += orientNaive(a, b, c) != expected ? 1 : 0;
    }
  }
  EXPECT_GT(naiveWrong, 1000) << "the grid should defeat plain floating point";
}

// Points within about 1e-17 of the line through a and b (slope 3, but the doubles 0.1 and 0.3
// are not exactly on it): the exact sign from 128-bit integers (every coordinate is a multiple of
// 2^-60 below 4).
TEST(Predicates, OrientationAt1e17FromALine) {
  const Point2 a{0.1, 0.3}, b{0.7, 2.1};
  std::mt19937_64 rng(17);
  std::uniform_real_distribution<double> ux(0.25, 0.6);
  int naiveWrong = 0, zeros = 0, positives = 0;
  for (int k = 0; k < 20000; ++k) {
    const double x = ux(rng);
    double y = 3 * x;
    const int offset = static_cast<int>(rng() % 7) - 3;
    y = offset > 0 ? up(y, offset) : down(y, -offset);
    const Point2 c{x, y};
    const int expected = orientExactInt(a, b, c, 60);
    ASSERT_EQ(orient2d(a, b, c), expected) << k;
    ASSERT_EQ(orient2d(c, a, b), expected);
    naiveWrong += orientNaive(a, b, c) != expected ? 1 : 0;
    zeros += expected == 0 ? 1 : 0;
    positives += expected > 0 ? 1 : 0;
  }
  EXPECT_GT(naiveWrong, 0);
  EXPECT_GT(positives, 1000);
  EXPECT_GT(20000 - zeros - positives, 1000);
  // Exactly on a line: (0.25, 0.75) on the line through (0, 0) and (1, 3) (all dyadic).
  EXPECT_EQ(orient2d({0, 0}, {1, 3}, {0.25, 0.75}), 0);
  EXPECT_EQ(orient2d({0, 0}, {1, 3}, {0.25, up(0.75)}), 1);
  EXPECT_EQ(orient2d({0, 0}, {1, 3}, {0.25, down(0.75)}), -1);
}

// Twelve integer points on x^2 + y^2 = 25 are exactly cocircular; a fourth point moved one unit
// in the last place outwards is outside, inwards inside. The same after translating by 2^30 and
// scaling by 2^150 and 2^-150 (exact operations, so the answers stay).
TEST(Predicates, IncircleOnExactlyCocircularPoints) {
  const std::vector<Point2> circle = {{5, 0},  {4, 3},   {3, 4},   {0, 5},  {-3, 4}, {-4, 3},
                                      {-5, 0}, {-4, -3}, {-3, -4}, {0, -5}, {3, -4}, {4, -3}};  // counterclockwise
  for (const double shift : {0.0, 0x1p30}) {
    for (const double s : {1.0, 0x1p150, 0x1p-150}) {
      auto at = [&](Point2 p) { return scale(Point2{p.x + shift, p.y + shift}, s); };
      for (std::size_t i = 0; i < circle.size(); ++i)
        for (std::size_t j = i + 1; j < circle.size(); ++j)
          for (std::size_t k = j + 1; k < circle.size(); ++k)
            for (std::size_t l = 0; l < circle.size(); ++l) {
              if (l == i || l == j || l == k) continue;
              ASSERT_EQ(incircle(at(circle[i]), at(circle[j]), at(circle[k]), at(circle[l])), 0)
                  << i << j << k << l << " shift " << shift << " scale " << s;
            }
      const Point2 a = at(circle[1]), b = at(circle[4]), c = at(circle[8]);  // counterclockwise
      const Point2 d = at(circle[0]);
      EXPECT_EQ(incircle(a, b, c, {up(d.x), d.y}), -1) << "outside, shift " << shift << " scale " << s;
      EXPECT_EQ(incircle(a, b, c, {down(d.x), d.y}), 1) << "inside";
      EXPECT_EQ(incircle(b, a, c, {down(d.x), d.y}), -1) << "clockwise triple flips the sign";
      EXPECT_EQ(orient2d(a, b, c), 1);
    }
  }
  // A unit square's corners, and a square grid's cells, are cocircular.
  EXPECT_EQ(incircle({0, 0}, {1, 0}, {1, 1}, {0, 1}), 0);
  EXPECT_EQ(incircle({0x1p30, 0x1p30}, {0x1p30 + 1, 0x1p30}, {0x1p30 + 1, 0x1p30 + 1}, {0x1p30, 0x1p30 + 1}), 0);
  EXPECT_EQ(incircle({0x1p30, 0x1p30}, {0x1p30 + 1, 0x1p30}, {0x1p30 + 1, 0x1p30 + 1}, {0x1p30, up(0x1p30 + 1)}), -1);
}

// Integer points far from the origin on a circle with many lattice points (x^2 + y^2 = r^2 for
// r = 5 * 13 * 17 * 29: exactly cocircular), and integer points rounded from a circle (near it):
// exact answers from 128-bit integers; plain floating point misses many.
TEST(Predicates, IncircleOnIntegerPointsOnAndNearACircle) {
  const std::int64_t r = 5 * 13 * 17 * 29;
  const double base = 0x1p27;
  std::vector<Point2> lattice;
  for (std::int64_t x = -r; x <= r; ++x) {
    const auto y = static_cast<std::int64_t>(std::llround(std::sqrt(static_cast<double>(r * r - x * x))));
    if (x * x + y * y != r * r) continue;
    lattice.push_back({base + static_cast<double>(x), base + static_cast<double>(y)});
    if (y != 0) lattice.push_back({base + static_cast<double>(x), base - static_cast<double>(y)});
  }
  ASSERT_GT(lattice.size(), 50u);
  std::mt19937_64 rng(1997);
  int naiveWrong = 0, zeros = 0;
  for (int k = 0; k < 40000; ++k) {
    Point2 q[4];
    if (k % 2 == 0) {
      for (Point2& p : q) p = lattice[rng() % lattice.size()];
    } else {
      const double radius = 1000 + static_cast<double>(rng() % 100000);
      for (Point2& p : q) {
        const double angle = std::ldexp(static_cast<double>(rng() >> 11), -53) * 6.283185307179586;
        p = {base + std::round(radius * std::cos(angle)), base + std::round(radius * std::sin(angle))};
      }
    }
    if (orient2d(q[0], q[1], q[2]) == 0) continue;
    const int expected = incircleExactInt(q[0], q[1], q[2], q[3]);
    ASSERT_EQ(incircle(q[0], q[1], q[2], q[3]), expected) << k;
    ASSERT_EQ(incircle(q[1], q[2], q[0], q[3]), expected);
    ASSERT_EQ(incircle(q[1], q[0], q[2], q[3]), -expected);
    naiveWrong += incircleNaive(q[0], q[1], q[2], q[3]) != expected ? 1 : 0;
    zeros += expected == 0 ? 1 : 0;
  }
  EXPECT_GT(zeros, 10000);
  EXPECT_GT(naiveWrong, 1000);
}

// Magnitudes from 1e-30 to 1e30 (and 2^-198, 2^198, near the documented range's ends): near-collinear
// triples and near-cocircular quadruples, against CGAL's exact predicates.
TEST(Predicates, AgreeWithCgalOnRandomNearDegenerateInputs) {
  std::mt19937_64 rng(2024);
  std::uniform_real_distribution<double> unit(-1, 1);
  auto perturb = [&](double v) {
    const int k = static_cast<int>(rng() % 5) - 2;
    return k > 0 ? up(v, k) : down(v, -k);
  };
  int orientNaiveWrong = 0, incircleNaiveWrong = 0, orientZeros = 0, incircleZeros = 0;
  const std::vector<double> magnitudes = {0x1p-198, 1e-30, 1e-8, 1.0, 640.0, 1e8, 1e30, 0x1p198};
  for (int k = 0; k < 200000; ++k) {
    const double m = magnitudes[static_cast<std::size_t>(k) % magnitudes.size()];
    const Point2 a{m * unit(rng), m * unit(rng)}, b{m * unit(rng), m * unit(rng)};
    const double t = unit(rng) * 2;
    const Point2 c{perturb(a.x + t * (b.x - a.x)), perturb(a.y + t * (b.y - a.y))};
    const int expected = cgalOrientation(a, b, c);
    ASSERT_EQ(orient2d(a, b, c), expected) << k;
    ASSERT_EQ(signOf(orient2dValue(a, b, c)), expected);
    orientNaiveWrong += orientNaive(a, b, c) != expected ? 1 : 0;
    orientZeros += expected == 0 ? 1 : 0;

    const Point2 centre{m * unit(rng), m * unit(rng)};
    const double r = m * (0.01 + std::fabs(unit(rng)));
    auto onCircle = [&] {
      const double angle = 3.141592653589793 * unit(rng);
      return Point2{perturb(centre.x + r * std::cos(angle)), perturb(centre.y + r * std::sin(angle))};
    };
    const Point2 p = onCircle(), q = onCircle(), s = onCircle(), d = onCircle();
    const int inside = cgalIncircle(p, q, s, d);
    ASSERT_EQ(incircle(p, q, s, d), inside) << k;
    incircleNaiveWrong += incircleNaive(p, q, s, d) != inside ? 1 : 0;
    incircleZeros += inside == 0 ? 1 : 0;
  }
  std::printf("plain floating point wrong: orientation %d, incircle %d of 200000; exact zeros %d, %d\n",
              orientNaiveWrong, incircleNaiveWrong, orientZeros, incircleZeros);
  EXPECT_GT(orientNaiveWrong, 100);
  EXPECT_GT(incircleNaiveWrong, 100);
}

// Differences that are not exact in floating point (coordinates of very different magnitude)
// take the exact stages: near-collinear triples with one point near 2^19 and one near 2^-30
// (every coordinate a multiple of 2^-40, so the integer oracle applies), and near-cocircular
// quadruples on a circle through the origin with one point close to it, against CGAL.
TEST(Predicates, InexactDifferencesTakeTheExactStages) {
  std::mt19937_64 rng(53);
  auto perturb = [&](double v) {
    const int k = static_cast<int>(rng() % 5) - 2;
    return k > 0 ? up(v, k) : down(v, -k);
  };
  std::uniform_real_distribution<double> unit(0, 1);
  for (int k = 0; k < 20000; ++k) {
    auto big = [&] { return std::ldexp(0x1p52 + static_cast<double>(rng() >> 12), -34); };  // in [2^18, 2^19)
    const Point2 a{big(), big()};
    const Point2 b{std::ldexp(static_cast<double>(rng() % 1024), -40),
                   std::ldexp(static_cast<double>(rng() % 1024), -40)};
    const double t = 0.9 * unit(rng);
    const Point2 c{perturb(a.x + t * (b.x - a.x)), perturb(a.y + t * (b.y - a.y))};
    const int expected = orientExactInt(a, b, c, 40);
    ASSERT_EQ(orient2d(a, b, c), expected) << k;
    ASSERT_EQ(orient2d(b, c, a), expected);
    ASSERT_EQ(cgalOrientation(a, b, c), expected);
  }
  int zeros = 0;
  for (int k = 0; k < 20000; ++k) {
    const double radius = std::ldexp(1.0 + unit(rng), static_cast<int>(rng() % 40));
    auto onCircle = [&](double angle) {  // the circle of centre (radius, 0) through the origin
      return Point2{perturb(radius + radius * std::cos(angle)), perturb(radius * std::sin(angle))};
    };
    const Point2 a = onCircle(3.141592653589793 - 1e-7 * unit(rng));  // within about 1e-7 radius of the origin
    const Point2 b = onCircle(-2.5 * unit(rng)), c = onCircle(0.3 + 2.5 * unit(rng)), d = onCircle(2.9 - unit(rng));
    const int expected = cgalIncircle(a, b, c, d);
    ASSERT_EQ(incircle(a, b, c, d), expected) << k;
    ASSERT_EQ(incircle(c, a, b, d), expected);
    zeros += expected == 0 ? 1 : 0;
  }
  std::printf("inexact-difference incircle cases on the circle exactly: %d of 20000\n", zeros);
}

}  // namespace
