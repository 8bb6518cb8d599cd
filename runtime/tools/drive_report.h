// clearroute-drive's offline report (report.html): an SVG chart of the route's visible fraction
// per frame for each rendered view, and thumbnails of the worst frames. No scripts, no network.
#pragma once

#include <string>
#include <vector>

namespace clearroute::tools {

/// What the report needs of one frame.
struct FrameBrief {
  double distanceM = 0;
  double perspective = -1, nonperspective = -1;  ///< visible fractions; -1: view not rendered
  int hiddenStretches = 0;                        ///< of the main view
};

/// "%05d.png", the frame file name.
std::string frameName(int index);

/// The whole page. `summaryLine` is the one-paragraph summary; `worst` are frame indices to show.
std::string reportHtml(const std::string& summaryLine, const std::vector<FrameBrief>& frames,
                       const std::vector<int>& worst, bool haveFrames);

}  // namespace clearroute::tools
