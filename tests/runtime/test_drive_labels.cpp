// clearroute-drive's frame labels and the ghost of the hidden route (drive_labels.h): the font's
// glyphs pixel for pixel, clipping, the label's text and place, and the ghost's dashes on
// samples with known screen positions.
#include "drive_labels.h"

#include <gtest/gtest.h>

#include <set>
#include <string>
#include <vector>

using namespace clearroute;
using namespace clearroute::tools;

namespace {

Image blank(int width, int height, std::uint8_t value = 0) {
  Image image;
  image.width = width;
  image.height = height;
  image.rgb.assign(static_cast<std::size_t>(width) * height * 3, value);
  return image;
}

bool white(const Image& image, int x, int y) {
  const std::size_t i = (static_cast<std::size_t>(y) * image.width + x) * 3;
  return image.rgb[i] == 255 && image.rgb[i + 1] == 255 && image.rgb[i + 2] == 255;
}

int countWhite(const Image& image) {
  int n = 0;
  for (int y = 0; y < image.height; ++y)
    for (int x = 0; x < image.width; ++x) n += white(image, x, y);
  return n;
}

// The glyph of one character as the font draws it at scale 1: a kGlyphHeight x kGlyphWidth mask.
std::vector<bool> glyphMask(char c) {
  Image image = blank(kGlyphWidth, kGlyphHeight);
  drawText(image, 0, 0, std::string(1, c), {255, 255, 255}, 1);
  std::vector<bool> mask;
  for (int y = 0; y < kGlyphHeight; ++y)
    for (int x = 0; x < kGlyphWidth; ++x) mask.push_back(white(image, x, y));
  return mask;
}

}  // namespace

TEST(DriveLabels, TextWidthIsTheAdvanceLessTheLastGap) {
  EXPECT_EQ(textWidth("", 1), 0);
  EXPECT_EQ(textWidth("a", 1), kGlyphWidth);
  EXPECT_EQ(textWidth("ab", 1), kGlyphAdvance + kGlyphWidth);
  EXPECT_EQ(textWidth("ab", 3), 3 * (kGlyphAdvance + kGlyphWidth));
}

TEST(DriveLabels, GlyphsAreExactAndDistinct) {
  // '!' is a bar of five pixels, a gap and a dot, in the middle column.
  const std::vector<bool> bang = glyphMask('!');
  for (int y = 0; y < kGlyphHeight; ++y)
    for (int x = 0; x < kGlyphWidth; ++x)
      EXPECT_EQ(bang[static_cast<std::size_t>(y * kGlyphWidth + x)], x == 2 && (y <= 4 || y == 6)) << x << "," << y;
  // At scale 2 every font pixel is a 2 x 2 block: four times the ink, in the same places.
  Image twice = blank(2 * kGlyphWidth, 2 * kGlyphHeight);
  drawText(twice, 0, 0, "!", {255, 255, 255}, 2);
  EXPECT_EQ(countWhite(twice), 4 * 6);
  EXPECT_TRUE(white(twice, 4, 0) && white(twice, 5, 1) && white(twice, 5, 13) && !white(twice, 4, 10));
  // Every printable character has its own glyph; only the space is blank; descenders below the baseline.
  std::set<std::vector<bool>> seen;
  for (int c = 32; c <= 126; ++c) {
    const std::vector<bool> mask = glyphMask(static_cast<char>(c));
    const bool inked = std::find(mask.begin(), mask.end(), true) != mask.end();
    EXPECT_EQ(inked, c != ' ') << static_cast<char>(c);
    EXPECT_TRUE(seen.insert(mask).second) << "glyph of '" << static_cast<char>(c) << "' repeats another";
  }
  for (char c : std::string("gjpqy,;")) {
    const std::vector<bool> mask = glyphMask(c);
    EXPECT_TRUE(std::find(mask.begin() + 7 * kGlyphWidth, mask.end(), true) != mask.end()) << c;
  }
  // Anything else draws as '?'.
  EXPECT_EQ(glyphMask('\x01'), glyphMask('?'));
  EXPECT_EQ(glyphMask('\xe9'), glyphMask('?'));
}

TEST(DriveLabels, DrawingIsClippedToTheImage) {
  Image image = blank(8, 8);
  drawText(image, -3, -4, "W", {255, 255, 255}, 1);
  drawText(image, 6, 5, "Hello, world", {255, 255, 255}, 4);
  drawText(image, 100000, -100000, "x", {255, 255, 255}, 1);
  darkenRect(image, -5, -5, 100, 100, 0.5);
  EXPECT_EQ(image.rgb.size(), 8u * 8u * 3u);
  Image none;  // no image: nothing drawn, nothing thrown
  drawText(none, 0, 0, "x", {255, 255, 255}, 1);
  drawViewLabel(none, {"perspective", 0.5, "", false, true}, 2);
  drawFramePosition(none, 1, 100, 1);
  EXPECT_TRUE(none.rgb.empty());
}

TEST(DriveLabels, ViewLabelSaysTheNameAndFractionInTheBottomLeftCorner) {
  // The label is exactly its lines of text on a darkened box: redraw them by hand and compare.
  const int s = 2, pad = 4 * s, line = kLineHeight * s;
  Image label = blank(640, 480, 200);
  drawViewLabel(label, {"perspective", 0.6923, "", false, false}, s);
  Image expected = blank(640, 480, 200);
  const int width = textWidth("route visible 69.2 %", s) + 2 * pad;
  const int height = 2 * line - (kLineHeight - kGlyphHeight) * s + 2 * pad;
  const int x = 6 * s, y = 480 - 6 * s - height;
  darkenRect(expected, x, y, width, height, 0.35);
  drawText(expected, x + pad, y + pad, "perspective", {255, 255, 255}, s);
  drawText(expected, x + pad, y + pad + line, "route visible 69.2 %", {255, 255, 255}, s);
  EXPECT_EQ(label.rgb, expected.rgb);

  // Unknown visibility says so; just below 1 never reads 100.0 %.
  Image unknown = blank(640, 480, 200), almost = blank(640, 480, 200), hundred = blank(640, 480, 200);
  drawViewLabel(unknown, {"occlusion-free", std::nullopt, "no terrain drawn", false, false}, s);
  Image unknownExpected = blank(640, 480, 200);
  const int unknownWidth = textWidth("route visible: unknown (no terrain drawn)", s) + 2 * pad;
  darkenRect(unknownExpected, x, y, unknownWidth, height, 0.35);
  drawText(unknownExpected, x + pad, y + pad, "occlusion-free", {255, 255, 255}, s);
  drawText(unknownExpected, x + pad, y + pad + line, "route visible: unknown (no terrain drawn)", {255, 255, 255}, s);
  EXPECT_EQ(unknown.rgb, unknownExpected.rgb);
  drawViewLabel(almost, {"occlusion-free", 0.99995, "", false, false}, s);
  drawViewLabel(hundred, {"occlusion-free", 1.0, "", false, false}, s);
  EXPECT_NE(almost.rgb, hundred.rgb);

  // With the ghost's legend and missing tiles the box grows by two lines, the legend last.
  Image full = blank(640, 480, 200);
  drawViewLabel(full, {"perspective", 0.5, "", true, true}, s);
  int top = 480;
  for (int py = 0; py < 480; ++py)
    if (full.rgb[(static_cast<std::size_t>(py) * 640 + x) * 3] != 200) top = std::min(top, py);
  EXPECT_EQ(top, 480 - 6 * s - (4 * line - (kLineHeight - kGlyphHeight) * s + 2 * pad));
  const GhostStyle ghost;
  bool ghostColour = false;
  for (std::size_t i = 0; i + 2 < full.rgb.size(); i += 3)
    ghostColour = ghostColour || (full.rgb[i] == ghost.colour[0] && full.rgb[i + 1] == ghost.colour[1] &&
                                  full.rgb[i + 2] == ghost.colour[2]);
  EXPECT_TRUE(ghostColour);
}

TEST(DriveLabels, FramePositionInTheBottomRightCorner) {
  Image image = blank(640, 480, 200);
  drawFramePosition(image, 1405, 8104, 1);
  Image expected = blank(640, 480, 200);
  const int width = textWidth("frame 1405, 8.10 km", 1) + 8, height = kGlyphHeight + 8;
  darkenRect(expected, 640 - 6 - width, 480 - 6 - height, width, height, 0.35);
  drawText(expected, 640 - 6 - width + 4, 480 - 6 - height + 4, "frame 1405, 8.10 km", {255, 255, 255}, 1);
  EXPECT_EQ(image.rgb, expected.rgb);
}

// Samples on a straight screen line, 3 pixels apart, world e = screen x: a run of ten hidden
// samples between visible ones is 27 px long, plus half a sample (1.5 px) at each end towards its
// visible neighbours: 30 px, cut into dashes of 9 px with gaps of 6 px: [0, 9] and [15, 24].
TEST(DriveLabels, GhostDashesTheHiddenRunsAlongTheScreen) {
  std::vector<RouteSample> samples;
  for (int k = 0; k < 20; ++k) {
    RouteSample s;
    s.aheadM = 10.0 * k;
    s.x = 3.0 * k;
    s.y = 100;
    s.point = {s.x, 0, 0};
    s.state = k >= 5 && k < 15 ? SampleState::Hidden : SampleState::Visible;
    samples.push_back(s);
  }
  const GhostStyle style;
  const std::vector<RenderLine> lines = hiddenRouteGhost(samples, style);
  ASSERT_EQ(lines.size(), 4u);  // two dashes, each with its underlay first
  const double start = 3.0 * 5 - 1.5;
  const double ends[2][2] = {{start, start + 9}, {start + 15, start + 24}};
  for (int d = 0; d < 2; ++d) {
    const RenderLine& under = lines[static_cast<std::size_t>(d)];
    const RenderLine& dash = lines[static_cast<std::size_t>(2 + d)];
    EXPECT_EQ(under.rgb, style.underlay);
    EXPECT_EQ(dash.rgb, style.colour);
    EXPECT_DOUBLE_EQ(dash.widthPx, style.widthPx);
    EXPECT_DOUBLE_EQ(under.widthPx, style.underlayWidthPx);
    EXPECT_FALSE(dash.depthTested);
    EXPECT_EQ(under.points.size(), dash.points.size());
    EXPECT_NEAR(dash.points.front().e, ends[d][0], 1e-9);
    EXPECT_NEAR(dash.points.back().e, ends[d][1], 1e-9);
  }

  // Nothing hidden: no ghost. A hidden run beside samples that were not counted (off screen, in a
  // tunnel) is not extended towards them.
  for (RouteSample& s : samples) s.state = SampleState::Visible;
  EXPECT_TRUE(hiddenRouteGhost(samples, style).empty());
  for (int k = 0; k < 20; ++k)
    samples[static_cast<std::size_t>(k)].state = k < 4 ? SampleState::Hidden : SampleState::NotCounted;
  const std::vector<RenderLine> edge = hiddenRouteGhost(samples, style);  // 9 px from x = 0: one dash
  ASSERT_EQ(edge.size(), 2u);
  EXPECT_NEAR(edge[1].points.front().e, 0, 1e-9);
  EXPECT_NEAR(edge[1].points.back().e, 9, 1e-9);
  // A lone hidden sample is a dot.
  for (RouteSample& s : samples) s.state = SampleState::NotCounted;
  samples[7].state = SampleState::Hidden;
  const std::vector<RenderLine> dot = hiddenRouteGhost(samples, style);
  ASSERT_EQ(dot.size(), 2u);
  EXPECT_EQ(dot[1].points.size(), 1u);
}

// Drawn by the renderer through a real camera: ghost pixels lie along the hidden samples only, with
// the gaps between dashes left as they were.
TEST(DriveLabels, GhostIsDrawnWhereTheHiddenSamplesProject) {
  CameraView camera;
  camera.view = lookAt(Enu{0, -300, 300}, Enu{0, 600, 0}, Enu{0, 0, 1});
  camera.projection = perspective(60, 640.0 / 480.0, 1, 10000);
  FrameBuffers frame;
  clearFrame(camera, frame, {});
  std::vector<RouteSample> samples;
  for (int k = 0; k <= 100; ++k) {  // the road north from the car, 10 m apart; 200 to 400 m hidden
    RouteSample s;
    s.aheadM = 10.0 * k;
    s.point = {0, s.aheadM, 0};
    const ScreenPoint p = projectToScreen(camera, s.point);
    s.x = p.x;
    s.y = p.y;
    s.state = s.aheadM >= 200 && s.aheadM <= 400 ? SampleState::Hidden : SampleState::Visible;
    samples.push_back(s);
  }
  const Image before = frame.color;
  drawLines(camera, hiddenRouteGhost(samples), frame);
  const double yNear = projectToScreen(camera, Enu{0, 195, 0}).y, yFar = projectToScreen(camera, Enu{0, 405, 0}).y;
  int changed = 0, unchangedOnTheLine = 0;
  for (int y = 0; y < camera.height; ++y)
    for (int x = 0; x < camera.width; ++x) {
      const std::size_t i = (static_cast<std::size_t>(y) * camera.width + x) * 3;
      const bool differs = frame.color.rgb[i] != before.rgb[i] || frame.color.rgb[i + 1] != before.rgb[i + 1];
      if (differs) {
        ++changed;
        EXPECT_NEAR(x + 0.5, 320, 3.5) << x << "," << y;
        EXPECT_GE(y + 0.5, yFar - 3.5);
        EXPECT_LE(y + 0.5, yNear + 3.5);
      } else if (x == 320 && y > yFar + 3 && y < yNear - 3) {
        ++unchangedOnTheLine;  // the gaps
      }
    }
  EXPECT_GT(changed, 0);
  EXPECT_GT(unchangedOnTheLine, 0);
}
