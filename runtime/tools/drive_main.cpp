// clearroute-drive command line: the conventions every tool shares (cli/command_line.h), then one
// call of runDrive. Exit codes (cli/exit_codes.h): 2 for a bad command line, 3 when the tileset
// cannot be found or read, 9 when it can but the drive cannot use it (no routing graph, no route),
// 13 when the drive ran but could not measure, 14 when --renderer gl finds no GL renderer.
#include "command_line.h"
#include "drive_gl.h"
#include "drive_tool.h"

#include <clearroute/fetch.h>

#include <algorithm>
#include <cstdio>
#include <memory>

namespace {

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
  CLI::App app{"clearroute-drive: drive a route over a baked tileset, render each frame, measure route visibility",
               "clearroute-drive"};
  cli::addVersionFlag(app, cli::runtimeLibraryVersions());
  app.add_option("--tiles", o.tiles, "baked tileset: a directory or an http(s) URL (required)");
  std::string routeFile;
  app.add_option("--route", routeFile,
                 "the route as a GeoJSON LineString or a GPX track (WGS84), matched to the baked roads");
  app.add_option("--from", from, "start LAT,LON (WGS84 degrees), snapped to the nearest road node (at most --snap-m away)");
  app.add_option("--to", to, "end LAT,LON");
  app.add_option("--from-node", o.ends.fromNode, "start OSM node id");
  app.add_option("--to-node", o.ends.toNode, "end OSM node id");
  app.add_option("--snap-m", o.ends.snap.maxDistanceM, "--from/--to farther than this from a road node are an error, metres")
      ->capture_default_str();
  app.add_option("--out", out, "output directory (frames/, metrics.json, report.html, drive.mp4) (required)");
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
                 "perspective (the ordinary view), occlusion-free (the deformed view of Takahashi et al. 2006; "
                 "also accepted: nonperspective) or both (side by side)")
      ->capture_default_str();
  app.add_option("--solver", solver,
                 "landmark (Takahashi et al. 2006, the --mode views) or variational (also every "
                 "--variational-every frames solved with Degener & Klein 2009, to compare)")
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
  app.add_option("--horizon-m", o.horizon.horizonM,
                 "draw to this distance from the car with the level-of-detail pyramid: level 0 within 8 km, coarser "
                 "tiles beyond by screen-space error within --horizon-triangles (0: level 0 within 8 km only)")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str();
  app.add_option("--horizon-triangles", o.horizon.levels.maxTriangles,
                 "with --horizon-m: the most triangles a frame draws, beyond the level-0 tiles near the car")
      ->check(CLI::PositiveNumber)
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
      ->capture_default_str();
  app.add_option("--depth-slope-bias", o.visibility.depthSlopeBiasPx,
                 "draped lines and the metric: extra depth bias in pixels of the terrain's depth change (0: metres only)")
      ->capture_default_str();
  app.add_option("--repair-step", o.deform.repair.marchStepM,
                 "visibility repair: terrain samples along each sight line, metres")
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
  bool noLabels = false;
  app.add_flag("--no-labels", noLabels, "frames without their labels and the hidden route's dashed ghost");
  app.add_flag("--no-video", noVideo, "do not encode drive.mp4");
  const auto exit = cli::parse(app, argc, argv, [&] {
    const bool byPoint = cli::given(app, "--from") || cli::given(app, "--to");
    const bool byNode = cli::given(app, "--from-node") || cli::given(app, "--to-node");
    const bool byFile = cli::given(app, "--route");
    std::vector<std::string> missing;
    for (const char* name : {"--tiles", "--out"})
      if (!cli::given(app, name)) missing.emplace_back(name);
    if (!byPoint && !byNode && !byFile) missing.emplace_back("--route FILE, --from and --to, or --from-node and --to-node");
    if (byPoint) {
      for (const char* name : {"--from", "--to"})
        if (!cli::given(app, name)) missing.emplace_back(name);
    } else if (byNode) {
      for (const char* name : {"--from-node", "--to-node"})
        if (!cli::given(app, name)) missing.emplace_back(name);
    }
    if (!missing.empty()) throw cli::UsageError(cli::missingOptionsMessage(missing));
    if (static_cast<int>(byPoint) + static_cast<int>(byNode) + static_cast<int>(byFile) > 1)
      throw cli::UsageError("give one of --route FILE, --from and --to, or --from-node and --to-node, not several");
    if (byFile) o.ends.routeFile = routeFile;
    if (byPoint) {
      Geodetic a, b;
      if (!parseLatLon(from, a)) throw cli::UsageError("--from " + from + ": expected LAT,LON");
      if (!parseLatLon(to, b)) throw cli::UsageError("--to " + to + ": expected LAT,LON");
      o.ends.fromPoint = a;
      o.ends.toPoint = b;
    }
    mode = cli::chooseValue("--mode", mode, {"perspective", "occlusion-free", "both"}, {{"nonperspective", "occlusion-free"}});
    solver = cli::chooseValue("--solver", solver, {"landmark", "variational"});
    floorRange = cli::chooseValue("--floor-range", floorRange, {"window", "made"});
    if (o.horizon.horizonM > 0 && cli::given(app, "--export-web"))
      throw cli::UsageError("--horizon-m: the web export draws level 0 only; drop one of --horizon-m and --export-web");
    if (mode != "perspective") {
      const ErrorList e = validate(o.deform);
      if (e.hasErrors()) throw cli::UsageError(e.joinedErrors());
    }
  });
  if (exit) return *exit;
  o.outDir = out;
  o.deform.selection.silhouettesForView = !allTerrainLandmarks;
  o.solver = solver == "variational" ? DriveSolver::Variational : DriveSolver::Landmarks;
  o.deform.floor.enabled = !noFloor;
  o.deform.repair.enabled = !noRepair;
  o.deform.floor.wholeWindow = floorRange == "window";
  o.mode = mode == "both" ? DriveMode::Both : mode == "occlusion-free" ? DriveMode::NonPerspective : DriveMode::Perspective;
  o.deform.selection.region.radialFadeM = std::min(o.deform.selection.region.radialFadeM, o.deform.selection.region.radiusM);
  o.cache.budgetBytes = static_cast<std::size_t>(cacheMb * (1 << 20));
  o.writeFrames = !noFrames;
  o.annotateFrames = !noLabels;
  o.writeVideo = !noVideo;
  o.renderer = renderer == "gl" ? DriveRenderer::Gl : DriveRenderer::Cpu;
  o.exportWebDir = exportWeb;

  // A tileset that is not there (or not readable) is "input missing", whatever else is wrong.
  if (const auto probe = makeFetcher(o.tiles)->fetch("tileset.json"); !probe.ok()) {
    std::fprintf(stderr, "clearroute-drive: error: %s: no tileset: %s\n", o.tiles.c_str(), probe.errors.joinedErrors().c_str());
    return cli::exitStatus(cli::ExitCode::InputMissing);
  }
  std::unique_ptr<DriveGl> gl;
  if (o.renderer == DriveRenderer::Gl) {
    auto opened = DriveGl::open();
    if (!opened.ok()) {
      std::fprintf(stderr, "clearroute-drive: error: --renderer gl: no GL renderer: %s\n",
                   opened.errors.joinedErrors().c_str());
      return cli::exitStatus(cli::ExitCode::NoGlDisplay);
    }
    gl = std::move(*opened.value);
  }
  const auto r = runDrive(o, gl.get());
  if (!r.ok()) {
    std::fprintf(stderr, "clearroute-drive: error: %s\n", r.errors.joinedErrors().c_str());
    return cli::exitStatus(cli::ExitCode::BadData);
  }
  const DriveSummary& s = *r.value;
  for (const std::string& w : s.warnings) std::fprintf(stderr, "clearroute-drive: warning: %s\n", w.c_str());
  std::printf("clearroute-drive: %s Metrics: %s; report: %s%s%s.\n", summaryParagraph(s).c_str(), s.metrics.c_str(),
              s.report.c_str(), s.video.empty() ? "" : "; video: ", s.video.c_str());
  if (!s.glDevice.empty()) std::printf("clearroute-drive: drawn on the GL renderer: %s.\n", s.glDevice.c_str());
  if (!s.web.empty())
    std::printf(
        "clearroute-drive: web player: %s/index.html (serve it: python3 -m http.server -d %s 8000, then open "
        "http://127.0.0.1:8000/)\n",
        s.web.c_str(), s.web.c_str());
  // Every output is written; a drive that could not measure says why and fails.
  for (const std::string& p : s.problems) std::fprintf(stderr, "clearroute-drive: error: %s\n", p.c_str());
  return cli::exitStatus(s.problems.empty() ? cli::ExitCode::Ok : cli::ExitCode::UntrustedDrive);
}
