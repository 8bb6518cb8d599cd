// What clearroute-drive writes over its frames so they show the point of the method (Takahashi et
// al. 2006: the route the terrain hides in the perspective view, shown by the deformed one):
//   * each view's label: its name and the visible fraction of the route ahead, in a small bitmap
//     font embedded here (printable ASCII, no font library);
//   * the ghost of the hidden route: the samples the visibility metric found hidden
//     (measureRouteVisibility's sample list, visibility.h: the same depth test, not a second one)
//     drawn as a dashed line over the terrain.
// Images are render.h's: 8-bit RGB, pixels x right, y down, row 0 at the top. Everything here is
// a pure function of its arguments or writes only the image it is given; drawing is clipped to the
// image, so no position or text can write outside it. Never throws.
#pragma once

#include <clearroute/render.h>
#include <clearroute/visibility.h>

#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

namespace clearroute::tools {

/// The font's cell at scale 1, pixels: glyphs 5 wide and 7 tall above the baseline, with 2 rows
/// below it for descenders; characters advance 6 pixels, lines 11. At scale s every font pixel is
/// an s x s block. Characters outside printable ASCII (32..126) draw as '?'.
inline constexpr int kGlyphWidth = 5, kGlyphHeight = 9, kGlyphAdvance = 6, kLineHeight = 11;
/// Scales are clamped to 1..kMaxTextScale (labelScale gives 2 for the default frames).
inline constexpr int kMaxTextScale = 16;

/// Width in pixels of `text` in one line at `scale`: its characters' advance, less the blank
/// column after the last one.
int textWidth(std::string_view text, int scale);

/// Draws one line of text with the top-left corner of its first cell at (x, y), pixels.
void drawText(Image& image, int x, int y, std::string_view text, Rgb8 colour, int scale);

/// Scales the rectangle's pixels to `keep` of their brightness (0: black, 1: unchanged), a
/// translucent backdrop for text.
void darkenRect(Image& image, int x, int y, int width, int height, double keep);

/// The label scale for a frame `imageHeight` pixels tall: 1 below 400 px, 2 below 800 (the default
/// 480), and so on, so labels stay legible where a side-by-side frame is shown scaled down.
int labelScale(int imageHeight);

/// What one view's label says.
struct ViewLabel {
  std::string name;                       ///< "perspective", "occlusion-free"
  std::optional<double> visibleFraction;  ///< of the route ahead, [0, 1]; empty: unknown
  std::string unknownReason;              ///< why it is unknown ("no terrain drawn")
  bool tilesMissing = false;              ///< the frame lacked tiles: its numbers are left out of the means
  bool ghostLegend = false;               ///< explain the dashed ghost (the view drew one)
};

/// The label in the bottom-left corner of one view's image (the route runs up the middle of a
/// navigation view and hides behind ridges near the top): white text on a darkened box.
void drawViewLabel(Image& image, const ViewLabel& label, int scale);

/// "frame N, X.XX km" in the bottom-right corner of the (composed) frame.
void drawFramePosition(Image& image, int frame, double distanceM, int scale);

/// The ghost's look: dashes along the screen (so they read the same near and far) in a faded red,
/// thinner than the route (its own colour, so the ghost is never mistaken for the route drawn),
/// on a white underlay so they stand out on any terrain colour.
struct GhostStyle {
  double dashPx = 9, gapPx = 6;  ///< along the projected route, pixels
  double widthPx = 3;            ///< the dash; the route itself is 6 px (drive_scene.h)
  double underlayWidthPx = 5;    ///< the white border around each dash
  Rgb8 colour{235, 80, 80}, underlay{255, 255, 255};
};

/// The dashes of the hidden route: every run of consecutive Hidden samples (with half a sample's
/// length on each side towards counted neighbours, where the terrain's edge lies) cut into dashes
/// of the projected length; each dash twice, the underlay first, not depth-tested (drawLines draws
/// them over the terrain). Points are the samples' ENU points, interpolated linearly between
/// neighbours. Empty when nothing is hidden.
std::vector<RenderLine> hiddenRouteGhost(std::span<const RouteSample> samples, const GhostStyle& style = {});

}  // namespace clearroute::tools
