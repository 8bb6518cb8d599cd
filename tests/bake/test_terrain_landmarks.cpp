// Terrain landmarks (Takahashi et al. 2006, Sec. 4.2): the view directions and their bit
// mapping, the edge masks against a brute-force mesh walk, silhouettes of an analytic Gaussian
// hill against its closed-form contour generator, and tile independence of the thinning.
#include "extract_terrain_landmarks.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <map>
#include <numbers>
#include <random>
#include <set>
#include <utility>
#include <vector>

using namespace clearroute::bake;

namespace {

constexpr double kPi = std::numbers::pi;
double deg(double rad) { return rad * 180 / kPi; }
std::size_t sz(int v) { return static_cast<std::size_t>(v); }

double elevationDeg(const std::array<double, 3>& d) { return deg(std::asin(-d[2])); }
double azimuthDeg(const std::array<double, 3>& d) {
  const double a = deg(std::atan2(d[0], d[1]));
  return a < 0 ? a + 360 : a;
}
double angleDeg(const std::array<double, 3>& a, const std::array<double, 3>& b) {
  return deg(std::acos(std::clamp(a[0] * b[0] + a[1] * b[1] + a[2] * b[2], -1.0, 1.0)));
}
bool hasBit(const TerrainLandmark& l, int k) { return (l.viewMask[sz(k / 32)] >> (k % 32)) & 1u; }

// A whole grid of vertices with enu = (x, y, z) and heights; windows are cut out of it.
struct Grid {
  int nx = 0, ny = 0;
  double spacing = 0;
  std::vector<double> height, enu;
};

// A window's own copies of the grid's data, and the TerrainWindow viewing them.
struct Window {
  std::vector<double> height, enu;
  TerrainWindow view;
};

// The window of vertices [i0, i1] x [j0, j1], clipped to the grid.
Window cut(const Grid& g, int i0, int j0, int i1, int j1) {
  i0 = std::max(i0, 0);
  j0 = std::max(j0, 0);
  i1 = std::min(i1, g.nx - 1);
  j1 = std::min(j1, g.ny - 1);
  Window w;
  for (int j = j0; j <= j1; ++j)
    for (int i = i0; i <= i1; ++i) {
      const std::size_t v = sz(j) * sz(g.nx) + sz(i);
      w.height.push_back(g.height[v]);
      for (int a = 0; a < 3; ++a) w.enu.push_back(g.enu[3 * v + sz(a)]);
    }
  w.view = {i1 - i0 + 1, j1 - j0 + 1, i0, j0, g.spacing, w.height, w.enu};
  return w;
}

template <class HeightFn>
Grid makeGrid(int nx, int ny, double spacing, HeightFn heightAt, double earthCurvature = 0) {
  Grid g{nx, ny, spacing, {}, {}};
  for (int j = 0; j < ny; ++j)
    for (int i = 0; i < nx; ++i) {
      const double x = i * spacing, y = j * spacing, hgt = heightAt(x, y);
      g.height.push_back(hgt);
      // A tileset ENU frame is not flat: the surface drops below the tangent plane away from
      // its origin (here the grid centre), so enu.z != height in general.
      const double ex = x - 0.5 * nx * spacing, ey = y - 0.5 * ny * spacing;
      g.enu.insert(g.enu.end(), {ex, ey, hgt - earthCurvature * (ex * ex + ey * ey)});
    }
  return g;
}

// The Gaussian hill h = H exp(-r^2 / (2 s^2)) smoothed by a Gaussian of sigma: exactly
// H s^2 / s'^2 exp(-r^2 / (2 s'^2)) with s'^2 = s^2 + sigma^2. Its silhouette for a view direction
// d is where the normal (-h_x, -h_y, 1) is perpendicular to d: with h' = -k(r) along the ray
// r_hat, k(r) (r_hat . d_h) = -d_z.
struct Hill {
  double cx, cy, height, s;
  [[nodiscard]] double slope(double r) const { return height / (s * s) * r * std::exp(-r * r / (2 * s * s)); }
};

// Dense points of the hill's silhouette curve for direction d: by rays from the centre (two roots
// each, by bisection) and by circles of radius r (two azimuths each), so that the parts of the
// curve nearly along a ray are sampled as densely as the rest.
std::vector<std::array<double, 2>> silhouetteCurve(const Hill& hill, const std::array<double, 3>& d) {
  std::vector<std::array<double, 2>> pts;
  const double dh = std::hypot(d[0], d[1]), beta = std::atan2(d[0], d[1]);
  const double kMax = hill.slope(hill.s);
  auto bisect = [&](double a, double b, double target) {  // slope(a) - target and slope(b) - target differ in sign
    const double fa = hill.slope(a) - target;
    for (int it = 0; it < 200; ++it) {
      const double m = 0.5 * (a + b);
      if ((hill.slope(m) - target > 0) == (fa > 0)) a = m; else b = m;
    }
    return 0.5 * (a + b);
  };
  const int rays = 20000;
  for (int t = 0; t < rays; ++t) {
    const double theta = 2 * kPi * t / rays;
    const double proj = dh * std::cos(theta - beta);
    if (proj <= 0) continue;
    const double target = -d[2] / proj;
    if (target >= kMax) continue;
    for (double r : {bisect(0, hill.s, target), bisect(hill.s, 20 * hill.s, target)})
      pts.push_back({hill.cx + r * std::sin(theta), hill.cy + r * std::cos(theta)});
  }
  for (int t = 1; t < 20000; ++t) {
    const double r = 6 * hill.s * t / 20000;
    const double c = -d[2] / (hill.slope(r) * dh);
    if (c > 1) continue;
    for (double theta : {beta + std::acos(c), beta - std::acos(c)})
      pts.push_back({hill.cx + r * std::sin(theta), hill.cy + r * std::cos(theta)});
  }
  return pts;
}

double nearest(const std::vector<std::array<double, 2>>& pts, double x, double y) {
  double best = INFINITY;
  for (const auto& p : pts) best = std::min(best, std::hypot(p[0] - x, p[1] - y));
  return best;
}

void expectSame(const std::vector<TerrainLandmark>& a, const std::vector<TerrainLandmark>& b) {
  ASSERT_EQ(a.size(), b.size());
  for (std::size_t k = 0; k < a.size(); ++k) {
    EXPECT_EQ(a[k].id, b[k].id) << k;
    EXPECT_EQ(a[k].enu, b[k].enu) << k;  // bit for bit
    EXPECT_EQ(a[k].gridI, b[k].gridI) << k;
    EXPECT_EQ(a[k].gridJ, b[k].gridJ) << k;
    EXPECT_EQ(a[k].viewMask, b[k].viewMask) << k;
  }
}

std::vector<TerrainLandmark> merged(std::vector<TerrainLandmark> a, const std::vector<TerrainLandmark>& b) {
  a.insert(a.end(), b.begin(), b.end());
  std::sort(a.begin(), a.end(), [](const auto& x, const auto& y) { return x.id < y.id; });
  return a;
}

}  // namespace

// --- view directions ---

TEST(ViewDirections, CountUnitLengthElevationAndDeterminism) {
  std::vector<SilhouetteOptions> cases(6);
  cases[1].directionCount = 1;
  cases[2].directionCount = 7;
  cases[3].directionCount = 128;
  cases[3].minElevationDeg = cases[3].maxElevationDeg = 20;
  cases[4].minElevationDeg = 0;
  cases[4].maxElevationDeg = 60;
  cases[5].directionCount = 33;
  for (const SilhouetteOptions& o : cases) {
    const auto dirs = sampleViewDirections(o);
    ASSERT_EQ(dirs.size(), sz(o.directionCount));
    for (const auto& d : dirs) {
      EXPECT_NEAR(std::hypot(d[0], d[1], d[2]), 1.0, 1e-15);
      EXPECT_GE(elevationDeg(d), o.minElevationDeg - 1e-9);
      EXPECT_LE(elevationDeg(d), o.maxElevationDeg + 1e-9);
    }
    EXPECT_EQ(dirs, sampleViewDirections(o));  // bit for bit
  }
}

TEST(ViewDirections, DefaultLayoutIsTheStoredMapping) {
  // Pinned: changing it changes the meaning of every stored view mask.
  const SilhouetteOptions o;
  const auto dirs = sampleViewDirections(o);
  ASSERT_EQ(dirs.size(), 128u);
  std::vector<std::pair<double, int>> rings;  // (elevation, count), in bit order
  for (const auto& d : dirs) {
    if (rings.empty() || std::abs(rings.back().first - elevationDeg(d)) > 1e-9) rings.emplace_back(elevationDeg(d), 0);
    ++rings.back().second;
  }
  ASSERT_EQ(rings.size(), 6u);
  const int counts[6] = {29, 27, 24, 21, 16, 11};
  for (int r = 0; r < 6; ++r) {
    EXPECT_NEAR(rings[sz(r)].first, 10 + (r + 0.5) * 65.0 / 6, 1e-9);
    EXPECT_EQ(rings[sz(r)].second, counts[r]);
  }
  // Direction 0 looks due north on the lowest ring; ring 1 starts half a step east of north.
  const double e0 = (10 + 65.0 / 12) * kPi / 180;
  EXPECT_NEAR(dirs[0][0], 0, 1e-15);
  EXPECT_NEAR(dirs[0][1], std::cos(e0), 1e-15);
  EXPECT_NEAR(dirs[0][2], -std::sin(e0), 1e-15);
  EXPECT_NEAR(azimuthDeg(dirs[1]), 360.0 / 29, 1e-9);  // clockwise: towards the east
  EXPECT_GT(dirs[1][0], 0);
  EXPECT_NEAR(azimuthDeg(dirs[29]), 0.5 * 360 / 27, 1e-9);
}

TEST(ViewDirections, CoverAllAzimuthsRoughlyUniformly) {
  const auto dirs = sampleViewDirections(SilhouetteOptions{});
  std::map<long, std::vector<double>> byRing;  // azimuths of each ring
  for (const auto& d : dirs) byRing[std::lround(elevationDeg(d) * 1e6)].push_back(azimuthDeg(d));
  std::vector<double> all;
  for (auto& [e, az] : byRing) {
    std::sort(az.begin(), az.end());
    const double step = 360.0 / static_cast<double>(az.size());
    for (std::size_t k = 0; k < az.size(); ++k) {
      const double next = k + 1 < az.size() ? az[k + 1] : az[0] + 360;
      EXPECT_NEAR(next - az[k], step, 1e-9);  // evenly around the full circle
    }
    all.insert(all.end(), az.begin(), az.end());
  }
  std::sort(all.begin(), all.end());
  double maxGap = all.front() + 360 - all.back();
  for (std::size_t k = 0; k + 1 < all.size(); ++k) maxGap = std::max(maxGap, all[k + 1] - all[k]);
  EXPECT_LT(maxGap, 360.0 / 29);
  // Roughly uniform on the band: every direction's nearest neighbour is 8..14 degrees away.
  for (std::size_t a = 0; a < dirs.size(); ++a) {
    double nn = 180;
    for (std::size_t b = 0; b < dirs.size(); ++b)
      if (a != b) nn = std::min(nn, angleDeg(dirs[a], dirs[b]));
    EXPECT_GT(nn, 8.0) << a;
    EXPECT_LT(nn, 14.0) << a;
  }
}

TEST(ViewDirections, RejectsBadOptions) {
  SilhouetteOptions o;
  o.directionCount = 129;
  EXPECT_THROW(sampleViewDirections(o), std::invalid_argument);
  o.directionCount = 0;
  EXPECT_THROW(sampleViewDirections(o), std::invalid_argument);
  o = {};
  o.minElevationDeg = 50;
  o.maxElevationDeg = 40;
  EXPECT_THROW(sampleViewDirections(o), std::invalid_argument);
  o = {};
  o.maxElevationDeg = 90;
  EXPECT_THROW(sampleViewDirections(o), std::invalid_argument);
}

// --- smoothing and margin ---

TEST(SmoothHeights, PreservesPlanesUpToTheEdgesAndIsWindowIndependentInside) {
  const int w = 40, h = 30;
  std::vector<double> plane(sz(w * h));
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) plane[sz(y * w + x)] = 500 + 3.0 * x - 2.0 * y;
  const auto s = smoothHeights(plane, w, h, 150, 50);  // radius 9
  EXPECT_EQ(smoothingRadiusCells(150, 50), 9);
  // Everywhere, edges included: the field is continued past its edges by point reflection.
  for (int k = 0; k < w * h; ++k) EXPECT_NEAR(s[sz(k)], plane[sz(k)], 1e-9);

  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(0, 1000);
  std::vector<double> big(sz(w * h));
  for (double& v : big) v = u(rng);
  const auto sb = smoothHeights(big, w, h, 150, 50);
  // A sub-field starting at (5, 3): values 9 cells inside both fields agree bit for bit.
  const int sw = 30, sh = 24;
  std::vector<double> sub;
  for (int y = 3; y < 3 + sh; ++y)
    for (int x = 5; x < 5 + sw; ++x) sub.push_back(big[sz(y * w + x)]);
  const auto ss = smoothHeights(sub, sw, sh, 150, 50);
  for (int y = 9; y < sh - 9; ++y)
    for (int x = 9; x < sw - 9; ++x) EXPECT_EQ(ss[sz(y * sw + x)], sb[sz((y + 3) * w + x + 5)]);
  EXPECT_EQ(smoothHeights(big, w, h, 0, 50), big);  // sigma 0: unchanged
}

TEST(TerrainLandmarkMargin, SmoothingPlusEdgePlusThreeCellsOfThinning) {
  SilhouetteOptions o;
  EXPECT_EQ(terrainLandmarkMarginCells(o, 50), 9 + 1 + 8);
  o.smoothingSigmaM = 0;
  EXPECT_EQ(terrainLandmarkMarginCells(o, 50), 1 + 8);
  o.minSpacingM = 30;  // thinning cells of 1.2 grid cells
  EXPECT_EQ(terrainLandmarkMarginCells(o, 25), 1 + 5);
}

// --- edge masks ---

TEST(SilhouetteEdgeMasks, MatchBruteForceOverTheBakeTriangulation) {
  const int w = 7, h = 5;
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> u(-40, 40);
  std::vector<double> pos;
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) pos.insert(pos.end(), {x * 50.0 + 0.3 * u(rng), y * 50.0, u(rng)});
  const auto dirs = sampleViewDirections(SilhouetteOptions{});
  const EdgeSilhouetteMasks m = silhouetteEdgeMasks(pos, w, h, dirs);

  // The bake's index buffer (build_mesh.cpp), its triangles' facing masks, and its edges.
  std::vector<std::array<std::size_t, 3>> tris;
  for (int r = 0; r + 1 < h; ++r)
    for (int c = 0; c + 1 < w; ++c) {
      const std::size_t v00 = sz(r * w + c), v10 = v00 + 1, v01 = v00 + sz(w), v11 = v01 + 1;
      tris.push_back({v00, v10, v01});
      tris.push_back({v10, v11, v01});
    }
  auto P = [&](std::size_t v, int a) { return pos[3 * v + sz(a)]; };
  std::map<std::pair<std::size_t, std::size_t>, std::vector<std::pair<std::uint64_t, std::uint64_t>>> edges;
  int nonZero = 0;
  for (const auto& t : tris) {
    double e1[3], e2[3];
    for (int a = 0; a < 3; ++a) {
      e1[a] = P(t[1], a) - P(t[0], a);
      e2[a] = P(t[2], a) - P(t[0], a);
    }
    const double n[3] = {e1[1] * e2[2] - e1[2] * e2[1], e1[2] * e2[0] - e1[0] * e2[2], e1[0] * e2[1] - e1[1] * e2[0]};
    EXPECT_GT(n[2], 0);  // counter-clockwise seen from above
    std::uint64_t lo = 0, hi = 0;
    for (std::size_t k = 0; k < dirs.size(); ++k)
      if (n[0] * dirs[k][0] + n[1] * dirs[k][1] + n[2] * dirs[k][2] < 0) (k < 64 ? lo : hi) |= std::uint64_t{1} << (k % 64);
    for (int e = 0; e < 3; ++e) {
      const std::size_t a = t[sz(e)], b = t[sz((e + 1) % 3)];
      edges[{std::min(a, b), std::max(a, b)}].push_back({lo, hi});
    }
  }
  std::set<std::size_t> interiorSlots;
  for (const auto& [e, faces] : edges) {
    if (faces.size() == 1) continue;
    ASSERT_EQ(faces.size(), 2u);
    const auto [a, b] = e;
    const int ax = static_cast<int>(a % sz(w)), ay = static_cast<int>(a / sz(w));
    std::size_t slot;
    if (b == a + 1) slot = 3 * sz(ay * (w - 1) + ax) + 1;                   // south edge of cell (ax, ay)
    else if (b == a + sz(w)) slot = 3 * sz(ay * (w - 1) + ax) + 2;          // west edge of cell (ax, ay)
    else slot = 3 * sz(ay * (w - 1) + ax - 1);                              // diagonal v10-v01 of cell (ax - 1, ay)
    interiorSlots.insert(slot);
    EXPECT_EQ(m.lo[slot], faces[0].first ^ faces[1].first);
    EXPECT_EQ(m.hi[slot], faces[0].second ^ faces[1].second);
    nonZero += (m.lo[slot] | m.hi[slot]) != 0;
  }
  EXPECT_EQ(static_cast<std::int64_t>(interiorSlots.size()), m.interiorEdges);
  EXPECT_GT(nonZero, 10);  // the rough mesh has silhouettes
  for (std::size_t s = 0; s < m.lo.size(); ++s)
    if (!interiorSlots.count(s)) {
      EXPECT_EQ(m.lo[s] | m.hi[s], 0u) << s;  // border slots stay empty
    }
}

// --- landmarks ---

TEST(TerrainLandmarks, PlanesHaveNone) {
  for (double slope : {0.0, 0.8}) {  // 0.8: steeper than tan(10 deg), still one normal everywhere
    const Grid g = makeGrid(60, 50, 50, [&](double x, double y) { return 700 + slope * (0.6 * x - 0.8 * y); });
    const Window w = cut(g, 0, 0, g.nx - 1, g.ny - 1);
    EXPECT_TRUE(extractTerrainLandmarks(w.view, 0, 0, g.nx, g.ny, SilhouetteOptions{}).empty()) << slope;
  }
}

namespace {

// Landmarks of a Gaussian hill for the given options, checked against its exact silhouette.
void checkHill(const SilhouetteOptions& o, double tolerance) {
  const double spacing = 25, H = 800, s = 400, c = 2000;
  const Grid g = makeGrid(161, 161, spacing, [&](double x, double y) {
    const double r2 = (x - c) * (x - c) + (y - c) * (y - c);
    return H * std::exp(-r2 / (2 * s * s));
  });
  const Window w = cut(g, 0, 0, g.nx - 1, g.ny - 1);
  const auto landmarks = extractTerrainLandmarks(w.view, 0, 0, g.nx, g.ny, o);
  const double s2 = s * s + o.smoothingSigmaM * o.smoothingSigmaM;
  const Hill smoothed{c, c, H * s * s / s2, std::sqrt(s2)};
  const auto dirs = sampleViewDirections(o);
  for (int k = 0; k < o.directionCount; ++k) {
    const auto curve = silhouetteCurve(smoothed, dirs[sz(k)]);
    ASSERT_GT(curve.size(), 1000u);
    std::vector<const TerrainLandmark*> onK;
    for (const auto& l : landmarks)
      if (hasBit(l, k)) onK.push_back(&l);
    ASSERT_GE(onK.size(), 10u) << k;
    for (const TerrainLandmark* l : onK) {
      EXPECT_LE(nearest(curve, l->gridI * spacing, l->gridJ * spacing), tolerance) << k << " " << l->id;
      // The landmark sits on the original surface, at the mean of its edge's ends.
      const double r2 = std::pow(l->gridI * spacing - c, 2) + std::pow(l->gridJ * spacing - c, 2);
      EXPECT_NEAR(l->enu[2], H * std::exp(-r2 / (2 * s * s)), 0.02 * H);
    }
    // Covered: every point of the curve has a landmark within (1 + sqrt 2) minSpacing + a cell.
    double worst = 0;
    for (std::size_t p = 0; p < curve.size(); p += 7) {
      double best = INFINITY;
      for (const TerrainLandmark* l : onK)
        best = std::min(best, std::hypot(l->gridI * spacing - curve[p][0], l->gridJ * spacing - curve[p][1]));
      worst = std::max(worst, best);
    }
    EXPECT_LE(worst, (1 + std::sqrt(2.0)) * o.minSpacingM + spacing) << k;
  }
  // Thinned: no two landmarks closer than minSpacing; ids are their thinning cells.
  const double cell = o.minSpacingM / spacing;
  for (std::size_t a = 0; a < landmarks.size(); ++a) {
    EXPECT_EQ(landmarks[a].id, (static_cast<std::uint64_t>(std::floor(landmarks[a].gridJ / cell)) << 32) |
                                   static_cast<std::uint64_t>(std::floor(landmarks[a].gridI / cell)));
    for (std::size_t b = a + 1; b < landmarks.size(); ++b)
      EXPECT_GE(std::hypot(landmarks[a].gridI - landmarks[b].gridI, landmarks[a].gridJ - landmarks[b].gridJ) * spacing,
                o.minSpacingM);
  }
  for (const auto& l : landmarks) {
    for (int k = o.directionCount; k < 128; ++k) EXPECT_FALSE(hasBit(l, k));
  }
}

}  // namespace

TEST(TerrainLandmarks, GaussianHillSingleDirectionLiesOnTheExactSilhouette) {
  SilhouetteOptions o;
  o.directionCount = 1;  // looking north, 20 degrees down
  o.minElevationDeg = o.maxElevationDeg = 20;
  // Every landmark is the midpoint of a silhouette edge of this very direction: within a cell.
  checkHill(o, 25);
}

TEST(TerrainLandmarks, GaussianHillThreeDirections) {
  SilhouetteOptions o;
  o.directionCount = 3;  // azimuths 0, 120, 240 at 20 degrees down
  o.minElevationDeg = o.maxElevationDeg = 20;
  // A landmark's mask is its thinning cell's OR: bit k means a direction-k silhouette edge in the
  // cell, so within the cell diagonal plus a grid cell of curve k.
  checkHill(o, std::sqrt(2.0) * o.minSpacingM + 25);
}

TEST(TerrainLandmarks, TileIndependent) {
  // Rough terrain on a 150 x 130 grid at 50 m, in a curved ENU frame.
  const Grid g = makeGrid(
      150, 130, 50,
      [](double x, double y) {
        return 400 * std::sin(x / 900) * std::cos(y / 700) + 150 * std::sin((x + 2 * y) / 260) +
               60 * std::cos((3 * x - y) / 170);
      },
      1 / (2 * 6.371e6));
  const SilhouetteOptions o;
  const int m = terrainLandmarkMarginCells(o, g.spacing);
  ASSERT_EQ(m, 18);
  const Window all = cut(g, 0, 0, g.nx - 1, g.ny - 1);
  auto own = [&](const Window& w, int i0, int j0, int i1, int j1) {
    const auto r = extractTerrainLandmarks(w.view, i0, j0, i1, j1, o);
    for (std::size_t k = 0; k < r.size(); ++k) {
      EXPECT_TRUE(r[k].gridI >= i0 && r[k].gridI < i1 && r[k].gridJ >= j0 && r[k].gridJ < j1);
      if (k > 0) {
        EXPECT_LT(r[k - 1].id, r[k].id);
      }
    }
    return r;
  };
  auto withMargin = [&](int i0, int j0, int i1, int j1) { return cut(g, i0 - m, j0 - m, i1 + m, j1 + m); };

  // Two adjacent owned regions, each from its own window, against one window over both.
  const auto both = own(all, 20, 20, 130, 110);
  ASSERT_GT(both.size(), 200u);
  const auto west = own(withMargin(20, 20, 75, 110), 20, 20, 75, 110);
  const auto east = own(withMargin(75, 20, 130, 110), 75, 20, 130, 110);
  for (const auto& a : west)
    for (const auto& b : east) EXPECT_NE(a.id, b.id);
  expectSame(merged(west, east), both);

  // The same region from windows shifted against it.
  expectSame(own(cut(g, 20 - m - 7, 20 - m - 2, 75 + m + 3, 110 + m + 11), 20, 20, 75, 110), west);
  expectSame(own(cut(g, 20 - m, 20 - m, 75 + m + 9, 110 + m), 20, 20, 75, 110), west);

  // At the grid's edges, with windows clipped to the grid (ownI1 = grid width for the last column).
  expectSame(own(withMargin(0, 0, 40, 35), 0, 0, 40, 35), own(all, 0, 0, 40, 35));
  expectSame(own(withMargin(110, 100, 150, 130), 110, 100, 150, 130), own(all, 110, 100, 150, 130));

  // Four tiles of a 2 x 2 tiling cover the grid, exactly once.
  std::vector<TerrainLandmark> tiles;
  for (const auto& [i0, i1] : {std::pair{0, 80}, std::pair{80, 150}})
    for (const auto& [j0, j1] : {std::pair{0, 64}, std::pair{64, 130}})
      tiles = merged(tiles, own(withMargin(i0, j0, i1, j1), i0, j0, i1, j1));
  expectSame(tiles, own(all, 0, 0, g.nx, g.ny));
}

TEST(TerrainLandmarks, WorkspaceGivesTheSameLandmarks) {
  // One workspace through windows of different sizes and places, large, small, large again (its
  // buffers then hold stale values from the others): every result equals the allocating call's.
  const Grid g = makeGrid(
      150, 130, 50,
      [](double x, double y) { return 350 * std::sin(x / 800) * std::cos(y / 600) + 90 * std::sin((x - y) / 230); },
      1 / (2 * 6.371e6));
  const SilhouetteOptions o;
  TerrainLandmarkWorkspace workspace;
  std::size_t found = 0;
  for (const auto& [i0, j0, i1, j1] :
       {std::array{0, 0, 149, 129}, std::array{30, 40, 80, 75}, std::array{10, 5, 140, 120}}) {
    const Window w = cut(g, i0, j0, i1, j1);
    const auto reused = extractTerrainLandmarks(w.view, i0 + 20, j0 + 20, i1 - 20, j1 - 20, o, workspace);
    expectSame(reused, extractTerrainLandmarks(w.view, i0 + 20, j0 + 20, i1 - 20, j1 - 20, o));
    found += reused.size();
  }
  EXPECT_GT(found, 100u);
  // The masks and the smoothing into reused buffers, too.
  const Window w = cut(g, 0, 0, g.nx - 1, g.ny - 1);
  EdgeSilhouetteMasks masks;
  silhouetteEdgeMasks(w.view.enu, g.nx, g.ny, sampleViewDirections(o), masks);
  const EdgeSilhouetteMasks fresh = silhouetteEdgeMasks(w.view.enu, g.nx, g.ny, sampleViewDirections(o));
  EXPECT_EQ(masks.lo, fresh.lo);
  EXPECT_EQ(masks.hi, fresh.hi);
  EXPECT_EQ(masks.interiorEdges, fresh.interiorEdges);
  std::vector<double> rows(7, 1.0), smoothed(3, 2.0);
  smoothHeights(w.view.heightM, g.nx, g.ny, 150, 50, rows, smoothed);
  EXPECT_EQ(smoothed, smoothHeights(w.view.heightM, g.nx, g.ny, 150, 50));
}
