// clearroute-panorama command line: the conventions every tool shares (cli/command_line.h), then
// one call of runPanorama, whose failure class is the exit code (cli/exit_codes.h).
#include "command_line.h"
#include "library_versions.h"
#include "panorama_tool.h"

#include <cstdio>
#include <sstream>

namespace {

// "A,B" or "A,B,C" of doubles.
bool parseNumbers(const std::string& text, std::size_t count, std::vector<double>& out) {
  out.clear();
  std::stringstream in(text);
  std::string part;
  while (std::getline(in, part, ',')) {
    try {
      std::size_t used = 0;
      out.push_back(std::stod(part, &used));
      if (used != part.size()) return false;
    } catch (const std::exception&) {
      return false;
    }
  }
  return out.size() == count;
}

}  // namespace

int main(int argc, char** argv) {
  using namespace clearroute;
  using namespace clearroute::panorama;
  PanoramaToolOptions o;
  std::string tiles, dem, roads, osm, eye, lookAt, regionCentre, features, routeFrom, routeTo, out;
  CLI::App app{"clearroute-panorama: a panoramic map (Degener & Klein 2009) that deforms a terrain region so the "
               "chosen features are visible from one viewpoint",
               "clearroute-panorama"};
  cli::LibraryVersions libraries = bake::bakeLibraryVersions();
  for (auto& l : cli::runtimeLibraryVersions()) libraries.push_back(std::move(l));
  cli::addVersionFlag(app, libraries);
  app.add_option("--tiles", tiles, "baked tileset directory (tileset.json, tiles/, routing_graph.bin)");
  app.add_option("--dem", dem, "DEM raster GDAL reads (instead of --tiles)");
  app.add_option("--roads", roads, "with --dem: roads (OSM PBF/XML or OGR); an OSM file also gives pistes and lifts");
  app.add_option("--osm", osm, "OSM PBF/XML holding the pistes (piste:type) and lifts (aerialway)");
  app.add_option("--grid", o.gridSpacingM, "with --dem: grid spacing, metres")->capture_default_str();
  app.add_option("--eye", eye, "camera position LAT,LON,HEIGHT_M (WGS84 degrees; metres in the terrain's datum) (required)");
  app.add_option("--look-at", lookAt, "LAT,LON the camera aims at (on the terrain) (required)");
  app.add_option("--region-centre", regionCentre, "LAT,LON the region is centred on (default: the look-at point)");
  app.add_option("--region", o.regionVertices, "region side, vertices (at the grid spacing)")->capture_default_str();
  app.add_option("--fov", o.fovDeg, "vertical field of view, degrees (orthographic: frame height at the look-at)")
      ->capture_default_str();
  app.add_flag("--orthographic", o.orthographic, "orthographic instead of perspective projection");
  app.add_option("--width", o.width, "image width, pixels")->capture_default_str();
  app.add_option("--height", o.height, "image height, pixels")->capture_default_str();
  app.add_option("--features", features, "comma-separated: route, roads, pistes, lifts, or vector file paths (required)");
  app.add_option("--route-from-node", o.routeFromNode, "route start: routing graph node id (OSM node id)");
  app.add_option("--route-to-node", o.routeToNode, "route end: routing graph node id");
  app.add_option("--route-from", routeFrom, "route start LAT,LON, snapped to the nearest graph node");
  app.add_option("--route-to", routeTo, "route end LAT,LON");
  app.add_option("--falloff", o.falloffCells, "feature map falloff, grid cells")->capture_default_str();
  app.add_option("--w-curvature", o.solver.weights.curvature, "weight of E_curv")->capture_default_str();
  app.add_option("--w-tangential", o.solver.weights.tangential, "weight of E_tang")->capture_default_str();
  app.add_option("--w-screen", o.solver.weights.screen, "weight of E_screen")->capture_default_str();
  app.add_option("--w-backface", o.solver.weights.backFace, "weight of E_back")->capture_default_str();
  app.add_option("--w-occlusion", o.solver.weights.occlusion, "weight of E_occ")->capture_default_str();
  app.add_option("--w-anchor", o.solver.weights.anchor, "weight of E_anchor (the terrain stays where it is)")
      ->capture_default_str();
  app.add_option("--levels", o.solver.levels, "coarse-to-fine control grid levels")->capture_default_str();
  app.add_option("--control-spacing", o.solver.controlSpacingVertices, "coarsest control node spacing, vertices")
      ->capture_default_str();
  app.add_option("--iterations", o.solver.maxIterationsPerLevel, "L-BFGS iterations per level")->capture_default_str();
  app.add_option("--border-taper", o.solver.borderTaperFraction,
                 "the deformation fades to zero over this fraction of the region's side at its border, [0, 0.5)")
      ->capture_default_str();
  app.add_option("--out", out, "output directory (before.png, after.png, panorama.glb, metrics.json) (required)");
  const auto exit = cli::parse(app, argc, argv, [&] {
    std::vector<std::string> missing;
    if (!cli::given(app, "--tiles") && !cli::given(app, "--dem")) missing.emplace_back("--tiles or --dem");
    for (const char* name : {"--eye", "--look-at", "--features", "--out"})
      if (!cli::given(app, name)) missing.emplace_back(name);
    if (!missing.empty()) throw cli::UsageError(cli::missingOptionsMessage(missing));
    if (!tiles.empty() && !dem.empty()) throw cli::UsageError("give either --tiles or --dem, not both");
    std::vector<double> v;
    if (!parseNumbers(eye, 3, v)) throw cli::UsageError("--eye " + eye + ": expected LAT,LON,HEIGHT_M");
    o.eye = {v[0], v[1], v[2]};
    if (!parseNumbers(lookAt, 2, v)) throw cli::UsageError("--look-at " + lookAt + ": expected LAT,LON");
    o.lookAtLatDeg = v[0];
    o.lookAtLonDeg = v[1];
    if (!regionCentre.empty()) {
      if (!parseNumbers(regionCentre, 2, v)) throw cli::UsageError("--region-centre " + regionCentre + ": expected LAT,LON");
      o.regionCentreLatLon = std::array<double, 2>{v[0], v[1]};
    }
    if (!routeFrom.empty() || !routeTo.empty()) {
      std::vector<double> a, b;
      if (!parseNumbers(routeFrom, 2, a) || !parseNumbers(routeTo, 2, b))
        throw cli::UsageError("--route-from/--route-to: expected LAT,LON each");
      o.routeFrom = Geodetic{a[0], a[1], 0};
      o.routeTo = Geodetic{b[0], b[1], 0};
    }
    // A kind, or a vector file (anything that looks like a path: the tool reads it).
    for (const std::string& kind : cli::splitList(features)) {
      const bool path = kind.find_first_of("/.") != std::string::npos;
      o.features.push_back(path ? kind : cli::chooseValue("--features", kind, kFeatureKinds));
    }
    if (o.features.empty()) throw cli::UsageError("--features: give at least one of route, roads, pistes, lifts or a file");
  });
  if (exit) return *exit;
  o.tiles = tiles;
  o.dem = dem;
  o.roads = roads;
  o.osm = osm;
  o.outDir = out;

  cli::ExitCode failure = cli::ExitCode::Internal;
  const auto r = runPanorama(o, &failure);
  if (!r.ok()) {
    std::fprintf(stderr, "clearroute-panorama: error: %s\n", r.errors.joinedErrors().c_str());
    return cli::exitStatus(failure);
  }
  const PanoramaToolSummary& s = *r.value;
  for (const auto& w : s.warnings) std::fprintf(stderr, "clearroute-panorama: warning: %s\n", w.c_str());
  std::printf(
      "clearroute-panorama: features visible %.1f %% before, %.1f %% after (%d samples); E_curv %.4g, E_tang %.4g, "
      "E_occ %.4g -> %.4g; %d L-BFGS iterations, solver %.1f s, total %.1f s. Metrics: %s\n",
      100 * s.before.fraction(), 100 * s.after.fraction(), s.before.samples, s.energiesAfter.curvature,
      s.energiesAfter.tangential, s.energiesBefore.occlusion, s.energiesAfter.occlusion, s.iterations, s.solverSeconds,
      s.totalSeconds, s.metrics.string().c_str());
  return 0;
}
