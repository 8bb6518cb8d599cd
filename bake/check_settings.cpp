#include "check_settings.h"

#include "bake_error.h"

#include <clearroute/tile.h>

#include <cmath>
#include <cstdio>
#include <string>

namespace clearroute::bake {
namespace {

constexpr const char* kStage = "check_settings";

[[noreturn]] void bad(const std::string& message) {
  throw BakeError(ExitCode::Usage, kStage, "", message);
}

std::string number(double v) {
  char text[64];
  std::snprintf(text, sizeof text, "%g", v);
  return text;
}

}  // namespace

void checkSettings(const BakeSettings& s) {
  if (s.demPaths.empty()) bad("no --dem given");
  if (s.outDir.empty()) bad("no --out given");
  if (!(s.gridSpacingM > 0) || !std::isfinite(s.gridSpacingM))
    bad("--grid " + number(s.gridSpacingM) + ": the grid spacing must be a positive number of metres");
  if (s.tileCells < 1 || s.tileCells > kMaxTileCells) {
    const double vertices = (static_cast<double>(s.tileCells) + 1) * (static_cast<double>(s.tileCells) + 1);
    bad("--tile-cells " + std::to_string(s.tileCells) + ": must be 1 .. " + std::to_string(kMaxTileCells) + " (" +
        (s.tileCells < 1 ? std::string("a tile needs at least one cell") : number(vertices) + " vertices per tile") +
        "; at most " + std::to_string((kMaxTileCells + 1) * (kMaxTileCells + 1)) + ")");
  }
  if (!(s.positionStepM > 0 && s.positionStepM <= 0.5))
    bad("--position-step " + number(s.positionStepM) + ": must be in (0, 0.5] metres");
  if (s.voidSearchCells < 0 || s.voidSearchCells > kMaxVoidSearchCells)
    bad("--void-search " + std::to_string(s.voidSearchCells) + ": must be 0 .. " + std::to_string(kMaxVoidSearchCells) +
        " cells (0: no void filling)");
  const SilhouetteOptions& l = s.silhouettes;
  if (l.directionCount < 0 || l.directionCount > kViewMaskWords * 32)
    bad("--view-directions " + std::to_string(l.directionCount) + ": must be 0 (no terrain landmarks) .. " +
        std::to_string(kViewMaskWords * 32));
  if (!(l.smoothingSigmaM >= 0 && l.smoothingSigmaM <= kMaxLandmarkScaleM))
    bad("--silhouette-sigma " + number(l.smoothingSigmaM) + ": must be 0 (no pre-filter) .. " +
        number(kMaxLandmarkScaleM) + " metres");
  if (!(l.minSpacingM > 0 && l.minSpacingM <= kMaxLandmarkScaleM))
    bad("--landmark-spacing " + number(l.minSpacingM) + ": must be more than 0 and at most " +
        number(kMaxLandmarkScaleM) + " metres");
  if (!(l.minElevationDeg >= 0 && l.minElevationDeg <= l.maxElevationDeg && l.maxElevationDeg < 90))
    bad("the terrain landmarks' elevation band must satisfy 0 <= min <= max < 90 degrees");
  if (s.threads < 0)
    bad("--threads " + std::to_string(s.threads) + ": must be at least 1 (0 in the settings: all cores)");
  const HeightChecks& h = s.heights;
  if (!(std::isfinite(h.minPlausibleM) && std::isfinite(h.maxPlausibleM) && h.minPlausibleM < h.maxPlausibleM))
    bad("--plausible-heights " + number(h.minPlausibleM) + "," + number(h.maxPlausibleM) +
        ": must be two finite heights MIN,MAX with MIN < MAX, metres");
  if (!(h.maxImplausibleShare > 0 && h.maxImplausibleShare <= 1))
    bad("the share of implausible heights that fails the bake must be in (0, 1], got " + number(h.maxImplausibleShare));
  if (s.maxGridCells < 1) bad("--max-cells " + std::to_string(s.maxGridCells) + ": must be at least 1");
}

}  // namespace clearroute::bake
