#include "drive_report.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <iterator>
#include <numeric>

namespace clearroute::tools {
namespace {

// The chart's frame, SVG user units (= CSS pixels): the plot area and the margins for the axes.
constexpr double kPlotLeft = 56, kPlotTop = 12, kPlotWidth = 880, kPlotHeight = 250;
constexpr double kSvgWidth = kPlotLeft + kPlotWidth + 24, kSvgHeight = kPlotTop + kPlotHeight + 76;

// Each view's colour (Okabe-Ito: distinct for colour-blind readers too), everywhere in the report.
constexpr const char* kPerspectiveColour = "#d55e00";    // vermillion
constexpr const char* kOcclusionFreeColour = "#0072b2";  // blue

std::string fixed(double v, int decimals) {
  char text[64];
  std::snprintf(text, sizeof text, "%.*f", decimals, v);
  return text;
}

std::string escape(const std::string& text) {
  std::string out;
  for (char c : text) {
    if (c == '&')
      out += "&amp;";
    else if (c == '<')
      out += "&lt;";
    else if (c == '>')
      out += "&gt;";
    else if (c == '"')
      out += "&quot;";
    else
      out += c;
  }
  return out;
}

std::string base64(const std::string& bytes) {
  static const char* kDigits = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  std::string out;
  out.reserve((bytes.size() + 2) / 3 * 4);
  for (std::size_t i = 0; i < bytes.size(); i += 3) {
    const std::size_t n = std::min<std::size_t>(3, bytes.size() - i);
    std::uint32_t v = 0;
    for (std::size_t k = 0; k < 3; ++k) v = v << 8 | (k < n ? static_cast<unsigned char>(bytes[i + k]) : 0u);
    for (std::size_t k = 0; k < 4; ++k) out += k <= n ? kDigits[(v >> (18 - 6 * k)) & 63] : '=';
  }
  return out;
}

// "m:ss" (or "h:mm:ss").
std::string clock(double seconds) {
  const long s = std::lround(std::max(0.0, seconds));
  char text[32];
  if (s >= 3600)
    std::snprintf(text, sizeof text, "%ld:%02ld:%02ld", s / 3600, s / 60 % 60, s % 60);
  else
    std::snprintf(text, sizeof text, "%ld:%02ld", s / 60, s % 60);
  return text;
}

// The smallest step of `steps` giving at most `maxTicks` ticks over `span`.
double niceStep(double span, std::initializer_list<double> steps, int maxTicks) {
  for (double s : steps)
    if (span / s <= maxTicks) return s;
  return *std::prev(steps.end()) * std::ceil(span / (*std::prev(steps.end()) * maxTicks));
}

const std::optional<double>& fractionOf(const FrameBrief& f, bool occlusionFree) {
  return occlusionFree ? f.occlusionFree : f.perspective;
}

// Maps the drive onto the plot: x from distance, y from a fraction in [lo, hi] (hi a few pixels
// below the plot's top, so a series at 100 % does not run along its border).
constexpr double kPlotHeadroom = 6;
struct Axes {
  double d0 = 0, d1 = 1, lo = 0.5, hi = 1;
  double x(double distanceM) const { return kPlotLeft + kPlotWidth * (distanceM - d0) / (d1 - d0); }
  double y(double fraction) const {
    return kPlotTop + kPlotHeadroom + (kPlotHeight - kPlotHeadroom) * (hi - fraction) / (hi - lo);
  }
};

// Runs of consecutive frames for which `in` holds, as x ranges half-way to the neighbours.
template <class Pred>
std::string bands(const std::vector<FrameBrief>& frames, const Axes& a, const char* cls, const char* title, Pred in) {
  std::string out;
  const std::size_t n = frames.size();
  for (std::size_t i = 0; i < n;) {
    if (!in(frames[i])) {
      ++i;
      continue;
    }
    std::size_t j = i;
    while (j + 1 < n && in(frames[j + 1])) ++j;
    const double from = i > 0 ? (frames[i - 1].distanceM + frames[i].distanceM) / 2 : frames[i].distanceM;
    const double to = j + 1 < n ? (frames[j].distanceM + frames[j + 1].distanceM) / 2 : frames[j].distanceM;
    const double x0 = a.x(from), x1 = std::max(a.x(to), x0 + 1.5);  // at least visible
    out += "<rect class=\"" + std::string(cls) + "\" data-first=\"" + std::to_string(frames[i].index) +
           "\" data-last=\"" + std::to_string(frames[j].index) + "\" x=\"" + fixed(x0, 1) + "\" y=\"" +
           fixed(kPlotTop, 1) + "\" width=\"" + fixed(x1 - x0, 1) + "\" height=\"" + fixed(kPlotHeight, 1) +
           "\"><title>" + title + ": frames " + std::to_string(frames[i].index) + "-" +
           std::to_string(frames[j].index) + "</title></rect>";
    i = j + 1;
  }
  return out;
}

// One view's series: polylines over the measured frames, broken where frames are left out. Per
// pixel column only the frames with the column's lowest and highest value are kept (in frame
// order), so a long drive stays small and no dip is lost.
std::string series(const std::vector<FrameBrief>& frames, const Axes& a, bool occlusionFree) {
  std::string out;
  std::string points;
  int count = 0;
  auto flush = [&] {
    if (count > 0)
      out += std::string("<polyline class=\"") + (occlusionFree ? "occlusion-free" : "perspective") +
             "\" fill=\"none\" stroke=\"" + (occlusionFree ? kOcclusionFreeColour : kPerspectiveColour) +
             "\" stroke-width=\"1.6\" stroke-linejoin=\"round\" points=\"" + points + "\"/>";
    points.clear();
    count = 0;
  };
  auto point = [&](const FrameBrief& f) {
    points += fixed(a.x(f.distanceM), 1) + "," + fixed(a.y(*fractionOf(f, occlusionFree)), 1) + " ";
    ++count;
  };
  const std::size_t n = frames.size();
  for (std::size_t i = 0; i < n;) {
    if (!measured(frames[i], fractionOf(frames[i], occlusionFree))) {
      flush();
      ++i;
      continue;
    }
    // The measured frames in this pixel column (and this unbroken run).
    const long column = std::lround(std::floor(a.x(frames[i].distanceM)));
    std::size_t j = i, lowest = i, highest = i;
    while (j + 1 < n && measured(frames[j + 1], fractionOf(frames[j + 1], occlusionFree)) &&
           std::lround(std::floor(a.x(frames[j + 1].distanceM))) == column) {
      ++j;
      if (*fractionOf(frames[j], occlusionFree) < *fractionOf(frames[lowest], occlusionFree)) lowest = j;
      if (*fractionOf(frames[j], occlusionFree) > *fractionOf(frames[highest], occlusionFree)) highest = j;
    }
    point(frames[std::min(lowest, highest)]);
    if (lowest != highest) point(frames[std::max(lowest, highest)]);
    i = j + 1;
  }
  flush();
  return out;
}

// Where on the km axis the drive was at time t (frames are in time order).
double distanceAtTime(const std::vector<FrameBrief>& frames, double t) {
  const auto after = std::lower_bound(frames.begin(), frames.end(), t,
                                      [](const FrameBrief& f, double time) { return f.timeS < time; });
  if (after == frames.begin()) return frames.front().distanceM;
  if (after == frames.end()) return frames.back().distanceM;
  const FrameBrief &p = *(after - 1), &q = *after;
  const double s = q.timeS > p.timeS ? (t - p.timeS) / (q.timeS - p.timeS) : 0;
  return p.distanceM + s * (q.distanceM - p.distanceM);
}

std::string chart(const ReportInput& in, const ReportOptions& o, double lo, const std::vector<int>& below,
                  const std::vector<int>& worst, const char* cls) {
  const std::vector<FrameBrief>& frames = in.frames;
  Axes a;
  a.d0 = frames.front().distanceM;
  a.d1 = std::max(frames.back().distanceM, a.d0 + 1);
  a.lo = lo;
  std::string svg = std::string("<svg class=\"") + cls + "\" width=\"" + fixed(kSvgWidth, 0) + "\" height=\"" +
                    fixed(kSvgHeight, 0) + "\" viewBox=\"0 0 " + fixed(kSvgWidth, 0) + " " + fixed(kSvgHeight, 0) +
                    "\" role=\"img\" aria-label=\"route visible per frame, " + fixed(100 * lo, 0) +
                    "-100 %\"><defs><clipPath id=\"plot-" + cls + "\"><rect x=\"" + fixed(kPlotLeft, 1) + "\" y=\"" +
                    fixed(kPlotTop, 1) + "\" width=\"" + fixed(kPlotWidth, 1) + "\" height=\"" + fixed(kPlotHeight, 1) +
                    "\"/></clipPath></defs>";
  svg += "<rect x=\"" + fixed(kPlotLeft, 1) + "\" y=\"" + fixed(kPlotTop, 1) + "\" width=\"" + fixed(kPlotWidth, 1) +
         "\" height=\"" + fixed(kPlotHeight, 1) + "\" fill=\"#fafafa\" stroke=\"#999\"/>";
  // Frames left out: tiles missing, and (darker) visibility unknown in a drawn view.
  svg += bands(frames, a, "missing", "tiles missing, left out of the means",
               [](const FrameBrief& f) { return !f.tilesComplete; });
  svg += bands(frames, a, "unknown", "route visibility unknown (no terrain drawn or no route on screen)",
               [&](const FrameBrief& f) {
                 return (in.perspective && !f.perspective) || (in.occlusionFree && !f.occlusionFree);
               });
  // y grid and labels.
  const double yStep = lo >= 0.5 ? 0.1 : 0.2;
  for (int k = 0; lo + k * yStep <= 1 + 1e-9; ++k) {
    const double v = lo + k * yStep, y = a.y(v);
    svg += "<line x1=\"" + fixed(kPlotLeft, 1) + "\" x2=\"" + fixed(kPlotLeft + kPlotWidth, 1) + "\" y1=\"" +
           fixed(y, 1) + "\" y2=\"" + fixed(y, 1) + "\" stroke=\"#ddd\"/><text class=\"y-tick\" x=\"" +
           fixed(kPlotLeft - 5, 1) + "\" y=\"" + fixed(y + 4, 1) + "\" font-size=\"11\" text-anchor=\"end\">" +
           fixed(100 * v, 0) + " %</text>";
  }
  svg += "<text class=\"axis-label\" transform=\"translate(14," + fixed(kPlotTop + kPlotHeight / 2, 1) +
         ") rotate(-90)\" font-size=\"12\" text-anchor=\"middle\">route visible (next " +
         fixed(o.lookAheadM / 1000, 1) + " km)</text>";
  // x axis: km along the route, and the drive's time under it.
  const double spanKm = (a.d1 - a.d0) / 1000;
  const double kmStep = niceStep(spanKm, {0.05, 0.1, 0.2, 0.25, 0.5, 1, 2, 2.5, 5, 10, 20, 25, 50}, 12);
  const int kmDecimals = kmStep < 0.1 ? 2 : kmStep < 1 ? 1 : 0;
  const double yAxis = kPlotTop + kPlotHeight;
  for (double km = std::ceil(a.d0 / 1000 / kmStep - 1e-9) * kmStep; km <= a.d1 / 1000 + 1e-9; km += kmStep) {
    if (std::abs(km) < 1e-9) km = 0;  // "0", not "-0"
    const double x = a.x(km * 1000);
    svg += "<line x1=\"" + fixed(x, 1) + "\" x2=\"" + fixed(x, 1) + "\" y1=\"" + fixed(yAxis, 1) + "\" y2=\"" +
           fixed(yAxis + 5, 1) + "\" stroke=\"#666\"/><text class=\"x-tick\" x=\"" + fixed(x, 1) + "\" y=\"" +
           fixed(yAxis + 17, 1) + "\" font-size=\"11\" text-anchor=\"middle\">" + fixed(km, kmDecimals) + "</text>";
  }
  const double t0 = frames.front().timeS, t1 = frames.back().timeS;
  const double tStep = niceStep(t1 - t0, {1, 2, 5, 10, 15, 30, 60, 120, 300, 600, 900, 1800, 3600}, 10);
  for (double t = std::ceil(t0 / tStep - 1e-9) * tStep; t <= t1 + 1e-9 && t1 > t0; t += tStep) {
    const double x = a.x(distanceAtTime(frames, t));
    svg += "<text class=\"t-tick\" x=\"" + fixed(x, 1) + "\" y=\"" + fixed(yAxis + 33, 1) +
           "\" font-size=\"10\" fill=\"#555\" text-anchor=\"middle\">" + clock(t) + "</text>";
  }
  svg += "<text class=\"axis-label\" x=\"" + fixed(kPlotLeft + kPlotWidth / 2, 1) + "\" y=\"" + fixed(yAxis + 52, 1) +
         "\" font-size=\"12\" text-anchor=\"middle\">distance along the route (km); below it, the drive's time "
         "(min:s)</text>";
  // The series, clipped to the plot (below its range they leave the chart: the other range shows them).
  svg += "<g clip-path=\"url(#plot-" + std::string(cls) + ")\">";
  if (in.perspective) svg += series(frames, a, false);
  if (in.occlusionFree) svg += series(frames, a, true);
  for (int i : below) {
    const FrameBrief& f = frames[static_cast<std::size_t>(i)];
    const double x = a.x(f.distanceM), y = a.y(*f.occlusionFree);
    svg += "<path class=\"below\" data-frame=\"" + std::to_string(f.index) + "\" d=\"M" + fixed(x, 1) + "," +
           fixed(y + 5, 1) + " l-4,-7 h8 z\" fill=\"#000\"><title>frame " + std::to_string(f.index) +
           ": occlusion-free " + percentText(f.occlusionFree) + " below perspective " + percentText(f.perspective) +
           "</title></path>";
  }
  for (int i : worst) {
    const FrameBrief& f = frames[static_cast<std::size_t>(i)];
    svg += "<line class=\"worst\" data-frame=\"" + std::to_string(f.index) + "\" x1=\"" + fixed(a.x(f.distanceM), 1) +
           "\" x2=\"" + fixed(a.x(f.distanceM), 1) + "\" y1=\"" + fixed(kPlotTop, 1) + "\" y2=\"" +
           fixed(kPlotTop + 8, 1) + "\" stroke=\"#000\" stroke-width=\"2\"><title>worst frame " +
           std::to_string(f.index) + "</title></line>";
  }
  svg += "</g></svg>";
  return svg;
}

// A still with its caption: frame, km, time and both views' fractions.
std::string still(const ReportInput& in, const FrameBrief& f) {
  std::string html =
      "<figure data-frame=\"" + std::to_string(f.index) + "\" data-km=\"" + fixed(f.distanceM / 1000, 3) + "\"";
  if (in.perspective && f.perspective) html += " data-perspective=\"" + fixed(*f.perspective, 6) + "\"";
  if (in.occlusionFree && f.occlusionFree) html += " data-occlusion-free=\"" + fixed(*f.occlusionFree, 6) + "\"";
  html += ">";
  if (!in.framesDir.empty()) {
    std::ifstream file(in.framesDir / frameName(f.index), std::ios::binary);
    const std::string png((std::istreambuf_iterator<char>(file)), std::istreambuf_iterator<char>());
    if (file && !png.empty())
      html += "<img alt=\"frame " + std::to_string(f.index) + "\" src=\"data:image/png;base64," + base64(png) + "\">";
    else
      html += "<p class=\"note\">(frames/" + frameName(f.index) + " could not be read)</p>";
  }
  html += "<figcaption>frame " + std::to_string(f.index) + " at " + fixed(f.distanceM / 1000, 2) + " km (" +
          clock(f.timeS) + "): ";
  if (in.perspective) html += "<span class=\"perspective\">perspective " + percentText(f.perspective) + "</span>";
  if (in.perspective && in.occlusionFree) html += ", ";
  if (in.occlusionFree)
    html += "<span class=\"occlusion-free\">occlusion-free " + percentText(f.occlusionFree) + "</span>";
  html += " of the route visible</figcaption></figure>";
  return html;
}

}  // namespace

bool measured(const FrameBrief& frame, const std::optional<double>& fraction) {
  return frame.tilesComplete && fraction.has_value();
}

std::vector<int> worstFrames(const std::vector<FrameBrief>& frames, bool occlusionFree, int count, double separationM) {
  std::vector<int> kept;  // the measured frames, in drive order (distance along the route never falls)
  for (std::size_t i = 0; i < frames.size(); ++i)
    if (measured(frames[i], fractionOf(frames[i], occlusionFree))) kept.push_back(static_cast<int>(i));
  auto value = [&](int i) { return *fractionOf(frames[static_cast<std::size_t>(i)], occlusionFree); };
  auto distance = [&](int i) { return frames[static_cast<std::size_t>(i)].distanceM; };
  // A frame is its stretch's worst when no measured frame closer than separationM is lower, and
  // none before it is as low (so of equal frames the earliest stands for the stretch).
  std::vector<int> worst;
  for (std::size_t k = 0; k < kept.size(); ++k) {
    const int i = kept[k];
    bool lowest = true;
    for (std::size_t j = k; lowest && j-- > 0 && distance(i) - distance(kept[j]) < separationM;)
      lowest = value(i) < value(kept[j]);
    for (std::size_t j = k + 1; lowest && j < kept.size() && distance(kept[j]) - distance(i) < separationM; ++j)
      lowest = value(i) <= value(kept[j]);
    if (lowest) worst.push_back(i);
  }
  std::stable_sort(worst.begin(), worst.end(), [&](int a, int b) { return value(a) < value(b); });
  if (static_cast<int>(worst.size()) > std::max(0, count)) worst.resize(static_cast<std::size_t>(std::max(0, count)));
  return worst;
}

std::vector<int> framesBelowPerspective(const std::vector<FrameBrief>& frames) {
  std::vector<int> out;
  for (std::size_t i = 0; i < frames.size(); ++i) {
    const FrameBrief& f = frames[i];
    if (measured(f, f.perspective) && measured(f, f.occlusionFree) && *f.occlusionFree < *f.perspective)
      out.push_back(static_cast<int>(i));
  }
  auto drop = [&](int i) {
    const FrameBrief& f = frames[static_cast<std::size_t>(i)];
    return *f.perspective - *f.occlusionFree;
  };
  std::stable_sort(out.begin(), out.end(), [&](int a, int b) { return drop(a) > drop(b); });
  return out;
}

std::string percentText(const std::optional<double>& fraction) {
  if (!fraction) return "unknown";
  const std::string text = fixed(100 * *fraction, 1);
  return (*fraction < 1 && text == "100.0" ? "99.9" : text) + " %";
}

std::string frameName(int index) {
  char name[32];
  std::snprintf(name, sizeof name, "%05d.png", index);
  return name;
}

std::string reportHtml(const ReportInput& in, const ReportOptions& o) {
  std::string html =
      "<!doctype html><html><head><meta charset=\"utf-8\"><title>clearroute drive report</title><style>"
      "body{font-family:sans-serif;margin:2em;max-width:1300px}svg{display:block}figure{display:inline-block;"
      "margin:.5em;vertical-align:top}figure img{max-width:100%}figcaption{font-size:.9em}"
      ".perspective{color:" +
      std::string(kPerspectiveColour) + "}.occlusion-free{color:" + kOcclusionFreeColour +
      "}.swatch{display:inline-block;width:2em;height:.3em;vertical-align:middle;margin:0 .4em 0 1em}"
      "rect.missing{fill:#000;fill-opacity:.10}rect.unknown{fill:#000;fill-opacity:.25}"
      ".problems{border:2px solid #b00;padding:.5em 1em;background:#fff4f4}"
      "table{border-collapse:collapse}td,th{padding:.15em .8em;text-align:right}"
      ".chart.full{display:none}#full-range:checked~.chart.narrow{display:none}"
      "#full-range:checked~.chart.full{display:block}</style></head><body><h1>clearroute drive report</h1>";
  html += "<p class=\"summary\">" + escape(in.summary) + "</p>";
  if (!in.problems.empty()) {
    html += "<div class=\"problems\"><p>This drive's measurements cannot be trusted:</p><ul>";
    for (const std::string& p : in.problems) html += "<li>" + escape(p) + "</li>";
    html += "</ul></div>";
  }
  if (in.frames.empty()) return html + "<p>No frames.</p></body></html>\n";

  const std::vector<int> below =
      in.perspective && in.occlusionFree ? framesBelowPerspective(in.frames) : std::vector<int>{};
  // The worst frames of each view; a frame that shows the whole route ahead is nobody's worst.
  auto worstOf = [&](bool occlusionFree) {
    std::vector<int> list = worstFrames(in.frames, occlusionFree, o.worstFrames, o.stretchSeparationM);
    std::erase_if(list, [&](int i) { return *fractionOf(in.frames[static_cast<std::size_t>(i)], occlusionFree) >= 1; });
    return list;
  };
  std::vector<int> worstOccluded, worstPerspective;
  if (in.occlusionFree) worstOccluded = worstOf(true);
  if (in.perspective) worstPerspective = worstOf(false);
  std::vector<int> worst = worstOccluded;
  worst.insert(worst.end(), worstPerspective.begin(), worstPerspective.end());

  html += "<h2>Visible share of the route ahead, per frame</h2><p class=\"legend\">";
  if (in.perspective)
    html += "<span class=\"swatch\" style=\"background:" + std::string(kPerspectiveColour) +
            "\"></span><span class=\"perspective\">perspective</span> (the ordinary view)";
  if (in.occlusionFree)
    html += "<span class=\"swatch\" style=\"background:" + std::string(kOcclusionFreeColour) +
            "\"></span><span class=\"occlusion-free\">occlusion-free</span> (the deformed view)";
  html +=
      "<span class=\"swatch\" style=\"background:#e6e6e6;height:1em\"></span>tiles missing"
      "<span class=\"swatch\" style=\"background:#bfbfbf;height:1em\"></span>visibility unknown (both left out of "
      "the means)";
  if (!below.empty()) html += " &nbsp; &#9660; occlusion-free below perspective";
  if (!worst.empty()) html += " &nbsp; &#9646; worst frames (ticks along the top)";
  html += "</p>";
  html += "<input type=\"checkbox\" id=\"full-range\"><label for=\"full-range\"> show the full range, 0-100 %</label>";
  html += "<div class=\"chart narrow\">" + chart(in, o, 0.5, below, worst, "range-50") + "</div>";
  html += "<div class=\"chart full\">" + chart(in, o, 0.0, below, worst, "range-0") + "</div>";

  if (in.perspective && in.occlusionFree) {
    html +=
        "<h2 id=\"below-perspective\">Frames where the occlusion-free view shows less of the route than the "
        "perspective view</h2>";
    if (below.empty()) {
      html +=
          "<p class=\"below-none\">None: in every measured frame the occlusion-free view shows at least as much.</p>";
    } else {
      html += "<p>" + std::to_string(below.size()) +
              " frames, the largest drop first.</p><table class=\"below\">"
              "<tr><th>frame</th><th>km</th><th>time</th><th>perspective</th><th>occlusion-free</th><th>drop</th></tr>";
      const std::size_t rows =
          std::min<std::size_t>(below.size(), static_cast<std::size_t>(std::max(0, o.belowPerspectiveRows)));
      for (std::size_t k = 0; k < rows; ++k) {
        const FrameBrief& f = in.frames[static_cast<std::size_t>(below[k])];
        html += "<tr data-frame=\"" + std::to_string(f.index) + "\"><td>" + std::to_string(f.index) + "</td><td>" +
                fixed(f.distanceM / 1000, 2) + "</td><td>" + clock(f.timeS) + "</td><td>" + percentText(f.perspective) +
                "</td><td>" + percentText(f.occlusionFree) + "</td><td>" +
                fixed(100 * (*f.perspective - *f.occlusionFree), 1) + " pp</td></tr>";
      }
      html += "</table>";
      if (rows < below.size())
        html += "<p>... and " + std::to_string(below.size() - rows) + " more (metrics.json).</p>";
      for (std::size_t k = 0; k < below.size() && k < static_cast<std::size_t>(std::max(0, o.belowPerspectiveStills));
           ++k)
        html += still(in, in.frames[static_cast<std::size_t>(below[k])]);
    }
  }
  auto worstSection = [&](const std::vector<int>& list, const char* id, const char* title) {
    html += std::string("<h2 id=\"") + id + "\">" + title + "</h2><p>One frame per stretch of the route (at least " +
            fixed(o.stretchSeparationM, 0) + " m apart), frames with tiles missing or unknown visibility left out.</p>";
    if (list.empty()) html += "<p class=\"worst-none\">None: every measured frame shows the whole route ahead.</p>";
    for (int i : list) html += still(in, in.frames[static_cast<std::size_t>(i)]);
  };
  if (in.occlusionFree) worstSection(worstOccluded, "worst-occlusion-free", "Worst frames of the occlusion-free view");
  if (in.perspective)
    worstSection(worstPerspective, "worst-perspective",
                 "Worst frames of the perspective view (where the terrain hides most of the route)");
  html += "</body></html>\n";
  return html;
}

}  // namespace clearroute::tools
