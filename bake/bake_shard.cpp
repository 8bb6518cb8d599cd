// Stage "bake_shard" (bake_shard.h).
#include "bake_shard.h"

#include "bake_blocks.h"
#include "bake_error.h"
#include "check_settings.h"
#include "checksum.h"
#include "keep_tiles.h"
#include "lock_output.h"
#include "plan_shards.h"
#include "prepare_bake.h"
#include "progress.h"
#include "publish_bake.h"
#include "shard_files.h"
#include "write_file.h"

#include <clearroute/sha256.h>

#include <chrono>
#include <system_error>

namespace clearroute::bake {

ShardReport bakeShard(const std::filesystem::path& planPath, int index, int threads, bool progressBar, bool quiet) {
  const auto start = std::chrono::steady_clock::now();
  setUpGdal();

  // 1. The plan (its hash checked), the shard's index, the inputs against the plan's fingerprints.
  const ShardPlan plan = readPlan(planPath);
  if (index < 0 || index >= plan.shardCount)
    throw BakeError(ExitCode::Usage, "bake_shard", planPath.string(),
                    "--shard " + std::to_string(index) + " is not a shard of this plan (it has " +
                        std::to_string(plan.shardCount) + ": 0 .. " + std::to_string(plan.shardCount - 1) + ")");
  checkSettings(plan.settings);
  checkInputsAgainstPlan(plan, planPath);
  DemSource dem = openDem(plan.settings.demPaths);
  const std::filesystem::path dir = shardDirectory(plan.settings.outDir, index);
  const OutputLock lock = lockOutput(dir);

  // 2. The bake as every shard prepares it, checked against the plan.
  const PreparedBake bake = prepareBake(plan.settings, std::move(dem), true);
  checkPreparedAgainstPlan(plan, bake, planPath);

  // 3. The work directory, emptied (the manifest of an earlier run goes first), then the blocks.
  std::error_code ec;
  std::filesystem::remove(dir / kShardManifestName, ec);
  std::filesystem::remove_all(dir, ec);
  if (ec)
    throw BakeError(ExitCode::OutputUnwritable, "bake_shard", dir.string(),
                    "cannot empty the shard directory: " + ec.message());
  const Staging staging{dir, dir};
  makeLevelDirectories(staging.tilesDir(), plan.blockLevel);
  KeptTiles journal(staging, false);
  const std::vector<TileBlock>& blocks = plan.shards[static_cast<std::size_t>(index)];
  std::vector<TileAddress> tiles;
  for (const TileBlock& b : blocks) tiles.insert(tiles.end(), b.tiles.begin(), b.tiles.end());
  Progress progress(tiles.empty() ? 0 : tilesAtLevels(tiles, 0, plan.blockLevel), progressBar, quiet);
  TileBaker baker(bake, staging.tilesDir(), journal, progress, workerThreads(threads));
  BakedTiles baked;
  baker.bakeBlocks(blocks, plan.blockLevel, baked);
  progress.finish();
  sortRecords(baked);

  // 4. The shares for level S + 1, then the manifest, last.
  std::vector<LevelGrid> shares;
  for (auto& [yx, grids] : baked.shares)
    for (LevelGrid& g : grids) shares.push_back(std::move(g));
  const std::vector<std::uint8_t> sharesBytes = serializeLevelGrids(shares);
  writeFileAtomically(dir / kShardSharesName, sharesBytes);
  std::filesystem::remove(dir / kJournalFileName, ec);
  ShardManifest manifest;
  manifest.shard = index;
  manifest.planSha256 = plan.sha256;
  manifest.bakeId = bake.bakeId;
  manifest.inputs = bake.inputs;
  manifest.tiles = baked.records;
  manifest.sharesBytes = sharesBytes.size();
  manifest.sharesSha256 = sha256Hex(sharesBytes);
  writeFileAtomically(dir / kShardManifestName, shardManifestText(manifest));
  syncDirectory(dir);

  ShardReport report;
  report.shard = index;
  report.shards = plan.shardCount;
  report.tiles = static_cast<int>(baked.records.size());
  report.blocks = static_cast<int>(blocks.size());
  for (const TileRecord& r : baked.records) report.tileBytes += r.bytes;
  report.dir = dir;
  report.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return report;
}

}  // namespace clearroute::bake
