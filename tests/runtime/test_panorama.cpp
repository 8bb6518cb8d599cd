// The variational panorama solver (Degener & Klein 2009; panorama.h): each energy at the
// identity and against closed forms, every analytic gradient against central finite differences
// (perspective and orthographic), a ridge that hides a valley road and is made to show it
// (checked with the reference renderer's depth test), and bad input.
#include <clearroute/camera.h>
#include <clearroute/panorama.h>
#include <clearroute/render.h>

#include <gtest/gtest.h>

#include <algorithm>
#include <string>
#include <cmath>
#include <functional>
#include <random>
#include <vector>

using namespace clearroute;

namespace {

using V3 = std::array<double, 3>;

/// A grid of nx x ny vertices, spacing `h`, origin (x0, y0), heights from `height(x, y)`.
struct Grid {
  int nx = 0, ny = 0;
  double h = 0;
  std::vector<float> positions;
  std::vector<float> feature;

  [[nodiscard]] PanoramaRegion region() const { return {nx, ny, h, positions, feature}; }
  [[nodiscard]] std::vector<double> rest() const { return {positions.begin(), positions.end()}; }
};

Grid makeGrid(int nx, int ny, double h, const std::function<double(double, double)>& height) {
  Grid g;
  g.nx = nx;
  g.ny = ny;
  g.h = h;
  for (int j = 0; j < ny; ++j)
    for (int i = 0; i < nx; ++i) {
      const double x = i * h, y = j * h;
      g.positions.push_back(static_cast<float>(x));
      g.positions.push_back(static_cast<float>(y));
      g.positions.push_back(static_cast<float>(height(x, y)));
    }
  g.feature.assign(static_cast<std::size_t>(nx * ny), 0.0f);
  return g;
}

CameraView perspectiveCamera(const V3& eye, const V3& target, int width, int height, double fovy, double nearM,
                             double farM) {
  CameraView c;
  c.eye = eye;
  c.width = width;
  c.height = height;
  c.fovyDeg = fovy;
  c.view = lookAt(eye, target, V3{0, 0, 1});
  c.projection = perspective(fovy, static_cast<double>(width) / height, nearM, farM);
  return c;
}

/// An orthographic camera at `eye` looking at `target`, showing `visibleHeightM` metres vertically.
CameraView orthoCamera(const V3& eye, const V3& target, const V3& up, int width, int height, double visibleHeightM) {
  CameraView c;
  c.eye = eye;
  c.width = width;
  c.height = height;
  c.view = lookAt(eye, target, up);
  const double hh = 0.5 * visibleHeightM, hw = hh * width / height;
  c.projection = orthographic(-hw, hw, -hh, hh, 1, 10000);
  return c;
}

/// The small bumpy test region of the gradient checks: a hill between the camera (south) and a
/// feature band on the north side, so every term, the occlusion term included, is active.
Grid smallBumpyGrid() {
  Grid g = makeGrid(9, 8, 10.0, [](double x, double y) {
    return 25.0 * std::exp(-((x - 40) * (x - 40) + (y - 30) * (y - 30)) / 300.0) + 0.05 * x + 0.02 * x * y / 10;
  });
  for (int j = 0; j < g.ny; ++j)
    for (int i = 0; i < g.nx; ++i)
      if (j >= 4) g.feature[static_cast<std::size_t>(j * g.nx + i)] = (j == 5 ? 1.0f : 0.4f) * (i % 3 == 1 ? 0.7f : 1.0f);
  return g;
}

/// Options that make the small grid's occlusion and screen terms non-trivial: wide columns and a
/// soft h_occ, so many vertex pairs contribute with partial weights.
PanoramaOptions smallGridOptions() {
  PanoramaOptions o;
  o.occColumnHalfWidthPx = 25;
  o.occSigmaPx = 6;
  o.occDepthRampCells = 2.5;
  o.screenFullPixelsPerCell = 12;
  o.screenMarginFraction = 0.3;  // a wide viewport window: many feature triangles on its slope
  o.alphaLength = 1.0;
  o.alphaArea = 0.5;
  o.alphaAngle = 0.7;
  return o;
}

std::vector<double> randomDisplacement(const Grid& g, double amplitude, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(-amplitude, amplitude);
  std::vector<double> x = g.rest();
  for (double& v : x) v += u(rng);
  return x;
}

/// max |analytic - central difference| / max |central difference| over all coordinates.
double gradientError(const PanoramaRegion& region, const CameraView& camera, const PanoramaOptions& options,
                     PanoramaTerm term, std::vector<double> x, double& valueOut, double& gradNormOut) {
  const auto analytic = evaluatePanoramaTerm(region, camera, options, term, x);
  EXPECT_TRUE(analytic.ok()) << analytic.errors.joinedErrors();
  if (!analytic.ok()) return 1e9;
  valueOut = analytic.value->value;
  const double step = 1e-4;  // metres; the positions are ~100 m, the energies smooth at that scale
  double maxDiff = 0, maxFd = 0;
  for (std::size_t k = 0; k < x.size(); ++k) {
    const double saved = x[k];
    x[k] = saved + step;
    const double fp = evaluatePanoramaTerm(region, camera, options, term, x).value->value;
    x[k] = saved - step;
    const double fm = evaluatePanoramaTerm(region, camera, options, term, x).value->value;
    x[k] = saved;
    const double fd = (fp - fm) / (2 * step);
    maxDiff = std::max(maxDiff, std::abs(fd - analytic.value->gradient[k]));
    maxFd = std::max(maxFd, std::abs(fd));
  }
  gradNormOut = maxFd;
  return maxFd > 0 ? maxDiff / maxFd : maxDiff;
}

}  // namespace

// ---------------------------------------------------------------------------------------------
TEST(PanoramaEnergy, ShapeTermsVanishAtIdentityAndUnderRigidMotions) {
  const Grid g = smallBumpyGrid();
  const CameraView cam = perspectiveCamera({40, -120, 90}, {40, 45, 10}, 200, 150, 50, 1, 2000);
  const PanoramaOptions o = smallGridOptions();
  const auto id = evaluatePanoramaEnergies(g.region(), cam, o, g.rest());
  ASSERT_TRUE(id.ok()) << id.errors.joinedErrors();
  EXPECT_EQ(id.value->curvature, 0.0);
  EXPECT_NEAR(id.value->tangential, 0.0, 1e-12);
  // The visibility terms are only evaluated; they are within their documented ranges.
  EXPECT_LT(id.value->screen, 0.0);
  EXPECT_GE(id.value->screen, -1.0);
  EXPECT_GE(id.value->backFace, 0.0);
  EXPECT_GT(id.value->occlusion, 0.0);  // the hill occludes part of the feature band

  EXPECT_EQ(id.value->anchor, 0.0);

  // The identity is a stationary point of both shape terms and of the anchor.
  for (PanoramaTerm term : {PanoramaTerm::Curvature, PanoramaTerm::Tangential, PanoramaTerm::Anchor}) {
    const auto t = evaluatePanoramaTerm(g.region(), cam, o, term, g.rest());
    ASSERT_TRUE(t.ok());
    double gmax = 0;
    for (double v : t.value->gradient) gmax = std::max(gmax, std::abs(v));
    EXPECT_LT(gmax, 1e-12) << static_cast<int>(term);
  }

  // A rotation about z plus a translation: still zero (the shape terms see no rigid motion).
  std::vector<double> moved = g.rest();
  const double c = std::cos(0.3), s = std::sin(0.3);
  for (std::size_t v = 0; v < moved.size() / 3; ++v) {
    const double x = moved[3 * v], y = moved[3 * v + 1];
    moved[3 * v] = c * x - s * y + 5;
    moved[3 * v + 1] = s * x + c * y - 3;
    moved[3 * v + 2] += 2;
  }
  const auto rigid = evaluatePanoramaEnergies(g.region(), cam, o, moved);
  ASSERT_TRUE(rigid.ok());
  EXPECT_NEAR(rigid.value->tangential, 0.0, 1e-9);
  // E_curv measures the Laplacian of the displacement, which a rotation of a curved grid does not
  // leave at exactly zero (the documented departure); a translation does.
  std::vector<double> shifted = g.rest();
  for (std::size_t v = 0; v < shifted.size() / 3; ++v) shifted[3 * v + 2] += 7;
  EXPECT_NEAR(evaluatePanoramaEnergies(g.region(), cam, o, shifted).value->curvature, 0.0, 1e-15);

  // Any other small perturbation raises both (the identity is their minimum).
  for (unsigned seed = 1; seed <= 5; ++seed) {
    const auto e = evaluatePanoramaEnergies(g.region(), cam, o, randomDisplacement(g, 0.2, seed));
    ASSERT_TRUE(e.ok());
    EXPECT_GT(e.value->curvature, 0.0);
    EXPECT_GT(e.value->tangential, 0.0);
  }
}

TEST(PanoramaEnergy, TangentialMatchesClarenzForUniformScaling) {
  // A flat grid scaled by lambda in the plane: G = lambda^2 I, t = 2 lambda^2, d = lambda^4.
  const Grid g = makeGrid(6, 5, 20.0, [](double, double) { return 0.0; });
  Grid f = g;
  f.feature[7] = 1;
  const CameraView cam = orthoCamera({50, 40, 500}, {50, 40, 0}, {0, 1, 0}, 100, 80, 200);
  PanoramaOptions o;
  o.alphaLength = 0.8;
  o.alphaArea = 1.3;
  o.alphaAngle = 0.6;
  for (double lambda : {0.7, 0.95, 1.0, 1.1, 1.6}) {
    std::vector<double> x = g.rest();
    for (std::size_t v = 0; v < x.size() / 3; ++v) {
      x[3 * v] *= lambda;
      x[3 * v + 1] *= lambda;
    }
    const double t = 2 * lambda * lambda, d = std::pow(lambda, 4);
    const double expected = o.alphaLength * t + o.alphaArea * d + (o.alphaLength + o.alphaArea) / d +
                            o.alphaAngle * (t * t / d - 4) - (3 * o.alphaLength + 2 * o.alphaArea);
    const auto e = evaluatePanoramaEnergies(f.region(), cam, o, x);
    ASSERT_TRUE(e.ok()) << e.errors.joinedErrors();
    EXPECT_NEAR(e.value->tangential, expected, 1e-10 * std::max(1.0, expected)) << lambda;
    if (lambda != 1.0) {
      EXPECT_GT(e.value->tangential, 0.0);
    }
  }
  // A pure shear (angle change, area kept): t^2 / d > 4, so the angle part alone is positive.
  std::vector<double> sheared = g.rest();
  for (std::size_t v = 0; v < sheared.size() / 3; ++v) sheared[3 * v] += 0.3 * sheared[3 * v + 1];
  PanoramaOptions angleOnly = o;
  angleOnly.alphaLength = 0;
  angleOnly.alphaArea = 1e-9;  // keeps the 1/d barrier defined
  const auto e = evaluatePanoramaEnergies(f.region(), cam, angleOnly, sheared);
  ASSERT_TRUE(e.ok());
  // G = [[1, 0.3], [0.3, 1.09]] in the orthonormal frame: t = 2.09, d = 1.
  EXPECT_NEAR(e.value->tangential, 0.6 * (2.09 * 2.09 - 4) + 1e-9 * (1 + 1 - 2), 1e-8);
}

TEST(PanoramaEnergy, ScreenTermMatchesTheHullOnAFlatGridSeenFromAbove) {
  // Orthographic, straight down, 2 px per metre: every triangle's dsigma' is 4 px^2 / m^2.
  Grid g = makeGrid(6, 6, 10.0, [](double, double) { return 100.0; });
  for (float& f : g.feature) f = 1;
  const CameraView cam = orthoCamera({25, 25, 600}, {25, 25, 100}, {0, 1, 0}, 200, 160, 80);
  PanoramaOptions o;
  const auto e = evaluatePanoramaEnergies(g.region(), cam, o, g.rest());
  ASSERT_TRUE(e.ok()) << e.errors.joinedErrors();
  const double sFull = std::pow(o.screenFullPixelsPerCell / 10.0, 2);
  const double z = 4.0 / sFull;
  EXPECT_NEAR(e.value->screen, -0.5 * (1 + std::tanh(o.hullSteepness * (z - 0.5))), 1e-9);
  EXPECT_EQ(e.value->backFace, 0.0);
  // Everything at one depth: nothing is in front of anything, no occlusion.
  EXPECT_EQ(e.value->occlusion, 0.0);

  // Seen from below (camera under the surface, looking up) every triangle is back-facing:
  // dsigma' = -4, E_back = (4 / sFull)^2, and h has nearly no pull left.
  const CameraView below = orthoCamera({25, 25, -400}, {25, 25, 100}, {0, 1, 0}, 200, 160, 80);
  const auto b = evaluatePanoramaEnergies(g.region(), below, o, g.rest());
  ASSERT_TRUE(b.ok()) << b.errors.joinedErrors();
  EXPECT_NEAR(b.value->backFace, z * z, 1e-9);
  EXPECT_NEAR(b.value->screen, -0.5 * (1 + std::tanh(o.hullSteepness * (-z - 0.5))), 1e-9);
}

TEST(PanoramaEnergy, OcclusionCountsTheOccludersOfAPoint) {
  // Orthographic camera looking north, horizontal: screen up = z, depth = y. A 2 x 2 "grid"
  // column: the feature vertex p far, q straight in front of it and higher.
  Grid g = makeGrid(2, 2, 10.0, [](double, double y) { return y > 5 ? 0.0 : 30.0; });
  g.feature = {0, 0, 1, 0};  // the north-west vertex (x 0, y 10, z 0) is the feature
  const CameraView cam = orthoCamera({5, -500, 10}, {5, 0, 10}, {0, 0, 1}, 100, 100, 100);
  PanoramaOptions o;
  o.occColumnHalfWidthPx = 20;  // 1 px per metre: the vertices 10 m east are inside the column
  o.borderTaperFraction = 0;    // every vertex of a 2 x 2 grid is on the border
  const auto e = evaluatePanoramaEnergies(g.region(), cam, o, g.rest());
  ASSERT_TRUE(e.ok()) << e.errors.joinedErrors();
  // Occluders of p = (0, 10, 0): q0 = (0, 0, 30) (dx 0, 30 px above, 10 m nearer: full depth weight
  // with a ramp of one cell) and q1 = (10, 0, 30) (dx 10 px). The north-east vertex is level
  // with p in depth (d_t = 0): no weight. Each q weighs a_q / h^2 = 1/6 (a corner vertex of one
  // or two triangles: a third of their areas).
  const double dsPx = 30;
  const double hocc = 0.5 * std::erfc(-(dsPx / o.occSigmaPx + o.occOffsetSigmas) / std::sqrt(2.0));
  const double r = 10.0 / 20.0;
  const double wx1 = (1 - r * r) * (1 - r * r);
  // Rest areas: the cell is a slanted 10 x ~31.6 rectangle split along (0,0)-(1,1): both
  // triangles have the same area A = 10 * sqrt(10^2 + 30^2) / 2. q0 (vertex 0) is in both,
  // q1 (vertex 1) in one.
  const double triArea = 10 * std::sqrt(100.0 + 900.0) / 2;
  const double a0 = 2 * triArea / 3, a1 = triArea / 3;
  const double expected = (a0 * hocc * 1.0 + a1 * hocc * wx1) / 100.0;
  EXPECT_NEAR(e.value->occlusion, expected, 1e-9);
}

// ---------------------------------------------------------------------------------------------
class PanoramaGradient : public ::testing::TestWithParam<PanoramaTerm> {};

TEST_P(PanoramaGradient, MatchesCentralDifferencesPerspectiveAndOrthographic) {
  const Grid g = smallBumpyGrid();
  const PanoramaOptions o = smallGridOptions();
  const std::vector<CameraView> cameras{
      perspectiveCamera({40, -120, 90}, {40, 45, 10}, 200, 150, 50, 1, 2000),
      orthoCamera({40, -300, 140}, {40, 45, 10}, {0, 0, 1}, 200, 150, 90),
      // Looking past the region's east side: the features cross the viewport's left edge, so
      // E_screen's viewport window is on its slope.
      perspectiveCamera({95, -120, 90}, {95, 45, 10}, 200, 150, 50, 1, 2000),
  };
  for (std::size_t c = 0; c < cameras.size(); ++c) {
    for (unsigned seed : {11u, 12u}) {
      const std::vector<double> x = randomDisplacement(g, 1.5, seed);
      double value = 0, gradMax = 0;
      const double err = gradientError(g.region(), cameras[c], o, GetParam(), x, value, gradMax);
      EXPECT_LT(err, 1e-4) << "term " << static_cast<int>(GetParam()) << " camera " << c << " seed " << seed;
      // Not a vacuous check: the term is active here.
      EXPECT_GT(gradMax, 1e-8) << "term " << static_cast<int>(GetParam()) << " camera " << c;
      EXPECT_NE(value, 0.0);
    }
  }
}

std::string termName(const ::testing::TestParamInfo<PanoramaTerm>& param) {
  switch (param.param) {
    case PanoramaTerm::Curvature: return "Curvature";
    case PanoramaTerm::Tangential: return "Tangential";
    case PanoramaTerm::Screen: return "Screen";
    case PanoramaTerm::BackFace: return "BackFace";
    case PanoramaTerm::Occlusion: return "Occlusion";
    case PanoramaTerm::Anchor: return "Anchor";
  }
  return "Unknown";
}

INSTANTIATE_TEST_SUITE_P(AllTerms, PanoramaGradient,
                         ::testing::Values(PanoramaTerm::Curvature, PanoramaTerm::Tangential, PanoramaTerm::Screen,
                                           PanoramaTerm::BackFace, PanoramaTerm::Occlusion, PanoramaTerm::Anchor),
                         termName);

// ---------------------------------------------------------------------------------------------
namespace {

/// The ridge scene: a 48 x 48 grid at 25 m, an east-west ridge 150 m high at y = 400 m, a valley
/// road along y = 700 m (row 28) behind it, and a camera south of the ridge, 120 m up, looking
/// at the road. The road stops 8 vertices short of the east and west borders (outside the border
/// taper's band, panorama.h), or with `acrossTheRegion` runs from border to border.
struct RidgeScene {
  Grid grid;
  CameraView camera;
  int roadRow = 28;
};

RidgeScene ridgeScene(bool acrossTheRegion = false) {
  RidgeScene s;
  s.grid = makeGrid(48, 48, 25.0, [](double, double y) { return 150.0 * std::exp(-std::pow((y - 400) / 90.0, 2)); });
  const int margin = acrossTheRegion ? 0 : 8;
  for (int i = margin; i < s.grid.nx - margin; ++i) {
    s.grid.feature[static_cast<std::size_t>(s.roadRow * s.grid.nx + i)] = 1.0f;
    s.grid.feature[static_cast<std::size_t>((s.roadRow - 1) * s.grid.nx + i)] = 0.5f;
    s.grid.feature[static_cast<std::size_t>((s.roadRow + 1) * s.grid.nx + i)] = 0.5f;
  }
  s.camera = perspectiveCamera({587.5, -600, 120}, {587.5, 700, 0}, 320, 240, 45, 10, 5000);
  return s;
}

/// Share of the road's vertices (f = 1) on screen that pass the renderer's depth test (the mesh
/// drawn with back faces culled, the vertex moved 2 m towards the eye, as RenderLine's bias).
double visibleRoadFraction(const RidgeScene& s, std::span<const float> positions) {
  std::vector<std::uint32_t> indices;
  for (int j = 0; j + 1 < s.grid.ny; ++j)
    for (int i = 0; i + 1 < s.grid.nx; ++i) {
      const auto v00 = static_cast<std::uint32_t>(j * s.grid.nx + i), v10 = v00 + 1,
                 v01 = v00 + static_cast<std::uint32_t>(s.grid.nx), v11 = v01 + 1;
      indices.insert(indices.end(), {v00, v10, v11, v00, v11, v01});
    }
  RenderMesh mesh;
  mesh.positions = positions;
  mesh.indices = indices;
  FrameBuffers frame;
  renderTerrain(s.camera, std::span<const RenderMesh>(&mesh, 1), frame, ShadingOptions{});
  int onScreen = 0, visible = 0;
  for (int i = 0; i < s.grid.nx; ++i) {
    const std::size_t v = static_cast<std::size_t>(s.roadRow * s.grid.nx + i);
    if (!(s.grid.feature[v] > 0)) continue;
    const Enu p{positions[3 * v], positions[3 * v + 1], positions[3 * v + 2]};
    const ScreenPoint sp = projectToScreen(s.camera, p);
    if (!sp.inFront || sp.x < 0 || sp.x >= s.camera.width || sp.y < 0 || sp.y >= s.camera.height) continue;
    ++onScreen;
    if (biasedDepth01(s.camera, p, 2.0) <= terrainDepthAt(frame, sp.x, sp.y)) ++visible;
  }
  return onScreen > 0 ? static_cast<double>(visible) / onScreen : 0.0;
}

}  // namespace

/// Solves the ridge scene with `camera` and checks that the road becomes visible within the
/// distortion bound, the border stays put, and the energy went down.
void expectRidgeRevealed(RidgeScene s, const CameraView& camera, const char* label,
                         PanoramaControlBasis basis = PanoramaControlBasis::CubicBSpline) {
  s.camera = camera;
  const double before = visibleRoadFraction(s, s.grid.positions);
  EXPECT_LT(before, 0.05) << label << ": the ridge should hide the road in the ordinary view";

  PanoramaOptions o;
  o.controlSpacingVertices = 8;
  o.levels = 3;
  o.controlBasis = basis;
  const auto r = solvePanorama(s.grid.region(), s.camera, o);
  ASSERT_TRUE(r.ok()) << r.errors.joinedErrors();
  const PanoramaResult& res = *r.value;
  ASSERT_EQ(res.positions.size(), s.grid.positions.size());
  ASSERT_EQ(res.iterationsPerLevel.size(), 3u);
  EXPECT_EQ(res.controlSpacingVertices, 2);
  // Every 2 vertices over 47 cells: 24 cells, so 25 bilinear nodes, or 27 B-spline nodes (one
  // before the region, two past it).
  const int nodes = basis == PanoramaControlBasis::Bilinear ? 25 : 27;
  EXPECT_EQ(res.controlNx, nodes);
  EXPECT_EQ(res.controlNy, nodes);
  EXPECT_EQ(res.controlDisplacement.size(), 3u * static_cast<unsigned>(nodes * nodes));
  EXPECT_LT(res.after.total, res.before.total);
  EXPECT_LT(res.after.occlusion, 0.2 * res.before.occlusion) << label;

  const double after = visibleRoadFraction(s, res.positions);
  EXPECT_GE(after, 0.95) << label << ": before " << before;
  // The bound on the distortion: E_tang < 0.3 is as much as a uniform 11 % stretch of the whole
  // region (scaling by 1.11 in the plane gives 0.30 with alpha = 1).
  EXPECT_LT(res.after.tangential, 0.3) << label;
  EXPECT_GT(res.after.tangential, 0.0);
  // fixBoundary: the border vertices have not moved.
  for (int j = 0; j < s.grid.ny; ++j)
    for (int i = 0; i < s.grid.nx; ++i) {
      if (i != 0 && j != 0 && i != s.grid.nx - 1 && j != s.grid.ny - 1) continue;
      const std::size_t v = static_cast<std::size_t>(j * s.grid.nx + i);
      for (std::size_t c = 0; c < 3; ++c) EXPECT_EQ(res.positions[3 * v + c], s.grid.positions[3 * v + c]);
    }
  std::printf("ridge (%s): visible %.2f -> %.2f, E_occ %.3f -> %.3f, E_tang %.4f, E_curv %.4f, %.2f s\n", label, before,
              after, res.before.occlusion, res.after.occlusion, res.after.tangential, res.after.curvature, res.wallSeconds);
}

TEST(PanoramaSolve, RidgeStopsHidingTheValleyRoadPerspective) {
  const RidgeScene s = ridgeScene();
  expectRidgeRevealed(s, s.camera, "perspective");
}

TEST(PanoramaSolve, RidgeStopsHidingTheValleyRoadBilinearControlGrid) {
  const RidgeScene s = ridgeScene();
  expectRidgeRevealed(s, s.camera, "perspective, bilinear", PanoramaControlBasis::Bilinear);
}

TEST(PanoramaSolve, RidgeStopsHidingTheValleyRoadOrthographic) {
  // The same line of sight, orthographic (the paper's case): 700 m of view height.
  const RidgeScene s = ridgeScene();
  expectRidgeRevealed(s, orthoCamera({587.5, -600, 120}, {587.5, 700, 0}, {0, 0, 1}, 320, 240, 700), "orthographic");
}

TEST(PanoramaSolve, PinnedBorderWithoutInteriorNodesLeavesTheTerrainAndWarns) {
  // 3 x 3 vertices, bilinear nodes every 2 vertices: all four nodes per axis end are on the
  // pinned border, so there is nothing to move; the solver says so and returns the identity.
  Grid g = makeGrid(3, 3, 10.0, [](double x, double) { return x; });
  g.feature[4] = 1;
  const CameraView cam = orthoCamera({10, -100, 200}, {10, 10, 0}, {0, 0, 1}, 100, 100, 100);
  PanoramaOptions o;
  o.controlBasis = PanoramaControlBasis::Bilinear;
  o.controlSpacingVertices = 2;
  o.levels = 1;
  const auto r = solvePanorama(g.region(), cam, o);
  ASSERT_TRUE(r.ok()) << r.errors.joinedErrors();
  ASSERT_EQ(r.errors.warnings.size(), 1u);
  EXPECT_NE(r.errors.warnings[0].find("no movable control node"), std::string::npos);
  EXPECT_EQ(r.value->positions, g.positions);
  EXPECT_EQ(r.value->iterationsPerLevel, std::vector<int>{0});
  // Unpinned, the same grid moves (its one feature vertex is occluded by nothing, but the screen
  // term wants it bigger).
  o.fixBoundary = false;
  const auto free = solvePanorama(g.region(), cam, o);
  ASSERT_TRUE(free.ok()) << free.errors.joinedErrors();
  EXPECT_NE(free.value->positions, g.positions);
  EXPECT_LT(free.value->after.total, free.value->before.total);
}


/// The largest displacement (metres) of the vertices at most `band` vertices from the border.
double borderDisplacement(const Grid& g, std::span<const float> deformed, int band) {
  double worst = 0;
  for (int j = 0; j < g.ny; ++j)
    for (int i = 0; i < g.nx; ++i) {
      if (std::min({i, j, g.nx - 1 - i, g.ny - 1 - j}) > band) continue;
      const std::size_t v = static_cast<std::size_t>(j * g.nx + i);
      double d2 = 0;
      for (std::size_t c = 0; c < 3; ++c) d2 += std::pow(deformed[3 * v + c] - g.positions[3 * v + c], 2);
      worst = std::max(worst, std::sqrt(d2));
    }
  return worst;
}

TEST(PanoramaSolve, DeformationFadesOutAtTheBorderAndStaysWhereFeaturesNeedIt) {
  // The ridge scene with the road from border to border, so the solver wants to move the terrain
  // right up to the held border. The old solver (border pinned only, no anchor) did, with a ramp
  // at the border, and moved the whole region (the shape terms are blind to rigid motion). With
  // the taper and the anchor the deformation fades out smoothly into the border and is smaller
  // everywhere, and the road still comes into view.
  const RidgeScene s = ridgeScene(true);
  PanoramaOptions o;
  o.controlSpacingVertices = 8;
  o.levels = 3;
  PanoramaOptions old = o;
  old.borderTaperFraction = 0;
  old.weights.anchor = 0;
  const auto now = solvePanorama(s.grid.region(), s.camera, o);
  const auto before = solvePanorama(s.grid.region(), s.camera, old);
  ASSERT_TRUE(now.ok() && before.ok()) << now.errors.joinedErrors() << before.errors.joinedErrors();
  const auto& p = now.value->positions;
  const auto& q = before.value->positions;

  auto mean = [&](std::span<const float> x) {
    double sum = 0;
    for (std::size_t v = 0; v < x.size() / 3; ++v)
      sum += std::hypot(x[3 * v] - s.grid.positions[3 * v], x[3 * v + 1] - s.grid.positions[3 * v + 1],
                        x[3 * v + 2] - s.grid.positions[3 * v + 2]);
    return sum / static_cast<double>(x.size() / 3);
  };
  const double largest = borderDisplacement(s.grid, p, s.grid.nx), largestOld = borderDisplacement(s.grid, q, s.grid.nx);
  const double ring = borderDisplacement(s.grid, p, 1), ringOld = borderDisplacement(s.grid, q, 1);
  EXPECT_EQ(borderDisplacement(s.grid, p, 0), 0.0);  // the border itself never moves
  // One vertex in, the smootherstep lets through a few per cent of the largest displacement; the
  // pinned border's ramp let through a sixth of it.
  EXPECT_LT(ring, 0.05 * largest) << "largest " << largest;
  EXPECT_GT(ringOld, 0.1 * largestOld) << "the old solver should ramp at the border: the check would be vacuous";
  EXPECT_LT(mean(p), 0.5 * mean(q));
  EXPECT_GE(visibleRoadFraction(s, p), 0.85);  // the road's ends lie in the band, which is not asked to show them
  std::printf("one vertex from the border: %.2f m of a largest %.1f m (old solver %.2f of %.1f m); mean displacement "
              "%.1f m (old %.1f m); road visible %.2f (old %.2f)\n",
              ring, largest, ringOld, largestOld, mean(p), mean(q), visibleRoadFraction(s, p), visibleRoadFraction(s, q));
}

// ---------------------------------------------------------------------------------------------
TEST(PanoramaInput, BadInputGivesClearErrors) {
  const RidgeScene s = ridgeScene();
  const PanoramaOptions o;
  auto mentions = [](const ErrorList& e, const std::string& what) {
    return e.joinedErrors().find(what) != std::string::npos;
  };

  // A camera looking away from the region (due south, the region is north of it).
  const CameraView away = perspectiveCamera({587.5, -600, 120}, {587.5, -2000, 120}, 320, 240, 45, 10, 5000);
  auto r = solvePanorama(s.grid.region(), away, o);
  EXPECT_FALSE(r.ok());
  EXPECT_TRUE(mentions(r.errors, "does not see the region")) << r.errors.joinedErrors();

  // An empty feature set.
  Grid empty = s.grid;
  std::fill(empty.feature.begin(), empty.feature.end(), 0.0f);
  r = solvePanorama(empty.region(), s.camera, o);
  EXPECT_FALSE(r.ok());
  EXPECT_TRUE(mentions(r.errors, "empty feature set")) << r.errors.joinedErrors();

  // Mismatched sizes.
  Grid shortPos = s.grid;
  shortPos.positions.resize(shortPos.positions.size() - 3);
  r = solvePanorama(shortPos.region(), s.camera, o);
  EXPECT_FALSE(r.ok());
  EXPECT_TRUE(mentions(r.errors, "positions hold")) << r.errors.joinedErrors();
  Grid shortFeat = s.grid;
  shortFeat.feature.pop_back();
  r = solvePanorama(shortFeat.region(), s.camera, o);
  EXPECT_FALSE(r.ok());
  EXPECT_TRUE(mentions(r.errors, "feature map holds")) << r.errors.joinedErrors();
  PanoramaRegion tiny = s.grid.region();
  tiny.nx = 1;
  EXPECT_FALSE(solvePanorama(tiny, s.camera, o).ok());

  // Non-finite data and out-of-range features.
  Grid nan = s.grid;
  nan.positions[100] = std::numeric_limits<float>::quiet_NaN();
  r = solvePanorama(nan.region(), s.camera, o);
  EXPECT_TRUE(mentions(r.errors, "non-finite vertex position")) << r.errors.joinedErrors();
  Grid big = s.grid;
  big.feature[5] = 1.5f;
  r = solvePanorama(big.region(), s.camera, o);
  EXPECT_TRUE(mentions(r.errors, "[0, 1]")) << r.errors.joinedErrors();

  // Features only outside the view (behind the camera's back: the southern half is off-screen
  // for a camera looking north from the middle of the region).
  Grid offView = s.grid;
  std::fill(offView.feature.begin(), offView.feature.end(), 0.0f);
  offView.feature[10 * offView.nx + 10] = 1.0f;  // in the south-west, clear of the border taper's band
  const CameraView north = perspectiveCamera({587.5, 600, 300}, {587.5, 1100, 0}, 320, 240, 30, 10, 5000);
  r = solvePanorama(offView.region(), north, o);
  EXPECT_TRUE(mentions(r.errors, "no feature vertex")) << r.errors.joinedErrors();
  // Features only on the border, which the taper holds.
  Grid onBorder = s.grid;
  std::fill(onBorder.feature.begin(), onBorder.feature.end(), 0.0f);
  onBorder.feature[5] = 1.0f;
  r = solvePanorama(onBorder.region(), s.camera, o);
  EXPECT_TRUE(mentions(r.errors, "on the region's border")) << r.errors.joinedErrors();

  // Bad options name the field.
  PanoramaOptions bad;
  bad.levels = 0;
  bad.occSigmaPx = -1;
  bad.freeEast = bad.freeNorth = bad.freeUp = false;
  const ErrorList e = validate(bad);
  EXPECT_TRUE(mentions(e, "levels"));
  EXPECT_TRUE(mentions(e, "occSigmaPx"));
  EXPECT_TRUE(mentions(e, "freeEast"));

  // Evaluation with deformed positions of the wrong size or non-finite.
  std::vector<double> x = s.grid.rest();
  x.pop_back();
  EXPECT_TRUE(mentions(evaluatePanoramaEnergies(s.grid.region(), s.camera, o, x).errors, "deformed positions hold"));
  x = s.grid.rest();
  x[7] = std::numeric_limits<double>::infinity();
  EXPECT_TRUE(mentions(evaluatePanoramaTerm(s.grid.region(), s.camera, o, PanoramaTerm::Screen, x).errors,
                       "non-finite deformed"));
}
