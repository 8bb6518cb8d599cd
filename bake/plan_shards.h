// Stage "plan_shards": a bake cut into shards, so that N processes (array tasks of Slurm or a
// Kubernetes Indexed Job, README "Sharded bakes") bake it together, byte-identical to one
// process. The unit of assignment is a block: the level-0 tiles under one tile of the block
// level S (bake_blocks.h), so a shard builds the levels 1 .. S of its blocks itself and hands
// `merge` only the level-S shares. Blocks are balanced by land: the DEM posts with data under
// each (open_dem's scan), largest first onto the least-loaded shard. The single-process bake is
// the plan of one shard, in memory.
//
// The plan file (JSON, README "Sharded bakes") holds everything the shards and the merge must
// agree on: every setting, the CRS and grid, the top and block levels, the bake id, the size and
// SHA-256 of every input, and each shard's blocks and tiles (objects, so later fields, such as
// per-tile fingerprints, fit in); plus the SHA-256 of its own canonical content, so a plan
// edited by hand is refused. Choices and measurements: docs/design/sharded-bake.md.
#pragma once

#include "bake.h"
#include "bake_blocks.h"
#include "prepare_bake.h"
#include "write_tileset.h"

#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

namespace clearroute::bake {

/// The highest block level S <= 3 with at least this many blocks per shard (balance), for
/// more than one shard. One shard: S = min(top, 3), the block size of a single bake.
inline constexpr int kMaxBlockLevel = 3;
inline constexpr int kBlocksPerShard = 4;

struct ShardPlan {
  BakeSettings settings;  ///< outDir: the final bake's directory (--bake-dir)
  int shardCount = 1;
  int topLevel = 0;
  int blockLevel = 0;  ///< S
  std::string bakeId;
  std::vector<InputRecord> inputs;
  std::vector<std::vector<TileBlock>> shards;  ///< each shard's blocks, by address
  std::vector<std::int64_t> landPosts;         ///< each shard's DEM posts with data
  std::string bakeParametersJson;              ///< bakeParameters()
  std::string gridJson;                        ///< CRS and grid, as the plan records them (compared by the shards)
  std::string sha256;                          ///< of the plan's canonical content (planJsonText)
};

/// Most shards a plan makes: more than blocks exist is pointless, and each is a process.
inline constexpr int kMaxShards = 100000;

/// `clearroute-bake plan`: checks the settings, opens the inputs, prepares the bake (without
/// placing the roads), cuts it into `shards` and writes the plan to `planPath` atomically.
/// settings.outDir is the final bake's directory (made absolute). Throws BakeError: Usage for
/// --resume, --layout cesium-terrain or a shard count outside 1 .. kMaxShards; the input errors
/// of a bake.
ShardPlan writeShardPlan(BakeSettings settings, int shards, const std::filesystem::path& planPath);

/// Cuts `bake` into `shards` (>= 1) shards. Pure.
ShardPlan planShards(const PreparedBake& bake, int shards);

/// The plan file's text, with its hash (sets plan.sha256).
std::string planJsonText(ShardPlan& plan);

/// Reads a plan file. Throws BakeError: InputMissing (cannot be read), BadData (not a plan, or
/// its content does not match its hash: edited by hand).
ShardPlan readPlan(const std::filesystem::path& path);

/// Throws BakeError(BadData) naming `planPath` when `bake` (prepared from the plan's settings on
/// this machine) differs from what the plan recorded: inputs, grid, levels or bake id.
void checkPreparedAgainstPlan(const ShardPlan& plan, const PreparedBake& bake, const std::filesystem::path& planPath);

/// Throws BakeError(BadData) when an input file's size or SHA-256 differs from the plan's.
void checkInputsAgainstPlan(const ShardPlan& plan, const std::filesystem::path& planPath);

/// Shard `index`'s work directory: DIR.shards/I beside the bake directory DIR.
std::filesystem::path shardDirectory(const std::filesystem::path& bakeDir, int index);

}  // namespace clearroute::bake
