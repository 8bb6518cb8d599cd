// Stage "finish_bake": the end of every tileset bake, single-process or merged from shards
// (merge_shards.h): the pyramid's levels above the block level from the blocks' shares, the
// routing graph of the whole region, and tileset.json, into the staging directory, which then
// replaces the output directory in one step (publish_bake.h). The report's
// tile numbers are sums over the tile records, so a merged bake reports (and tileset.json
// states) exactly what one process would.
#pragma once

#include "bake.h"
#include "bake_blocks.h"
#include "prepare_bake.h"
#include "progress.h"
#include "publish_bake.h"

#include <filesystem>

namespace clearroute::bake {

/// Builds levels blockLevel + 1 .. top from baked.shares with `baker` (whose tiles directory is
/// staging.tilesDir(); `progress` is its progress, finished here), writes routing_graph.bin (when
/// the bake has roads) and tileset.json into the staging directory, and publishes it. Returns the
/// report (seconds left 0). Throws BakeError.
BakeReport finishBake(const PreparedBake& bake, int blockLevel, BakedTiles baked, TileBaker& baker, Progress& progress,
                      const Staging& staging);

}  // namespace clearroute::bake
