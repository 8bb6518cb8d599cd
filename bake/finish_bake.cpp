// Stage "finish_bake" (finish_bake.h).
#include "finish_bake.h"

#include "checksum.h"
#include "write_file.h"
#include "write_routing_graph.h"
#include "write_tileset.h"

#include <cstdio>
#include <memory>

namespace clearroute::bake {

BakeReport finishBake(const PreparedBake& bake, int blockLevel, BakedTiles baked, TileBaker& baker, Progress& progress,
                      const Staging& staging) {
  for (int level = blockLevel + 1; level <= bake.topLevel; ++level) baker.buildLevel(level, baked);
  progress.finish();
  sortRecords(baked);
  const std::filesystem::path& stagingDir = staging.dir;

  TilesetContent content;
  content.plan = &bake.plan;
  content.dem = &bake.dem;
  content.settings = &bake.settings;
  content.bakeId = bake.bakeId;
  content.inputs = bake.inputs;
  content.bakeParametersJson = bake.bakeParametersJson;
  content.report = bake.report;
  BakeReport& report = content.report;
  const BakeSettings& settings = bake.settings;

  // The routing graph of the whole region, then the tileset.
  if (bake.network) {
    auto projection = std::make_shared<GridProjection>(bake.plan);
    const RoutingGraphReport g = writeRoutingGraph(
        stagingDir / kRoutingGraphFileName, *bake.network,
        [projection](double e, double n, double h) { return projection->enu(e, n, h); }, bake.plan.frame.origin());
    content.routingGraph = {kRoutingGraphFileName, g.bytes, sha256File(stagingDir / kRoutingGraphFileName)};
    content.routingGraphEdges = g.directedEdges;
    report.bytesWritten += g.bytes;
    report.routingGraphBytes = g.bytes;
  }
  const std::vector<TileRecord>& records = baked.records;
  report.tilesTotal = static_cast<int>(records.size());
  report.levels = bake.topLevel + 1;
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
    const bool kept = baked.kept[k] != 0;
    report.filledVertices += records[k].filledVertices;
    report.terrainLandmarks += records[k].terrainLandmarks;
    report.tileBytesWritten += kept ? 0 : records[k].bytes;
    (levelZero ? report.levelZeroBytes : report.coarseBytes) += records[k].bytes;
    report.levelZeroTiles += levelZero;
    (kept ? report.tilesResumed : report.tilesWritten)++;
    report.tilesPartial += levelZero && records[k].partial;
  }
  for (const TileAddress& a : bake.plan.tiles) {
    const OwnedRange own = ownedRange(bake.plan, a);
    report.gridVertices += static_cast<std::int64_t>(own.i1 - own.i0) * (own.j1 - own.j0);
  }
  report.bytesWritten += report.tileBytesWritten;
  content.tiles = std::move(baked.records);
  const std::string tileset = makeTilesetJson(content);
  writeFileAtomically(stagingDir / "tileset.json", tileset);
  report.bytesWritten += tileset.size();
  // The new bake replaces the previous one in one step.
  publishBake(staging);
  return content.report;
}

}  // namespace clearroute::bake
