// The bake driver: the stages in order, top to bottom. Each tile is independent once the grid
// is planned, so tiles run in parallel; everything a tile needs is a pure function of the DEM and
// the plan, which makes the output byte-identical whatever the thread count or order.
#include "bake.h"

#include "bake_error.h"
#include "build_mesh.h"
#include "build_pyramid.h"
#include "build_terrain_levels.h"
#include "check_settings.h"
#include "cut_terrain.h"
#include "checksum.h"
#include "encode_tile.h"
#include "fill_voids.h"
#include "input_file.h"
#include "keep_tiles.h"
#include "lock_output.h"
#include "open_dem.h"
#include "paint_texture.h"
#include "place_roads.h"
#include "plan_grid.h"
#include "progress.h"
#include "publish_bake.h"
#include "sample_dem.h"
#include "write_file.h"
#include "write_cesium_terrain.h"
#include "write_routing_graph.h"
#include "write_tileset.h"

#include <clearroute/sha256.h>
#include <clearroute/tile.h>
#include <clearroute/tile_cache.h>

#include <gdal_priv.h>
#include <nlohmann/json.hpp>
#include <tbb/enumerable_thread_specific.h>
#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <map>
#include <mutex>
#include <numeric>
#include <set>
#include <thread>
#include <tuple>

namespace clearroute::bake {
namespace {

// GDAL's block cache defaults to 5 % of RAM; a fixed budget keeps peak memory flat.
constexpr const char* kGdalCacheMegabytes = "256";

// What one worker thread keeps between tiles: its DEM reader, its PROJ transformation and the
// storage of its window and landmarks (fresh buffers cost page faults, docs/design/bake-throughput.md).
struct Worker {
  DemSampler sampler;
  GridProjection projection;
  VertexWindow window;
  TerrainLandmarkWorkspace landmarks;
  Worker(const DemSource& dem, const GridPlan& plan) : sampler(dem, plan), projection(plan) {}
};

// The margin a level-0 tile reads around itself, in vertices: one ring for the normals, the
// landmark margin for the silhouettes, and the void search on top (a filled height is final once
// all its search rays fit in the window).
int lookMargin(const BakeSettings& settings, const GridPlan& plan) {
  const bool silhouettes = settings.silhouettes.directionCount > 0;
  return silhouettes ? std::max(1, terrainLandmarkMarginCells(settings.silhouettes, plan.spacingM)) : 1;
}
int readMargin(const BakeSettings& settings, const GridPlan& plan) { return settings.voidSearchCells + lookMargin(settings, plan); }

// Terrain silhouette landmarks owned by `tile`, from the filled heights around it, computed in the
// tile's ENU frame and stored on its lattice.
std::vector<TerrainLandmarkPoint> findTerrainLandmarks(const VertexWindow& window, const EcefGrid& ecef,
                                                       const OwnedRange& own, const GridPlan& plan,
                                                       const SilhouetteOptions& options, const TileLattice& lattice,
                                                       TerrainLandmarkWorkspace& workspace) {
  const VertexRange& r = ecef.range;
  std::vector<double>& heights = workspace.heightM;
  std::vector<double>& xyz = workspace.enu;
  heights.clear();
  xyz.clear();
  for (int j = r.j0; j <= r.j1; ++j)
    for (int i = r.i0; i <= r.i1; ++i) {
      heights.push_back(window.heightM[window.index(i, j)]);
      const Enu p = lattice.enu.fromEcef(ecef.at(i, j));
      xyz.insert(xyz.end(), {p.e, p.n, p.u});
    }
  TerrainWindow w;
  w.width = r.width();
  w.height = r.height();
  w.i0 = r.i0;
  w.j0 = r.j0;
  w.spacingM = plan.spacingM;
  w.heightM = heights;
  w.enu = xyz;
  std::vector<TerrainLandmarkPoint> out;
  for (const TerrainLandmark& l : extractTerrainLandmarks(w, own.i0, own.j0, own.i1, own.j1, options, workspace))
    out.push_back({l.id, latticeOffset(lattice, lattice.enu.toEcef({l.enu[0], l.enu[1], l.enu[2]})), l.viewMask});
  return out;
}

// What a tile job leaves: its record, whether the file was kept from an earlier bake, and its
// share of its parent's grid (empty at the top level).
struct TileResult {
  TileRecord record;
  bool kept = false;
  bool empty = false;  // a coarse tile holding one row or column of its level's vertices: no cell, no tile
  std::optional<LevelGrid> patch;
};

// The tile's encoding settings: its codec's, and the skirt of its level (BakeSettings::skirtCells).
TileEncoding tileEncoding(const BakeSettings& settings, const GridPlan& plan, int level) {
  TileEncoding encoding;
  encoding.codec = settings.codec;
  encoding.normalBits = settings.normalBits;
  encoding.texcoordBits = settings.texcoordBits;
  encoding.connectivity = settings.dracoConnectivity;
  encoding.normalPrediction = settings.dracoNormalPrediction;
  encoding.skirtDepthM = settings.skirtCells * std::ldexp(plan.spacingM, level);
  return encoding;
}

// What the runtime's cache will count for the tile once decoded (tileByteSize, tile_cache.h).
std::uint64_t decodedBytes(const EncodedTile& encoded, const std::vector<std::uint8_t>& png, const std::string& bakeId,
                           int level, const TileOverlay* overlay) {
  TileSizeCounts size;
  size.vertices = encoded.vertices;
  size.indices = encoded.triangles * 3;
  if (level > 0) {  // the runtime reads coarse tiles' skirts only (tile.h)
    size.skirtVertices = encoded.skirtVertices;
    size.skirtTriangles = encoded.skirtTriangles;
  }
  size.textureBytes = png.size();
  size.bakeIdBytes = bakeId.size();
  if (overlay) {
    size.terrainLandmarks = overlay->terrainLandmarks.size();
    size.roadLandmarks = overlay->roadLandmarks.size();
    size.landmarkLinks = overlay->landmarkLinks.size();
    size.roadPieces = overlay->roads.size();
    for (const TileRoad& r : overlay->roads) size.roadPoints += r.points.size();
  }
  return tileByteSize(size);
}

// Records the tile (size and SHA-256) in the journal, then puts its file in place: every tile a
// killed bake left under its name has its record (a record without its file is a tile to bake
// again).
void writeTile(const std::filesystem::path& path, const std::vector<std::uint8_t>& glb, TileRecord& record,
               KeptTiles& journal) {
  record.bytes = glb.size();
  record.sha256 = sha256Hex(glb);
  journal.record(record);
  writeFileAtomically(path, glb);
}

TileResult bakeTile(Worker& worker, const GridPlan& plan, const BakeSettings& settings, TileAddress address,
                    const std::string& bakeId, const std::filesystem::path& path, TileOverlay overlay, int topLevel,
                    KeptTiles& journal) {
  const std::string name = tileName(address);
  const VertexRange tile = tileVertices(plan, address);
  const VertexRange around = grownRange(plan, tile, 1);
  const OwnedRange own = ownedRange(plan, address);
  const TileLattice lattice = tileLattice(plan, address, worker.projection);
  const bool silhouettes = settings.silhouettes.directionCount > 0;
  const int look = lookMargin(settings, plan);
  // WGS84 positions are needed where ECEF points are made: the tile and its look margin.
  VertexWindow& window = worker.window;
  worker.sampler.sample(grownRange(plan, tile, settings.voidSearchCells + look), grownRange(plan, tile, look), window);
  fillVoids(window.heightM, window.state, window.range.width(), window.range.height(), settings.voidSearchCells);

  TileResult result;
  TileRecord& record = result.record;
  record.address = address;
  record.partial = isPartial(plan, address, readMargin(settings, plan));
  for (int j = around.j0; j <= around.j1; ++j)
    for (int i = around.i0; i <= around.i1; ++i) {
      const std::uint8_t s = window.state[window.index(i, j)];
      if (s == kVoidCell) {
        throw BakeError(ExitCode::BadData, "fill_voids",
                        settings.demPaths.size() == 1 ? settings.demPaths[0].string() : "the DEM mosaic",
                        "a DEM void near grid vertex (" + std::to_string(i) + ", " + std::to_string(j) +
                            ") is larger than --void-search " + std::to_string(settings.voidSearchCells) +
                            " cells in every direction",
                        name);
      }
      if (s == kFilledCell && own.contains(i, j)) ++record.filledVertices;
    }

  const EcefGrid ecef = toEcefGrid(window, grownRange(plan, tile, look));
  const TileGeometry geometry = buildMesh(window, ecef, tile, plan, lattice);
  const auto rgb = paintTexture(geometry.heightM, geometry.normalEnu, tile.width(), tile.height());
  if (address.level < topLevel) {
    const TileAddress parent = ancestor(address, 1);
    result.patch = makePatch(levelZeroGrid(geometry, rgb, lattice, address, record.partial, topLevel), parent,
                             tileLattice(plan, parent, worker.projection));
  }
  // An earlier bake's intact tile is kept (keep_tiles.h); its share of the parent was made above
  // all the same: the pyramid needs it.
  if (auto kept = journal.keep(address)) {
    result.record = *kept;
    result.record.partial = record.partial;
    result.kept = true;
    return result;
  }
  if (silhouettes) overlay.terrainLandmarks = findTerrainLandmarks(window, ecef, own, plan, settings.silhouettes, lattice, worker.landmarks);
  record.terrainLandmarks = static_cast<std::int64_t>(overlay.terrainLandmarks.size());
  const auto png = encodePng(rgb, tile.width(), tile.height());
  TileMetadata meta{address, bakeId, record.filledVertices, 0.0, record.partial};
  const EncodedTile encoded = encodeTile(geometry, png, lattice, tileEncoding(settings, plan, 0), meta, overlay);
  record.origin = lattice.origin;
  record.bounds = encoded.bounds;
  record.triangles = static_cast<std::int64_t>(encoded.triangles);
  record.decodedBytes = decodedBytes(encoded, png, bakeId, address.level, &overlay);
  writeTile(path, encoded.glb, record, journal);
  return result;
}

// A tile of level 1 and up, from its children's shares (build_pyramid.h).
TileResult bakeCoarseTile(Worker& worker, const GridPlan& plan, const BakeSettings& settings, TileAddress address,
                          const std::string& bakeId, const std::filesystem::path& path,
                          std::span<const LevelGrid> patches, int topLevel, KeptTiles& journal) {
  const TileLattice lattice = tileLattice(plan, address, worker.projection);
  const LevelGrid grid = assembleGrid(plan, address, lattice, patches);
  TileResult result;
  if (address.level < topLevel) {
    const TileAddress parent = ancestor(address, address.level + 1);
    result.patch = makePatch(grid, parent, tileLattice(plan, parent, worker.projection));
  }
  if (grid.range.width() < 2 || grid.range.height() < 2) {  // its vertices are its neighbour's border
    result.empty = true;
    return result;
  }
  if (auto kept = journal.keep(address)) {
    result.record = *kept;
    result.kept = true;
    return result;
  }
  const double maxErrorM = settings.lodMaxErrorCells * std::ldexp(plan.spacingM, address.level);
  const CoarseTile coarse = simplifyLevel(grid, lattice.enu, settings.simplify, maxErrorM);
  if (coarse.geometry.indices.empty()) {  // no cell of its grid has data (--bbox baked none under it)
    result.empty = true;
    return result;
  }
  const auto png = encodePng(grid.rgb, grid.range.width(), grid.range.height());
  const TileMetadata meta{address, bakeId, 0, coarse.geometricErrorM, grid.partial};
  const EncodedTile encoded =
      encodeTile(coarse.geometry, png, lattice, tileEncoding(settings, plan, address.level), meta);
  TileRecord& record = result.record;
  record.address = address;
  record.origin = lattice.origin;
  record.bounds = encoded.bounds;
  record.geometricErrorM = coarse.geometricErrorM;
  record.triangles = static_cast<std::int64_t>(encoded.triangles);
  record.partial = grid.partial;
  record.decodedBytes = decodedBytes(encoded, png, bakeId, address.level, nullptr);
  writeTile(path, encoded.glb, record, journal);
  return result;
}

// The level whose one tile holds every tile given: the smallest L with one ancestor (x >> L,
// y >> L) for them all, capped by BakeSettings::levels.
int topLevelOf(const std::vector<TileAddress>& tiles, int levels) {
  int top = 0;
  auto single = [&](int level) {
    for (const TileAddress& t : tiles)
      if (ancestor(t, level) != ancestor(tiles.front(), level)) return false;
    return true;
  };
  while (top < kMaxTileLevel && !single(top)) ++top;
  return levels > 0 ? std::min(top, levels - 1) : top;
}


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
  GDALAllRegister();
  // A GDAL_CACHEMAX the user gave (environment, --config) wins.
  if (CPLGetConfigOption("GDAL_CACHEMAX", nullptr) == nullptr) CPLSetConfigOption("GDAL_CACHEMAX", kGdalCacheMegabytes);
  CPLSetErrorHandler(CPLQuietErrorHandler);  // GDAL's messages reach the user through BakeError

  // 1. Settings and inputs, checked before anything is written.
  checkSettings(settings);
  const DemSource dem = openDem(settings.demPaths);
  const OutputLock lock = lockOutput(settings.outDir);

  // 2. The grid, the tiles and the shared quantisation. The grid's rectangle does not depend on
  //    the heights, so it is planned first; then only the DEM posts under its tiles are scanned (the
  //    report's statistics and the quantisation's height range are the baked area's, not the
  //    whole file's), and the plan is made again with their height range.
  const GridPlan area = planGrid(dem, DemStats{}, settings);
  VertexRange baked{area.data.i1, area.data.j1, area.data.i0, area.data.j0};  // the baked tiles' vertices
  for (const TileAddress& t : area.tiles) {
    const VertexRange r = tileVertices(area, t);
    baked = {std::min(baked.i0, r.i0), std::min(baked.j0, r.j0), std::max(baked.i1, r.i1), std::max(baked.j1, r.j1)};
  }
  const DemStats stats = scanDem(dem,
                                 postsUnderGrid(dem, area.crsWkt, baked.i0 * area.spacingM, baked.j0 * area.spacingM,
                                                area.spacingM, baked.width(), baked.height()),
                                 settings.heights);
  const GridPlan plan = planGrid(dem, stats, settings);

  // 3. Roads: read, projected and clipped to the grid. A road file that cannot be used costs the
  //    roads, not the terrain: the bake goes on and the tool reports the error at the end.
  TilesetContent content;
  BakeReport& report = content.report;
  if (stats.implausiblePosts > 0) {
    char text[300];
    std::snprintf(text, sizeof text, "%lld heights are outside the plausible %g .. %g m (--plausible-heights), the first %g m at (%d, %d)",
                  static_cast<long long>(stats.implausiblePosts), settings.heights.minPlausibleM,
                  settings.heights.maxPlausibleM, stats.firstImplausibleM, stats.firstImplausibleX, stats.firstImplausibleY);
    report.warnings.push_back(dem.displayName + ": " + text);
  }
  std::optional<RoadNetwork> network;
  if (!settings.roadsPath.empty()) {
    RoadReadOutcome roads = tryReadRoads(settings.roadsPath, settings.roadOptions);
    if (roads.error) {
      report.roadsError = roads.error;
    } else {
      report.roadStats = roads.roads->stats;
      for (const auto& w : roads.roads->warnings) report.warnings.push_back(settings.roadsPath.string() + ": " + w);
      try {
        network = buildRoadNetwork(*roads.roads, plan);
      } catch (const BakeError& e) {
        if (!isRoadInputError(e.code())) throw;
        report.roadsError = e;
      }
      if (network && network->edges.empty()) {
        report.warnings.push_back(settings.roadsPath.string() + ": no road lies inside the DEM; baked terrain only");
        network.reset();
      }
    }
  }

  // 4. Identity of this bake: inputs and the settings that shape the output.
  content.plan = &plan;
  content.dem = &dem;
  content.settings = &settings;
  std::vector<std::filesystem::path> inputPaths = settings.demPaths;
  if (network) inputPaths.push_back(settings.roadsPath);
  for (const auto& p : inputPaths) {
    const InputDigest d = digestInput(p);
    content.inputs.push_back({p.string(), d.bytes, d.sha256});
  }
  content.bakeParametersJson = bakeParameters(settings, plan);
  std::string identity =
      "clearroute tile format " + std::to_string(tileFormatVersion(settings.codec)) + "\n" + content.bakeParametersJson;
  for (const auto& in : content.inputs) identity += "\n" + in.sha256;
  content.bakeId = sha256Text(identity);

  // 5. Roads on the terrain: draped from the same filled grid as the tiles, their landmarks,
  //    and each tile's share.
  std::vector<TileOverlay> overlays(static_cast<std::size_t>(plan.tileRange.width()) *
                                    static_cast<std::size_t>(plan.tileRange.height()));
  if (network) {
    drapeRoads(*network, dem, plan, settings);
    const RoadLandmarks landmarks = findRoadLandmarks(*network, plan, settings.roadLandmarks);
    overlays = cutRoads(*network, landmarks, plan);
    std::copy(std::begin(landmarks.countByKind), std::end(landmarks.countByKind), std::begin(report.roadLandmarksByKind));
    const NetworkCounts& c = network->counts;
    report.roadWays = c.waysKept;
    report.roadWaysClipped = c.waysClipped;
    report.roadKm = c.kmKept;
    report.roadKmClipped = c.kmClipped;
    report.junctions = c.junctions;
    report.deadEnds = c.deadEnds;
    report.tunnelEdges = c.tunnelEdges;
    if (c.waysClipped > 0)
      report.warnings.push_back(settings.roadsPath.string() + ": " + std::to_string(c.waysClipped) +
                                " ways leave the DEM and were clipped at its edge");
  }

  // 6. Tiles, in parallel, into the staging directory: the previous bake stays whole and
  //    readable until the new one is published (step 8).
  const Staging staging = prepareStaging(settings.outDir, settings.resume);
  KeptTiles kept(staging, content.bakeId, settings.resume);

  // Level 0 in blocks of 2^K x 2^K tiles (the tiles of one level-K tile), each block's levels 1
  // to K right after it, so only one block's shares of coarser grids are held at a time; then
  // the levels above K from the blocks' shares. Every tile is a pure function of its inputs, so
  // the order changes no byte.
  const int top = topLevelOf(plan.tiles, settings.levels);
  constexpr int kBlockLevel = 3;
  const int blockLevel = std::min(top, kBlockLevel);
  std::map<std::pair<int, int>, std::vector<TileAddress>> blocks;
  for (const TileAddress& a : plan.tiles) {
    const TileAddress b = ancestor(a, blockLevel);
    blocks[top > 0 ? std::pair{b.y, b.x} : std::pair{0, 0}].push_back(a);  // level 0 only: one block
  }
  const std::filesystem::path tilesDir = staging.tilesDir();
  std::size_t total = 0;
  for (int level = 0; level <= top; ++level) {
    std::set<std::pair<int, int>> at;
    for (const TileAddress& a : plan.tiles) at.insert({ancestor(a, level).y, ancestor(a, level).x});
    total += at.size();
    ensureWritableDirectory(tilesDir / std::to_string(level));
  }
  std::vector<TileRecord> records;
  std::vector<char> resumed;
  Progress progress(static_cast<int>(total), settings.progressBar, settings.quiet);
  const int threads = settings.threads > 0 ? settings.threads : static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  tbb::task_arena arena(threads);
  tbb::enumerable_thread_specific<std::unique_ptr<Worker>> workers;
  auto worker = [&]() -> Worker& {
    auto& w = workers.local();
    if (!w) w = std::make_unique<Worker>(dem, plan);
    return *w;
  };
  auto keep = [&](std::vector<TileResult>& results, std::map<std::pair<int, int>, std::vector<LevelGrid>>& up) {
    for (TileResult& r : results) {
      if (!r.empty) {
        records.push_back(r.record);
        resumed.push_back(r.kept ? 1 : 0);
      }
      if (r.patch) up[{r.patch->address.y, r.patch->address.x}].push_back(std::move(*r.patch));
    }
  };
  // One level's coarse tiles from the shares of the level below, in parallel.
  auto buildLevel = [&](int level, std::map<std::pair<int, int>, std::vector<LevelGrid>>& shares) {
    std::vector<std::pair<TileAddress, std::vector<LevelGrid>>> jobs;
    for (auto& [yx, patches] : shares) jobs.push_back({{yx.second, yx.first, level}, std::move(patches)});
    shares.clear();
    std::vector<TileResult> results(jobs.size());
    arena.execute([&] {
      tbb::parallel_for(std::size_t{0}, jobs.size(), [&](std::size_t k) {
        const TileAddress a = jobs[k].first;
        results[k] = bakeCoarseTile(worker(), plan, settings, a, content.bakeId, tilesDir / (tileName(a) + ".glb"),
                                    jobs[k].second, top, kept);
        progress.tick(tileName(a) + (results[k].kept ? " kept" : ""));
      });
    });
    keep(results, shares);
  };
  std::map<std::pair<int, int>, std::vector<LevelGrid>> aboveBlocks;  // shares for level blockLevel + 1
  for (auto& [key, tiles] : blocks) {
    std::vector<TileResult> results(tiles.size());
    arena.execute([&] {
      tbb::parallel_for(std::size_t{0}, tiles.size(), [&](std::size_t k) {
        const TileAddress a = tiles[k];
        results[k] = bakeTile(worker(), plan, settings, a, content.bakeId, tilesDir / (tileName(a) + ".glb"),
                              std::move(overlays[tileSlot(plan, a)]), top, kept);
        progress.tick(tileName(a) + (results[k].kept ? " kept" : ""));
      });
    });
    std::map<std::pair<int, int>, std::vector<LevelGrid>> shares;
    keep(results, shares);
    for (int level = 1; level <= blockLevel; ++level) buildLevel(level, shares);
    for (auto& [yx, patches] : shares)
      for (LevelGrid& p : patches) aboveBlocks[yx].push_back(std::move(p));
  }
  for (int level = blockLevel + 1; level <= top; ++level) buildLevel(level, aboveBlocks);
  progress.finish();

  // Records by level, each level by address (y, then x): the order tileset.json lists them in.
  std::vector<std::size_t> order(records.size());
  std::iota(order.begin(), order.end(), std::size_t{0});
  std::sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) {
    const TileAddress p = records[a].address, q = records[b].address;
    return std::tuple(p.level, p.y, p.x) < std::tuple(q.level, q.y, q.x);
  });
  std::vector<TileRecord> sorted;
  std::vector<char> sortedResumed;
  for (const std::size_t k : order) {
    sorted.push_back(records[k]);
    sortedResumed.push_back(resumed[k]);
  }
  records = std::move(sorted);
  resumed = std::move(sortedResumed);

  // 7. The routing graph of the whole region, then the tileset, in the staging directory.
  if (network) {
    auto projection = std::make_shared<GridProjection>(plan);
    const RoutingGraphReport g = writeRoutingGraph(
        staging.dir / kRoutingGraphFileName, *network,
        [projection](double e, double n, double h) { return projection->enu(e, n, h); }, plan.frame.origin());
    content.routingGraph = {kRoutingGraphFileName, g.bytes, sha256File(staging.dir / kRoutingGraphFileName)};
    content.routingGraphEdges = g.directedEdges;
    report.bytesWritten += g.bytes;
    report.routingGraphBytes = g.bytes;
  }
  report.tilesTotal = static_cast<int>(records.size());
  report.levels = top + 1;
  for (std::size_t k = 0; k < records.size(); ++k) {
    if (static_cast<double>(records[k].decodedBytes) > settings.tileBudgetMb * 1048576.0) {
      char line[200];
      std::snprintf(
          line, sizeof line,
          "tile %s decodes to %.1f MB, more than --tile-budget-mb %g: a runtime with that cache budget cannot draw it",
          tileName(records[k].address).c_str(), static_cast<double>(records[k].decodedBytes) / 1048576.0,
          settings.tileBudgetMb);
      report.warnings.push_back(line);
    }
    const bool levelZero = records[k].address.level == 0;
    report.filledVertices += records[k].filledVertices;
    report.terrainLandmarks += records[k].terrainLandmarks;
    report.tileBytesWritten += resumed[k] ? 0 : records[k].bytes;
    (levelZero ? report.levelZeroBytes : report.coarseBytes) += records[k].bytes;
    report.levelZeroTiles += levelZero;
    (resumed[k] ? report.tilesResumed : report.tilesWritten)++;
    report.tilesPartial += levelZero && records[k].partial;
  }
  for (const TileAddress& a : plan.tiles) {
    const OwnedRange own = ownedRange(plan, a);
    report.gridVertices += static_cast<std::int64_t>(own.i1 - own.i0) * (own.j1 - own.j0);
  }
  report.bytesWritten += report.tileBytesWritten;
  report.sourcePosts = stats.posts;
  report.sourceVoidPosts = stats.voidPosts;
  report.sourceFilePosts = static_cast<std::int64_t>(dem.width) * dem.height;
  report.implausiblePosts = stats.implausiblePosts;
  report.heightMinM = stats.minM;
  report.heightMaxM = stats.maxM;
  report.crsName = plan.crsName;
  content.tiles = std::move(records);
  const std::string tileset = makeTilesetJson(content);
  writeFileAtomically(staging.dir / "tileset.json", tileset);
  // 8. The new bake replaces the previous one in one step (publish_bake.h).
  publishBake(staging);
  report.bytesWritten += tileset.size();
  report.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return report;
}

}  // namespace clearroute::bake
