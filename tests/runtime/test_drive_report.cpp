// clearroute-drive's report (drive_report.h): the worst frames one per stretch, the frames below
// the perspective view, the fraction text, and the page's parts (the chart's axes and toggle,
// left-out frames, the lists, the embedded stills) on hand-made drives with known answers.
#include "drive_report.h"

#include <clearroute/render.h>

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <string>
#include <vector>

using namespace clearroute;
using namespace clearroute::tools;

namespace {

// 301 frames 10 m apart (3 km), 1 s apart, both views at `base` but for the given dips.
std::vector<FrameBrief> drive(double base = 0.9) {
  std::vector<FrameBrief> frames;
  for (int i = 0; i <= 300; ++i) {
    FrameBrief f;
    f.index = i;
    f.distanceM = 10.0 * i;
    f.timeS = i;
    f.perspective = base;
    f.occlusionFree = 1.0;
    frames.push_back(f);
  }
  return frames;
}

int count(const std::string& text, const std::string& what) {
  int n = 0;
  for (std::size_t at = text.find(what); at != std::string::npos; at = text.find(what, at + 1)) ++n;
  return n;
}

}  // namespace

TEST(DriveReport, WorstFramesAreOnePerStretch) {
  std::vector<FrameBrief> frames = drive();
  // A dip at 500 m (frames 48 to 52, the lowest at 50) and a shallower one at 2000 m (199 to 201).
  for (int i = 48; i <= 52; ++i) frames[static_cast<std::size_t>(i)].perspective = 0.5 + 0.01 * std::abs(i - 50);
  for (int i = 199; i <= 201; ++i) frames[static_cast<std::size_t>(i)].perspective = 0.7 + 0.01 * std::abs(i - 200);
  // Lower still, but left out: tiles missing, and unknown visibility.
  frames[100].perspective = 0.1;
  frames[100].tilesComplete = false;
  frames[150].perspective.reset();
  EXPECT_EQ(worstFrames(frames, false, 1, 500), (std::vector<int>{50}));
  // Two dips, two frames: the flat 0.9 between them is no stretch's worst (each 0.9 frame has an
  // equal one just before it, or a dip within 500 m).
  EXPECT_EQ(worstFrames(frames, false, 5, 500), (std::vector<int>{50, 200}));
  // With 200 m the drive's first frame is a stretch's worst too: the earliest of its plateau, the
  // dip more than 200 m away (later plateau frames each have an equal one just before them).
  EXPECT_EQ(worstFrames(frames, false, 5, 200), (std::vector<int>{50, 200, 0}));
  // Without a spacing every frame is its own stretch: the neighbours come next; with a spacing
  // longer than the drive, one frame.
  EXPECT_EQ(worstFrames(frames, false, 3, 0), (std::vector<int>{50, 49, 51}));
  EXPECT_EQ(worstFrames(frames, false, 5, 5000), (std::vector<int>{50}));
  EXPECT_TRUE(worstFrames({}, false, 5, 500).empty());
}

TEST(DriveReport, FramesBelowPerspectiveLargestDropFirst) {
  std::vector<FrameBrief> frames = drive(0.9);
  frames[10].occlusionFree = 0.85;  // 5 pp below
  frames[20].occlusionFree = 0.60;  // 30 pp below
  frames[30].occlusionFree = 0.90;  // equal: not below
  frames[40].occlusionFree = 0.50;  // below, but tiles missing
  frames[40].tilesComplete = false;
  frames[50].occlusionFree.reset();  // unknown
  frames[60].perspective.reset();
  EXPECT_EQ(framesBelowPerspective(frames), (std::vector<int>{20, 10}));
}

TEST(DriveReport, PercentText) {
  EXPECT_EQ(percentText(0.6923), "69.2 %");
  EXPECT_EQ(percentText(1.0), "100.0 %");
  EXPECT_EQ(percentText(0.99995), "99.9 %");
  EXPECT_EQ(percentText(0.0), "0.0 %");
  EXPECT_EQ(percentText(std::nullopt), "unknown");
}

TEST(DriveReport, PageHasTheAxesTheToggleTheListsAndTheStills) {
  std::vector<FrameBrief> frames = drive(0.9);
  frames[0].perspective.reset();  // an empty first frame: unknown, tiles missing
  frames[0].occlusionFree.reset();
  frames[0].tilesComplete = false;
  frames[1].tilesComplete = false;
  frames[120].occlusionFree = 0.8;  // below the perspective view
  frames[250].perspective = 0.4;    // the perspective's worst, below the 50 % of the default range
  // Stills of the frames the report shows: written as the drive writes them.
  const std::filesystem::path dir = std::filesystem::path(CLEARROUTE_TEST_SCRATCH) / "drive_report" / "frames";
  std::filesystem::remove_all(dir.parent_path());
  std::filesystem::create_directories(dir);
  Image still;
  still.width = 4;
  still.height = 2;
  still.rgb.assign(4 * 2 * 3, 128);
  for (int i : {120, 250}) ASSERT_TRUE(writePng((dir / frameName(i)).string(), still));

  ReportInput in;
  in.summary = "a drive & <its> summary";
  in.problems = {"2 of 301 frames drew no terrain"};
  in.frames = frames;
  in.perspective = in.occlusionFree = true;
  in.framesDir = dir;
  ReportOptions o;
  o.worstFrames = 1;
  const std::string html = reportHtml(in, o);

  EXPECT_EQ(count(html, "<script"), 0);
  EXPECT_EQ(count(html, "http://") + count(html, "https://"), 0);
  EXPECT_NE(html.find("a drive &amp; &lt;its&gt; summary"), std::string::npos);
  EXPECT_NE(html.find("<li>2 of 301 frames drew no terrain</li>"), std::string::npos);
  // Two charts, 50-100 % (shown) and 0-100 %, switched by a checkbox; both axes labelled.
  EXPECT_EQ(count(html, "<svg class=\"range-50\""), 1);
  EXPECT_EQ(count(html, "<svg class=\"range-0\""), 1);
  EXPECT_EQ(count(html, "<input type=\"checkbox\" id=\"full-range\">"), 1);
  EXPECT_NE(html.find("#full-range:checked~.chart.full{display:block}"), std::string::npos);
  EXPECT_EQ(count(html, ">distance along the route (km); below it, the drive's time (min:s)</text>"), 2);
  EXPECT_EQ(count(html, ">route visible (next 3.0 km)</text>"), 2);
  EXPECT_EQ(count(html, "\">50 %</text>"), 1);  // 50 to 100 % every 10 %, 0 to 100 % every 20 %
  EXPECT_EQ(count(html, "\">60 %</text>"), 2);
  EXPECT_EQ(count(html, "\">0 %</text>"), 1);
  EXPECT_EQ(count(html, "\">2.5</text>"), 2);  // km ticks every 0.5 km over 3 km, from 0 (not -0)
  EXPECT_EQ(count(html, "\">0.0</text>"), 2);
  EXPECT_EQ(count(html, "\">-0.0</text>"), 0);
  EXPECT_EQ(count(html, "\">5:00</text>"), 2);  // time ticks every minute over 5 minutes
  // Both views in their own colours, in the legend and the series.
  EXPECT_EQ(count(html, "<polyline class=\"perspective\" fill=\"none\" stroke=\"#d55e00\""), 2);
  EXPECT_EQ(count(html, "<polyline class=\"occlusion-free\" fill=\"none\" stroke=\"#0072b2\""), 2);
  EXPECT_NE(html.find("<span class=\"occlusion-free\">occlusion-free</span>"), std::string::npos);
  // Frames 0 and 1 left out: one band of missing tiles, one of unknown visibility, in each chart.
  EXPECT_EQ(count(html, "<rect class=\"missing\" data-first=\"0\" data-last=\"1\""), 2);
  EXPECT_EQ(count(html, "<rect class=\"unknown\" data-first=\"0\" data-last=\"0\""), 2);
  // The frame below the perspective view: a marker in each chart, a row, a still.
  EXPECT_EQ(count(html, "<path class=\"below\" data-frame=\"120\""), 2);
  EXPECT_EQ(count(html, "<tr data-frame=\""), 1);
  EXPECT_NE(html.find("<tr data-frame=\"120\"><td>120</td><td>1.20</td><td>2:00</td><td>90.0 %</td><td>80.0 %</td>"
                      "<td>10.0 pp</td></tr>"),
            std::string::npos);
  // Stills labelled with frame, km, time and both fractions, embedded (the PNG signature in base64).
  EXPECT_NE(html.find("<figcaption>frame 120 at 1.20 km (2:00): <span class=\"perspective\">perspective 90.0 %</span>, "
                      "<span class=\"occlusion-free\">occlusion-free 80.0 %</span> of the route visible</figcaption>"),
            std::string::npos);
  EXPECT_NE(html.find("<figcaption>frame 250 at 2.50 km (4:10): <span class=\"perspective\">perspective 40.0 %</span>"),
            std::string::npos);
  EXPECT_GE(count(html, "src=\"data:image/png;base64,iVBORw0KGgo"), 3);
  // The worst frame of each view: the occlusion-free view's is frame 120, the perspective's 250.
  const std::size_t worstFree = html.find("id=\"worst-occlusion-free\""),
                    worstPersp = html.find("id=\"worst-perspective\"");
  ASSERT_NE(worstFree, std::string::npos);
  ASSERT_NE(worstPersp, std::string::npos);
  EXPECT_EQ(html.find("<figure data-frame=\"120\"", worstFree), html.find("<figure", worstFree));
  EXPECT_EQ(html.find("<figure data-frame=\"250\"", worstPersp), html.find("<figure", worstPersp));
  // A view that shows the whole route in every frame has no worst frames.
  ReportInput whole = in;
  for (FrameBrief& f : whole.frames)
    if (f.occlusionFree) f.occlusionFree = 1.0;
  const std::string wholeHtml = reportHtml(whole, o);
  EXPECT_EQ(count(wholeHtml, "<p class=\"worst-none\">"), 1);
  EXPECT_EQ(wholeHtml.find("<figure", wholeHtml.find("id=\"worst-occlusion-free\"")),
            wholeHtml.find("<figure", wholeHtml.find("id=\"worst-perspective\"")));
  // A still that cannot be read is a note, not a broken page.
  std::filesystem::remove(dir / frameName(250));
  EXPECT_NE(reportHtml(in, o).find("(frames/00250.png could not be read)"), std::string::npos);
}

TEST(DriveReport, PerspectiveOnlyHasNoBelowList) {
  std::vector<FrameBrief> frames = drive(0.9);
  for (FrameBrief& f : frames) f.occlusionFree.reset();
  ReportInput in;
  in.frames = frames;
  in.perspective = true;
  const std::string html = reportHtml(in);
  EXPECT_EQ(count(html, "id=\"below-perspective\""), 0);
  EXPECT_EQ(count(html, "id=\"worst-occlusion-free\""), 0);
  EXPECT_EQ(count(html, "id=\"worst-perspective\""), 1);
  EXPECT_EQ(count(html, "<polyline class=\"occlusion-free\""), 0);
  EXPECT_EQ(count(html, "<img"), 0);  // no frames written
}
