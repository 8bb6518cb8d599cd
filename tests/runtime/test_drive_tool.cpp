// clearroute-drive's verdict on its own measurements (drive_tool.h): when a drive's problems make
// it exit 13 (cli::ExitCode::UntrustedDrive), and what its summary says about frames it could not measure.
#include "drive_tool.h"

#include <gtest/gtest.h>

#include <string>

using namespace clearroute::tools;

TEST(DriveTool, ProblemsWhenTooManyFramesDrewNoTerrainOrTilesWereRejected) {
  EXPECT_TRUE(untrustedDriveProblems(100, 0, 0.05, 0, "").empty());
  EXPECT_TRUE(untrustedDriveProblems(100, 5, 0.05, 0, "").empty());  // 5 %: not more than the share
  const auto six = untrustedDriveProblems(100, 6, 0.05, 0, "");
  ASSERT_EQ(six.size(), 1u);
  EXPECT_EQ(six[0],
            "6 of 100 frames (6.0 %) drew no terrain, more than 5.0 %: the route's visibility is unknown there");
  EXPECT_TRUE(untrustedDriveProblems(0, 0, 0.05, 0, "").empty());
  const auto rejected = untrustedDriveProblems(100, 0, 0.05, 3, "tiles/1_2.glb: truncated");
  ASSERT_EQ(rejected.size(), 1u);
  EXPECT_EQ(rejected[0],
            "3 tile errors (tiles rejected, their terrain not drawn); the first: tiles/1_2.glb: truncated");
  EXPECT_EQ(untrustedDriveProblems(10, 10, 0.05, 1, "x").size(), 2u);
}

TEST(DriveTool, SummarySaysWhatWasLeftOut) {
  DriveSummary s;
  s.frames = 10;
  s.routeLengthM = 2500;
  s.lookAheadM = 3000;
  s.perspective.present = true;
  s.perspective.visibleMean = 0.8;
  s.perspective.visibleMin = 0.69238;
  s.perspective.framesMeasured = 8;
  s.occlusionFree.present = true;  // nothing measured
  s.framesWithoutTerrain = 2;
  s.framesWithMissingTiles = 2;
  const std::string text = summaryParagraph(s);
  EXPECT_NE(text.find("Drove 10 frames over a 2.5 km route."), std::string::npos) << text;
  EXPECT_NE(text.find("In the perspective view 80.0 % of the route ahead (3000 m) was visible on average and 69.2 % in "
                      "the worst frame (8 frames measured)."),
            std::string::npos)
      << text;
  EXPECT_NE(text.find("In the occlusion-free view no frame was measured: the route's visibility is unknown."),
            std::string::npos)
      << text;
  EXPECT_NE(text.find("2 frames drew no terrain and 2 had tiles missing (left out of the means and minima)"),
            std::string::npos)
      << text;
  EXPECT_EQ(text.find("non-perspective"), std::string::npos);
}
