// clearroute-drive's report (report.html): one offline file (no scripts, no network, the stills
// embedded) that answers at a glance how much of the route ahead each view showed along the drive:
//   * a chart of the visible fraction per frame, x in km along the route with the drive's time
//     below, y 50-100 % with a toggle (CSS only) for 0-100 %, each view in its own labelled colour;
//     frames with tiles missing and frames whose visibility is unknown are marked and left out;
//   * the frames where the occlusion-free view shows less of the route than the perspective view,
//     in their own list;
//   * the worst frames of each view (worstFrames, less those showing the whole route), one per
//     stretch of the route, each still labelled with the frame, its km along the route and both
//     views' visible fractions.
// Fractions are of the route's samples ahead (visibility.h), in [0, 1]; distances are metres
// along the route, times seconds from the drive's start. Pure functions but for reportHtml, which
// reads the stills' PNG files. Never throws.
#pragma once

#include <filesystem>
#include <optional>
#include <string>
#include <vector>

namespace clearroute::tools {

/// What the report needs of one frame.
struct FrameBrief {
  int index = 0;
  double distanceM = 0, timeS = 0;
  /// Visible fractions of the views drawn; empty when the view was not drawn or its visibility is
  /// unknown (it drew no terrain, or no route sample was on screen).
  std::optional<double> perspective, occlusionFree;
  bool tilesComplete = true;  ///< false: tiles were missing (its fractions are left out of the means)
};

/// Whether a view's fraction in this frame counts in the means, minima and lists: known, with every tile.
bool measured(const FrameBrief& frame, const std::optional<double>& fraction);

/// The worst frames of one view (`occlusionFree` picks it), one per stretch of the route: the
/// frames that are the lowest of every frame closer than separationM metres along the route (the
/// earliest of equal ones), lowest first, at most `count`. So each dip of the curve gives its
/// lowest frame, and no two frames given are closer than separationM. Only measured frames
/// (measured()) take part. Indices into `frames`.
std::vector<int> worstFrames(const std::vector<FrameBrief>& frames, bool occlusionFree, int count, double separationM);

/// The frames where the occlusion-free view shows less of the route than the perspective view
/// (both measured), the largest drop first (ties: the earlier frame). Indices into `frames`.
std::vector<int> framesBelowPerspective(const std::vector<FrameBrief>& frames);

struct ReportOptions {
  int worstFrames = 5;              ///< stills per view
  double stretchSeparationM = 500;  ///< the worst frames' minimum spacing along the route
  int belowPerspectiveStills = 3;   ///< stills of the largest drops below the perspective view
  int belowPerspectiveRows = 200;   ///< rows of that list (the count says how many more)
  double lookAheadM = 3000;         ///< the route ahead that fractions are of (for the labels)
};

struct ReportInput {
  std::string summary;                ///< the drive's one-paragraph summary
  std::vector<std::string> problems;  ///< why the drive's measurements cannot be trusted (drive_tool.h)
  std::vector<FrameBrief> frames;
  bool perspective = false, occlusionFree = false;  ///< the views drawn
  /// Where frame i's PNG is (framesDir / frameName(index)); empty: no stills (--no-frames).
  std::filesystem::path framesDir;
};

/// A fraction as the report, the frame labels and the summary print it: "69.2 %", one decimal,
/// never rounded up to "100.0 %" unless it is 1; "unknown" when empty.
std::string percentText(const std::optional<double>& fraction);

/// "%05d.png", the frame file name.
std::string frameName(int index);

/// The whole page. Stills are read from input.framesDir and embedded as data: URIs; one that
/// cannot be read is left out with a note.
std::string reportHtml(const ReportInput& input, const ReportOptions& options = {});

}  // namespace clearroute::tools
