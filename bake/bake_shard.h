// Stage "bake_shard": `clearroute-bake tiles --plan PLAN --shard I`, one shard of a plan
// (plan_shards.h). It checks its inputs against the plan's fingerprints, prepares the bake as
// every shard does (the whole road pass included: each shard reads, builds, drapes and cuts the
// whole network and keeps its tiles' pieces, so roads that cross shard borders come out as in one
// process), bakes its blocks' level-0 tiles and levels 1 .. S (bake_blocks.h) into its work
// directory DIR.shards/I, and writes the level-S shares and the manifest last (shard_files.h).
// The work directory is emptied first and locked (lock_output.h) while the shard runs.
#pragma once

#include <cstdint>
#include <filesystem>

namespace clearroute::bake {

struct ShardReport {
  int shard = 0, shards = 0;
  int tiles = 0;  ///< tiles written (levels 0 .. S)
  int blocks = 0;
  std::uint64_t tileBytes = 0;
  std::filesystem::path dir;  ///< the shard's work directory
  double seconds = 0;
};

/// Bakes shard `index` of the plan at `planPath` with `threads` workers (0: all cores). Throws
/// BakeError: Usage for an index outside the plan, BadData for a plan edited by hand or inputs
/// that differ from the plan's, and a bake's errors.
ShardReport bakeShard(const std::filesystem::path& planPath, int index, int threads, bool progressBar, bool quiet);

}  // namespace clearroute::bake
