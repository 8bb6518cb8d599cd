#include "drive_report.h"

#include <cstdio>

namespace clearroute::tools {
namespace {

std::string number(double v) {
  char text[32];
  std::snprintf(text, sizeof text, "%.1f", v);
  return text;
}

// One series of the chart as an SVG polyline; frames without the view are skipped.
std::string series(const std::vector<FrameBrief>& frames, bool nonperspective, const char* colour, double w,
                   double h) {
  std::string points;
  const std::size_t n = frames.size();
  for (std::size_t i = 0; i < n; ++i) {
    const double v = nonperspective ? frames[i].nonperspective : frames[i].perspective;
    if (v < 0) continue;
    const double x = n > 1 ? w * static_cast<double>(i) / static_cast<double>(n - 1) : 0;
    points += number(x) + "," + number(h - v * h) + " ";
  }
  if (points.empty()) return "";
  return std::string("<polyline fill=\"none\" stroke=\"") + colour + "\" stroke-width=\"1.5\" points=\"" + points +
         "\"/>";
}

}  // namespace

std::string frameName(int index) {
  char name[32];
  std::snprintf(name, sizeof name, "%05d.png", index);
  return name;
}

std::string reportHtml(const std::string& summaryLine, const std::vector<FrameBrief>& frames,
                       const std::vector<int>& worst, bool haveFrames) {
  const double w = 900, h = 240;
  std::string html =
      "<!doctype html><html><head><meta charset=\"utf-8\"><title>clearroute drive report</title>"
      "<style>body{font-family:sans-serif;margin:2em}svg{background:#f7f7f7}figure{display:inline-block;margin:.5em}"
      "figcaption{font-size:.85em}.key{font-size:.9em}</style></head><body><h1>clearroute drive report</h1><p>";
  html += summaryLine;
  html += "</p><h2>Visible fraction of the route ahead, per frame</h2><p class=\"key\">"
          "<span style=\"color:#888\">&#9632;</span> perspective (the baseline) &nbsp; "
          "<span style=\"color:#c00\">&#9632;</span> non-perspective (occlusion-free)</p>";
  html += "<svg width=\"" + number(w) + "\" height=\"" + number(h + 20) + "\" viewBox=\"0 -10 " + number(w) + " " +
          number(h + 20) + "\">";
  for (double g : {0.0, 0.25, 0.5, 0.75, 1.0})
    html += "<line x1=\"0\" x2=\"" + number(w) + "\" y1=\"" + number(h - g * h) + "\" y2=\"" + number(h - g * h) +
            "\" stroke=\"#ccc\"/><text x=\"2\" y=\"" + number(h - g * h - 2) + "\" font-size=\"10\">" +
            std::to_string(static_cast<int>(g * 100)) + "%</text>";
  html += series(frames, false, "#888", w, h) + series(frames, true, "#c00", w, h) + "</svg>";
  html += "<h2>Worst frames</h2>";
  for (int i : worst) {
    const FrameBrief& f = frames[static_cast<std::size_t>(i)];
    char line[256];
    std::snprintf(line, sizeof line, "frame %d at %.0f m: visible %s%s%s, %d hidden stretches", i, f.distanceM,
                  f.perspective >= 0 ? ("perspective " + number(100 * f.perspective) + " %").c_str() : "",
                  f.perspective >= 0 && f.nonperspective >= 0 ? ", " : "",
                  f.nonperspective >= 0 ? ("non-perspective " + number(100 * f.nonperspective) + " %").c_str() : "",
                  f.hiddenStretches);
    html += "<figure>";
    if (haveFrames) html += "<img width=\"480\" src=\"frames/" + frameName(i) + "\">";
    html += std::string("<figcaption>") + line + "</figcaption></figure>";
  }
  html += "</body></html>\n";
  return html;
}

}  // namespace clearroute::tools
