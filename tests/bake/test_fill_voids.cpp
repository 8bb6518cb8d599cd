// Void filling: exact on planes where the ray search is symmetric, untouched valid cells,
// and voids larger than the search reported.
#include "fill_voids.h"

#include <gtest/gtest.h>

#include <vector>

using namespace clearroute::bake;

namespace {
double plane(int x, int y) { return 100.0 + 3.0 * x - 2.0 * y; }
}  // namespace

TEST(FillVoids, SingleVoidInPlaneIsExact) {
  const int w = 9, h = 7;
  std::vector<double> heights(w * h);
  std::vector<std::uint8_t> state(w * h, kValidCell);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) heights[y * w + x] = plane(x, y);
  heights[3 * w + 4] = -9999;
  state[3 * w + 4] = kVoidCell;
  const FillResult r = fillVoids(heights, state, w, h, 8);
  EXPECT_EQ(r.filled, 1);
  EXPECT_EQ(r.unfilled, 0);
  EXPECT_DOUBLE_EQ(heights[3 * w + 4], plane(4, 3));  // opposite rays average to the centre value
  EXPECT_EQ(state[3 * w + 4], kFilledCell);
}

TEST(FillVoids, CentreOfSymmetricBlockIsExactAndAllFilled) {
  const int w = 11, h = 11;
  std::vector<double> heights(w * h);
  std::vector<std::uint8_t> state(w * h, kValidCell);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      heights[y * w + x] = plane(x, y);
      if (x >= 4 && x <= 6 && y >= 4 && y <= 6) {
        heights[y * w + x] = 0;
        state[y * w + x] = kVoidCell;
      }
    }
  const auto before = heights;
  const FillResult r = fillVoids(heights, state, w, h, 8);
  EXPECT_EQ(r.filled, 9);
  EXPECT_NEAR(heights[5 * w + 5], plane(5, 5), 1e-9);
  for (int k = 0; k < w * h; ++k) {
    if (state[k] == kValidCell) {
      EXPECT_EQ(heights[k], before[k]);  // valid cells never change
    }
  }
  for (int y = 4; y <= 6; ++y)
    for (int x = 4; x <= 6; ++x) {
      EXPECT_EQ(state[y * w + x], kFilledCell);
      EXPECT_GT(heights[y * w + x], 80.0);  // within the range of the surrounding plane
      EXPECT_LT(heights[y * w + x], 130.0);
    }
}

TEST(FillVoids, FillUsesOnlyOriginalValuesSoOrderDoesNotMatter) {
  // A row of voids filled from both ends: each cell is the inverse-square mean of the two ends.
  const int w = 6, h = 1;
  std::vector<double> heights = {10, 0, 0, 0, 0, 60};
  std::vector<std::uint8_t> state = {kValidCell, kVoidCell, kVoidCell, kVoidCell, kVoidCell, kValidCell};
  fillVoids(heights, state, w, h, 10);
  for (int x = 1; x <= 4; ++x) {
    const double wl = 1.0 / (x * x), wr = 1.0 / ((5 - x) * (5 - x));
    EXPECT_DOUBLE_EQ(heights[x], (wl * 10 + wr * 60) / (wl + wr));
  }
}

TEST(FillVoids, VoidBeyondSearchIsReported) {
  const int w = 20, h = 1;
  std::vector<double> heights(w, 0.0);
  std::vector<std::uint8_t> state(w, kVoidCell);
  state[0] = kValidCell;
  const FillResult r = fillVoids(heights, state, w, h, 5);
  EXPECT_EQ(r.filled, 5);  // cells 1..5 reach cell 0
  EXPECT_EQ(r.unfilled, 14);
  EXPECT_EQ(r.firstUnfilledX, 6);
  EXPECT_EQ(state[6], kVoidCell);
}
