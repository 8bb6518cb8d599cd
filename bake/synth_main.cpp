// clearroute-synth command line: writes the synthetic region (dem.tif, roads.osm, routes.json).
// Every file is written under a temporary name and renamed into place. On failure: one line on
// stderr naming the file and the problem, exit code 1 (2 for a bad command line).
#include "synth_region.h"

#include <cpl_error.h>
#include <CLI/CLI.hpp>

#include <chrono>
#include <cstdio>
#include <exception>
#include <filesystem>
#include <system_error>

int main(int argc, char** argv) {
  using namespace clearroute::synth;
  SynthOptions opt;
  std::string out;
  bool noRoads = false;
  CLI::App app{"clearroute-synth: writes the deterministic synthetic mountain region (UTM 31N)"};
  app.add_option("--out", out, "output directory (dem.tif, roads.osm, routes.json)")->required();
  app.add_option("--cells", opt.cells, "DEM width and height in cells")->capture_default_str();
  app.add_option("--spacing", opt.spacingM, "cell size in metres")->capture_default_str();
  app.add_flag("--no-roads", noRoads, "write only dem.tif (the terrain keeps its road benches)");
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e) == 0 ? 0 : 2;
  }
  opt.roads = !noRoads;
  CPLSetErrorHandler(CPLQuietErrorHandler);  // GDAL's messages go into our one error line

  const std::filesystem::path dir(out);
  const std::filesystem::path dem = dir / "dem.tif", osm = dir / "roads.osm", routes = dir / "routes.json";
  try {
    std::error_code ec;
    std::filesystem::create_directories(dir, ec);
    if (ec || !std::filesystem::is_directory(dir))
      throw SynthError(dir, "cannot create output directory" + (ec ? ": " + ec.message() : std::string()));
    if (opt.roads) checkRoadsInsideDem(opt, osm);  // fail before the long DEM write

    const auto t0 = std::chrono::steady_clock::now();
    const DemSummary d = writeDem(opt, dem);
    const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    std::printf(
        "clearroute-synth: wrote %s: %d x %d cells of %g m (%.1f km square), EPSG:%d, Float32 %s, "
        "heights %.1f .. %.1f m, %.1f MB, %.2f s\n",
        dem.c_str(), d.width, d.height, opt.spacingM, d.width * opt.spacingM / 1000, kEpsg,
        d.compressed ? "DEFLATE" : "uncompressed", d.minM, d.maxM,
        static_cast<double>(std::filesystem::file_size(dem)) / 1e6, seconds);

    if (opt.roads) {
      const RoadNetwork& net = roadNetwork();
      writeTextFile(osm, osmXml(net));
      std::printf("clearroute-synth: wrote %s: %zu nodes, %zu ways\n", osm.c_str(), net.nodes.size(), net.ways.size());
      writeTextFile(routes, routesJson(net));
      const auto p = routePoints(net, net.passRoute);
      std::printf("clearroute-synth: wrote %s: route %d \"%s\", nodes %lld -> %lld, %.1f m, %d hairpins\n",
                  routes.c_str(), net.passRoute.id, net.passRoute.name.c_str(),
                  static_cast<long long>(net.nodes[net.passRoute.nodes.front()].id),
                  static_cast<long long>(net.nodes[net.passRoute.nodes.back()].id), polylineLengthM(p),
                  countHairpins(p));
    }
    return 0;
  } catch (const SynthError& e) {
    std::fprintf(stderr, "clearroute-synth: error: %s\n", e.what());
    return 1;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "clearroute-synth: internal error: %s\n", e.what());
    return 1;
  }
}
