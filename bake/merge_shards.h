// Stage "merge_shards": `clearroute-bake merge --plan PLAN`, the end of a sharded bake. It checks
// every shard first and writes nothing unless all are sound: a shard missing, incomplete (no
// manifest), baked from another plan or other inputs, or a tile or shares file whose size or
// SHA-256 differs from its record is one error naming the shard. Then, holding the bake
// directory's lock (lock_output.h), it prepares the bake as the shards did, hard-links the
// shards' tiles into the staging directory (copies where the file system cannot link; the
// shard directories are left whole, so a failed merge loses nothing), builds the levels above S
// from the shares and writes the routing graph and tileset.json (finish_bake.h), and publishes
// (publish_bake.h). The result is byte-identical to a single-process bake.
#pragma once

#include "bake.h"

#include <filesystem>

namespace clearroute::bake {

/// Merges the shards of the plan at `planPath` into its bake directory. Throws BakeError:
/// InputMissing (a shard directory or manifest missing), BadData (another plan, other inputs,
/// a file that differs from its record), and a bake's errors.
BakeReport mergeShards(const std::filesystem::path& planPath, int threads, bool progressBar, bool quiet);

}  // namespace clearroute::bake
