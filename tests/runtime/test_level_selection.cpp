// Level-of-detail selection (level_selection.h) on a synthetic three-level pyramid over a flat
// 51.2 km square: the tile under a low camera is full detail, distant ones coarse; the selected
// tiles cover every visible level-0 tile exactly once; the pixel budget, the triangle bound,
// frustum culling and missing children behave as stated; the level-0 area and the horizon
// distance of the navigation view to the horizon (frameTiles with HorizonOptions, tile_cache.h)
// give the tiles worked out by hand.
#include <clearroute/level_selection.h>
#include <clearroute/tile_cache.h>

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <map>
#include <tuple>

using namespace clearroute;

namespace {

constexpr double kTileM = 256 * 50.0;  // a level-0 tile: 256 cells of 50 m
const double kErrorM[3] = {0, 20, 80};
const std::int64_t kTriangles[3] = {100000, 30000, 8000};

// 4 x 4 level-0 tiles, 2 x 2 of level 1, one of level 2, boxes 200 m deep around height 0.
TilesetInfo pyramid() {
  TilesetInfo ts;
  ts.formatVersion = 3;
  ts.gridSpacingM = 50;
  ts.tileCells = 256;
  ts.gridRange = {0, 0, 1024, 1024};
  ts.levels = 3;
  for (int level = 0; level < 3; ++level) {
    const int n = 4 >> level;
    const double size = kTileM * (1 << level);
    for (int y = 0; y < n; ++y)
      for (int x = 0; x < n; ++x) {
        TilesetTile t;
        t.address = {x, y, level};
        t.box = {(x + 0.5) * size, (y + 0.5) * size, 0, size / 2, 0, 0, 0, size / 2, 0, 0, 0, 100};
        t.geometricError = kErrorM[level];
        t.triangles = kTriangles[level];
        (level == 0 ? ts.tiles : ts.coarseTiles).push_back(t);
      }
  }
  ts.tileCount = {4, 4};
  indexTiles(ts);
  return ts;
}

CameraView camera(const std::array<double, 3>& eye, const std::array<double, 3>& target, double farM = 200000) {
  CameraView c;
  c.eye = eye;
  c.view = lookAt(eye, target, {0, 0, 1});
  c.fovyDeg = 45;
  c.projection = perspective(45, 640.0 / 480.0, 10, farM);
  return c;
}

// The level-0 tiles a selected tile stands for.
std::vector<std::pair<int, int>> leaves(TileAddress a) {
  std::vector<std::pair<int, int>> out;
  const int n = 1 << a.level;
  for (int dy = 0; dy < n; ++dy)
    for (int dx = 0; dx < n; ++dx) out.push_back({a.x * n + dx, a.y * n + dy});
  return out;
}

}  // namespace

TEST(LevelSelection, NearTilesAreFineFarTilesCoarseAndEachPlaceIsDrawnOnce) {
  const TilesetInfo ts = pyramid();
  // Low over the south-west corner, looking north-east across the whole square.
  const CameraView cam = camera({3000, 3000, 800}, {40000, 40000, 0});
  const LevelSelection s = selectLevels(ts, cam, {2.0, 10'000'000});
  ASSERT_FALSE(s.tiles.empty());
  std::map<std::pair<int, int>, int> drawn;
  int levels[3] = {0, 0, 0};
  std::size_t triangles = 0;
  for (const TileAddress& a : s.tiles) {
    ++levels[a.level];
    triangles += static_cast<std::size_t>(kTriangles[a.level]);
    for (const auto& leaf : leaves(a)) ++drawn[leaf];
  }
  EXPECT_EQ(triangles, s.triangles);
  for (const auto& [leaf, count] : drawn) EXPECT_EQ(count, 1) << leaf.first << "," << leaf.second;
  // The tile under the eye is full detail; the far corner is not.
  EXPECT_TRUE(std::find(s.tiles.begin(), s.tiles.end(), TileAddress{0, 0, 0}) != s.tiles.end());
  EXPECT_GT(levels[0], 0);
  EXPECT_GT(levels[1] + levels[2], 0);
  EXPECT_EQ(drawn.count({3, 3}), 1u);
  EXPECT_LE(s.largestPixelError, 2.0);
  // Every coarse tile drawn is within the budget by the rule: error * height / (2 d tan(fov/2)).
  for (const TileAddress& a : s.tiles) {
    if (a.level == 0) continue;
    const auto& t = ts.coarseTiles[static_cast<std::size_t>(a.level == 1 ? a.y * 2 + a.x : 4)];
    const double d = std::hypot(std::max(0.0, std::abs(cam.eye[0] - t.box[0]) - t.box[3]),
                                std::max(0.0, std::abs(cam.eye[1] - t.box[1]) - t.box[7]),
                                std::max(0.0, std::abs(cam.eye[2] - t.box[2]) - t.box[11]));
    EXPECT_LE(screenSpaceError(cam, t.geometricError, d), 2.0);
  }
  // Coarse first, then by row and column.
  for (std::size_t k = 1; k < s.tiles.size(); ++k) EXPECT_GE(s.tiles[k - 1].level, s.tiles[k].level);
}

TEST(LevelSelection, BudgetsBoundTheSelection) {
  const TilesetInfo ts = pyramid();
  const CameraView cam = camera({3000, 3000, 800}, {40000, 40000, 0});
  const LevelSelection fine = selectLevels(ts, cam, {0.5, 10'000'000});
  const LevelSelection coarse = selectLevels(ts, cam, {8.0, 10'000'000});
  EXPECT_GE(fine.triangles, coarse.triangles);
  // A triangle bound below what one more refinement needs: no tile passes it beyond the root.
  const LevelSelection bounded = selectLevels(ts, cam, {0.5, 50'000});
  ASSERT_EQ(bounded.tiles.size(), 1u);
  EXPECT_EQ(bounded.tiles[0], (TileAddress{0, 0, 2}));
  EXPECT_GT(bounded.largestPixelError, 0.5);
  // A bound that allows the four level-1 tiles but not a full level 0 under the eye.
  const LevelSelection middle = selectLevels(ts, cam, {0.5, 200'000});
  EXPECT_LE(middle.triangles, 200'000u);
  EXPECT_GT(middle.tiles.size(), 1u);
  // Seen from far above, the whole square is one tile within the budget.
  const LevelSelection far = selectLevels(ts, camera({25600, 25600, 2e6}, {25600, 25601, 0}, 3e6), {2.0, 10'000'000});
  ASSERT_EQ(far.tiles.size(), 1u);
  EXPECT_EQ(far.tiles[0].level, 2);
}

TEST(LevelSelection, TilesBehindTheCameraAreCulledAndHolesAreNeverMade) {
  TilesetInfo ts = pyramid();
  // Looking east from the middle of the west edge, low: the square's western half behind or
  // beside the eye is not drawn where it is outside the frustum.
  const CameraView cam = camera({26000, 25600, 300}, {60000, 25600, 0});
  const LevelSelection s = selectLevels(ts, cam, {2.0, 10'000'000});
  EXPECT_GT(s.culled, 0u);
  for (const TileAddress& a : s.tiles)
    for (const auto& leaf : leaves(a)) EXPECT_GE(leaf.first, 1) << "a tile behind the eye was drawn";
  // Without one level-0 tile the level-1 tile holding it is not refined.
  ts.tiles.erase(std::remove_if(ts.tiles.begin(), ts.tiles.end(), [](const TilesetTile& t) { return t.address == TileAddress{2, 1, 0}; }),
                 ts.tiles.end());
  const LevelSelection holed = selectLevels(ts, cam, {2.0, 10'000'000});
  for (const TileAddress& a : holed.tiles) EXPECT_FALSE(a.level == 0 && a.x >= 2 && a.x <= 3 && a.y <= 1) << a.x << "," << a.y;
  EXPECT_TRUE(std::find(holed.tiles.begin(), holed.tiles.end(), TileAddress{1, 0, 1}) != holed.tiles.end());
}

namespace {

// Every level-0 place under the selection, with how often it is covered.
std::map<std::pair<int, int>, int> coverage(const std::vector<TileAddress>& tiles) {
  std::map<std::pair<int, int>, int> drawn;
  for (const TileAddress& a : tiles)
    for (const auto& leaf : leaves(a)) ++drawn[leaf];
  return drawn;
}

std::vector<TileAddress> sortedTiles(std::vector<TileAddress> v) {
  std::sort(v.begin(), v.end(),
            [](TileAddress a, TileAddress b) { return std::tuple(a.level, a.y, a.x) < std::tuple(b.level, b.y, b.x); });
  return v;
}

// 0.5 px within a bound that alone allows only the root (see BudgetsBoundTheSelection), and a
// level-0 area of 1 m around (3 km, 3 km), under the eye of lowCamera().
LevelSelectionOptions levelZeroAtTheEye() {
  LevelSelectionOptions o{0.5, 50'000};
  o.centre = {3000, 3000, 0};
  o.levelZeroRadiusM = 1;
  return o;
}

// Low over the south-west corner, looking north-east across the whole square.
CameraView lowCamera() { return camera({3000, 3000, 800}, {40000, 40000, 0}); }

}  // namespace

TEST(LevelSelection, TheLevelZeroAreaIsFullDetailWhateverTheBounds) {
  const TilesetInfo ts = pyramid();
  const CameraView cam = lowCamera();
  // The level-0 area forces the chain root -> (0, 0, 1) -> (0, 0, 0). What the refinements
  // bring in beside it stays as it is: three level-1 tiles and (0, 0, 1)'s other three children.
  LevelSelectionOptions o = levelZeroAtTheEye();
  const LevelSelection s = selectLevels(ts, cam, o);
  const std::vector<TileAddress> expected = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {1, 1, 0},
                                             {1, 0, 1}, {0, 1, 1}, {1, 1, 1}};
  EXPECT_EQ(sortedTiles(s.tiles), expected);
  EXPECT_EQ(s.triangles, 4u * 100000 + 3u * 30000);
  EXPECT_EQ(s.levelZeroAreaTriangles, s.triangles);  // nothing beyond the area could be refined
  for (const auto& [leaf, count] : coverage(s.tiles)) EXPECT_EQ(count, 1) << leaf.first << "," << leaf.second;
  EXPECT_EQ(coverage(s.tiles).size(), 16u);
  // The bound applies to what the rest adds: 900,000 allows one more level-1 tile to be refined,
  // not two: the nearest, (0, 1, 1) (its tie with (1, 0, 1) goes to the later address), whose
  // child (0, 3, 0) lies outside the 45 degree frustum: 490,000 - 30,000 + 3 x 100,000.
  o.maxTriangles = 900'000;
  const LevelSelection one = selectLevels(ts, cam, o);
  EXPECT_EQ(one.triangles, 760'000u);
  EXPECT_EQ(one.levelZeroAreaTriangles, 490'000u);
  EXPECT_EQ(sortedTiles(one.tiles),
            (std::vector<TileAddress>{
                {0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {1, 1, 0}, {0, 2, 0}, {1, 2, 0}, {1, 3, 0}, {1, 0, 1}, {1, 1, 1}}));

  EXPECT_LE(one.triangles, o.maxTriangles);
  for (const auto& [leaf, count] : coverage(one.tiles)) EXPECT_EQ(count, 1) << leaf.first << "," << leaf.second;
}

TEST(LevelSelection, NothingIsDrawnBeyondTheHorizonDistance) {
  const TilesetInfo ts = pyramid();
  const CameraView cam = lowCamera();
  LevelSelectionOptions o = levelZeroAtTheEye();
  // Plan distances from (3 km, 3 km): level-1 tiles (1, 0) and (0, 1) at 22.6 km, (1, 1) at
  // 32.0 km; the level-0 tiles of (0, 0, 1) within 13.9 km.
  o.maxDistanceM = 25'000;
  const LevelSelection within25 = selectLevels(ts, cam, o);
  EXPECT_EQ(sortedTiles(within25.tiles),
            (std::vector<TileAddress>{{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {1, 1, 0}, {1, 0, 1}, {0, 1, 1}}));
  EXPECT_EQ(within25.culled, 1u);
  o.maxDistanceM = 20'000;
  const LevelSelection within20 = selectLevels(ts, cam, o);
  EXPECT_EQ(sortedTiles(within20.tiles), (std::vector<TileAddress>{{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {1, 1, 0}}));
  EXPECT_EQ(within20.triangles, 400'000u);
}

TEST(LevelSelection, TheFrameToTheHorizonDrawsLevelZeroNearTheCarAndCoarseTilesBeyond) {
  const TilesetInfo ts = pyramid();
  const Enu car{3000, 3000, 0};
  const CameraView cam = lowCamera();
  HorizonOptions horizon;
  horizon.horizonM = 1e6;
  horizon.levels.maxPixelError = 0.5;
  horizon.levels.maxTriangles = 50'000;
  // Level 0 within 13 km of the car: tiles (0, 0), (1, 0) and (0, 1) (9.8 km; (1, 1) is at
  // 13.9 km, a sibling the refinement brings in); the deformation's area within 5 km: (0, 0) only.
  const FrameTiles f = frameTiles(ts, cam, car, 13'000, 5'000, horizon);
  ASSERT_TRUE(f.selection.has_value());
  EXPECT_EQ(f.drawn, 7u);
  EXPECT_EQ(f.tiles.size(), 7u);  // the deformation's tile is drawn already
  // Level 0 nearest first (ties by address), then the coarse tiles by row and column.
  EXPECT_EQ(f.tiles,
            (std::vector<TileAddress>{{0, 0, 0}, {0, 1, 0}, {1, 0, 0}, {1, 1, 0}, {1, 0, 1}, {0, 1, 1}, {1, 1, 1}}));
  EXPECT_EQ(f.selection->triangles, 490'000u);
  // The same frame without the pyramid draws level 0 within the radius only, and the level-0
  // tiles it draws are the pyramid frame's first ones.
  const FrameTiles flat = frameTiles(ts, cam, car, 13'000, 5'000);
  EXPECT_FALSE(flat.selection.has_value());
  EXPECT_EQ(flat.tiles, (std::vector<TileAddress>{{0, 0, 0}, {0, 1, 0}, {1, 0, 0}}));
  EXPECT_TRUE(std::equal(flat.tiles.begin(), flat.tiles.end(), f.tiles.begin()));
  // A horizon not beyond the draw radius is the frame without the pyramid.
  horizon.horizonM = 13'000;
  EXPECT_EQ(frameTiles(ts, cam, car, 13'000, 5'000, horizon).tiles, flat.tiles);
}

TEST(LevelSelection, InTheLevelZeroAreaTilesOutsideTheFrustumAreNotDrawn) {
  const TilesetInfo ts = pyramid();
  // Looking east from the middle of the west edge, low; the whole square is the level-0 area.
  const Enu car{26000, 25600, 0};
  const CameraView cam = camera({26000, 25600, 300}, {60000, 25600, 0});
  HorizonOptions horizon;
  horizon.horizonM = 1e6;
  const FrameTiles f = frameTiles(ts, cam, car, 1e5, 0, horizon);
  ASSERT_TRUE(f.selection.has_value());
  // Exactly the level-0 tiles the frame without the pyramid draws, in its order.
  EXPECT_EQ(f.tiles, frameTiles(ts, cam, car, 1e5, 0).tiles);
  for (const TileAddress& a : f.tiles) {
    EXPECT_EQ(a.level, 0);
    EXPECT_GE(a.x, 1) << "a tile behind the eye was drawn";
  }
  EXPECT_GT(f.selection->culled, 0u);
}
