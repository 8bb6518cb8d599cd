#include "drive_labels.h"

#include "drive_report.h"

#include <algorithm>
#include <cmath>
#include <cstdio>

namespace clearroute::tools {
namespace {

// The glyphs of printable ASCII, 32 (space) to 126 (tilde): kGlyphHeight rows top to bottom,
// kGlyphWidth columns each, '#' inked. Rows 0-6 stand on the baseline, rows 7-8 are descenders.
// Drawn for this project (a plain 5 x 7 dot-matrix design).
constexpr const char* kGlyphs[95][kGlyphHeight] = {
    {".....", ".....", ".....", ".....", ".....", ".....", ".....", ".....", "....."},  // space
    {"..#..", "..#..", "..#..", "..#..", "..#..", ".....", "..#..", ".....", "....."},  // !
    {".#.#.", ".#.#.", ".....", ".....", ".....", ".....", ".....", ".....", "....."},  // "
    {".#.#.", ".#.#.", "#####", ".#.#.", "#####", ".#.#.", ".#.#.", ".....", "....."},  // #
    {"..#..", ".####", "#.#..", ".###.", "..#.#", "####.", "..#..", ".....", "....."},  // $
    {"##...", "##..#", "...#.", "..#..", ".#...", "#..##", "...##", ".....", "....."},  // %
    {".##..", "#..#.", "#.#..", ".#...", "#.#.#", "#..#.", ".##.#", ".....", "....."},  // &
    {"..#..", "..#..", ".....", ".....", ".....", ".....", ".....", ".....", "....."},  // '
    {"...#.", "..#..", ".#...", ".#...", ".#...", "..#..", "...#.", ".....", "....."},  // (
    {".#...", "..#..", "...#.", "...#.", "...#.", "..#..", ".#...", ".....", "....."},  // )
    {".....", "..#..", "#.#.#", ".###.", "#.#.#", "..#..", ".....", ".....", "....."},  // *
    {".....", "..#..", "..#..", "#####", "..#..", "..#..", ".....", ".....", "....."},  // +
    {".....", ".....", ".....", ".....", ".....", "..#..", "..#..", ".#...", "....."},  // ,
    {".....", ".....", ".....", ".###.", ".....", ".....", ".....", ".....", "....."},  // -
    {".....", ".....", ".....", ".....", ".....", ".....", "..#..", ".....", "....."},  // .
    {"....#", "....#", "...#.", "..#..", ".#...", "#....", "#....", ".....", "....."},  // /
    {".###.", "#...#", "#..##", "#.#.#", "##..#", "#...#", ".###.", ".....", "....."},  // 0
    {"..#..", ".##..", "..#..", "..#..", "..#..", "..#..", ".###.", ".....", "....."},  // 1
    {".###.", "#...#", "....#", "...#.", "..#..", ".#...", "#####", ".....", "....."},  // 2
    {"#####", "...#.", "..#..", "...#.", "....#", "#...#", ".###.", ".....", "....."},  // 3
    {"...#.", "..##.", ".#.#.", "#..#.", "#####", "...#.", "...#.", ".....", "....."},  // 4
    {"#####", "#....", "####.", "....#", "....#", "#...#", ".###.", ".....", "....."},  // 5
    {"..##.", ".#...", "#....", "####.", "#...#", "#...#", ".###.", ".....", "....."},  // 6
    {"#####", "....#", "...#.", "..#..", ".#...", ".#...", ".#...", ".....", "....."},  // 7
    {".###.", "#...#", "#...#", ".###.", "#...#", "#...#", ".###.", ".....", "....."},  // 8
    {".###.", "#...#", "#...#", ".####", "....#", "...#.", ".##..", ".....", "....."},  // 9
    {".....", ".....", "..#..", ".....", ".....", "..#..", ".....", ".....", "....."},  // :
    {".....", ".....", "..#..", ".....", ".....", "..#..", "..#..", ".#...", "....."},  // ;
    {"...#.", "..#..", ".#...", "#....", ".#...", "..#..", "...#.", ".....", "....."},  // <
    {".....", ".....", "#####", ".....", "#####", ".....", ".....", ".....", "....."},  // =
    {".#...", "..#..", "...#.", "....#", "...#.", "..#..", ".#...", ".....", "....."},  // >
    {".###.", "#...#", "....#", "...#.", "..#..", ".....", "..#..", ".....", "....."},  // ?
    {".###.", "#...#", "....#", ".##.#", "#.#.#", "#.#.#", ".###.", ".....", "....."},  // @
    {".###.", "#...#", "#...#", "#####", "#...#", "#...#", "#...#", ".....", "....."},  // A
    {"####.", "#...#", "#...#", "####.", "#...#", "#...#", "####.", ".....", "....."},  // B
    {".###.", "#...#", "#....", "#....", "#....", "#...#", ".###.", ".....", "....."},  // C
    {"###..", "#..#.", "#...#", "#...#", "#...#", "#..#.", "###..", ".....", "....."},  // D
    {"#####", "#....", "#....", "####.", "#....", "#....", "#####", ".....", "....."},  // E
    {"#####", "#....", "#....", "####.", "#....", "#....", "#....", ".....", "....."},  // F
    {".###.", "#...#", "#....", "#.###", "#...#", "#...#", ".####", ".....", "....."},  // G
    {"#...#", "#...#", "#...#", "#####", "#...#", "#...#", "#...#", ".....", "....."},  // H
    {".###.", "..#..", "..#..", "..#..", "..#..", "..#..", ".###.", ".....", "....."},  // I
    {"..###", "...#.", "...#.", "...#.", "...#.", "#..#.", ".##..", ".....", "....."},  // J
    {"#...#", "#..#.", "#.#..", "##...", "#.#..", "#..#.", "#...#", ".....", "....."},  // K
    {"#....", "#....", "#....", "#....", "#....", "#....", "#####", ".....", "....."},  // L
    {"#...#", "##.##", "#.#.#", "#.#.#", "#...#", "#...#", "#...#", ".....", "....."},  // M
    {"#...#", "#...#", "##..#", "#.#.#", "#..##", "#...#", "#...#", ".....", "....."},  // N
    {".###.", "#...#", "#...#", "#...#", "#...#", "#...#", ".###.", ".....", "....."},  // O
    {"####.", "#...#", "#...#", "####.", "#....", "#....", "#....", ".....", "....."},  // P
    {".###.", "#...#", "#...#", "#...#", "#.#.#", "#..#.", ".##.#", ".....", "....."},  // Q
    {"####.", "#...#", "#...#", "####.", "#.#..", "#..#.", "#...#", ".....", "....."},  // R
    {".####", "#....", "#....", ".###.", "....#", "....#", "####.", ".....", "....."},  // S
    {"#####", "..#..", "..#..", "..#..", "..#..", "..#..", "..#..", ".....", "....."},  // T
    {"#...#", "#...#", "#...#", "#...#", "#...#", "#...#", ".###.", ".....", "....."},  // U
    {"#...#", "#...#", "#...#", "#...#", "#...#", ".#.#.", "..#..", ".....", "....."},  // V
    {"#...#", "#...#", "#...#", "#.#.#", "#.#.#", "#.#.#", ".#.#.", ".....", "....."},  // W
    {"#...#", "#...#", ".#.#.", "..#..", ".#.#.", "#...#", "#...#", ".....", "....."},  // X
    {"#...#", "#...#", ".#.#.", "..#..", "..#..", "..#..", "..#..", ".....", "....."},  // Y
    {"#####", "....#", "...#.", "..#..", ".#...", "#....", "#####", ".....", "....."},  // Z
    {".###.", ".#...", ".#...", ".#...", ".#...", ".#...", ".###.", ".....", "....."},  // [
    {"#....", "#....", ".#...", "..#..", "...#.", "....#", "....#", ".....", "....."},  // backslash
    {".###.", "...#.", "...#.", "...#.", "...#.", "...#.", ".###.", ".....", "....."},  // ]
    {"..#..", ".#.#.", "#...#", ".....", ".....", ".....", ".....", ".....", "....."},  // ^
    {".....", ".....", ".....", ".....", ".....", ".....", ".....", "#####", "....."},  // _
    {".#...", "..#..", ".....", ".....", ".....", ".....", ".....", ".....", "....."},  // `
    {".....", ".....", ".###.", "....#", ".####", "#...#", ".####", ".....", "....."},  // a
    {"#....", "#....", "####.", "#...#", "#...#", "#...#", "####.", ".....", "....."},  // b
    {".....", ".....", ".###.", "#....", "#....", "#...#", ".###.", ".....", "....."},  // c
    {"....#", "....#", ".####", "#...#", "#...#", "#...#", ".####", ".....", "....."},  // d
    {".....", ".....", ".###.", "#...#", "#####", "#....", ".###.", ".....", "....."},  // e
    {"..##.", ".#..#", ".#...", "###..", ".#...", ".#...", ".#...", ".....", "....."},  // f
    {".....", ".....", ".####", "#...#", "#...#", "#...#", ".####", "....#", ".###."},  // g
    {"#....", "#....", "#.##.", "##..#", "#...#", "#...#", "#...#", ".....", "....."},  // h
    {"..#..", ".....", ".##..", "..#..", "..#..", "..#..", ".###.", ".....", "....."},  // i
    {"...#.", ".....", "..##.", "...#.", "...#.", "...#.", "...#.", "#..#.", ".##.."},  // j
    {"#....", "#....", "#..#.", "#.#..", "##...", "#.#..", "#..#.", ".....", "....."},  // k
    {".##..", "..#..", "..#..", "..#..", "..#..", "..#..", ".###.", ".....", "....."},  // l
    {".....", ".....", "##.#.", "#.#.#", "#.#.#", "#.#.#", "#.#.#", ".....", "....."},  // m
    {".....", ".....", "#.##.", "##..#", "#...#", "#...#", "#...#", ".....", "....."},  // n
    {".....", ".....", ".###.", "#...#", "#...#", "#...#", ".###.", ".....", "....."},  // o
    {".....", ".....", "####.", "#...#", "#...#", "#...#", "####.", "#....", "#...."},  // p
    {".....", ".....", ".####", "#...#", "#...#", "#...#", ".####", "....#", "....#"},  // q
    {".....", ".....", "#.##.", "##..#", "#....", "#....", "#....", ".....", "....."},  // r
    {".....", ".....", ".####", "#....", ".###.", "....#", "####.", ".....", "....."},  // s
    {".#...", ".#...", "###..", ".#...", ".#...", ".#..#", "..##.", ".....", "....."},  // t
    {".....", ".....", "#...#", "#...#", "#...#", "#..##", ".##.#", ".....", "....."},  // u
    {".....", ".....", "#...#", "#...#", "#...#", ".#.#.", "..#..", ".....", "....."},  // v
    {".....", ".....", "#...#", "#...#", "#.#.#", "#.#.#", ".#.#.", ".....", "....."},  // w
    {".....", ".....", "#...#", ".#.#.", "..#..", ".#.#.", "#...#", ".....", "....."},  // x
    {".....", ".....", "#...#", "#...#", "#...#", "#...#", ".####", "....#", ".###."},  // y
    {".....", ".....", "#####", "...#.", "..#..", ".#...", "#####", ".....", "....."},  // z
    {"...##", "..#..", "..#..", ".#...", "..#..", "..#..", "...##", ".....", "....."},  // {
    {"..#..", "..#..", "..#..", "..#..", "..#..", "..#..", "..#..", ".....", "....."},  // |
    {"##...", "..#..", "..#..", "...#.", "..#..", "..#..", "##...", ".....", "....."},  // }
    {".....", ".....", ".#...", "#.#.#", "...#.", ".....", ".....", ".....", "....."},  // ~
};

const char* const* glyphOf(char c) {
  const int code = static_cast<unsigned char>(c);
  return kGlyphs[(code >= 32 && code <= 126 ? code : '?') - 32];
}

// Fills the rectangle, clipped to the image.
void fillRect(Image& image, int x, int y, int width, int height, Rgb8 colour) {
  const int x0 = std::max(0, x), y0 = std::max(0, y);
  const int x1 = std::min(image.width, x + width), y1 = std::min(image.height, y + height);
  for (int py = y0; py < y1; ++py)
    for (int px = x0; px < x1; ++px) {
      const std::size_t i = (static_cast<std::size_t>(py) * static_cast<std::size_t>(image.width) + px) * 3;
      image.rgb[i] = colour[0];
      image.rgb[i + 1] = colour[1];
      image.rgb[i + 2] = colour[2];
    }
}

bool validImage(const Image& image) {
  return image.width > 0 && image.height > 0 &&
         image.rgb.size() == static_cast<std::size_t>(image.width) * static_cast<std::size_t>(image.height) * 3;
}

// A point between two samples, in the world and on the screen.
struct GhostPoint {
  Enu world;
  double x = 0, y = 0;
};

GhostPoint between(const GhostPoint& a, const GhostPoint& b, double t) {
  return {{a.world.e + t * (b.world.e - a.world.e), a.world.n + t * (b.world.n - a.world.n),
           a.world.u + t * (b.world.u - a.world.u)},
          a.x + t * (b.x - a.x),
          a.y + t * (b.y - a.y)};
}

// Cuts one hidden run's polyline into dashes of the style's projected length, dash first: dash k
// covers the screen arc lengths [k * period, k * period + dashPx] of the run, with the run's own
// points inside it. A run of one point, or one that does not move on the screen, is a dot.
void cutDashes(std::span<const GhostPoint> run, const GhostStyle& style, std::vector<std::vector<Enu>>& dashes) {
  std::vector<double> at(run.size(), 0.0);  // screen arc length at each point
  for (std::size_t k = 1; k < run.size(); ++k) {
    const double length = std::hypot(run[k].x - run[k - 1].x, run[k].y - run[k - 1].y);
    at[k] = at[k - 1] + (std::isfinite(length) ? length : 0.0);
  }
  const double total = at.back(), period = style.dashPx + style.gapPx;
  if (!(total > 0) || !(style.dashPx > 0) || !(style.gapPx >= 0) || total / period > 1e5) {  // a dot, or solid
    std::vector<Enu> all;
    for (const GhostPoint& p : run) all.push_back(p.world);
    dashes.push_back(std::move(all));
    return;
  }
  std::size_t segment = 0;  // the segment holding arc length s; s only grows
  auto pointAt = [&](double s) {
    while (segment + 2 < run.size() && at[segment + 1] < s) ++segment;
    const double span = at[segment + 1] - at[segment];
    return between(run[segment], run[segment + 1], span > 0 ? std::clamp((s - at[segment]) / span, 0.0, 1.0) : 0.0)
        .world;
  };
  for (double start = 0; start < total; start += period) {
    const double end = std::min(start + style.dashPx, total);
    std::vector<Enu> dash{pointAt(start)};
    for (std::size_t k = segment + 1; k < run.size() && at[k] < end; ++k)
      if (at[k] > start) dash.push_back(run[k].world);
    dash.push_back(pointAt(end));
    dashes.push_back(std::move(dash));
  }
}

}  // namespace

int textWidth(std::string_view text, int scale) {
  if (text.empty()) return 0;
  const int s = std::clamp(scale, 1, kMaxTextScale);
  return (static_cast<int>(text.size()) * kGlyphAdvance - (kGlyphAdvance - kGlyphWidth)) * s;
}

void drawText(Image& image, int x, int y, std::string_view text, Rgb8 colour, int scale) {
  if (!validImage(image)) return;
  const int s = std::clamp(scale, 1, kMaxTextScale);
  for (std::size_t i = 0; i < text.size(); ++i) {
    const char* const* glyph = glyphOf(text[i]);
    const int cellX = x + static_cast<int>(i) * kGlyphAdvance * s;
    if (cellX >= image.width) break;
    for (int row = 0; row < kGlyphHeight; ++row)
      for (int col = 0; col < kGlyphWidth; ++col)
        if (glyph[row][col] == '#') fillRect(image, cellX + col * s, y + row * s, s, s, colour);
  }
}

void darkenRect(Image& image, int x, int y, int width, int height, double keep) {
  if (!validImage(image)) return;
  const double k = std::clamp(std::isfinite(keep) ? keep : 1.0, 0.0, 1.0);
  const int x0 = std::max(0, x), y0 = std::max(0, y);
  const int x1 = std::min(image.width, x + std::max(0, width)), y1 = std::min(image.height, y + std::max(0, height));
  for (int py = y0; py < y1; ++py)
    for (int px = x0; px < x1; ++px)
      for (int c = 0; c < 3; ++c) {
        std::uint8_t& v =
            image.rgb[(static_cast<std::size_t>(py) * static_cast<std::size_t>(image.width) + px) * 3 + c];
        v = static_cast<std::uint8_t>(std::lround(v * k));
      }
}

int labelScale(int imageHeight) {
  return 1 + std::max(0, imageHeight) / 400;
}

void drawViewLabel(Image& image, const ViewLabel& label, int scale) {
  if (!validImage(image)) return;
  const int s = std::clamp(scale, 1, kMaxTextScale), pad = 4 * s, line = kLineHeight * s;
  const std::string visible =
      label.visibleFraction
          ? "route visible " + percentText(label.visibleFraction)
          : "route visible: unknown" + (label.unknownReason.empty() ? "" : " (" + label.unknownReason + ")");
  std::vector<std::string> lines = {label.name, visible};
  if (label.tilesMissing) lines.push_back("tiles missing");
  const std::string legend = "hidden by terrain";
  const int legendIndent = 22 * s;  // the dashed sample before the legend's text
  int width = 0;
  for (const std::string& text : lines) width = std::max(width, textWidth(text, s));
  if (label.ghostLegend) width = std::max(width, legendIndent + textWidth(legend, s));
  const int rows = static_cast<int>(lines.size()) + (label.ghostLegend ? 1 : 0);
  const int height = rows * line - (kLineHeight - kGlyphHeight) * s + 2 * pad;
  const int x = 6 * s, y = image.height - 6 * s - height;
  darkenRect(image, x, y, width + 2 * pad, height, 0.35);
  const Rgb8 white{255, 255, 255};
  for (std::size_t i = 0; i < lines.size(); ++i)
    drawText(image, x + pad, y + pad + static_cast<int>(i) * line, lines[i], white, s);
  if (label.ghostLegend) {
    const GhostStyle ghost;
    const int ly = y + pad + static_cast<int>(lines.size()) * line, mid = ly + 3 * s;
    for (int d = 0; d < 3; ++d) {  // three dashes, as hiddenRouteGhost draws them
      fillRect(image, x + pad + d * 6 * s - s, mid - 2 * s, 6 * s, 5 * s, ghost.underlay);
      fillRect(image, x + pad + d * 6 * s, mid - s, 4 * s, 3 * s, ghost.colour);
    }
    drawText(image, x + pad + legendIndent, ly, legend, white, s);
  }
}

void drawFramePosition(Image& image, int frame, double distanceM, int scale) {
  if (!validImage(image)) return;
  const int s = std::clamp(scale, 1, kMaxTextScale), pad = 4 * s;
  char text[64];
  std::snprintf(text, sizeof text, "frame %d, %.2f km", frame, distanceM / 1000);
  const int width = textWidth(text, s);
  const int height = kGlyphHeight * s + 2 * pad;
  const int x = image.width - 6 * s - width - 2 * pad, y = image.height - 6 * s - height;
  darkenRect(image, x, y, width + 2 * pad, height, 0.35);
  drawText(image, x + pad, y + pad, text, {255, 255, 255}, s);
}

std::vector<RenderLine> hiddenRouteGhost(std::span<const RouteSample> samples, const GhostStyle& style) {
  std::vector<std::vector<Enu>> dashes;
  std::vector<GhostPoint> run;
  auto counted = [&](std::size_t k) { return samples[k].state != SampleState::NotCounted; };
  for (std::size_t i = 0; i < samples.size();) {
    if (samples[i].state != SampleState::Hidden) {
      ++i;
      continue;
    }
    std::size_t j = i;
    while (j + 1 < samples.size() && samples[j + 1].state == SampleState::Hidden) ++j;
    auto point = [&](std::size_t k) { return GhostPoint{samples[k].point, samples[k].x, samples[k].y}; };
    run.clear();
    if (i > 0 && counted(i - 1)) run.push_back(between(point(i - 1), point(i), 0.5));
    for (std::size_t k = i; k <= j; ++k) run.push_back(point(k));
    if (j + 1 < samples.size() && counted(j + 1)) run.push_back(between(point(j), point(j + 1), 0.5));
    cutDashes(run, style, dashes);
    i = j + 1;
  }
  std::vector<RenderLine> lines;
  lines.reserve(2 * dashes.size());
  for (const auto& dash : dashes) lines.push_back({dash, style.underlay, style.underlayWidthPx, false, 0, 0});
  for (auto& dash : dashes) lines.push_back({std::move(dash), style.colour, style.widthPx, false, 0, 0});
  return lines;
}

}  // namespace clearroute::tools
