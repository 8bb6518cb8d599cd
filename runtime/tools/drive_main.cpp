// clearroute-drive command line (the only file of the tool that includes CLI11).
#include "drive_gl.h"
#include "drive_tool.h"

#include <CLI/CLI.hpp>

#include <algorithm>
#include <cstdio>
#include <memory>

namespace {

// --renderer gl where no GL renderer can be had (no EGL display or OpenGL ES 3.0 context).
constexpr int kExitNoGl = 13;

bool parseLatLon(const std::string& text, clearroute::Geodetic& out) {
  double lat = 0, lon = 0;
  char comma = 0;
  if (std::sscanf(text.c_str(), "%lf %c %lf", &lat, &comma, &lon) != 3 || comma != ',') return false;
  out = {lat, lon, 0.0};
  return true;
}

}  // namespace

int main(int argc, char** argv) {
  using namespace clearroute;
  using namespace clearroute::tools;
  DriveToolOptions o;
  std::string from, to, out;
  double cacheMb = static_cast<double>(o.cache.budgetBytes) / (1 << 20);
  bool noFrames = false, noVideo = false;
  std::string mode = "perspective", solver = "landmark";
  CLI::App app{"clearroute-drive: drive a route over a baked tileset, render each frame, measure route visibility"};
  app.add_option("--tiles", o.tiles, "baked tileset: a directory or an http(s) URL")->required();
  std::string routeFile;
  app.add_option("--route", routeFile,
                 "the route as a GeoJSON LineString or a GPX track (WGS84), matched to the baked roads");
  app.add_option("--from", from, "start LAT,LON (WGS84 degrees), snapped to the nearest road node (at most --snap-m away)");
  app.add_option("--to", to, "end LAT,LON");
  app.add_option("--from-node", o.ends.fromNode, "start OSM node id");
  app.add_option("--to-node", o.ends.toNode, "end OSM node id");
  app.add_option("--snap-m", o.ends.snap.maxDistanceM, "--from/--to farther than this from a road node are an error, metres")
      ->capture_default_str();
  app.add_option("--out", out, "output directory (frames/, metrics.json, report.html, drive.mp4)")->required();
  app.add_option("--speed", o.drive.speedKmh, "car speed, km/h")->capture_default_str();
  app.add_option("--fps", o.drive.framesPerSecond, "frames per second")->capture_default_str();
  app.add_flag("--gnss", o.drive.gnss, "take 1 Hz GNSS-like fixes and interpolate between them");
  app.add_option("--start-m", o.drive.startM, "start this far along the route, metres")->capture_default_str();
  app.add_option("--end-m", o.drive.endM, "stop this far along the route, metres (-1: the end)")->capture_default_str();
  app.add_option("--max-frames", o.maxFrames, "stop after this many frames")->capture_default_str();
  app.add_option("--tilt", o.camera.tiltDeg, "camera tilt below the horizon, degrees (20..70)")->capture_default_str();
  app.add_option("--distance", o.camera.distanceM, "camera distance from the car, metres")->capture_default_str();
  app.add_option("--width", o.camera.width, "frame width, pixels")->capture_default_str();
  app.add_option("--height", o.camera.height, "frame height, pixels")->capture_default_str();
  app.add_option("--cache-mb", cacheMb, "tile cache budget, MB")->capture_default_str();
  app.add_flag("--synchronous", o.cache.synchronous, "load tiles inline (reproducible runs) instead of prefetching");
  app.add_option("--mode", mode,
                 "perspective (the ordinary view), nonperspective (occlusion-free, Takahashi et al. 2006) or both "
                 "(side by side)")
      ->check(CLI::IsMember({"perspective", "nonperspective", "both"}))
      ->capture_default_str();
  app.add_option("--solver", solver,
                 "landmark (Takahashi et al. 2006, the --mode views) or variational (also every "
                 "--variational-every frames solved with Degener & Klein 2009, to compare)")
      ->check(CLI::IsMember({"landmark", "variational"}))
      ->capture_default_str();
  app.add_option("--variational-every", o.variationalEvery, "with --solver variational: every K-th frame")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  app.add_option("--export-glb-every", o.exportGlbEvery,
                 "write every K-th frame's terrain, route and camera as glb/NNNNN.glb (0: never)")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str();
  app.add_option("--deform-radius", o.deform.selection.region.radiusM,
                 "radius of the deformation area around the car, metres")
      ->capture_default_str();
  app.add_option("--temporal-m", o.deform.temporalM, "frames blended on each side (Sec. 7.2: 2M + 1 frames)")
      ->capture_default_str();
  app.add_option("--keyframe-hz", o.deform.keyframeRateHz, "deformation keyframes per second")->capture_default_str();
  app.add_option("--temporal-sigma", o.deform.temporalSigmaFrames, "Gaussian sigma of the blend, keyframes")
      ->capture_default_str();
  app.add_option("--route-sample-spacing", o.deform.selection.routeSampleSpacingM,
                 "route points every this many metres become road landmarks (0: the paper's landmarks only)")
      ->capture_default_str();
  app.add_option("--lattice-cells", o.deform.latticeCells, "finest B-spline cells across the deformation area")
      ->capture_default_str();
  app.add_option("--mba-levels", o.deform.mba.levels, "levels of the B-spline hierarchy")->capture_default_str();
  app.add_option("--floor-headroom", o.deform.floor.headroom,
                 "visibility floor: factor on each frame's needed flattening")
      ->capture_default_str();
  app.add_option("--floor-margin", o.deform.floor.marginPx,
                 "visibility floor: pixels the terrain must end below the route")
      ->capture_default_str();
  app.add_option("--floor-coarsening", o.deform.floor.coarsening,
                 "visibility floor: its knots are this many of the main lattice's apart")
      ->capture_default_str();
  app.add_option("--repair-margin", o.deform.repair.marginPx,
                 "visibility repair: pixels the terrain must end below the route in each frame")
      ->capture_default_str();
  std::string floorRange = "window";
  app.add_option("--floor-range", floorRange,
                 "visibility floor's worst case: the whole blend window (window) or the keyframes made before it (made)")
      ->check(CLI::IsMember({"window", "made"}))
      ->capture_default_str();
  app.add_option("--depth-slope-bias", o.visibility.depthSlopeBiasPx,
                 "draped lines and the metric: extra depth bias in pixels of the terrain's depth change (0: metres only)")
      ->capture_default_str();
  bool noRepair = false;
  app.add_flag("--no-repair", noRepair, "no per-frame visibility repair");
  bool noFloor = false;
  app.add_flag("--no-floor", noFloor, "no visibility floor (the paper's landmarks only)");
  bool allTerrainLandmarks = false;
  app.add_flag("--all-terrain-landmarks", allTerrainLandmarks,
               "use every terrain landmark in the area, not only those on a silhouette seen from the eye");
  std::string renderer = "cpu", exportWeb;
  app.add_option("--renderer", renderer,
                 "cpu (the reference renderer, the deformation applied on the host) or gl (OpenGL ES 3.0 through "
                 "headless EGL, the deformation applied by the reference vertex shader)")
      ->check(CLI::IsMember({"cpu", "gl"}))
      ->capture_default_str();
  app.add_option("--export-web", exportWeb,
                 "also write the drive as a static page there: tiles, every frame's camera and field, the metrics "
                 "and a WebGL2 player (serve the directory over HTTP, e.g. python3 -m http.server)");
  app.add_flag("--no-frames", noFrames, "do not write frame PNGs (metrics only)");
  app.add_flag("--no-video", noVideo, "do not encode drive.mp4");
  try {
    app.parse(argc, argv);
    const bool byPoint = !from.empty() || !to.empty(), byNode = o.ends.fromNode != 0 || o.ends.toNode != 0;
    const bool byFile = !routeFile.empty();
    if (static_cast<int>(byPoint) + static_cast<int>(byNode) + static_cast<int>(byFile) != 1)
      throw CLI::ValidationError("route", "give one of --route FILE, --from and --to, or --from-node and --to-node");
    if (byFile) {
      o.ends.routeFile = routeFile;
    } else if (byPoint) {
      Geodetic a, b;
      if (!parseLatLon(from, a) || !parseLatLon(to, b)) throw CLI::ValidationError("--from/--to", "expected LAT,LON");
      o.ends.fromPoint = a;
      o.ends.toPoint = b;
    } else if (o.ends.fromNode == 0 || o.ends.toNode == 0) {
      throw CLI::ValidationError("route", "give both --from-node and --to-node");
    }
  } catch (const CLI::ParseError& e) {
    const int code = app.exit(e);
    return code == 0 ? 0 : 2;
  }
  o.outDir = out;
  o.deform.selection.silhouettesForView = !allTerrainLandmarks;
  o.solver = solver == "variational" ? DriveSolver::Variational : DriveSolver::Landmarks;
  o.deform.floor.enabled = !noFloor;
  o.deform.repair.enabled = !noRepair;
  o.deform.floor.wholeWindow = floorRange == "window";
  o.mode = mode == "both" ? DriveMode::Both : mode == "nonperspective" ? DriveMode::NonPerspective : DriveMode::Perspective;
  o.deform.selection.region.radialFadeM = std::min(o.deform.selection.region.radialFadeM, o.deform.selection.region.radiusM);
  o.cache.budgetBytes = static_cast<std::size_t>(cacheMb * (1 << 20));
  o.writeFrames = !noFrames;
  o.writeVideo = !noVideo;
  o.renderer = renderer == "gl" ? DriveRenderer::Gl : DriveRenderer::Cpu;
  o.exportWebDir = exportWeb;

  std::unique_ptr<DriveGl> gl;
  if (o.renderer == DriveRenderer::Gl) {
    auto opened = DriveGl::open();
    if (!opened.ok()) {
      std::fprintf(stderr, "clearroute-drive: error: --renderer gl: no GL renderer: %s\n",
                   opened.errors.joinedErrors().c_str());
      return kExitNoGl;
    }
    gl = std::move(*opened.value);
  }
  const auto r = runDrive(o, gl.get());
  if (!r.ok()) {
    std::fprintf(stderr, "clearroute-drive: error: %s\n", r.errors.joinedErrors().c_str());
    return 1;
  }
  const DriveSummary& s = *r.value;
  for (const std::string& w : s.warnings) std::fprintf(stderr, "clearroute-drive: warning: %s\n", w.c_str());
  std::printf("clearroute-drive: drove %d frames over a %.1f km route.", s.frames, s.routeLengthM / 1000);
  if (s.perspective.present)
    std::printf(" In the ordinary perspective view the terrain left on average %.1f %% of the route ahead (%.0f m) "
                "visible, %.1f %% in the worst frame.",
                100 * s.perspective.visibleMean, o.visibility.lookAheadM, 100 * s.perspective.visibleMin);
  if (s.nonperspective.present)
    std::printf(" In the occlusion-free view %.1f %% was visible on average and %.1f %% in the worst frame, with at "
                "most %d side violations and %d fold-overs in a frame, jitter %.3f px (perspective %.3f px), and a "
                "median deformation time of %.2f ms per frame.",
                100 * s.nonperspective.visibleMean, 100 * s.nonperspective.visibleMin,
                s.nonperspective.sideViolationsMax, s.nonperspective.foldOversMax, s.nonperspective.jitterMedianPx,
                s.perspective.jitterMedianPx, s.nonperspective.deformMsMedian);
  if (o.solver == DriveSolver::Variational)
    std::printf(" The variational solver (every %d frames, %d frames) showed %.1f %% on average, %.1f %% at worst, in "
                "a median %.0f ms per frame%s.",
                o.variationalEvery, s.variational.frames, 100 * s.variational.visibleMean,
                100 * s.variational.visibleMin, s.variational.solveMsMedian,
                s.variational.failed > 0 ? " (some frames failed: see metrics.json)" : "");
  if (!s.glDevice.empty()) std::printf(" Drawn on the GL renderer: %s.", s.glDevice.c_str());
  std::printf(" %d frames had tiles missing and %d tile errors were reported. Metrics: %s; report: %s%s%s.\n",
              s.framesWithMissingTiles, s.errors, s.metrics.c_str(), s.report.c_str(),
              s.video.empty() ? "" : "; video: ", s.video.c_str());
  if (!s.web.empty())
    std::printf(
        "clearroute-drive: web player: %s/index.html (serve it: python3 -m http.server -d %s 8000, then open "
        "http://127.0.0.1:8000/)\n",
        s.web.c_str(), s.web.c_str());
  return 0;
}
