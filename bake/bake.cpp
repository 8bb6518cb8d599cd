// The bake driver: the stages in order, top to bottom. Each tile is independent once the grid
// is planned, so tiles run in parallel; everything a tile needs is a pure function of the DEM and
// the plan, which makes the output byte-identical whatever the thread count or order.
#include "bake.h"

#include "bake_error.h"
#include "build_mesh.h"
#include "check_settings.h"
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
#include "write_routing_graph.h"
#include "write_tileset.h"

#include <clearroute/sha256.h>
#include <clearroute/tile.h>
#include <clearroute/tile_cache.h>

#include <gdal_priv.h>
#include <tbb/enumerable_thread_specific.h>
#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <mutex>
#include <thread>

namespace clearroute::bake {
namespace {

// GDAL's block cache defaults to 5 % of RAM; a fixed budget keeps peak memory flat.
constexpr const char* kGdalCacheMegabytes = "256";

// Terrain silhouette landmarks owned by `tile`, from the filled heights around it.
std::vector<TerrainLandmarkPoint> findTerrainLandmarks(const VertexWindow& window, const EnuGrid& enu,
                                                       const OwnedRange& own, const GridPlan& plan,
                                                       const SilhouetteOptions& options) {
  const VertexRange& r = enu.range;
  std::vector<double> heights, xyz;
  heights.reserve(enu.points.size());
  xyz.reserve(enu.points.size() * 3);
  for (int j = r.j0; j <= r.j1; ++j)
    for (int i = r.i0; i <= r.i1; ++i) {
      heights.push_back(window.heightM[window.index(i, j)]);
      const Enu& p = enu.at(i, j);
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
  for (const TerrainLandmark& l : extractTerrainLandmarks(w, own.i0, own.j0, own.i1, own.j1, options))
    out.push_back({l.id, {static_cast<float>(l.enu[0]), static_cast<float>(l.enu[1]), static_cast<float>(l.enu[2])},
                   l.viewMask});
  return out;
}

TileRecord bakeTile(DemSampler& sampler, const GridPlan& plan, const BakeSettings& settings, TileAddress address,
                    const std::string& bakeId, const std::filesystem::path& path, TileOverlay overlay,
                    KeptTiles& journal) {
  const std::string name = tileName(address);
  const VertexRange tile = tileVertices(plan, address);
  const VertexRange around = grownRange(plan, tile, 1);
  const OwnedRange own = ownedRange(plan, address);
  // Heights must be final (window-independent) wherever a later stage looks: one ring for the
  // normals, the landmark margin for the silhouettes. A filled height is final once all its
  // search rays fit in the window, hence the void search on top.
  const bool silhouettes = settings.silhouettes.directionCount > 0;
  const int lookMargin = silhouettes ? std::max(1, terrainLandmarkMarginCells(settings.silhouettes, plan.spacingM)) : 1;
  VertexWindow window = sampler.sample(grownRange(plan, tile, settings.voidSearchCells + lookMargin));
  fillVoids(window.heightM, window.state, window.range.width(), window.range.height(), settings.voidSearchCells);

  TileRecord record;
  record.address = address;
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

  const EnuGrid enu = toEnuGrid(window, grownRange(plan, tile, lookMargin), plan);
  const TileGeometry geometry = buildMesh(window, enu, tile, plan);
  if (silhouettes) overlay.terrainLandmarks = findTerrainLandmarks(window, enu, own, plan, settings.silhouettes);
  record.terrainLandmarks = static_cast<std::int64_t>(overlay.terrainLandmarks.size());
  const auto rgb = paintTexture(geometry.heightM, geometry.normalEnu, tile.width(), tile.height());
  const auto png = encodePng(rgb, tile.width(), tile.height());
  TileEncoding encoding;
  encoding.normalBits = settings.normalBits;
  encoding.texcoordBits = settings.texcoordBits;
  encoding.connectivity = settings.dracoConnectivity;
  encoding.normalPrediction = settings.dracoNormalPrediction;
  const EncodedTile encoded = encodeTile(geometry, png, plan.quantization, encoding,
                                         TileMetadata{address, bakeId, record.filledVertices}, overlay);
  record.minEnu = encoded.minEnu;
  record.maxEnu = encoded.maxEnu;
  record.bytes = encoded.glb.size();
  record.sha256 = sha256Hex(encoded.glb);
  // Recorded before the file is in place, so every tile a killed bake left under its name has
  // its record (a record without its file is a tile to bake again).
  journal.record(record);
  writeFileAtomically(path, encoded.glb);
  TileSizeCounts size;
  size.vertices = encoded.vertices;
  size.indices = encoded.triangles * 3;
  size.textureBytes = png.size();
  size.bakeIdBytes = bakeId.size();
  size.terrainLandmarks = overlay.terrainLandmarks.size();
  size.roadLandmarks = overlay.roadLandmarks.size();
  size.landmarkLinks = overlay.landmarkLinks.size();
  size.roadPieces = overlay.roads.size();
  for (const TileRoad& r : overlay.roads) size.roadPoints += r.points.size();
  record.decodedBytes = tileByteSize(size);
  return record;
}

}  // namespace

BakeReport runBake(const BakeSettings& settings) {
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
  //    the heights, so it is planned first; then only the DEM posts under it are scanned (the
  //    report's statistics and the quantisation's height range are the baked area's, not the
  //    whole file's), and the plan is made again with their height range.
  const GridPlan area = planGrid(dem, DemStats{}, settings);
  const DemStats stats = scanDem(
      dem, postsUnderGrid(dem, area.crsWkt, area.originE, area.originN, area.spacingM, area.verticesX, area.verticesY),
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
  std::string identity = "clearroute tile format " + std::to_string(kTileFormatVersion) + "\n" + content.bakeParametersJson;
  for (const auto& in : content.inputs) identity += "\n" + in.sha256;
  content.bakeId = sha256Text(identity);

  // 5. Roads on the terrain: draped from the same filled grid as the tiles, their landmarks,
  //    and each tile's share.
  std::vector<TileOverlay> overlays(static_cast<std::size_t>(plan.tilesX) * static_cast<std::size_t>(plan.tilesY));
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

  std::vector<TileAddress> addresses;
  for (int y = 0; y < plan.tilesY; ++y)
    for (int x = 0; x < plan.tilesX; ++x) addresses.push_back({x, y});
  std::vector<TileRecord> records(addresses.size());
  std::vector<char> resumed(addresses.size(), 0);
  Progress progress(static_cast<int>(addresses.size()), settings.progressBar, settings.quiet);
  const int threads = settings.threads > 0 ? settings.threads : static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  tbb::task_arena arena(threads);
  tbb::enumerable_thread_specific<std::unique_ptr<DemSampler>> samplers;
  arena.execute([&] {
    tbb::parallel_for(std::size_t{0}, addresses.size(), [&](std::size_t k) {
      const TileAddress a = addresses[k];
      if (auto previous = kept.keep(a)) {
        records[k] = *previous;
        resumed[k] = 1;
        progress.tick(tileName(a) + " kept");
        return;
      }
      auto& sampler = samplers.local();
      if (!sampler) sampler = std::make_unique<DemSampler>(dem, plan);
      const std::filesystem::path path = staging.tilesDir() / (tileName(a) + ".glb");
      records[k] = bakeTile(*sampler, plan, settings, a, content.bakeId, path, std::move(overlays[k]), kept);
      progress.tick(tileName(a));
    });
  });
  progress.finish();

  // 7. The routing graph of the whole region, then the tileset, in the staging directory.
  if (network) {
    auto toEnu = std::make_shared<GridToEnu>(plan);
    const RoutingGraphReport g = writeRoutingGraph(
        staging.dir / kRoutingGraphFileName, *network,
        [toEnu](double e, double n, double h) { return (*toEnu)(e, n, h); }, plan.frame.origin());
    content.routingGraph = {kRoutingGraphFileName, g.bytes, sha256File(staging.dir / kRoutingGraphFileName)};
    content.routingGraphEdges = g.directedEdges;
    report.bytesWritten += g.bytes;
    report.routingGraphBytes = g.bytes;
  }
  report.tilesTotal = static_cast<int>(addresses.size());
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
    report.filledVertices += records[k].filledVertices;
    report.terrainLandmarks += records[k].terrainLandmarks;
    report.tileBytesWritten += resumed[k] ? 0 : records[k].bytes;
    (resumed[k] ? report.tilesResumed : report.tilesWritten)++;
  }
  report.bytesWritten += report.tileBytesWritten;
  report.gridVertices = static_cast<std::int64_t>(plan.verticesX) * plan.verticesY;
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
