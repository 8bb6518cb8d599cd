// The variational frame of clearroute-drive (drive_variational.h) and the tile stitching under it
// (terrain_grid.h), on synthetic tiles built here as the bake lays them out: each tile a regular
// grid of its vertex range with the bake's texel-centre texcoords, vertices shuffled as Draco
// does.
#include "drive_variational.h"

#include <clearroute/terrain_grid.h>

#include <gtest/gtest.h>

#include <cmath>
#include <functional>
#include <numeric>

namespace clearroute::tools {
namespace {

using Height = std::function<double(double, double)>;

TilesetInfo makeTileset(int tilesX, int tilesY, int cells, double spacingM) {
  TilesetInfo ts;
  ts.gridSpacingM = spacingM;
  ts.tileCells = cells;
  ts.gridRange = {0, 0, tilesX * cells, tilesY * cells};
  return ts;
}

// Plan position of bake-grid vertex (I, J): a grid rotated by `rotationRad` about the origin
// (the bake grid is regular in its CRS, not in ENU).
std::array<double, 2> planOf(const TilesetInfo& ts, int i, int j, double rotationRad) {
  const double x = i * ts.gridSpacingM, y = j * ts.gridSpacingM;
  return {std::cos(rotationRad) * x - std::sin(rotationRad) * y, std::sin(rotationRad) * x + std::cos(rotationRad) * y};
}

// Tile `a`: its vertex range as a grid, two triangles per cell (diagonal (i,j)-(i+1,j+1)), the
// vertices then permuted (v -> (v * 7 + 3) mod n, n not a multiple of 7) as Draco reorders them.
std::shared_ptr<const TileMesh> makeTile(const TilesetInfo& ts, TileAddress a, const Height& height,
                                         double rotationRad = 0) {
  const auto r = tileGridRange(ts, a);
  const int w = r[2] - r[0] + 1, h = r[3] - r[1] + 1;
  const std::size_t n = static_cast<std::size_t>(w) * static_cast<std::size_t>(h);
  EXPECT_NE(n % 7, 0u);
  auto slot = [&](std::size_t local) { return (local * 7 + 3) % n; };
  TileMesh t;
  t.address = a;
  t.gridRange = r;
  t.positions.resize(3 * n);
  t.normals.resize(3 * n);
  t.texcoords.resize(2 * n);
  for (int j = 0; j < h; ++j)
    for (int i = 0; i < w; ++i) {
      const std::size_t v = slot(static_cast<std::size_t>(j) * static_cast<std::size_t>(w) + static_cast<std::size_t>(i));
      const auto p = planOf(ts, r[0] + i, r[1] + j, rotationRad);
      const double e = 0.5;  // normal from central differences of the height function
      const double gx = (height(p[0] + e, p[1]) - height(p[0] - e, p[1])) / (2 * e);
      const double gy = (height(p[0], p[1] + e) - height(p[0], p[1] - e)) / (2 * e);
      const double len = std::sqrt(gx * gx + gy * gy + 1);
      t.positions[3 * v] = static_cast<float>(p[0]);
      t.positions[3 * v + 1] = static_cast<float>(p[1]);
      t.positions[3 * v + 2] = static_cast<float>(height(p[0], p[1]));
      t.normals[3 * v] = static_cast<float>(-gx / len);
      t.normals[3 * v + 1] = static_cast<float>(-gy / len);
      t.normals[3 * v + 2] = static_cast<float>(1 / len);
      t.texcoords[2 * v] = static_cast<float>((i + 0.5) / w);
      t.texcoords[2 * v + 1] = static_cast<float>((h - 1 - j + 0.5) / h);
    }
  for (int j = 0; j + 1 < h; ++j)
    for (int i = 0; i + 1 < w; ++i) {
      const std::size_t a0 = static_cast<std::size_t>(j) * static_cast<std::size_t>(w) + static_cast<std::size_t>(i);
      const auto A = static_cast<std::uint32_t>(slot(a0)), B = static_cast<std::uint32_t>(slot(a0 + 1)),
                 C = static_cast<std::uint32_t>(slot(a0 + static_cast<std::size_t>(w) + 1)),
                 D = static_cast<std::uint32_t>(slot(a0 + static_cast<std::size_t>(w)));
      t.indices.insert(t.indices.end(), {A, B, C, A, C, D});
    }
  return std::make_shared<const TileMesh>(std::move(t));
}

// A texture whose texel (x, y) holds (tile x, x, y): tells which tile and texel a vertex took.
Image labelledTexture(const TilesetInfo& ts, TileAddress a) {
  const auto r = tileGridRange(ts, a);
  Image img{r[2] - r[0] + 1, r[3] - r[1] + 1, {}};
  for (int y = 0; y < img.height; ++y)
    for (int x = 0; x < img.width; ++x)
      img.rgb.insert(img.rgb.end(), {static_cast<std::uint8_t>(a.x), static_cast<std::uint8_t>(x), static_cast<std::uint8_t>(y)});
  return img;
}

TEST(TerrainGrid, GridPointsASimplifiedTileLeftOutAreInterpolatedOnItsTriangles) {
  // A level-1 tile of 5 x 5 grid vertices simplified to its four corners (a plane needs no
  // more): stitching its level gives all 25 points, linear on the two triangles, exactly.
  TilesetInfo ts = makeTileset(1, 1, 4, 50.0);
  ts.gridRange = {0, 0, 8, 8};  // level 0: 9 x 9, so level 1 is 5 x 5
  auto plane = [](double x, double y) { return 500 + 0.03 * x - 0.01 * y; };
  TileMesh t;
  t.address = {0, 0, 1};
  t.gridRange = tileGridRange(ts, t.address);
  ASSERT_EQ(t.gridRange, (std::array<int, 4>{0, 0, 4, 4}));
  for (const auto& [i, j] : {std::pair{0, 0}, std::pair{4, 0}, std::pair{4, 4}, std::pair{0, 4}}) {
    const double x = i * 100.0, y = j * 100.0;  // level-1 spacing
    t.positions.insert(t.positions.end(), {static_cast<float>(x), static_cast<float>(y), static_cast<float>(plane(x, y))});
    t.normals.insert(t.normals.end(), {0, 0, 1});
    t.texcoords.insert(t.texcoords.end(), {static_cast<float>((i + 0.5) / 5), static_cast<float>((4 - j + 0.5) / 5)});
  }
  t.indices = {0, 1, 2, 0, 2, 3};
  const std::vector<std::shared_ptr<const TileMesh>> tiles = {std::make_shared<const TileMesh>(t)};
  const auto g = stitchTerrainGrid(tiles, ts, GridWindow{0, 0, 5, 5, 1});
  ASSERT_TRUE(g.ok()) << g.errors.joinedErrors();
  EXPECT_DOUBLE_EQ(g.value->spacingM, 100.0);
  for (int j = 0; j < 5; ++j)
    for (int i = 0; i < 5; ++i) {
      const std::size_t v = static_cast<std::size_t>(j * 5 + i);
      EXPECT_NEAR(g.value->positions[3 * v], i * 100.0, 1e-3);
      EXPECT_NEAR(g.value->positions[3 * v + 1], j * 100.0, 1e-3);
      EXPECT_NEAR(g.value->positions[3 * v + 2], plane(i * 100.0, j * 100.0), 1e-3);
      EXPECT_NEAR(g.value->texcoords[2 * v], (i + 0.5) / 5, 1e-6);
      EXPECT_NEAR(g.value->normals[3 * v + 2], 1.0, 1e-6);
    }
  // Level-0 windows do not take level-1 tiles.
  EXPECT_FALSE(stitchTerrainGrid(tiles, ts, GridWindow{0, 0, 5, 5, 0}).ok());
}

TEST(TerrainGrid, TwoAdjacentTilesStitchIntoOneGridWithTheSharedColumnOnce) {
  const TilesetInfo ts = makeTileset(2, 1, 4, 50.0);  // 9 x 5 vertices, tiles share column I = 4
  const double rot = 0.02;                            // about a UTM grid's convergence
  auto height = [](double x, double y) { return 100 + 0.01 * x + 0.02 * y; };
  const std::vector<std::shared_ptr<const TileMesh>> tiles = {makeTile(ts, {1, 0}, height, rot),
                                                              makeTile(ts, {0, 0}, height, rot)};
  const GridWindow window{0, 0, 9, 5};
  auto g = stitchTerrainGrid(tiles, ts, window);
  ASSERT_TRUE(g.ok()) << g.errors.joinedErrors();
  ASSERT_EQ(g.value->positions.size(), 3u * 45u);
  for (int j = 0; j < 5; ++j)
    for (int i = 0; i < 9; ++i) {
      const std::size_t v = static_cast<std::size_t>(j * 9 + i);
      const auto p = planOf(ts, i, j, rot);
      EXPECT_EQ(g.value->positions[3 * v], static_cast<float>(p[0])) << i << "," << j;
      EXPECT_EQ(g.value->positions[3 * v + 1], static_cast<float>(p[1])) << i << "," << j;
      EXPECT_EQ(g.value->positions[3 * v + 2], static_cast<float>(height(p[0], p[1])));
      // The shared column comes once, from the first tile listed ({1, 0}).
      EXPECT_EQ(g.value->sourceTile[v], i >= 4 ? 0u : 1u) << i << "," << j;
    }
  // The texture: each vertex its own tile's texel, row 0 north.
  const Image t10 = labelledTexture(ts, {1, 0}), t00 = labelledTexture(ts, {0, 0});
  const std::vector<const Image*> textures = {&t10, &t00};
  const Image tex = stitchTexture(*g.value, textures);
  ASSERT_EQ(tex.width, 9);
  ASSERT_EQ(tex.height, 5);
  for (int j = 0; j < 5; ++j)
    for (int i = 0; i < 9; ++i) {
      const std::size_t px = 3 * static_cast<std::size_t>((4 - j) * 9 + i);
      EXPECT_EQ(tex.rgb[px], i >= 4 ? 1 : 0);
      EXPECT_EQ(tex.rgb[px + 1], i >= 4 ? i - 4 : i);
      EXPECT_EQ(tex.rgb[px + 2], 4 - j);
    }
  // A window of vertices the tiles do not hold, and one outside the grid.
  const std::vector<std::shared_ptr<const TileMesh>> west = {tiles[1]};
  auto missing = stitchTerrainGrid(west, ts, {3, 0, 4, 5});
  ASSERT_FALSE(missing.ok());
  EXPECT_NE(missing.errors.joinedErrors().find("10 vertices"), std::string::npos) << missing.errors.joinedErrors();
  EXPECT_FALSE(stitchTerrainGrid(tiles, ts, {6, 0, 4, 5}).ok());
  // coveredWindow moves a window into the tiles given, to the nearest place.
  const auto moved = coveredWindow(west, ts, {3, 0, 4, 4});
  ASSERT_TRUE(moved.has_value());
  EXPECT_EQ(*moved, (GridWindow{1, 0, 4, 4}));
  EXPECT_FALSE(coveredWindow(west, ts, {0, 0, 6, 4}).has_value());
  // nearestGridVertex and gridCoordinates invert the grid's placement.
  const auto p = planOf(ts, 6, 3, rot);
  const auto nearest = nearestGridVertex(tiles, ts, {p[0] + 10, p[1] - 12, 0});
  ASSERT_TRUE(nearest.has_value());
  EXPECT_EQ(*nearest, (std::array<int, 2>{6, 3}));
  const Enu q = surfacePoint(g.value->positions, 9, 5, 2.3, 1.7).position;
  const auto ij = gridCoordinates(g.value->positions, 9, 5, q);
  ASSERT_TRUE(ij.has_value());
  EXPECT_NEAR((*ij)[0], 2.3, 1e-6);
  EXPECT_NEAR((*ij)[1], 1.7, 1e-6);
}

TEST(TerrainGrid, RasterizedPolylineFallsOffLinearlyOverTwoCells) {
  const std::vector<WeightedPolyline> line = {{0.8, {{2, 5}, {8, 5}}}};
  const auto f = rasterizePolylines(11, 11, line);
  EXPECT_FLOAT_EQ(f[5 * 11 + 5], 0.8f);
  EXPECT_FLOAT_EQ(f[6 * 11 + 5], 0.4f);
  EXPECT_FLOAT_EQ(f[7 * 11 + 5], 0.0f);
  EXPECT_FLOAT_EQ(f[5 * 11 + 1], 0.4f);
}

// The ridge scene of test_panorama.cpp laid out as tiles: 2 x 2 tiles of 32 cells at 25 m (65 x
// 65 vertices), an east-west ridge 150 m high at y = 400 m, a straight route along y = 700 m
// behind it from x = 300 to 1300 m, and a camera south of the ridge, 120 m up, looking at it.
struct RidgeDrive {
  TilesetInfo tileset = makeTileset(2, 2, 32, 25.0);
  std::vector<std::shared_ptr<const TileMesh>> tiles;
  std::map<std::string, Image> textures;
  Route route;
  CameraView view;
};

RidgeDrive ridgeDrive() {
  RidgeDrive d;
  auto ridge = [](double, double y) { return 150.0 * std::exp(-std::pow((y - 400) / 90.0, 2)); };
  for (int ty = 0; ty < 2; ++ty)
    for (int tx = 0; tx < 2; ++tx) {
      d.tiles.push_back(makeTile(d.tileset, {tx, ty}, ridge));
      d.textures[tileName({tx, ty})] = Image{33, 33, std::vector<std::uint8_t>(33 * 33 * 3, 180)};
    }
  for (int k = 0; k <= 40; ++k) {
    const double x = 300 + 25.0 * k;
    d.route.points.push_back({x, 700, ridge(x, 700)});
    d.route.distanceM.push_back(25.0 * k);
    d.route.tunnel.push_back(0);
    d.route.pointIds.push_back(k);
  }
  d.route.nodeIds = {0, 40};
  d.route.lengthM = 1000;
  d.view.width = 320;
  d.view.height = 240;
  d.view.fovyDeg = 45;
  d.view.eye = {800, -600, 120};
  d.view.view = lookAt(std::array<double, 3>{800, -600, 120}, std::array<double, 3>{800, 700, 0},
                       std::array<double, 3>{0, 0, 1});
  d.view.projection = perspective(45, 320.0 / 240.0, 10, 5000);
  return d;
}

TEST(DriveVariational, RidgeFrameMakesTheHiddenRouteVisible) {
  const RidgeDrive d = ridgeDrive();
  VariationalFrameInput in;
  in.view = d.view;
  in.car = d.route.points.front();
  in.headingRad = 0;  // east, along the route
  in.route = &d.route;
  in.carDistanceM = 0;
  in.tiles = d.tiles;
  in.textures = &d.textures;
  in.tileset = &d.tileset;
  in.visibility.lookAheadM = 1000;
  in.frame.regionVertices = 64;    // the whole synthetic grid but its last column
  in.frame.centreAheadM = 500;     // x = 800 m, the middle of the route
  in.panorama.controlSpacingVertices = 8;  // as test_panorama's ridge scene (48 vertices there)
  in.panorama.levels = 3;
  auto r = solveVariationalFrame(in);
  ASSERT_TRUE(r.ok()) << r.errors.joinedErrors();
  const VariationalFrame& f = *r.value;
  EXPECT_EQ(f.window, (GridWindow{0, 0, 64, 64}));
  ASSERT_GT(f.visibilityBefore.samples, 50);
  ASSERT_GT(f.visibility.samples, 50);
  EXPECT_LT(f.visibilityBefore.visibleFraction, 0.2) << "the ridge should hide the route in the ordinary view";
  EXPECT_GT(f.visibility.visibleFraction, f.visibilityBefore.visibleFraction);
  EXPECT_GE(f.visibility.visibleFraction, 0.95);
  EXPECT_LT(f.energiesAfter.total, f.energiesBefore.total);
  EXPECT_LT(f.energiesAfter.occlusion, f.energiesBefore.occlusion);
  EXPECT_GT(f.iterations, 0);
  EXPECT_GT(f.solveMs, 0);
  ASSERT_EQ(f.image.width, 320);
  ASSERT_EQ(f.image.height, 240);
  // The route is drawn: red pixels (220, 0, 0) in the frame.
  int red = 0;
  for (std::size_t p = 0; p + 2 < f.image.rgb.size(); p += 3)
    red += f.image.rgb[p] == 220 && f.image.rgb[p + 1] == 0 && f.image.rgb[p + 2] == 0 ? 1 : 0;
  EXPECT_GT(red, 100);
  std::printf("variational ridge frame: visible %.3f -> %.3f, E_occ %.3f -> %.3f, E_tang %.4f, %d iterations, %.0f ms\n",
              f.visibilityBefore.visibleFraction, f.visibility.visibleFraction, f.energiesBefore.occlusion,
              f.energiesAfter.occlusion, f.energiesAfter.tangential, f.iterations, f.solveMs);
}

TEST(DriveVariational, BadInputIsAnError) {
  const RidgeDrive d = ridgeDrive();
  VariationalFrameInput in;
  in.view = d.view;
  in.tiles = d.tiles;
  in.textures = &d.textures;
  in.tileset = &d.tileset;
  EXPECT_FALSE(solveVariationalFrame(in).ok());  // no route
  in.route = &d.route;
  in.frame.regionVertices = 64;
  in.panorama.levels = 1;
  in.panorama.maxIterationsPerLevel = 2;
  // A camera looking away from the region.
  in.view.view = lookAt(std::array<double, 3>{800, -600, 120}, std::array<double, 3>{800, -2000, 120},
                        std::array<double, 3>{0, 0, 1});
  EXPECT_FALSE(solveVariationalFrame(in).ok());
  // No drawn tiles.
  in.view = d.view;
  in.tiles = {};
  EXPECT_FALSE(solveVariationalFrame(in).ok());
}

}  // namespace
}  // namespace clearroute::tools
