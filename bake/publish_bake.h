// Stage "publish_bake": a bake never changes the output directory it is replacing until it is
// complete. Everything is built in a staging directory beside the output (`.NAME.staging` in its
// parent, so on the same file system), then published in one step: every file and directory is
// fsync'ed, and renameat2(RENAME_EXCHANGE) swaps the staging directory and the output directory
// atomically; the previous bake, now under the staging name, is removed. A reader (a tile server,
// inspect) sees the whole previous bake or the whole new one; a bake killed at any point leaves
// the previous bake as it was. Where the file system cannot exchange (EINVAL: not ext4, xfs,
// btrfs, tmpfs, overlayfs), the output is renamed aside and the staging directory renamed in:
// two renames, with an instant between them where the output directory is missing.
// Callers hold the output's lock (lock_output.h). Design: docs/design/bake-output.md.
#pragma once

#include <filesystem>

namespace clearroute::bake {

struct Staging {
  std::filesystem::path outDir;  ///< the output directory, resolvedOutputDirectory (lock_output.h)
  std::filesystem::path dir;     ///< the staging directory beside it
  [[nodiscard]] std::filesystem::path tilesDir() const { return dir / "tiles"; }
};

/// Makes the staging directory of `outDir` (with its tiles/), emptied unless `keepStaged`
/// (--resume: an interrupted bake's tiles are candidates for keep_tiles.h); removes temporary
/// files left in it. Refuses an `outDir` that is not a directory, or that holds anything but a
/// previous bake (tileset.json, tiles/*.glb, routing_graph.bin), since publishing replaces it
/// whole. Throws BakeError(OutputUnwritable).
Staging prepareStaging(const std::filesystem::path& outDir, bool keepStaged);

/// Publishes the staged bake as `staging.outDir` (above) and removes the previous one. Throws
/// BakeError(OutputUnwritable); the previous bake is then still in place.
void publishBake(const Staging& staging);

}  // namespace clearroute::bake
