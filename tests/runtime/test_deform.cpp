// The occlusion-free deformation (deform.h, select_landmarks.h) on cases with known answers:
// unprojection at equal depth, Gaussian weights, blending on one knot grid, the area's weight,
// landmark selection, the flattening of a point, mesh rasters, and an analytic ridge in front of a
// straight road that the perspective view partly hides and the deformed view shows.
#include <clearroute/camera.h>
#include <clearroute/deform.h>
#include <clearroute/drive.h>
#include <clearroute/occlusion_free_view.h>
#include <clearroute/render.h>
#include <clearroute/visibility.h>

#include "deform/deform_frame.h"
#include "deform/mba.h"
#include "deform/select_landmarks.h"
#include "deform/sight_lines.h"
#include "deform/temporal_blend.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <limits>
#include <memory>
#include <numbers>
#include <random>
#include <vector>

using namespace clearroute;
using namespace clearroute::detail;  // the deformation's private steps (runtime/src/deform/)

namespace {

constexpr double kPi = std::numbers::pi;

CameraView navCamera(const Enu& car, double headingRad) {
  auto c = navigationCamera(NavCameraOptions{}, car, headingRad);
  EXPECT_TRUE(c.ok());
  return *c.value;
}

// A regular grid tile: x0..x0 + (n - 1) * step east, y0.. north, height h(e, n).
template <typename F>
TileMesh gridTile(double x0, double y0, double step, int n, F h) {
  TileMesh t;
  for (int j = 0; j < n; ++j)
    for (int i = 0; i < n; ++i) {
      const double e = x0 + i * step, nn = y0 + j * step;
      const double gx = (h(e + 1, nn) - h(e - 1, nn)) / 2, gy = (h(e, nn + 1) - h(e, nn - 1)) / 2;
      const double l = std::sqrt(gx * gx + gy * gy + 1);
      t.positions.insert(t.positions.end(), {static_cast<float>(e), static_cast<float>(nn), static_cast<float>(h(e, nn))});
      t.normals.insert(t.normals.end(), {static_cast<float>(-gx / l), static_cast<float>(-gy / l), static_cast<float>(1 / l)});
      t.texcoords.insert(t.texcoords.end(), {static_cast<float>(i) / static_cast<float>(n - 1), 1 - static_cast<float>(j) / static_cast<float>(n - 1)});
    }
  for (int j = 0; j + 1 < n; ++j)
    for (int i = 0; i + 1 < n; ++i) {
      const auto v = static_cast<std::uint32_t>(j * n + i), w = static_cast<std::uint32_t>(n);
      t.indices.insert(t.indices.end(), {v, v + 1, v + w + 1, v, v + w + 1, v + w});
    }
  return t;
}

// The road straight north along e = 0 from n = n0 to n1, one point every 10 m, draped on h.
template <typename F>
Route straightRoute(double n0, double n1, F h) {
  Route r;
  for (double n = n0; n <= n1 + 1e-9; n += 10) {
    r.points.push_back({0, n, h(0.0, n)});
    r.distanceM.push_back(r.points.size() == 1 ? 0 : r.distanceM.back() + std::hypot(10.0, r.points.back().u -
                                                                                          r.points[r.points.size() - 2].u));
    r.tunnel.push_back(0);
    r.pointIds.push_back(static_cast<std::int64_t>(r.points.size()));
  }
  r.lengthM = r.distanceM.back();
  return r;
}

}  // namespace

TEST(Deform, UnprojectionAtEqualDepthInvertsTheProjection) {
  const CameraView c = navCamera({100, 200, 1500}, 0.7);
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(-3000, 3000);
  for (int k = 0; k < 200; ++k) {
    const Enu p{100 + u(rng), 200 + u(rng), 1500 + u(rng) / 6};
    const double depth = eyeDepthM(c, p);
    if (!(depth > c.projection[14] / 1e6)) continue;  // behind the eye
    const ScreenPoint s = projectToScreen(c, p);
    const Enu w = unprojectAtEyeDepth(c, s.x, s.y, depth);
    EXPECT_NEAR(w.e, p.e, 1e-6 * depth);
    EXPECT_NEAR(w.n, p.n, 1e-6 * depth);
    EXPECT_NEAR(w.u, p.u, 1e-6 * depth);
  }
  // A pixel moved at equal depth keeps the distance from the screen (Fig. 9).
  const Enu p{600, 1500, 1500};
  const ScreenPoint s = projectToScreen(c, p);
  const Enu w = unprojectAtEyeDepth(c, s.x + 25, s.y - 40, eyeDepthM(c, p));
  EXPECT_NEAR(eyeDepthM(c, w), eyeDepthM(c, p), 1e-6);
  const ScreenPoint sw = projectToScreen(c, w);
  EXPECT_NEAR(sw.x, s.x + 25, 1e-6);
  EXPECT_NEAR(sw.y, s.y - 40, 1e-6);
  EXPECT_TRUE(std::isnan(unprojectAtEyeDepth(c, 10, 10, -5).e));
}

TEST(Deform, EyeDepthFromDepthBufferValues) {
  const CameraView c = navCamera({0, 0, 0}, 0);
  for (const Enu p : {Enu{500, 0, 0}, Enu{3000, 400, 200}, Enu{9000, -2000, 100}}) {
    const double d01 = biasedDepth01(c, p, 0);
    EXPECT_NEAR(eyeDepthFromDepth01(c, d01), eyeDepthM(c, p), 1e-6 * eyeDepthM(c, p));
  }
  CameraView ortho = c;
  ortho.projection = orthographic(-100, 100, -80, 80, 1, 5000);
  const Enu p{400, 50, -30};
  EXPECT_NEAR(eyeDepthFromDepth01(ortho, biasedDepth01(ortho, p, 0)), eyeDepthM(ortho, p), 1e-6);
}

TEST(Deform, GaussianWeightsSumToOneAndAreSymmetric) {
  // At a keyframe: the paper's 2M + 1 weights (the extra last one is 0), symmetric, peaked.
  const std::vector<double> w = gaussianWeights(kDefaultTemporalM, 2);
  ASSERT_EQ(w.size(), 10u);
  EXPECT_EQ(w[9], 0);
  double sum = 0;
  for (double x : w) sum += x;
  EXPECT_NEAR(sum, 1, 1e-15);
  for (int k = 0; k < 4; ++k) {
    EXPECT_DOUBLE_EQ(w[static_cast<std::size_t>(k)], w[static_cast<std::size_t>(8 - k)]);
    EXPECT_LT(w[static_cast<std::size_t>(k)], w[static_cast<std::size_t>(k + 1)]);
  }
  // Gaussian minus its value at M + 1 = 5: (exp(-16/8) - exp(-25/8)) / (1 - exp(-25/8)).
  EXPECT_NEAR(w[8] / w[4], (std::exp(-2.0) - std::exp(-25.0 / 8)) / (1 - std::exp(-25.0 / 8)), 1e-12);
  // Between keyframes the weights move continuously: just before the next keyframe they equal the
  // next keyframe's weights shifted by one.
  const std::vector<double> late = gaussianWeights(kDefaultTemporalM, 2, 1 - 1e-9);
  for (std::size_t k = 1; k < late.size(); ++k) EXPECT_NEAR(late[k], w[k - 1], 1e-8);
  EXPECT_NEAR(late[0], 0, 1e-8);
  const std::vector<double> half = gaussianWeights(kDefaultTemporalM, 2, 0.5);
  for (std::size_t k = 0; k < 5; ++k) EXPECT_DOUBLE_EQ(half[k], half[9 - k]);  // symmetric about 0.5
  EXPECT_EQ(gaussianWeights(0, 2), (std::vector<double>{1.0, 0.0}));
  EXPECT_EQ(gaussianWeights(3, 0), (std::vector<double>{1.0, 0.0}));
}

TEST(Deform, BlendingFieldsOnOneKnotGridIsTheWeightedSum) {
  // Two frames' fields, their domains 3 knots apart.
  std::vector<MbaPoint> pts = {{100, 100}, {400, 250}, {700, 600}};
  std::vector<double> a = {1, -0.5, 0.25}, b = {0.2, 0.8, -1};
  auto fa = fitMba(pts, a, 1, 0, 0, 20, 64, 64);
  auto fb = fitMba(pts, b, 1, 60, 0, 20, 64, 64);
  ASSERT_TRUE(fa.ok() && fb.ok());
  const MbaLattice* fields[3] = {&fa.value->lattice, nullptr, &fb.value->lattice};
  const double weights[3] = {0.25, 0.5, 0.25};
  auto blended = blendFields(fa.value->lattice, fields, weights);
  ASSERT_TRUE(blended.ok()) << blended.errors.joinedErrors();
  // The missing frame's weight is shared out: 0.5 and 0.5.
  for (const MbaPoint p : {MbaPoint{300, 300}, MbaPoint{650, 500}, MbaPoint{900, 1000}}) {
    const double want = 0.5 * evaluateMba(fa.value->lattice, p.x, p.y)[0] + 0.5 * evaluateMba(fb.value->lattice, p.x, p.y)[0];
    EXPECT_NEAR(evaluateMba(*blended.value, p.x, p.y)[0], want, 1e-12);
  }
  // Lattices off the knot grid cannot be blended.
  auto off = fitMba(pts, b, 1, 7, 0, 20, 64, 64);
  const MbaLattice* bad[2] = {&fa.value->lattice, &off.value->lattice};
  const double w2[2] = {0.5, 0.5};
  EXPECT_FALSE(blendFields(fa.value->lattice, bad, w2).ok());
}

TEST(Deform, SampledFieldIsExactForLinearFields) {
  std::vector<MbaPoint> pts;
  std::vector<double> v;
  for (int k = 0; k < 49; ++k) {
    const double x = 100.0 + 250 * (k % 7), y = 150.0 + 260 * (k / 7);
    pts.push_back({x, y});
    v.push_back(0.3 + 1e-4 * x - 2e-4 * y);
  }
  auto fit = fitMba(pts, v, 1, 0, 0, 16, 128, 128, MbaOptions{6, true});
  ASSERT_TRUE(fit.ok());
  const SampledField s = sampleField(fit.value->lattice, 16.0 / 3);
  for (const MbaPoint p : {MbaPoint{10, 10}, MbaPoint{1000.5, 777.7}, MbaPoint{2047, 2047}})
    EXPECT_NEAR(sampleAt(s, p.x, p.y), 0.3 + 1e-4 * p.x - 2e-4 * p.y, 1e-6);
  EXPECT_EQ(sampleAt(s, -1, 10), 0);
  const SampledField same = sampleFieldOn(fit.value->lattice, s);
  EXPECT_EQ(same.v, s.v);
}

TEST(Deform, RegionWeightFadesAtTheRadiusAndBehindTheEye) {
  const Enu car{0, 0, 0};
  const CameraView c = navCamera(car, kPi / 2);  // heading north
  RegionOptions o;
  EXPECT_DOUBLE_EQ(regionWeight(o, c, car, {0, 1000, 0}), 1);
  EXPECT_DOUBLE_EQ(regionWeight(o, c, car, {0, o.radiusM + 1, 0}), 0);
  EXPECT_DOUBLE_EQ(regionWeight(o, c, car, {0, -3000, 0}), 0);  // behind the eye
  const double mid = regionWeight(o, c, car, {0, o.radiusM - o.radialFadeM / 2, 0});
  EXPECT_NEAR(mid, 0.5, 1e-9);  // smoothstep midpoint
  // Continuous and monotone across the band.
  double last = 1;
  for (double n = o.radiusM - o.radialFadeM; n <= o.radiusM; n += 50) {
    const double w = regionWeight(o, c, car, {0, n, 0});
    EXPECT_LE(w, last + 1e-12);
    last = w;
  }
}

TEST(Deform, SelectionKeepsTheAreaTheRouteAndItsJunctions) {
  const Enu car{0, 0, 0};
  const CameraView c = navCamera(car, kPi / 2);
  auto flat = [](double, double) { return 0.0; };
  const Route route = straightRoute(-100, 4000, flat);
  TileMesh tile;
  tile.terrainLandmarks = {{1, {0, 1500, 0}, {}}, {2, {0, 9000, 0}, {}}, {3, {0, -4000, 0}, {}}, {1, {0, 1500, 0}, {}}};
  // Road landmarks: on the route at its points 50 (n = 390) and 150 (a junction, n = 1390); one
  // off the route 200 m from the junction, one off the route far from any junction.
  RoadLandmarkPoint onRoute{11, {0, 390, 0}, RoadLandmarkKind::CurvatureExtremum, RoadClass::Primary, 5, 50, true};
  RoadLandmarkPoint junction{12, {0, 1390, 0}, RoadLandmarkKind::Junction, RoadClass::Primary, 5, 150, true};
  RoadLandmarkPoint nearJunction{13, {200, 1390, 0}, RoadLandmarkKind::CurvatureExtremum, RoadClass::Residential, 6, 9001, true};
  RoadLandmarkPoint far{14, {1500, 2500, 0}, RoadLandmarkKind::DeadEnd, RoadClass::Residential, 7, 9002, true};
  tile.roadLandmarks = {onRoute, junction, nearJunction, far};
  tile.landmarkLinks = {{1, 2}, {2, 3}};
  const TileMesh* tiles[1] = {&tile};
  SelectionOptions o;
  o.routeSampleSpacingM = 1000;
  const SelectedLandmarks s = selectLandmarks(o, c, car, tiles, {}, route, 100);
  // Terrain: id 1 once (repeated), 2 beyond the radius and 3 behind the eye left out.
  ASSERT_EQ(s.terrainCount, 1);
  EXPECT_EQ(s.landmarks[0].id, 1u);
  // Roads: 11 and 12 on the route, 13 near the junction; samples at 0, 1000, 2000, 3000 and
  // 4000 m of route (the car is at 100 m; the route's start is behind the car but in the area).
  std::vector<std::uint64_t> roads, samples;
  for (const auto& l : s.landmarks) {
    if (l.source == LandmarkSource::Road) roads.push_back(l.id);
    if (l.source == LandmarkSource::RouteSample) samples.push_back(l.id);
  }
  EXPECT_EQ(roads, (std::vector<std::uint64_t>{11, 12, 13}));
  EXPECT_EQ(samples, (std::vector<std::uint64_t>{0, 1, 2, 3, 4}));
  // Edges: the route chain in route order (sample 0, 11 at 490 m, sample 1000, 12 at 1490 m,
  // samples 2000, 3000, 4000) and the tile link from the junction to 13; the link 11-12 between
  // two route landmarks is left out (the chain already orders the route).
  auto indexOf = [&](LandmarkSource src, std::uint64_t id) {
    for (std::uint32_t k = 0; k < s.landmarks.size(); ++k)
      if (s.landmarks[k].source == src && s.landmarks[k].id == id) return k;
    return UINT32_MAX;
  };
  auto has = [&](std::uint32_t a, std::uint32_t b) {
    for (const auto& e : s.edges)
      if ((e[0] == a && e[1] == b) || (e[0] == b && e[1] == a)) return true;
    return false;
  };
  const auto r11 = indexOf(LandmarkSource::Road, 11), r12 = indexOf(LandmarkSource::Road, 12),
             r13 = indexOf(LandmarkSource::Road, 13), s1 = indexOf(LandmarkSource::RouteSample, 1),
             s2 = indexOf(LandmarkSource::RouteSample, 2);
  EXPECT_TRUE(has(r11, s1));
  EXPECT_TRUE(has(s1, r12));
  EXPECT_TRUE(has(r12, s2));
  EXPECT_TRUE(has(r12, r13));
  EXPECT_FALSE(has(r11, r12));
  EXPECT_EQ(s.edges.size(), 7u);
}

TEST(Deform, FlatteningMovesAPointFromPToQAtItsDepth) {
  const Enu car{0, 0, 100};
  const CameraView c = navCamera(car, 0);
  const Enu s{2000, 300, 600};  // 500 m above the car's plane
  auto fit = fitMba(std::vector<MbaPoint>{{2000, 300}}, std::vector<double>{0.0}, 1, 0, 0, 50, 64, 64);
  ASSERT_TRUE(fit.ok());
  SampledField phi = sampleField(fit.value->lattice, 25);
  ViewDeformation d{c, car.u, phi};
  EXPECT_EQ(deformPoint(d, s).u, s.u);  // phi = 0: unchanged
  const ScreenPoint p = projectToScreen(c, s), q = projectToScreen(c, Enu{s.e, s.n, car.u});
  for (double value : {1.0, 0.5}) {
    std::fill(d.flattening.v.begin(), d.flattening.v.end(), static_cast<float>(value));
    const Enu w = deformPoint(d, s);
    const ScreenPoint sw = projectToScreen(c, w);
    EXPECT_NEAR(sw.x, p.x + value * (q.x - p.x), 1e-6);
    EXPECT_NEAR(sw.y, p.y + value * (q.y - p.y), 1e-6);
    EXPECT_NEAR(eyeDepthM(c, w), eyeDepthM(c, s), 1e-6);
  }
}

TEST(Deform, HeightRasterAndDrapedPointsFollowTheMesh) {
  auto plane = [](double e, double n) { return 100 + 0.1 * e - 0.05 * n; };
  const TileMesh tile = gridTile(0, 0, 50, 21, plane);
  const HeightRaster r = rasterizeHeights(tile, 25);
  const HeightRaster* rs[1] = {&r};
  for (const MbaPoint p : {MbaPoint{10, 10}, MbaPoint{333, 777}, MbaPoint{999, 1}})
    EXPECT_NEAR(heightAt(rs, p.x, p.y), plane(p.x, p.y), 1e-3);
  EXPECT_TRUE(std::isnan(heightAt(rs, -100, 5)));
  // A point draped on a triangle moves with the triangle's deformed vertices.
  const Enu car{500, -1500, 0};
  const CameraView c = navCamera(car, kPi / 2);
  SampledField phi;
  phi.x0 = -100, phi.y0 = -100, phi.step = 50, phi.nx = 40, phi.ny = 40;
  phi.v.assign(1600, 0.4f);
  const ViewDeformation d{c, car.u, phi};
  const LocatedTile lt[1] = {{&tile, &r}};
  const Enu p{537, 512, plane(537, 512)};
  const Enu draped = deformDraped(d, lt, p);
  // p lies in cell (10, 10)'s triangle a, b, cc below its diagonal: p = a + s (b - a) + t (cc - b).
  const Enu a{500, 500, plane(500, 500)}, b{550, 500, plane(550, 500)}, cc{550, 550, plane(550, 550)};
  const double sB = (537.0 - 500) / 50, tC = (512.0 - 500) / 50;
  const Enu da = deformPoint(d, a), db = deformPoint(d, b), dc = deformPoint(d, cc);
  const double wA = 1 - sB, wB = sB - tC, wC = tC;
  EXPECT_NEAR(draped.e, wA * da.e + wB * db.e + wC * dc.e, 1e-6);
  EXPECT_NEAR(draped.n, wA * da.n + wB * db.n + wC * dc.n, 1e-6);
  EXPECT_NEAR(draped.u, wA * da.u + wB * db.u + wC * dc.u, 1e-6);
}

// The analytic scene: flat land with a Gaussian ridge across a straight road. The perspective view
// hides the stretch of road just behind the ridge: its length follows from a ray cast against the
// analytic surface (no renderer), and the rendered metric must agree within 1 %. The deformed view
// shows at least 99 % of the road.
TEST(Deform, RidgeInFrontOfAStraightRoad) {
  const double ridgeN = 1300, ridgeH = 200, ridgeSigma = 150;
  auto h = [&](double, double n) { return ridgeH * std::exp(-0.5 * (n - ridgeN) * (n - ridgeN) / (ridgeSigma * ridgeSigma)); };
  const Enu car{0, 0, 0};
  const double heading = kPi / 2;
  const CameraView view = navCamera(car, heading);
  const TileMesh tile = gridTile(-4000, -2000, 25, 321, h);
  const Route route = straightRoute(-200, 4200, h);
  const double carDistance = 200;  // the route starts 200 m behind the car
  VisibilityOptions vis;

  // Expected hidden fraction by ray casting the analytic ridge (road points at n = d, e = 0).
  int counted = 0, hiddenExpected = 0;
  for (double d = 0; d <= vis.lookAheadM; d += vis.sampleSpacingM) {
    const Enu s = pointAtDistance(route, carDistance + d);
    const ScreenPoint sp = projectToScreen(view, s);
    if (!(sp.inFront && sp.x >= 0 && sp.y >= 0 && sp.x < view.width && sp.y < view.height)) continue;
    ++counted;
    bool hidden = false;
    const double dist = std::sqrt((s.e - view.eye[0]) * (s.e - view.eye[0]) + (s.n - view.eye[1]) * (s.n - view.eye[1]) +
                                  (s.u - view.eye[2]) * (s.u - view.eye[2]));
    for (double f = 0.001; f < 1 - (vis.depthBiasM + 1) / dist; f += 0.0005) {
      const double e = view.eye[0] + f * (s.e - view.eye[0]), n = view.eye[1] + f * (s.n - view.eye[1]);
      const double u = view.eye[2] + f * (s.u - view.eye[2]);
      if (u < h(e, n)) {
        hidden = true;
        break;
      }
    }
    hiddenExpected += hidden;
  }
  ASSERT_GT(counted, 250);
  const double expectedVisible = 1 - static_cast<double>(hiddenExpected) / counted;
  ASSERT_LT(expectedVisible, 0.8);  // the ridge hides a real stretch

  ShadingOptions shading;
  FrameBuffers buffers;
  const RenderMesh mesh{tile.positions, tile.normals, tile.texcoords, tile.indices, nullptr};
  renderTerrain(view, std::span<const RenderMesh>(&mesh, 1), buffers, shading);
  const VisibilityResult perspective = measureRouteVisibility(view, buffers, route, carDistance, vis);
  EXPECT_NEAR(perspective.visibleFraction, expectedVisible, 0.01);

  // The deformation of this frame (the ridge's crest as terrain landmarks), applied as drawn.
  TileMesh withLandmarks = tile;
  for (int k = -25; k <= 25; ++k)
    withLandmarks.terrainLandmarks.push_back(
        {static_cast<std::uint64_t>(k + 100), {static_cast<float>(k * 150), static_cast<float>(ridgeN), static_cast<float>(ridgeH)}, {}});
  const TileMesh* tiles[1] = {&withLandmarks};
  const HeightRaster raster = rasterizeHeights(withLandmarks, 25);
  const HeightRaster* rasters[1] = {&raster};
  DeformOptions o;
  auto frame = deformFrame(o, view, car, tiles, {}, route, carDistance, rasters);
  ASSERT_TRUE(frame.ok()) << frame.errors.joinedErrors();
  EXPECT_EQ(frame.value->sideViolations, 0);
  EXPECT_EQ(frame.value->foldOvers, 0);
  EXPECT_GT(frame.value->floorSamples, 0);
  SampledField phi = sampleField(frame.value->field, frame.value->field.spacing * o.sampleStepKnots);
  const SampledField floor = sampleFieldOn(frame.value->floorField, phi);
  ASSERT_EQ(floor.v.size(), phi.v.size());
  for (std::size_t k = 0; k < phi.v.size(); ++k) phi.v[k] = std::max(phi.v[k], floor.v[k]);
  const ViewDeformation d{view, car.u, phi};
  std::vector<float> xyz(tile.positions.size());
  ASSERT_TRUE(deformPositions(d, tile.positions, xyz));
  Route deformedRoute = route;
  const LocatedTile located[1] = {{&tile, &raster}};
  for (Enu& p : deformedRoute.points) p = deformDraped(d, located, p);
  const RenderMesh deformedMesh{xyz, tile.normals, tile.texcoords, tile.indices, nullptr};
  renderTerrain(view, std::span<const RenderMesh>(&deformedMesh, 1), buffers, shading);
  const VisibilityResult deformed = measureRouteVisibility(view, buffers, deformedRoute, carDistance, vis);
  EXPECT_GE(deformed.visibleFraction, 0.99) << "perspective " << perspective.visibleFraction;
  // The car stays where the navigation camera put it (zero flattening at the car).
  const ScreenPoint carOnScreen = projectToScreen(view, deformPoint(d, car));
  EXPECT_NEAR(carOnScreen.x, view.width / 2.0, 0.5);
  EXPECT_NEAR(carOnScreen.y, 0.8 * view.height, 0.5);
}

// Found by the C API's long fuzz run: a frame whose camera eye was 1e17 m away walked its sight
// lines in 25 m steps that, added to 1e17, never got anywhere (a hang). Such a walk is refused.
TEST(SightLines, AWalkFromAnEyeThousandsOfKilometresAwayIsRefused) {
  CameraView c = navCamera({0, 0, 0}, 0);
  HeightRaster heights;
  heights.x0 = -1000, heights.y0 = -1000, heights.step = 100, heights.nx = 21, heights.ny = 21;
  heights.h.assign(21 * 21, 0.0f);
  const DeformOptions o;
  detail::SightLine line;
  const Enu s{0, 500, 0};
  EXPECT_TRUE(detail::walkSightLine(o.floor, 1, c, 0, s, heights, line));  // the ordinary walk
  for (const double far : {2.6e6, 1e12, 1e17}) {
    c.eye = {far, 0, 100};
    EXPECT_FALSE(detail::walkSightLine(o.floor, 1, c, 0, s, heights, line)) << far;
  }
}

TEST(Deform, OptionsAreValidated) {
  DeformOptions o;
  EXPECT_FALSE(validate(o).hasErrors());
  o.latticeCells = 100;  // not divisible by 2^5
  EXPECT_TRUE(validate(o).hasErrors());
  o = {};
  o.selection.region.radialFadeM = o.selection.region.radiusM * 2;
  EXPECT_TRUE(validate(o).hasErrors());
  o = {};
  o.temporalSigmaFrames = 0;
  EXPECT_TRUE(validate(o).hasErrors());
  // Route samples: off, or at least 1 m apart (a spacing of 1e-300 m would loop for ever).
  for (const double spacing : {0.0, 1.0, 100.0}) {
    o = {};
    o.selection.routeSampleSpacingM = spacing;
    EXPECT_FALSE(validate(o).hasErrors()) << spacing;
  }
  for (const double spacing : {-1.0, 1e-300, 0.5, std::numeric_limits<double>::infinity(), std::nan("")}) {
    o = {};
    o.selection.routeSampleSpacingM = spacing;
    EXPECT_EQ(validate(o).joinedErrors(), "deform: selection.routeSampleSpacingM must be 0 (off) or at least 1 m")
        << spacing;
  }
  o = {};
  o.temporalSigmaFrames = 0;
  const CameraView c = navCamera({0, 0, 0}, 0);
  EXPECT_FALSE(deformFrame(o, c, {0, 0, 0}, {}, {}, Route{}, 0).ok());
  o = {};
  EXPECT_FALSE(deformFrame(o, c, {std::nan(""), 0, 0}, {}, {}, Route{}, 0).ok());
  // No landmarks, no route: a zero field.
  auto empty = deformFrame(o, c, {0, 0, 0}, {}, {}, Route{}, 0);
  ASSERT_TRUE(empty.ok());
  for (double v : empty.value->field.control) EXPECT_EQ(v, 0);
}

// A frame long after the last (a paused drive, a clock jump) makes only its own window's
// keyframes, as the first frame does, not every keyframe in between (fuzz_c_api found 8,940 made
// in one update after a 2.5 h jump: tests/fuzz/regressions/c_api/time_jump_keyframes.bin).
TEST(OcclusionFreeView, AFrameLongAfterTheLastMakesOnlyItsWindow) {
  auto h = [](double, double n) { return 150 * std::exp(-0.5 * (n - 1300) * (n - 1300) / (150.0 * 150.0)); };
  auto tile = std::make_shared<const TileMesh>(gridTile(-2000, -1000, 50, 81, h));
  const std::vector<std::shared_ptr<const TileMesh>> tiles = {tile};
  OcclusionFreeViewOptions options;
  auto view = OcclusionFreeView::create(options, straightRoute(-200, 2800, h), {});
  ASSERT_TRUE(view.ok()) << view.errors.joinedErrors();
  auto frame = [&](double timeS) {
    ViewFrameInput in;
    in.timeS = timeS;
    in.carDistanceM = 200;
    in.car = {0, 0, h(0, 0)};
    in.camera = navCamera(in.car, kPi / 2);
    in.tiles = tiles;
    return (*view.value)->update(in);
  };
  const ViewUpdate first = frame(0);
  ASSERT_GT(first.keyframesMade, 0) << first.errors.joinedErrors();
  const ViewUpdate later = frame(200);  // 200 keyframe intervals later (1 Hz)
  EXPECT_FALSE(later.errors.hasErrors()) << later.errors.joinedErrors();
  EXPECT_NE(later.deformation, nullptr);
  EXPECT_GT(later.keyframesMade, 0);
  EXPECT_LE(later.keyframesMade, first.keyframesMade + options.deform.temporalM);
  // A time whose keyframe index would not fit an int is refused, not converted.
  const ViewUpdate far = frame(1e300);
  EXPECT_TRUE(far.errors.hasErrors());
  EXPECT_EQ(far.deformation, nullptr);
}
