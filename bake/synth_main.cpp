// clearroute-synth command line: writes the synthetic region (dem.tif, roads.osm, routes.json).
// Every file is written under a temporary name and renamed into place. On failure: one line on
// stderr naming the file and the problem, and the exit code of its class (cli/exit_codes.h): 2
// for a bad command line or option value, 8 when an output cannot be written.
#include "command_line.h"
#include "synth_region.h"

#include <cpl_error.h>
#include <gdal.h>

#include <chrono>
#include <cstdio>
#include <exception>
#include <filesystem>
#include <system_error>

int main(int argc, char** argv) {
  using namespace clearroute;
  using namespace clearroute::synth;
  SynthOptions opt;
  std::string out;
  bool noRoads = false;
  CLI::App app{"clearroute-synth: writes the deterministic synthetic mountain region (UTM 31N)", "clearroute-synth"};
  cli::LibraryVersions libraries{{"GDAL", GDALVersionInfo("RELEASE_NAME")}};
  for (auto& l : cli::runtimeLibraryVersions()) libraries.push_back(std::move(l));
  cli::addVersionFlag(app, libraries);
  app.add_option("--out", out, "output directory (dem.tif, roads.osm, routes.json) (required)");
  app.add_option("--cells", opt.cells, "DEM width and height in cells (1 .. 50000)")->capture_default_str();
  app.add_option("--spacing", opt.spacingM, "cell size in metres (0.1 .. 10000)")->capture_default_str();
  app.add_flag("--no-roads", noRoads, "write only dem.tif (the terrain keeps its road benches)");
  const auto exit = cli::parse(app, argc, argv, [&] {
    cli::requireOptions(app, {"--out"});
    opt.roads = !noRoads;
    const std::filesystem::path dem = std::filesystem::path(out) / "dem.tif";
    try {
      validate(opt, dem);
      if (opt.roads) checkRoadsInsideDem(opt, std::filesystem::path(out) / "roads.osm");
    } catch (const SynthError& e) {
      throw cli::UsageError(e.what());
    }
  });
  if (exit) return *exit;
  CPLSetErrorHandler(CPLQuietErrorHandler);  // GDAL's messages go into our one error line

  const std::filesystem::path outDir(out);
  const std::filesystem::path dem = outDir / "dem.tif", osm = outDir / "roads.osm", routes = outDir / "routes.json";
  try {
    std::error_code ec;
    std::filesystem::create_directories(outDir, ec);
    if (ec || !std::filesystem::is_directory(outDir))
      throw SynthError(outDir, "cannot create output directory" + (ec ? ": " + ec.message() : std::string()));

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
    // The options were checked above: what is left is writing the outputs.
    std::fprintf(stderr, "clearroute-synth: error: %s\n", e.what());
    return cli::exitStatus(cli::ExitCode::OutputUnwritable);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "clearroute-synth: internal error: %s\n", e.what());
    return cli::exitStatus(cli::ExitCode::Internal);
  }
}
