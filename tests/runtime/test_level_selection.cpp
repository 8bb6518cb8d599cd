// Level-of-detail selection (level_selection.h) on a synthetic three-level pyramid over a flat
// 51.2 km square: the tile under a low camera is full detail, distant ones coarse; the selected
// tiles cover every visible level-0 tile exactly once; the pixel budget, the triangle bound,
// frustum culling and missing children behave as stated.
#include <clearroute/level_selection.h>

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <map>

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
