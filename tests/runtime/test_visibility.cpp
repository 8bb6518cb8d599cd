// Route visibility (visibility.h) on scenes with exact answers: a flat plane, and a wall across
// the road whose shadow on the ground (the hidden stretch) follows from similar triangles.
#include <clearroute/drive.h>
#include <clearroute/visibility.h>

#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <vector>

using namespace clearroute;

namespace {

struct Scene {
  std::vector<float> positions, normals;
  std::vector<std::uint32_t> indices;
  void quad(const Enu& a, const Enu& b, const Enu& c, const Enu& d) {  // counter-clockwise from the front
    const auto base = static_cast<std::uint32_t>(positions.size() / 3);
    for (const Enu& p : {a, b, c, d}) {
      positions.insert(positions.end(), {static_cast<float>(p.e), static_cast<float>(p.n), static_cast<float>(p.u)});
      normals.insert(normals.end(), {0.f, 0.f, 1.f});
    }
    indices.insert(indices.end(), {base, base + 1, base + 2, base, base + 2, base + 3});
  }
  RenderMesh mesh() const { return {positions, normals, {}, indices, nullptr}; }
};

Scene groundPlane() {
  Scene s;
  s.quad({-5000, -5000, 0}, {5000, -5000, 0}, {5000, 5000, 0}, {-5000, 5000, 0});
  return s;
}

// The road straight north along e = 0 from n = 0 to n = length at height u, one point per 100 m.
Route straightRoute(double length, double u = 0) {
  Route r;
  for (double n = 0; n <= length + 1e-9; n += 100) {
    r.points.push_back({0, n, u});
    r.distanceM.push_back(n);
    r.tunnel.push_back(0);
  }
  r.lengthM = length;
  return r;
}

// Eye 300 m behind the car (at n = 0) and 300 m up, looking 600 m ahead: the whole 3 km ahead is
// on screen (the bottom of the 60 degree view meets the ground at n = -34, the route's far end is
// below the horizon).
constexpr double kEyeN = -300, kEyeH = 300;
CameraView camera() {
  CameraView c;
  c.view = lookAt(Enu{0, kEyeN, kEyeH}, Enu{0, 600, 0}, Enu{0, 0, 1});
  c.projection = perspective(60, 640.0 / 480.0, 1, 10000);
  return c;
}

FrameBuffers render(const Scene& s, const CameraView& cam) {
  FrameBuffers f;
  const RenderMesh m = s.mesh();
  renderTerrain(cam, std::span(&m, 1), f, {});
  return f;
}

}  // namespace

TEST(RouteVisibility, FlatPlaneStraightRouteIsFullyVisible) {
  const CameraView cam = camera();
  const FrameBuffers f = render(groundPlane(), cam);
  const VisibilityResult r = measureRouteVisibility(cam, f, straightRoute(3000), 0, {});
  EXPECT_EQ(r.samples, 301);  // 0, 10, ..., 3000 m
  EXPECT_EQ(r.visible, 301);
  EXPECT_DOUBLE_EQ(r.visibleFraction, 1.0);
  EXPECT_EQ(r.hiddenStretches, 0);
  EXPECT_EQ(r.firstHiddenDistanceM, -1);
  // From the car at 1 km the look-ahead is clipped by the route's end: 201 samples.
  const VisibilityResult later = measureRouteVisibility(cam, f, straightRoute(3000), 1000, {});
  EXPECT_EQ(later.samples, 201);
  EXPECT_EQ(later.visible, 201);
  // A shorter look-ahead and a coarser spacing.
  const VisibilityResult near = measureRouteVisibility(cam, f, straightRoute(3000), 0, {25, 1000, 2});
  EXPECT_EQ(near.samples, 41);
}

TEST(RouteVisibility, WallAcrossTheRoadHidesItsShadow) {
  // A wall across the road at n = 505, height H. The ground point at n is hidden when the line
  // of sight from the eye passes below the wall top: kEyeH * (n - 505) / (n - kEyeN) < H, i.e.
  // 505 < n < nEnd = (505 * kEyeH - kEyeN * H) / (kEyeH - H). H is chosen so nEnd = 905 falls
  // halfway between samples: samples 510 ... 900 (40 of 301) are hidden.
  const double wallN = 505, nEnd = 905;
  const double H = kEyeH * (nEnd - wallN) / (nEnd - kEyeN);
  Scene s = groundPlane();
  s.quad({-300, wallN, -1}, {300, wallN, -1}, {300, wallN, H}, {-300, wallN, H});  // faces the camera
  const CameraView cam = camera();
  const FrameBuffers f = render(s, cam);
  const VisibilityResult r = measureRouteVisibility(cam, f, straightRoute(3000), 0, {});
  EXPECT_EQ(r.samples, 301);
  const double expectedHidden = std::floor((nEnd - wallN) / 10);  // 40
  EXPECT_NEAR(r.visibleFraction, (301 - expectedHidden) / 301, 0.01);
  EXPECT_EQ(r.hiddenStretches, 1);
  EXPECT_NEAR(r.firstHiddenDistanceM, 510, 10);
  // The same from the car 300 m along: the first hidden sample is 210 m ahead.
  const VisibilityResult later = measureRouteVisibility(cam, f, straightRoute(3000), 300, {});
  EXPECT_EQ(later.hiddenStretches, 1);
  EXPECT_NEAR(later.firstHiddenDistanceM, 210, 10);
  EXPECT_EQ(later.samples, 271);
  EXPECT_NEAR(later.samples - later.visible, expectedHidden, 3);
}

TEST(RouteVisibility, TwoWallsGiveTwoStretches) {
  const CameraView cam = camera();
  Scene s = groundPlane();
  s.quad({-300, 505, -1}, {300, 505, -1}, {300, 505, 40}, {-300, 505, 40});
  s.quad({-300, 1505, -1}, {300, 1505, -1}, {300, 1505, 40}, {-300, 1505, 40});
  const VisibilityResult r = measureRouteVisibility(cam, render(s, cam), straightRoute(3000), 0, {});
  EXPECT_EQ(r.hiddenStretches, 2);
  EXPECT_NEAR(r.firstHiddenDistanceM, 510, 10);
}

TEST(RouteVisibility, BiasIsInMetresAlongTheLineOfSight) {
  const CameraView cam = camera();
  const FrameBuffers f = render(groundPlane(), cam);
  // 5 m under the ground: hidden everywhere with a fixed 2 m bias (the line of sight enters the
  // ground at least 5 m before reaching it).
  const VisibilityResult under = measureRouteVisibility(cam, f, straightRoute(3000, -5), 0, {10, 3000, 2, 0});
  EXPECT_EQ(under.visible, 0);
  EXPECT_EQ(under.hiddenStretches, 1);
  EXPECT_EQ(under.firstHiddenDistanceM, 0);
  // 1 m under the ground at the car (300 m ahead, 300 m down: the sight line meets the ground
  // sqrt(300^2 + 301^2) / 301 = 1.412 m before the point): hidden with 1.3 m of bias, visible with 1.5 m.
  Route r = straightRoute(0, -1);
  EXPECT_EQ(measureRouteVisibility(cam, f, r, 0, {10, 0, 1.3, 0}).visible, 0);
  EXPECT_EQ(measureRouteVisibility(cam, f, r, 0, {10, 0, 1.5, 0}).visible, 1);
}

// The slope-scaled part of the bias (render.h kDefaultDepthSlopeBiasPx): far away the ground is
// seen at grazing angles and one pixel spans tens of metres of depth, so a point 1.5 m under it is
// less than a quarter pixel's depth behind it and counts as visible; nearer it stays hidden (and
// with the fixed 2 m bias alone it is hidden everywhere).
// Each sample's verdict is predicted from the geometry: the sight line to a point h under the
// ground, from an eye H above it, enters the ground a fraction h / (H + h) of its length before it.
TEST(RouteVisibility, BiasGrowsWithTheTerrainsDepthChangePerPixel) {
  const CameraView cam = camera();
  const FrameBuffers f = render(groundPlane(), cam);
  constexpr double kUnder = 1.5;
  const Route r = straightRoute(3000, -kUnder);
  EXPECT_EQ(measureRouteVisibility(cam, f, r, 0, {10, 3000, 2, 0}).visible, 0);
  const VisibilityOptions o;  // 2 m plus a quarter pixel of depth change
  int expectedVisible = 0, undecided = 0, samples = 0, nearHidden = 0, farVisible = 0;
  for (double d = 0; d <= 3000; d += o.sampleSpacingM) {
    const Enu p = pointAtDistance(r, d);
    const ScreenPoint s = projectToScreen(cam, p);
    if (!s.inFront || s.x < 0 || s.y < 0 || s.x >= cam.width || s.y >= cam.height) continue;
    ++samples;
    const double sight = std::hypot(p.e, p.n - kEyeN, p.u - kEyeH);
    const double entry = sight * kUnder / (kEyeH + kUnder);
    const double bias = o.depthBiasM + o.depthSlopeBiasPx * terrainDepthSlopeM(cam, f, s.x, s.y);
    // Samples within the depth buffer's resolution of the threshold (float depth: about half a
    // metre at 3 km) are left out of the prediction.
    if (std::abs(bias - entry) < 0.5 + 0.02 * entry) {
      ++undecided;
      continue;
    }
    if (bias > entry) ++expectedVisible;
    if (d < 1500 && bias < entry) ++nearHidden;
    if (d > 2700 && bias > entry) ++farVisible;
  }
  const VisibilityResult v = measureRouteVisibility(cam, f, r, 0, o);
  EXPECT_EQ(v.samples, samples);
  EXPECT_GT(nearHidden, 0);
  EXPECT_GT(farVisible, 0);
  EXPECT_GE(v.visible, expectedVisible);
  EXPECT_LE(v.visible, expectedVisible + undecided);
}

TEST(RouteVisibility, TunnelsAndOffScreenSamplesAreNotCounted) {
  const CameraView cam = camera();
  const FrameBuffers f = render(groundPlane(), cam);
  // A tunnel from the portal at 1000 m to the one at 1500 m (its points flagged), 20 m under the
  // ground between them: not counted. (distanceM stays the horizontal one: only its order matters.)
  Route r = straightRoute(3000);
  for (std::size_t i = 0; i < r.points.size(); ++i)
    if (r.distanceM[i] >= 1000 && r.distanceM[i] <= 1500) {
      if (r.distanceM[i] > 1000 && r.distanceM[i] < 1500) r.points[i].u = -20;
      r.tunnel[i] = 1;
    }
  const VisibilityResult t = measureRouteVisibility(cam, f, r, 0, {});
  EXPECT_EQ(t.samples, 301 - 51);
  EXPECT_EQ(t.visible, t.samples);
  EXPECT_EQ(t.hiddenStretches, 0);
  // Turning off screen: a route going east from the car leaves the view; samples there are skipped.
  Route east;
  for (int k = 0; k <= 30; ++k) {
    east.points.push_back({100.0 * k, 0, 0});
    east.distanceM.push_back(100.0 * k);
    east.tunnel.push_back(0);
  }
  east.lengthM = 3000;
  const VisibilityResult e = measureRouteVisibility(cam, f, east, 0, {});
  EXPECT_GT(e.samples, 0);
  EXPECT_LT(e.samples, 40);
  EXPECT_EQ(e.visible, e.samples);
}

TEST(RouteVisibility, BadInputGivesNoSamples) {
  const CameraView cam = camera();
  const FrameBuffers f = render(groundPlane(), cam);
  Route r = straightRoute(3000);
  r.distanceM.pop_back();
  EXPECT_EQ(measureRouteVisibility(cam, f, r, 0, {}).samples, 0);
  EXPECT_EQ(measureRouteVisibility(cam, f, Route{}, 0, {}).samples, 0);
  EXPECT_EQ(measureRouteVisibility(cam, f, straightRoute(3000), 0, {0, 3000, 2}).samples, 0);
  EXPECT_EQ(measureRouteVisibility(cam, f, straightRoute(3000), std::nan(""), {}).samples, 0);
  EXPECT_EQ(measureRouteVisibility(cam, FrameBuffers{}, straightRoute(3000), 0, {}).samples, 0);
  EXPECT_DOUBLE_EQ(measureRouteVisibility(cam, f, Route{}, 0, {}).visibleFraction, 1.0);
}

// The sample list is the metric's own verdict per sample: as many hidden as the counts say, in
// one run exactly where the wall's shadow lies, each at its projected pixel; tunnel samples are
// listed as not counted; a reused list is cleared.
TEST(RouteVisibility, SampleListIsTheMetricsVerdict) {
  const double wallN = 505, nEnd = 905;
  const double H = kEyeH * (nEnd - wallN) / (nEnd - kEyeN);
  Scene s = groundPlane();
  s.quad({-300, wallN, -1}, {300, wallN, -1}, {300, wallN, H}, {-300, wallN, H});
  const CameraView cam = camera();
  const FrameBuffers f = render(s, cam);
  std::vector<RouteSample> list;
  const VisibilityResult r = measureRouteVisibility(cam, f, straightRoute(3000), 0, {}, list);
  const VisibilityResult plain = measureRouteVisibility(cam, f, straightRoute(3000), 0, {});
  EXPECT_EQ(r.samples, plain.samples);
  EXPECT_EQ(r.visible, plain.visible);
  ASSERT_EQ(list.size(), 301u);
  int hidden = 0;
  for (std::size_t k = 0; k < list.size(); ++k) {
    const RouteSample& sample = list[k];
    EXPECT_DOUBLE_EQ(sample.aheadM, 10.0 * static_cast<double>(k));
    EXPECT_DOUBLE_EQ(sample.point.n, sample.aheadM);
    ASSERT_NE(sample.state, SampleState::NotCounted);
    const ScreenPoint p = projectToScreen(cam, sample.point);
    EXPECT_NEAR(sample.x, p.x, 1e-6);
    EXPECT_NEAR(sample.y, p.y, 1e-6);
    if (sample.state == SampleState::Hidden) {
      ++hidden;
      EXPECT_GT(sample.aheadM, wallN - 10) << k;  // the shadow, within one sample of its ends
      EXPECT_LT(sample.aheadM, nEnd + 10) << k;
    }
  }
  EXPECT_EQ(hidden, r.samples - r.visible);
  EXPECT_GE(hidden, 38);

  // Tunnel samples are listed, not counted; the same list, reused, holds only this call's samples.
  Route t = straightRoute(3000);
  for (std::size_t i = 0; i < t.points.size(); ++i)
    if (t.distanceM[i] >= 1000 && t.distanceM[i] <= 1500) t.tunnel[i] = 1;
  const VisibilityResult inTunnel = measureRouteVisibility(cam, render(groundPlane(), cam), t, 0, {}, list);
  ASSERT_EQ(list.size(), 301u);
  int notCounted = 0;
  for (const RouteSample& sample : list) {
    const bool tunnel = sample.aheadM >= 1000 && sample.aheadM <= 1500;
    EXPECT_EQ(sample.state == SampleState::NotCounted, tunnel) << sample.aheadM;
    notCounted += sample.state == SampleState::NotCounted;
  }
  EXPECT_EQ(notCounted, 51);
  EXPECT_EQ(inTunnel.samples, 301 - 51);

  // Bad input: no samples listed.
  measureRouteVisibility(cam, f, Route{}, 0, {}, list);
  EXPECT_TRUE(list.empty());
}
