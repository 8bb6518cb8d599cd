// Route sampling, the smoothed heading and the simulated drive, against exact answers.
#include <clearroute/drive.h>

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <numbers>

using namespace clearroute;

namespace {

constexpr double kPi = std::numbers::pi;

Route fromPoints(const std::vector<Enu>& pts) {
  Route r;
  r.points = pts;
  double s = 0;
  for (std::size_t i = 0; i < pts.size(); ++i) {
    if (i > 0) {
      const Enu& a = pts[i - 1];
      const Enu& b = pts[i];
      s += std::sqrt((b.e - a.e) * (b.e - a.e) + (b.n - a.n) * (b.n - a.n) + (b.u - a.u) * (b.u - a.u));
    }
    r.distanceM.push_back(s);
  }
  r.lengthM = s;
  return r;
}

/// A straight line at `heading`, rising `grade` m per m, cut into unequal segments.
Route straight(double heading, double lengthM, double grade = 0) {
  std::vector<Enu> pts;
  double h = 0;
  for (int i = 0; h < lengthM; ++i) {
    pts.push_back({50 + h * std::cos(heading), 70 + h * std::sin(heading), 900 + grade * h});
    h += 7 + (i % 5) * 13.5;
  }
  pts.push_back({50 + lengthM * std::cos(heading), 70 + lengthM * std::sin(heading), 900 + grade * lengthM});
  return fromPoints(pts);
}

/// North for `legM`, a right-hand half circle of radius `radiusM` (through east), south for `legM`.
Route hairpin(double legM, double radiusM, int arcSegments) {
  std::vector<Enu> pts;
  for (int i = 0; i <= 20; ++i) pts.push_back({0, -legM + legM * i / 20, 0});
  for (int i = 1; i <= arcSegments; ++i) {
    const double a = kPi - kPi * i / arcSegments;  // from the west end of the circle over the top
    pts.push_back({radiusM + radiusM * std::cos(a), radiusM * std::sin(a), 0});
  }
  for (int i = 1; i <= 20; ++i) pts.push_back({2 * radiusM, -legM * i / 20, 0});
  return fromPoints(pts);
}

Route circle(double radiusM, int segments) {
  std::vector<Enu> pts;
  for (int i = 0; i <= segments; ++i) {
    const double a = 2 * kPi * i / segments;
    pts.push_back({radiusM * std::cos(a), radiusM * std::sin(a), 0});
  }
  return fromPoints(pts);
}

double dist(const Enu& a, const Enu& b) { return std::sqrt((a.e - b.e) * (a.e - b.e) + (a.n - b.n) * (a.n - b.n) + (a.u - b.u) * (a.u - b.u)); }

double angleDiff(double a, double b) { return std::remainder(a - b, 2 * kPi); }

}  // namespace

TEST(Drive, PointAtDistance) {
  const Route r = fromPoints({{0, 0, 0}, {30, 40, 0}, {30, 40, 100}});  // 50 m, then 100 m up
  const Enu a = pointAtDistance(r, 25);
  EXPECT_DOUBLE_EQ(a.e, 15);
  EXPECT_DOUBLE_EQ(a.n, 20);
  const Enu b = pointAtDistance(r, 100);
  EXPECT_DOUBLE_EQ(b.e, 30);
  EXPECT_DOUBLE_EQ(b.u, 50);
  EXPECT_DOUBLE_EQ(pointAtDistance(r, -5).e, 0);   // clamped to the start
  EXPECT_DOUBLE_EQ(pointAtDistance(r, 1e9).u, 100);  // clamped to the end
  EXPECT_DOUBLE_EQ(pointAtDistance(r, std::nan("")).n, 0);
  EXPECT_DOUBLE_EQ(pointAtDistance(Route{}, 3).e, 0);
  // distanceM that does not match the points is recomputed, never read out of bounds.
  Route bad = r;
  bad.distanceM.pop_back();
  EXPECT_DOUBLE_EQ(pointAtDistance(bad, 100).u, 50);
}

TEST(Drive, SmoothedHeadingOnStraightRouteIsTheRouteDirection) {
  for (const double heading : {0.0, 0.3, kPi / 2, -2.2, kPi - 1e-3}) {
    const Route r = straight(heading, 3000, 0.08);
    for (const double d : {0.0, 10.0, 449.0, 1500.0, 2999.0, 3000.0})
      for (const double sigma : {0.0, 50.0, 150.0, 5000.0})
        EXPECT_NEAR(angleDiff(smoothedHeading(r, d, sigma), heading), 0.0, 1e-12)
            << "heading " << heading << " d " << d << " sigma " << sigma;
  }
  // Across the +-pi cut: segments alternating just above and below west average to west.
  const Route west = fromPoints({{0, 0, 0}, {-100, 1e-9, 0}, {-200, 0, 0}, {-300, 1e-9, 0}});
  EXPECT_NEAR(std::abs(smoothedHeading(west, 150, 150)), kPi, 1e-9);
}

TEST(Drive, SmoothedHeadingIsContinuousOnAHairpin) {
  const double sigma = 150, radius = 15;
  const Route r = hairpin(2000, radius, 36);
  const double apex = 2000 + 36 * radius * std::sin(kPi / 72);  // half the 36-gon arc
  // Far before and after the hairpin the heading is the road's.
  EXPECT_NEAR(angleDiff(smoothedHeading(r, apex - 3 * sigma - 100, sigma), kPi / 2), 0.0, 1e-12);
  EXPECT_NEAR(angleDiff(smoothedHeading(r, apex + 3 * sigma + 100, sigma), -kPi / 2), 0.0, 1e-12);
  // The heading turns by (turning in the window) * g(0) / (mass of the +-3 sigma window) per metre
  // at most: pi / (sigma sqrt(2 pi) erf(3 / sqrt 2)) = 0.48 deg/m for sigma 150 m.
  const double bound10 = 10 * kPi / (sigma * std::sqrt(2 * kPi) * std::erf(3 / std::numbers::sqrt2));
  double maxStep = 0, maxRawStep = 0, previous = smoothedHeading(r, 1000, sigma), previousRaw = smoothedHeading(r, 1000, 0);
  for (double d = 1010; d <= r.lengthM - 1000; d += 10) {
    const double h = smoothedHeading(r, d, sigma), raw = smoothedHeading(r, d, 0);
    maxStep = std::max(maxStep, std::abs(angleDiff(h, previous)));
    maxRawStep = std::max(maxRawStep, std::abs(angleDiff(raw, previousRaw)));
    previous = h;
    previousRaw = raw;
  }
  EXPECT_LE(maxStep, bound10 * (1 + 1e-9));
  EXPECT_GT(maxStep, 0.5 * bound10);    // it does turn, at close to the bound's rate at the apex
  EXPECT_GT(maxRawStep, 5 * bound10);  // the road itself turns far faster (40 deg per 10 m)
  // Fine sampling: no jump anywhere (0.1 m steps).
  previous = smoothedHeading(r, apex - 600, sigma);
  for (double d = apex - 599.9; d <= apex + 600; d += 0.1) {
    const double h = smoothedHeading(r, d, sigma);
    EXPECT_LE(std::abs(angleDiff(h, previous)), 0.1 * bound10 / 10 * (1 + 1e-6)) << d;
    previous = h;
  }
  // At the apex, by symmetry, the heading is east.
  EXPECT_NEAR(smoothedHeading(r, apex, sigma), 0.0, 1e-9);
}

TEST(Drive, FrameCountAndSpacing) {
  struct Case {
    double length, speedKmh, fps;
    int frames;
  };
  // 1000 m at 36 km/h = 100 s; 1005 m = 100.5 s; 1000 m at 50 km/h = 72 s (fp: 719.99...).
  for (const Case c : {Case{1000, 36, 10, 1001}, Case{1005, 36, 10, 1006}, Case{1000, 50, 10, 721},
                       Case{1000, 50, 4, 289}, Case{999.9, 36, 1, 100}}) {
    const Route r = straight(0.25, c.length);
    DriveOptions o;
    o.speedKmh = c.speedKmh;
    o.framesPerSecond = c.fps;
    const auto drive = simulateDrive(r, o);
    ASSERT_TRUE(drive.ok()) << drive.errors.joinedErrors();
    const auto& f = *drive.value;
    const double duration = r.lengthM / (c.speedKmh / 3.6);
    EXPECT_NEAR(r.lengthM, c.length, 1e-9);
    ASSERT_EQ(static_cast<int>(f.size()), c.frames) << c.length << " " << c.speedKmh << " " << c.fps;
    EXPECT_EQ(static_cast<int>(f.size()), static_cast<int>(std::floor(duration * c.fps + 1e-9)) + 1);
    const double spacing = c.speedKmh / 3.6 / c.fps;
    for (std::size_t i = 0; i < f.size(); ++i) {
      EXPECT_EQ(f[i].index, static_cast<int>(i));
      EXPECT_NEAR(f[i].timeS, static_cast<double>(i) / c.fps, 1e-12);
      EXPECT_NEAR(f[i].distanceM, spacing * static_cast<double>(i), 1e-9);
      EXPECT_LE(f[i].distanceM, r.lengthM);
      if (i > 0) {
        EXPECT_NEAR(dist(f[i].car, f[i - 1].car), spacing, 1e-9);
      }
      EXPECT_NEAR(angleDiff(f[i].headingRad, 0.25), 0.0, 1e-12);
    }
  }
}

TEST(Drive, StartEndAndDegenerateDrives) {
  const Route r = straight(1.0, 2000);
  DriveOptions o;
  o.speedKmh = 36;
  o.startM = 100;
  o.endM = 600;
  const auto d = simulateDrive(r, o);
  ASSERT_TRUE(d.ok());
  ASSERT_EQ(d.value->size(), 501u);
  EXPECT_DOUBLE_EQ(d.value->front().distanceM, 100);
  EXPECT_NEAR(d.value->back().distanceM, 600, 1e-9);
  EXPECT_NEAR(dist(d.value->front().car, pointAtDistance(r, 100)), 0, 1e-12);
  o.endM = 100;  // zero length: one frame
  ASSERT_EQ(simulateDrive(r, o).value->size(), 1u);
  const auto single = simulateDrive(fromPoints({{5, 6, 7}}), DriveOptions{});
  ASSERT_TRUE(single.ok());
  ASSERT_EQ(single.value->size(), 1u);
  EXPECT_EQ(single.value->front().car.u, 7);
}

TEST(Drive, GnssInterpolationIsExactOnAStraightRoute) {
  const Route r = straight(-0.8, 1500, 0.07);  // straight in 3D: a constant grade
  DriveOptions exact, gnss;
  gnss.gnss = true;
  for (const double hz : {1.0, 2.0, 0.7}) {
    gnss.gnssHz = hz;
    const auto a = simulateDrive(r, exact), b = simulateDrive(r, gnss);
    ASSERT_TRUE(a.ok() && b.ok());
    ASSERT_EQ(a.value->size(), b.value->size());
    for (std::size_t i = 0; i < a.value->size(); ++i) {
      EXPECT_NEAR(dist((*a.value)[i].car, (*b.value)[i].car), 0, 1e-9) << i;
      EXPECT_EQ((*a.value)[i].distanceM, (*b.value)[i].distanceM);
      EXPECT_EQ((*a.value)[i].headingRad, (*b.value)[i].headingRad);
    }
  }
}

TEST(Drive, GnssInterpolationOnACurveIsWithinTheSagitta) {
  const double radius = 200;
  const Route r = circle(radius, 2520);  // 0.4987 m segments
  DriveOptions exact, gnss;
  gnss.gnss = true;
  const auto a = simulateDrive(r, exact), b = simulateDrive(r, gnss);
  ASSERT_TRUE(a.ok() && b.ok());
  ASSERT_EQ(a.value->size(), b.value->size());
  const double chord = 50 / 3.6 / gnss.gnssHz;  // arc length between fixes, metres
  const double sagitta = radius * (1 - std::cos(chord / (2 * radius)));
  const double segment = r.distanceM[1];
  const double polygonSagitta = segment * segment / (8 * radius);
  double worst = 0;
  for (std::size_t i = 0; i < a.value->size(); ++i) {
    const double e = dist((*a.value)[i].car, (*b.value)[i].car);
    worst = std::max(worst, e);
    if (i % 10 == 0) {
      EXPECT_NEAR(e, 0, 1e-9) << "a fix: frame " << i;  // 10 fps, 1 Hz
    }
  }
  EXPECT_LE(worst, sagitta + polygonSagitta + 1e-9);
  EXPECT_GT(worst, 0.9 * sagitta);  // frames half-way between fixes are on the chord
}

TEST(Drive, InvalidOptionsGiveErrors) {
  const Route r = straight(0, 1000);
  auto fails = [&](const DriveOptions& o) { return !simulateDrive(r, o).ok() && simulateDrive(r, o).errors.hasErrors(); };
  EXPECT_FALSE(fails(DriveOptions{}));
  for (const double bad : {0.0, -5.0, std::nan(""), std::numeric_limits<double>::infinity()}) {
    DriveOptions o;
    o.speedKmh = bad;
    EXPECT_TRUE(fails(o));
    o = DriveOptions{};
    o.framesPerSecond = bad;
    EXPECT_TRUE(fails(o));
    o = DriveOptions{};
    o.gnss = true;
    o.gnssHz = bad;
    EXPECT_TRUE(fails(o));
    o.gnss = false;  // the rate is ignored without gnss
    EXPECT_FALSE(fails(o));
  }
  DriveOptions o;
  o.startM = -1;
  EXPECT_TRUE(fails(o));
  o.startM = 1000.5;
  EXPECT_TRUE(fails(o));
  o.startM = 500;
  o.endM = 400;
  EXPECT_TRUE(fails(o));
  o.endM = 1001;
  EXPECT_TRUE(fails(o));
  o.endM = -1;  // the route end
  EXPECT_FALSE(fails(o));
  o.headingSmoothingM = -1;
  EXPECT_TRUE(fails(o));
  o = DriveOptions{};
  o.speedKmh = 1e-9;  // far too many frames
  EXPECT_TRUE(fails(o));
  EXPECT_FALSE(simulateDrive(Route{}, DriveOptions{}).ok());
}
