// clearroute-bake command line. The only file that includes CLI11 (slow to compile).
// Catches BakeError once and maps it to the exit codes of bake_error.h.
#include "bake.h"
#include "bake_error.h"

#include <CLI/CLI.hpp>

#include <cstdio>
#include <exception>

int main(int argc, char** argv) {
  using namespace clearroute::bake;
  BakeSettings s;
  CLI::App app{"clearroute-bake: DEM rasters in, Draco glTF terrain tiles under a 3D Tiles 1.1 tileset out"};
  std::vector<std::string> dems;
  std::string out;
  std::vector<double> bbox;
  app.add_option("--dem", dems, "DEM raster(s) GDAL can read (SRTM .hgt, GeoTIFF, VRT, ASCII grid); several form a mosaic")
      ->required();
  app.add_option("--out", out, "output directory (tileset.json, tiles/)")->required();
  app.add_option("--grid", s.gridSpacingM, "grid spacing in metres")->capture_default_str();
  app.add_option("--crs", s.crs, "projected metric CRS, e.g. EPSG:32631 (default: UTM zone of the DEM centre)");
  app.add_option("--tile-cells", s.tileCells, "cells per tile side")->capture_default_str();
  app.add_option("--bbox", bbox, "bake only west,south,east,north (WGS84 degrees)")->delimiter(',')->expected(4);
  app.add_option("--position-step", s.positionStepM, "Draco position quantisation step in metres (<= 0.5)")
      ->capture_default_str();
  app.add_option("--void-search", s.voidSearchCells, "largest void gap filled, in cells along each ray")
      ->capture_default_str();
  app.add_option("--threads", s.threads, "worker threads (0: all cores)")->capture_default_str();
  app.add_flag("--resume", s.resume, "keep tiles already complete and valid for the same inputs and settings");
  bool quiet = false;
  app.add_flag("--no-progress", quiet, "no progress bar, even on a terminal");
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    const int code = app.exit(e);
    return code == 0 ? 0 : static_cast<int>(ExitCode::Usage);
  }
  for (const auto& d : dems) s.demPaths.emplace_back(d);
  s.outDir = out;
  if (!bbox.empty()) s.bboxDeg = std::array<double, 4>{bbox[0], bbox[1], bbox[2], bbox[3]};
  s.progressBar = !quiet;

  try {
    const BakeReport r = runBake(s);
    std::printf(
        "clearroute-bake: %d tiles (%d written, %d kept) in %s, CRS %s, %lld grid vertices\n"
        "  DEM: %lld posts, %lld voids; %lld grid vertices filled by interpolation; heights %.1f .. %.1f m\n"
        "  %.2f s, %.2f M grid vertices/s, %.1f MB written to %s\n",
        r.tilesTotal, r.tilesWritten, r.tilesResumed, (s.outDir / "tiles").c_str(), r.crsName.c_str(),
        static_cast<long long>(r.gridVertices), static_cast<long long>(r.sourcePosts),
        static_cast<long long>(r.sourceVoidPosts), static_cast<long long>(r.filledVertices), r.heightMinM,
        r.heightMaxM, r.seconds, static_cast<double>(r.gridVertices) / r.seconds / 1e6,
        static_cast<double>(r.bytesWritten) / 1e6, (s.outDir / "tileset.json").c_str());
    return 0;
  } catch (const BakeError& e) {
    std::fprintf(stderr, "clearroute-bake: error: %s\n", e.what());
    return static_cast<int>(e.code());
  } catch (const std::exception& e) {
    std::fprintf(stderr, "clearroute-bake: internal error: %s\n", e.what());
    return static_cast<int>(ExitCode::Internal);
  }
}
