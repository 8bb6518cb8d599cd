// clearroute-bake command line: the conventions every tool shares (cli/command_line.h), then one
// call of runBake, inspectTileset, or of a sharded bake's writeShardPlan, bakeShard, mergeShards. Catches BakeError once and exits with its code (the table
// of cli/exit_codes.h).
#include "bake.h"
#include "bake_error.h"
#include "bake_shard.h"
#include "command_line.h"
#include "inspect.h"
#include "library_versions.h"
#include "merge_shards.h"
#include "plan_shards.h"

#include <cpl_conv.h>

#include <cmath>
#include <cstdio>
#include <exception>
#include <filesystem>
#include <functional>

namespace {

using namespace clearroute;

void printReport(const std::filesystem::path& outDir, const bake::BakeReport& r) {
  std::printf("clearroute-bake: %d tiles (%d written, %d kept; %d of level 0, %d partial; %d levels) in %s, CRS %s, "
              "%lld grid vertices\n",
              r.tilesTotal, r.tilesWritten, r.tilesResumed, r.levelZeroTiles, r.tilesPartial, r.levels,
              (outDir / "tiles").c_str(), r.crsName.c_str(), static_cast<long long>(r.gridVertices));
  std::printf("  DEM under the baked area: %lld posts (of %lld in the file), %lld voids; %lld grid vertices filled by "
              "interpolation; heights %.1f .. %.1f m\n",
              static_cast<long long>(r.sourcePosts), static_cast<long long>(r.sourceFilePosts),
              static_cast<long long>(r.sourceVoidPosts), static_cast<long long>(r.filledVertices), r.heightMinM,
              r.heightMaxM);
  std::printf("  %.2f s, %.2f M grid vertices/s; %.1f MB of tiles written (tiles: %.1f MB level 0, %.1f MB levels 1 and "
              "up)",
              r.seconds, static_cast<double>(r.gridVertices) / r.seconds / 1e6,
              static_cast<double>(r.tileBytesWritten) / 1e6, static_cast<double>(r.levelZeroBytes) / 1e6,
              static_cast<double>(r.coarseBytes) / 1e6);
  if (r.routingGraphBytes > 0) std::printf(", %.1f MB routing graph", static_cast<double>(r.routingGraphBytes) / 1e6);
  std::printf("\n  %lld terrain landmarks\n", static_cast<long long>(r.terrainLandmarks));
  if (r.roadWays > 0)
    std::printf(
        "  roads: %lld ways, %.1f km (%lld ways clipped at the DEM edge), %lld junctions, %lld dead ends, %lld tunnel edges\n"
        "  road landmarks: %lld curvature extrema, %lld inflections, %lld dead ends, %lld junctions\n",
        static_cast<long long>(r.roadWays), r.roadKm, static_cast<long long>(r.roadWaysClipped),
        static_cast<long long>(r.junctions), static_cast<long long>(r.deadEnds), static_cast<long long>(r.tunnelEdges),
        static_cast<long long>(r.roadLandmarksByKind[1]), static_cast<long long>(r.roadLandmarksByKind[2]),
        static_cast<long long>(r.roadLandmarksByKind[3]), static_cast<long long>(r.roadLandmarksByKind[4]));
  const bake::RoadReadStats& o = r.roadStats;
  if (o.nodesDuplicated + o.waysDuplicated + o.nodesInvalid > 0)
    std::printf("  OSM oddities: %lld node ids repeated with other coordinates, %lld way ids repeated (dropped), %lld nodes "
                "with an invalid location (%lld ways dropped)\n",
                static_cast<long long>(o.nodesDuplicated), static_cast<long long>(o.waysDuplicated),
                static_cast<long long>(o.nodesInvalid), static_cast<long long>(o.waysInvalidNode));
}

// --layout cesium-terrain: the quadtree's levels and their measured errors.
void printTerrainReport(const std::filesystem::path& outDir, const bake::BakeReport& r) {
  const bake::TerrainLayoutReport& t = *r.terrain;
  std::string levels;
  for (const auto& [level, n] : t.tilesByLevel) levels += " " + std::to_string(level) + ":" + std::to_string(n);
  std::string errors;
  for (const auto& [level, e] : t.geometricErrorByLevel)
    if (level < t.finestLevel) errors += " " + std::to_string(level) + ":" + std::to_string(static_cast<int>(std::ceil(e)));
  std::printf(
      "clearroute-bake: CesiumJS terrain in %s: %d tiles (level:tiles%s), %d subtrees, finest level %d from %d level-0 "
      "tiles, CRS %s\n"
      "  DEM: %lld posts, %lld voids; heights %.1f .. %.1f m\n"
      "  measured error of the coarse levels, m (level:error):%s; finest level's positions within %.3f m\n"
      "  %.2f s, %.1f MB written\n",
      (outDir / "tileset.json").c_str(), t.tiles, levels.c_str(), t.subtrees, t.finestLevel, r.levelZeroTiles,
      r.crsName.c_str(), static_cast<long long>(r.sourcePosts), static_cast<long long>(r.sourceVoidPosts), r.heightMinM,
      r.heightMaxM, errors.c_str(), t.finestQuantizationErrorM, r.seconds, static_cast<double>(t.bytes) / 1e6);
}

// A finished bake's warnings and report (unless quiet), then its exit status: a road file that
// could not be used is the roads' error (the terrain is baked and valid; the roads are not in it).
int reportBake(const std::filesystem::path& outDir, bool quiet, const bake::BakeReport& r) {
  if (!quiet) {
    for (const auto& w : r.warnings) std::fprintf(stderr, "clearroute-bake: warning: %s\n", w.c_str());
    if (r.terrain) printTerrainReport(outDir, r);
    else printReport(outDir, r);
  }
  if (r.roadsError) {
    std::fprintf(stderr, "clearroute-bake: error: %s; the terrain was baked without roads\n", r.roadsError->what());
    return cli::exitStatus(r.roadsError->code());
  }
  return 0;
}

// Runs one command under the bake's error policy: a BakeError is one line and its exit code.
int runCommand(const std::function<int()>& command) {
  try {
    return command();
  } catch (const bake::BakeError& e) {
    std::fprintf(stderr, "clearroute-bake: error: %s\n", e.what());
    return cli::exitStatus(e.code());
  } catch (const std::exception& e) {
    std::fprintf(stderr, "clearroute-bake: internal error: %s\n", e.what());
    return cli::exitStatus(cli::ExitCode::Internal);
  }
}

}  // namespace

int main(int argc, char** argv) {
  using namespace clearroute::bake;
  BakeSettings s;
  CLI::App app{"clearroute-bake: DEM rasters in, Draco glTF terrain tiles under a 3D Tiles 1.1 tileset out",
               "clearroute-bake"};
  cli::LibraryVersions libraries = bakeLibraryVersions();
  for (auto& l : cli::runtimeLibraryVersions()) libraries.push_back(std::move(l));
  cli::addVersionFlag(app, libraries);
  app.require_subcommand(0, 1);
  std::vector<std::string> dems, config;
  std::string out, roads, classes;
  std::vector<double> bbox, plausible;
  app.add_option("--dem", dems,
                 "DEM raster(s) GDAL can read (SRTM .hgt, GeoTIFF, VRT, ASCII grid), or a GDAL /vsi path "
                 "(/vsigzip/, /vsizip/, /vsicurl/...); several form a mosaic (required)");
  app.add_option("--out", out, "output directory (tileset.json, tiles/, routing_graph.bin) (required)");
  app.add_option("--roads", roads, "road network: OSM PBF/XML, or any OGR vector file (GeoJSON, GeoPackage, Shapefile)");
  app.add_option("--road-classes", classes, "comma-separated highway=* classes to keep (default: drivable classes)");
  app.add_option("--view-directions", s.silhouettes.directionCount, "terrain landmark view directions (0: no terrain landmarks, at most 128)")
      ->capture_default_str();
  app.add_option("--silhouette-sigma", s.silhouettes.smoothingSigmaM, "Gaussian pre-filter of the terrain, metres (0: none)")
      ->capture_default_str();
  app.add_option("--landmark-spacing", s.silhouettes.minSpacingM, "minimum spacing of terrain landmarks, metres (> 0)")
      ->capture_default_str();
  app.add_option("--grid", s.gridSpacingM, "grid spacing in metres")->capture_default_str();
  app.add_option("--crs", s.crs, "projected metric CRS, e.g. EPSG:32631 (default: UTM zone of the DEM centre)");
  app.add_option("--tile-cells", s.tileCells, "cells per tile side (1 .. 1024)")->capture_default_str();
  app.add_option("--bbox", bbox, "bake only the tiles that meet west,south,east,north (WGS84 degrees)")->delimiter(',')->expected(4);
  app.add_option("--position-step", s.positionStepM, "position lattice step in metres, a power of two <= 0.5")
      ->capture_default_str();
  app.add_option("--void-search", s.voidSearchCells, "largest void gap filled, in cells along each ray (0 .. 256)")
      ->capture_default_str();
  app.add_option("--threads", s.threads, "worker threads (default: all cores)");
  app.add_option("--max-cells", s.maxGridCells, "refuse grids of more cells than this")->capture_default_str();
  app.add_option("--plausible-heights", plausible,
                 "MIN,MAX metres: heights outside warn, most of the DEM outside fails (default -500,9000)")
      ->delimiter(',')
      ->expected(2);
  app.add_option("--config", config, "KEY VALUE: a GDAL configuration option (repeatable), as in GDAL's tools")
      ->expected(2)
      ->type_name("KEY VALUE");
  app.add_option("--tile-budget-mb", s.tileBudgetMb,
                 "warn about tiles that decode to more than this many MB (a runtime tile cache budget)")
      ->capture_default_str();
  app.add_option("--levels", s.levels, "levels of the pyramid (0: up to one tile; 1: level 0 only)")->capture_default_str();
  std::string simplify = "meshopt";
  app.add_option("--simplify", simplify, "how coarse levels are simplified: meshopt, openmesh or grid")
      ->check(CLI::IsMember({"meshopt", "openmesh", "grid"}))
      ->capture_default_str();
  std::string layout = "tileset";
  app.add_option("--layout", layout, "what --out receives: tileset (3D Tiles of clearroute tiles) or cesium-terrain "
                                     "(CesiumJS globe terrain, terrain only)")
      ->check(CLI::IsMember({"tileset", "cesium-terrain"}))
      ->capture_default_str();
  std::string codec = "draco";
  app.add_option("--codec", codec, "tile geometry codec: draco (smallest) or meshopt (fastest to decode)")
      ->check(CLI::IsMember({"draco", "meshopt"}))
      ->capture_default_str();
  app.add_flag("--resume", s.resume, "keep tiles already complete and valid for the same inputs and settings");
  bool noProgress = false;
  app.add_flag("--no-progress", noProgress, "no progress bar, even on a terminal (log lines instead)");
  app.add_flag("-q,--quiet", s.quiet, "print nothing but errors");
  CLI::App* inspect = app.add_subcommand("inspect", "per-tile and total counts of a baked tileset");
  std::string inspectDir;
  bool inspectJson = false;
  inspect->add_option("DIR", inspectDir, "a directory holding tileset.json");
  inspect->add_flag("--json", inspectJson, "machine-readable output");
  // A sharded bake (README "Sharded bakes"): plan takes every bake option (they fall through to
  // the main command) and --out names the plan file; tiles and merge take the plan.
  CLI::App* plan = app.add_subcommand("plan", "cut a bake into shards: writes the plan (JSON) named by --out");
  plan->fallthrough();
  int shardCount = 0;
  std::string bakeDir, planPath;
  plan->add_option("--shards", shardCount, "number of shards, >= 1 (required)");
  plan->add_option("--bake-dir", bakeDir, "the final bake's directory, where merge publishes it (required)");
  CLI::App* tiles = app.add_subcommand("tiles", "bake one shard of a plan into DIR.shards/I beside its bake directory");
  tiles->fallthrough();
  int shardIndex = -1;
  tiles->add_option("--plan", planPath, "the plan file (required)");
  tiles->add_option("--shard", shardIndex, "the shard, 0 .. N - 1 (required)");
  CLI::App* merge = app.add_subcommand("merge", "check every shard of a plan and publish the bake they make");
  merge->fallthrough();
  merge->add_option("--plan", planPath, "the plan file (required)");
  const auto exit = cli::parse(app, argc, argv, [&] {
    if (*inspect) {
      if (inspectDir.empty()) throw cli::UsageError(cli::missingOptionsMessage({"DIR (clearroute-bake inspect DIR)"}));
      return;
    }
    if (cli::given(app, "--threads") && s.threads < 1)
      throw cli::UsageError("--threads " + std::to_string(s.threads) + ": must be at least 1 (leave it out for all cores)");
    if (*tiles || *merge) {
      std::vector<std::string> missing;
      if (planPath.empty()) missing.push_back("--plan");
      if (*tiles && !cli::given(*tiles, "--shard")) missing.push_back("--shard");
      if (!missing.empty()) throw cli::UsageError(cli::missingOptionsMessage(missing));
      return;
    }
    if (*plan) {
      std::vector<std::string> missing;
      for (const char* o : {"--dem", "--out"})
        if (!cli::given(app, o)) missing.push_back(o);
      if (!cli::given(*plan, "--shards")) missing.push_back("--shards");
      if (!cli::given(*plan, "--bake-dir")) missing.push_back("--bake-dir");
      if (!missing.empty()) throw cli::UsageError(cli::missingOptionsMessage(missing));
    } else {
      cli::requireOptions(app, {"--dem", "--out"});
    }
    if (!classes.empty()) {
      s.roadOptions.highwayClasses.clear();
      for (const std::string& c : cli::splitList(classes))
        s.roadOptions.highwayClasses.push_back(cli::chooseValue("--road-classes", c, knownHighwayClasses()));
      if (s.roadOptions.highwayClasses.empty()) throw cli::UsageError("--road-classes: give at least one class");
    }
    for (std::size_t k = 0; k < config.size(); k += 2)
      if (config[k].empty()) throw cli::UsageError("--config: the KEY of KEY VALUE is empty");
  });
  if (exit) return *exit;
  for (std::size_t k = 0; k + 1 < config.size(); k += 2) CPLSetConfigOption(config[k].c_str(), config[k + 1].c_str());

  if (*inspect) {
    return runCommand([&] {
      const InspectReport r = inspectTileset(inspectDir);
      std::fputs((inspectJson ? formatInspectJson(r) : formatInspectText(r)).c_str(), stdout);
      if (r.unreadableTiles > 0) {
        std::fprintf(stderr, "clearroute-bake: error: %s: %d tiles could not be read\n", inspectDir.c_str(), r.unreadableTiles);
        return cli::exitStatus(ExitCode::BadData);
      }
      return 0;
    });
  }
  if (*tiles) {
    return runCommand([&] {
      const ShardReport r = bakeShard(planPath, shardIndex, s.threads, !noProgress, s.quiet);
      if (!s.quiet)
        std::printf("clearroute-bake: shard %d of %d: %d tiles of %d blocks (%.1f MB) in %s, %.2f s\n", r.shard, r.shards,
                    r.tiles, r.blocks, static_cast<double>(r.tileBytes) / 1e6, r.dir.c_str(), r.seconds);
      return 0;
    });
  }
  if (*merge) {
    return runCommand([&] {
      const BakeReport r = mergeShards(planPath, s.threads, !noProgress, s.quiet);
      return reportBake(readPlan(planPath).settings.outDir, s.quiet, r);
    });
  }
  for (const auto& d : dems) s.demPaths.emplace_back(d);
  s.outDir = out;
  if (!bbox.empty()) s.bboxDeg = std::array<double, 4>{bbox[0], bbox[1], bbox[2], bbox[3]};
  if (!plausible.empty()) {
    s.heights.minPlausibleM = plausible[0];
    s.heights.maxPlausibleM = plausible[1];
  }
  s.codec = codec == "meshopt" ? TileCodec::Meshopt : TileCodec::Draco;
  s.layout = layout == "cesium-terrain" ? BakeLayout::CesiumTerrain : BakeLayout::Tileset;
  s.simplify = simplify == "openmesh" ? SimplifyMethod::OpenMesh : simplify == "grid" ? SimplifyMethod::Grid : SimplifyMethod::Meshopt;
  s.progressBar = !noProgress;
  s.roadsPath = roads;

  if (*plan) {
    s.outDir = bakeDir;
    return runCommand([&] {
      const ShardPlan written = writeShardPlan(s, shardCount, out);
      if (!s.quiet) {
        std::printf("clearroute-bake: plan %s: %d shards of blocks of level %d (tiles of levels 0 .. %d in the shards, "
                    "%d .. %d in merge) for %s\n",
                    out.c_str(), written.shardCount, written.blockLevel, written.blockLevel, written.blockLevel + 1,
                    written.topLevel, written.settings.outDir.c_str());
        for (std::size_t k = 0; k < written.shards.size(); ++k) {
          std::size_t n = 0;
          for (const TileBlock& b : written.shards[k]) n += b.tiles.size();
          std::printf("  shard %zu: %zu blocks, %zu level-0 tiles, %lld DEM posts with data\n", k, written.shards[k].size(),
                      n, static_cast<long long>(written.landPosts[k]));
        }
      }
      return 0;
    });
  }
  return runCommand([&] { return reportBake(s.outDir, s.quiet, runBake(s)); });
}
