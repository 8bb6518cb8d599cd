// The bake driver: the stages in order, top to bottom. Each tile is independent once the grid
// is planned, so tiles run in parallel; everything a tile needs is a pure function of the DEM and
// the plan, which makes the output byte-identical whatever the thread count or order, and
// whether one process bakes it or shards do (plan_shards.h, bake_shard.h, merge_shards.h: the
// single bake is the plan of one shard, through the same stages, in memory).
#include "bake.h"

#include "bake_blocks.h"
#include "bake_error.h"
#include "build_terrain_levels.h"
#include "check_settings.h"
#include "cut_terrain.h"
#include "finish_bake.h"
#include "keep_tiles.h"
#include "lock_output.h"
#include "open_dem.h"
#include "plan_shards.h"
#include "prepare_bake.h"
#include "progress.h"
#include "publish_bake.h"
#include "write_cesium_terrain.h"

#include <nlohmann/json.hpp>
#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>

#include <algorithm>
#include <chrono>
#include <map>
#include <set>
#include <thread>

namespace clearroute::bake {
namespace {

// --layout cesium-terrain (docs/design/cesium-terrain.md): the ordinary level-0 bake into a
// directory beside --out, its surface re-cut along the geographic quadtree (cut_terrain), the
// coarse levels up to the two roots (build_terrain_levels), the tiles, subtrees and tileset.json
// (write_cesium_terrain) into a staging directory that replaces --out in one step, then the
// level-0 directory removed. A failed bake leaves --out as it was and the level-0 directory (for
// --resume).
constexpr const char* kTerrainStagingName = ".cesium-terrain-level0";
/// Deepest finest level accepted (tiles of 1.2 m at level 24): beyond it a grid is not a DEM.
constexpr int kMaxTerrainLevel = 24;

BakeReport runCesiumTerrainBake(const BakeSettings& settings) {
  const auto start = std::chrono::steady_clock::now();
  if (!settings.roadsPath.empty())
    throw BakeError(ExitCode::Usage, "bake", "", "--roads is not used by --layout cesium-terrain (terrain only)");
  if (settings.outDir.empty()) throw BakeError(ExitCode::Usage, "bake", "", "no --out given");
  checkSettings(settings);
  const OutputLock lock = lockOutput(settings.outDir);

  // 1. The level-0 tiles, beside the output (a bake of their own, with its own lock and staging):
  //    no pyramid, no landmarks (the terrain carries neither).
  BakeSettings level0 = settings;
  level0.layout = BakeLayout::Tileset;
  level0.outDir = besideOutput(resolvedOutputDirectory(settings.outDir), kTerrainStagingName);
  level0.levels = 1;
  level0.silhouettes.directionCount = 0;
  BakeReport report = runBake(level0);
  std::vector<std::filesystem::path> paths;
  for (const auto& entry : std::filesystem::directory_iterator(level0.outDir / "tiles" / "0"))
    if (entry.path().extension() == ".glb") paths.push_back(entry.path());
  std::sort(paths.begin(), paths.end());

  // 2. The finest level: the quadtree level whose tiles are about as tall as a bake tile; its
  //    tiles that the level-0 surface covers wholly, cut from it.
  const std::vector<GeoMesh> surface = readLevelZeroSurface(paths);
  const int finest = levelForTileHeight(settings.tileCells * settings.gridSpacingM);
  if (finest > kMaxTerrainLevel)
    throw BakeError(ExitCode::Usage, "bake", "", "--grid x --tile-cells gives terrain tiles finer than level " +
                                                     std::to_string(kMaxTerrainLevel));
  std::set<GeoTile> candidates;
  for (const GeoMesh& m : surface) {
    const GeoTile sw = tileAt(finest, m.bounds.west, m.bounds.south), ne = tileAt(finest, m.bounds.east, m.bounds.north);
    for (int y = sw.y; y <= ne.y; ++y)
      for (int x = sw.x; x <= ne.x; ++x) candidates.insert({sw.root, finest, x, y});
  }
  const std::vector<GeoTile> finestTiles(candidates.begin(), candidates.end());
  std::vector<TerrainSurface> cuts(finestTiles.size());
  const int threads = settings.threads > 0 ? settings.threads : static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  tbb::task_arena arena(threads);
  arena.execute([&] {
    tbb::parallel_for(std::size_t{0}, finestTiles.size(),
                      [&](std::size_t k) { cuts[k] = cutTerrainTile(surface, tileRectangle(finestTiles[k])); });
  });
  std::map<GeoTile, TerrainTile> tiles;
  for (std::size_t k = 0; k < finestTiles.size(); ++k)
    if (coversRectangle(cuts[k])) tiles[finestTiles[k]] = {std::move(cuts[k]), 0.0};
  if (tiles.empty())
    throw BakeError(ExitCode::EmptyIntersection, "cut_terrain", "",
                    "the baked area covers no whole terrain tile of level " + std::to_string(finest));

  // 3. Every ancestor up to the two roots (the provider needs the whole chain), sampled from the
  //    level-0 surface and simplified.
  std::set<GeoTile> coarse = {{0, 0, 0, 0}, {1, 0, 0, 0}};
  for (const auto& [t, tile] : tiles)
    for (GeoTile a = t; a.level > 0;) coarse.insert(a = parentTile(a));
  const std::vector<GeoTile> coarseTiles(coarse.begin(), coarse.end());
  std::vector<CoarseTerrainTile> built(coarseTiles.size());
  const SurfaceSampler sampler(surface);
  TerrainLevelOptions options;
  options.method = settings.simplify;
  options.maxErrorCells = settings.lodMaxErrorCells;
  arena.execute([&] {
    tbb::parallel_for(std::size_t{0}, coarseTiles.size(),
                      [&](std::size_t k) { built[k] = buildCoarseTerrainTile(sampler, coarseTiles[k], options); });
  });
  for (std::size_t k = 0; k < coarseTiles.size(); ++k)
    tiles[coarseTiles[k]] = {std::move(built[k].surface), built[k].geometricErrorM};

  // 4. Tiles, subtrees and tileset.json; then the staging directory goes.
  const nlohmann::json extras = {{"layout", "cesium-terrain"},
                                 {"finest_level", finest},
                                 {"level0_tiles", paths.size()},
                                 {"grid_spacing_m", settings.gridSpacingM},
                                 {"tile_cells", settings.tileCells},
                                 {"coarse_grid_cells", options.gridCells},
                                 {"stated_error_cells", options.maxErrorCells}};
  // Into a staging directory, swapped in whole at the end like the tileset layout (publish_bake.h).
  const Staging staging = prepareStaging(settings.outDir, false);
  const TerrainWriteReport written = writeCesiumTerrain(staging.dir, tiles, finest + 1, extras.dump());
  publishBake(staging);
  std::filesystem::remove_all(level0.outDir);

  TerrainLayoutReport terrain;
  terrain.finestLevel = finest;
  terrain.tiles = written.tiles;
  terrain.subtrees = written.subtrees;
  for (const auto& [level, n] : written.tilesByLevel) terrain.tilesByLevel.push_back({level, n});
  terrain.finestQuantizationErrorM = written.quantizationErrorByLevel.at(finest);
  for (const auto& [level, e] : written.geometricErrorByLevel) terrain.geometricErrorByLevel.push_back({level, e});
  terrain.bytes = written.bytes;
  report.terrain = terrain;
  report.bytesWritten = written.bytes;
  report.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return report;
}

}  // namespace

BakeReport runBake(const BakeSettings& settings) {
  if (settings.layout == BakeLayout::CesiumTerrain) return runCesiumTerrainBake(settings);
  const auto start = std::chrono::steady_clock::now();
  setUpGdal();

  // 1. Settings and inputs, checked before anything is written.
  checkSettings(settings);
  DemSource dem = openDem(settings.demPaths);
  const OutputLock lock = lockOutput(settings.outDir);

  // 2. The grid, the roads (placed on the terrain, each tile's share cut) and the bake's identity.
  const PreparedBake bake = prepareBake(settings, std::move(dem), true);

  // 3. The plan of one shard: every block, in one process (plan_shards.h).
  const ShardPlan plan = planShards(bake, 1);

  // 4. Tiles, in parallel, into the staging directory: the previous bake stays whole and
  //    readable until the new one is published (step 5).
  const Staging staging = prepareStaging(settings.outDir, settings.resume);
  KeptTiles kept(staging, settings.resume);
  makeLevelDirectories(staging.tilesDir(), bake.topLevel);
  Progress progress(tilesAtLevels(bake.plan.tiles, 0, bake.topLevel), settings.progressBar, settings.quiet);
  TileBaker baker(bake, staging.tilesDir(), kept, progress, workerThreads(settings.threads));
  BakedTiles baked;
  baker.bakeBlocks(plan.shards.front(), plan.blockLevel, baked);

  // 5. The levels above the blocks, the routing graph and tileset.json; then the new bake
  //    replaces the previous one in one step (finish_bake.h).
  BakeReport report = finishBake(bake, plan.blockLevel, std::move(baked), baker, progress, staging);
  report.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return report;
}

}  // namespace clearroute::bake
