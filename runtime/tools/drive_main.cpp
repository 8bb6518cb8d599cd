// clearroute-drive command line (the only file of the tool that includes CLI11).
#include "drive_tool.h"

#include <CLI/CLI.hpp>

#include <cstdio>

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
  CLI::App app{"clearroute-drive: drive a route over a baked tileset, render each frame, measure route visibility"};
  app.add_option("--tiles", o.tiles, "baked tileset: a directory or an http(s) URL")->required();
  app.add_option("--from", from, "start LAT,LON (WGS84 degrees), snapped to the nearest road node");
  app.add_option("--to", to, "end LAT,LON");
  app.add_option("--from-node", o.ends.fromNode, "start OSM node id");
  app.add_option("--to-node", o.ends.toNode, "end OSM node id");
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
  app.add_flag("--no-frames", noFrames, "do not write frame PNGs (metrics only)");
  app.add_flag("--no-video", noVideo, "do not encode drive.mp4");
  try {
    app.parse(argc, argv);
    const bool byPoint = !from.empty() || !to.empty(), byNode = o.ends.fromNode != 0 || o.ends.toNode != 0;
    if (byPoint == byNode) throw CLI::ValidationError("route", "give either --from and --to, or --from-node and --to-node");
    if (byPoint) {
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
  o.cache.budgetBytes = static_cast<std::size_t>(cacheMb * (1 << 20));
  o.writeFrames = !noFrames;
  o.writeVideo = !noVideo;

  const auto r = runDrive(o);
  if (!r.ok()) {
    std::fprintf(stderr, "clearroute-drive: error: %s\n", r.errors.joinedErrors().c_str());
    return 1;
  }
  const DriveSummary& s = *r.value;
  std::printf(
      "clearroute-drive: drove %d frames over a %.1f km route; the terrain left on average %.1f %% of the route "
      "ahead (3 km) visible, %.1f %% in the worst frame; %d frames had tiles missing and %d tile errors were "
      "reported. Metrics: %s; report: %s%s%s.\n",
      s.frames, s.routeLengthM / 1000, 100 * s.visibleMean, 100 * s.visibleMin, s.framesWithMissingTiles, s.errors,
      s.metrics.c_str(), s.report.c_str(), s.video.empty() ? "" : "; video: ", s.video.c_str());
  return 0;
}
