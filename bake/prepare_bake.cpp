// Stage "prepare_bake" (prepare_bake.h): the grid, the roads and the bake's identity, in order.
#include "prepare_bake.h"

#include "bake_error.h"
#include "build_pyramid.h"
#include "checksum.h"
#include "fingerprint_tile.h"
#include "input_file.h"
#include "place_roads.h"
#include "read_roads.h"

#include <clearroute/tile.h>

#include <cpl_conv.h>
#include <cpl_error.h>
#include <gdal_priv.h>

#include <algorithm>
#include <cstdio>

namespace clearroute::bake {
namespace {

// GDAL's block cache defaults to 5 % of RAM; a fixed budget keeps peak memory flat.
constexpr const char* kGdalCacheMegabytes = "256";

}  // namespace

void setUpGdal() {
  GDALAllRegister();
  // A GDAL_CACHEMAX the user gave (environment, --config) wins.
  if (CPLGetConfigOption("GDAL_CACHEMAX", nullptr) == nullptr) CPLSetConfigOption("GDAL_CACHEMAX", kGdalCacheMegabytes);
  CPLSetErrorHandler(CPLQuietErrorHandler);  // GDAL's messages reach the user through BakeError
}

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

PreparedBake prepareBake(const BakeSettings& settings, DemSource dem, bool placeRoads) {
  PreparedBake bake;
  bake.settings = settings;
  bake.dem = std::move(dem);
  BakeReport& report = bake.report;

  // 1. The grid, the tiles and the shared quantisation. The grid's rectangle does not depend on
  //    the heights, so it is planned first; then only the DEM posts under its tiles are scanned (the
  //    report's statistics and the quantisation's height range are the baked area's, not the
  //    whole file's), and the plan is made again with their height range.
  const GridPlan area = planGrid(bake.dem, DemStats{}, settings);
  VertexRange baked{area.data.i1, area.data.j1, area.data.i0, area.data.j0};  // the baked tiles' vertices
  for (const TileAddress& t : area.tiles) {
    const VertexRange r = tileVertices(area, t);
    baked = {std::min(baked.i0, r.i0), std::min(baked.j0, r.j0), std::max(baked.i1, r.i1), std::max(baked.j1, r.j1)};
  }
  bake.stats = scanDem(bake.dem,
                       postsUnderGrid(bake.dem, area.crsWkt, baked.i0 * area.spacingM, baked.j0 * area.spacingM,
                                      area.spacingM, baked.width(), baked.height()),
                       settings.heights);
  const DemStats& stats = bake.stats;
  bake.plan = planGrid(bake.dem, stats, settings);
  const GridPlan& plan = bake.plan;
  bake.topLevel = topLevelOf(plan.tiles, settings.levels);
  report.sourcePosts = stats.posts;
  report.sourceVoidPosts = stats.voidPosts;
  report.sourceFilePosts = static_cast<std::int64_t>(bake.dem.width) * bake.dem.height;
  report.implausiblePosts = stats.implausiblePosts;
  report.heightMinM = stats.minM;
  report.heightMaxM = stats.maxM;
  report.crsName = plan.crsName;
  if (stats.implausiblePosts > 0) {
    char text[300];
    std::snprintf(text, sizeof text,
                  "%lld heights are outside the plausible %g .. %g m (--plausible-heights), the first %g m at (%d, %d)",
                  static_cast<long long>(stats.implausiblePosts), settings.heights.minPlausibleM,
                  settings.heights.maxPlausibleM, stats.firstImplausibleM, stats.firstImplausibleX,
                  stats.firstImplausibleY);
    report.warnings.push_back(bake.dem.displayName + ": " + text);
  }

  // 2. Roads: read, projected and clipped to the grid. A road file that cannot be used costs the
  //    roads, not the terrain: the bake goes on and the tool reports the error at the end.
  std::optional<RoadNetwork>& network = bake.network;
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

  // 3. Identity of this bake: inputs and the settings that shape the output.
  std::vector<std::filesystem::path> inputPaths = settings.demPaths;
  if (network) inputPaths.push_back(settings.roadsPath);
  for (const auto& p : inputPaths) {
    const InputDigest d = digestInput(p);
    bake.inputs.push_back({p.string(), d.bytes, d.sha256});
  }
  bake.bakeParametersJson = bakeParameters(settings, plan);
  std::string identity =
      "clearroute tile format " + std::to_string(tileFormatVersion(settings.codec)) + "\n" + bake.bakeParametersJson;
  for (const auto& in : bake.inputs) identity += "\n" + in.sha256;
  bake.bakeId = sha256Text(identity);
  bake.settingsId = settingsFingerprint(tileFormatVersion(settings.codec), bake.bakeParametersJson);

  // 4. Roads on the terrain: draped from the same filled grid as the tiles, their landmarks,
  //    and each tile's share.
  bake.overlays.resize(static_cast<std::size_t>(plan.tileRange.width()) *
                       static_cast<std::size_t>(plan.tileRange.height()));
  if (network) {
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
    if (placeRoads) {
      drapeRoads(*network, bake.dem, plan, settings);
      const RoadLandmarks landmarks = findRoadLandmarks(*network, plan, settings.roadLandmarks);
      bake.overlays = cutRoads(*network, landmarks, plan);
      std::copy(std::begin(landmarks.countByKind), std::end(landmarks.countByKind),
                std::begin(report.roadLandmarksByKind));
    }
  }
  return bake;
}

}  // namespace clearroute::bake
