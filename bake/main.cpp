// clearroute-bake command line. The only file that includes CLI11 (slow to compile).
// Catches BakeError once and maps it to the exit codes of bake_error.h.
#include "bake.h"
#include "bake_error.h"
#include "inspect.h"

#include <CLI/CLI.hpp>

#include <cstdio>
#include <exception>

int main(int argc, char** argv) {
  using namespace clearroute::bake;
  BakeSettings s;
  CLI::App app{"clearroute-bake: DEM rasters in, Draco glTF terrain tiles under a 3D Tiles 1.1 tileset out"};
  app.require_subcommand(0, 1);
  std::vector<std::string> dems;
  std::string out, roads, classes;
  std::vector<double> bbox;
  app.add_option("--dem", dems, "DEM raster(s) GDAL can read (SRTM .hgt, GeoTIFF, VRT, ASCII grid); several form a mosaic");
  app.add_option("--out", out, "output directory (tileset.json, tiles/, routing_graph.bin)");
  app.add_option("--roads", roads, "road network: OSM PBF/XML, or any OGR vector file (GeoJSON, GeoPackage, Shapefile)");
  app.add_option("--road-classes", classes, "comma-separated highway=* classes to keep (default: drivable classes)");
  app.add_option("--view-directions", s.silhouettes.directionCount, "terrain landmark view directions (0: no terrain landmarks, at most 128)")
      ->capture_default_str();
  app.add_option("--silhouette-sigma", s.silhouettes.smoothingSigmaM, "Gaussian pre-filter of the terrain, metres")
      ->capture_default_str();
  app.add_option("--landmark-spacing", s.silhouettes.minSpacingM, "minimum spacing of terrain landmarks, metres")
      ->capture_default_str();
  app.add_option("--grid", s.gridSpacingM, "grid spacing in metres")->capture_default_str();
  app.add_option("--crs", s.crs, "projected metric CRS, e.g. EPSG:32631 (default: UTM zone of the DEM centre)");
  app.add_option("--tile-cells", s.tileCells, "cells per tile side")->capture_default_str();
  app.add_option("--bbox", bbox, "bake only the tiles that meet west,south,east,north (WGS84 degrees)")->delimiter(',')->expected(4);
  app.add_option("--position-step", s.positionStepM, "position lattice step in metres, a power of two <= 0.5")
      ->capture_default_str();
  app.add_option("--void-search", s.voidSearchCells, "largest void gap filled, in cells along each ray")
      ->capture_default_str();
  app.add_option("--levels", s.levels, "levels of the pyramid (0: up to one tile; 1: level 0 only)")->capture_default_str();
  std::string simplify = "meshopt";
  app.add_option("--simplify", simplify, "how coarse levels are simplified: meshopt, openmesh or grid")
      ->check(CLI::IsMember({"meshopt", "openmesh", "grid"}))
      ->capture_default_str();
  std::string codec = "draco";
  app.add_option("--codec", codec, "tile geometry codec: draco (smallest) or meshopt (fastest to decode)")
      ->check(CLI::IsMember({"draco", "meshopt"}))
      ->capture_default_str();
  app.add_option("--threads", s.threads, "worker threads (0: all cores)")->capture_default_str();
  app.add_flag("--resume", s.resume, "keep tiles already complete and valid for the same inputs and settings");
  bool quiet = false;
  app.add_flag("--no-progress", quiet, "no progress bar, even on a terminal");
  CLI::App* inspect = app.add_subcommand("inspect", "per-tile and total counts of a baked tileset");
  std::string inspectDir;
  bool inspectJson = false;
  inspect->add_option("DIR", inspectDir, "a directory holding tileset.json")->required();
  inspect->add_flag("--json", inspectJson, "machine-readable output");
  try {
    app.parse(argc, argv);
    if (!*inspect && (dems.empty() || out.empty())) throw CLI::RequiredError("--dem and --out");
  } catch (const CLI::ParseError& e) {
    const int code = app.exit(e);
    return code == 0 ? 0 : static_cast<int>(ExitCode::Usage);
  }

  if (*inspect) {
    try {
      const InspectReport r = inspectTileset(inspectDir);
      std::fputs((inspectJson ? formatInspectJson(r) : formatInspectText(r)).c_str(), stdout);
      if (r.unreadableTiles > 0) {
        std::fprintf(stderr, "clearroute-bake: error: %s: %d tiles could not be read\n", inspectDir.c_str(), r.unreadableTiles);
        return static_cast<int>(ExitCode::BadData);
      }
      return 0;
    } catch (const BakeError& e) {
      std::fprintf(stderr, "clearroute-bake: error: %s\n", e.what());
      return static_cast<int>(e.code());
    }
  }
  for (const auto& d : dems) s.demPaths.emplace_back(d);
  s.outDir = out;
  if (!bbox.empty()) s.bboxDeg = std::array<double, 4>{bbox[0], bbox[1], bbox[2], bbox[3]};
  s.progressBar = !quiet;
  s.simplify = simplify == "openmesh" ? SimplifyMethod::OpenMesh : simplify == "grid" ? SimplifyMethod::Grid : SimplifyMethod::Meshopt;
  s.codec = codec == "meshopt" ? TileCodec::Meshopt : TileCodec::Draco;
  s.roadsPath = roads;
  if (!classes.empty()) {
    s.roadOptions.highwayClasses.clear();
    for (std::size_t at = 0; at <= classes.size();) {
      const std::size_t comma = std::min(classes.find(',', at), classes.size());
      if (comma > at) s.roadOptions.highwayClasses.push_back(classes.substr(at, comma - at));
      at = comma + 1;
    }
  }

  try {
    const BakeReport r = runBake(s);
    for (const auto& w : r.warnings) std::fprintf(stderr, "clearroute-bake: warning: %s\n", w.c_str());
    std::printf(
        "clearroute-bake: %d tiles (%d written, %d kept; %d of level 0, %d partial; %d levels) in %s, CRS %s, %lld grid vertices\n"
        "  DEM: %lld posts, %lld voids; %lld grid vertices filled by interpolation; heights %.1f .. %.1f m\n"
        "  %.2f s, %.2f M grid vertices/s, %.1f MB written to %s (tiles: %.1f MB level 0, %.1f MB levels 1 and up)\n",
        r.tilesTotal, r.tilesWritten, r.tilesResumed, r.levelZeroTiles, r.tilesPartial, r.levels, (s.outDir / "tiles").c_str(),
        r.crsName.c_str(),
        static_cast<long long>(r.gridVertices), static_cast<long long>(r.sourcePosts),
        static_cast<long long>(r.sourceVoidPosts), static_cast<long long>(r.filledVertices), r.heightMinM,
        r.heightMaxM, r.seconds, static_cast<double>(r.gridVertices) / r.seconds / 1e6,
        static_cast<double>(r.bytesWritten) / 1e6, (s.outDir / "tileset.json").c_str(), static_cast<double>(r.levelZeroBytes) / 1e6,
        static_cast<double>(r.coarseBytes) / 1e6);
    std::printf("  %lld terrain landmarks\n", static_cast<long long>(r.terrainLandmarks));
    if (r.roadWays > 0)
      std::printf(
          "  roads: %lld ways, %.1f km (%lld ways clipped at the DEM edge), %lld junctions, %lld dead ends, %lld tunnel edges\n"
          "  road landmarks: %lld curvature extrema, %lld inflections, %lld dead ends, %lld junctions\n",
          static_cast<long long>(r.roadWays), r.roadKm, static_cast<long long>(r.roadWaysClipped),
          static_cast<long long>(r.junctions), static_cast<long long>(r.deadEnds), static_cast<long long>(r.tunnelEdges),
          static_cast<long long>(r.roadLandmarksByKind[1]), static_cast<long long>(r.roadLandmarksByKind[2]),
          static_cast<long long>(r.roadLandmarksByKind[3]), static_cast<long long>(r.roadLandmarksByKind[4]));
    if (r.roadsError) {
      // The terrain is baked and valid; the roads are not in it.
      std::fprintf(stderr, "clearroute-bake: error: %s; the terrain was baked without roads\n", r.roadsError->what());
      return static_cast<int>(r.roadsError->code());
    }
    return 0;
  } catch (const BakeError& e) {
    std::fprintf(stderr, "clearroute-bake: error: %s\n", e.what());
    return static_cast<int>(e.code());
  } catch (const std::exception& e) {
    std::fprintf(stderr, "clearroute-bake: internal error: %s\n", e.what());
    return static_cast<int>(ExitCode::Internal);
  }
}
