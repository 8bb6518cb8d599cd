// Stage "bake_blocks": the tiles of a bake, block by block. A block is the level-0 tiles under one
// tile of the block level S (plan_shards.h); each block's level-0 tiles are baked in parallel,
// then its levels 1 .. S from their shares, so only one block's shares of coarser grids are held
// at a time; what leaves a block is the share its level-S tiles hand to level S + 1. The levels
// above S are built from those shares with buildLevel, in the same process (the single bake) or
// in `merge` from the shards' files (merge_shards.h). Every tile is a pure function of the
// prepared bake and its children's shares, so the grouping and the order change no byte.
#pragma once

#include "build_pyramid.h"
#include "keep_tiles.h"
#include "prepare_bake.h"
#include "progress.h"
#include "write_tileset.h"

#include <tbb/enumerable_thread_specific.h>
#include <tbb/task_arena.h>

#include <filesystem>
#include <map>
#include <memory>
#include <span>
#include <utility>
#include <vector>

namespace clearroute::bake {

struct BakeWorker;  // one worker thread's DEM reader and PROJ transformation (bake_blocks.cpp)

/// Shares of a level's grids, by the (y, x) address of the tile of the level above they belong to.
using LevelShares = std::map<std::pair<int, int>, std::vector<LevelGrid>>;

/// What baking leaves: the records of the tiles written or kept (kept[k] for records[k]), and
/// the shares the tiles of the highest level baked hand to the level above.
struct BakedTiles {
  std::vector<TileRecord> records;
  std::vector<char> kept;
  LevelShares shares;
};

/// A block: the level-0 tiles to bake under one tile of the block level.
struct TileBlock {
  TileAddress address;             ///< the block's tile of the block level
  std::vector<TileAddress> tiles;  ///< its level-0 tiles, in the plan's order (row by row from the south-west)
};

/// The blocks of `tiles` at `blockLevel`, by address (y, then x). Pure.
std::vector<TileBlock> blocksOf(const std::vector<TileAddress>& tiles, int blockLevel);

/// Bakes tiles into `tilesDir` (tiles/L/X_Y.glb), recording each in `journal` before its file is
/// in place. Not thread-safe itself; it runs its own TBB arena of `threads` workers.
class TileBaker {
 public:
  TileBaker(const PreparedBake& bake, std::filesystem::path tilesDir, KeptTiles& journal, Progress& progress,
            int threads);
  ~TileBaker();
  TileBaker(const TileBaker&) = delete;
  TileBaker& operator=(const TileBaker&) = delete;

  /// One block: its level-0 tiles (of one level-`blockLevel` ancestor), then its levels
  /// 1 .. blockLevel; records and the block's shares for level blockLevel + 1 go into `out`.
  void bakeBlock(std::span<const TileAddress> tiles, int blockLevel, BakedTiles& out);

  /// Every block (bakeBlock each; at block level 0, where no coarse level is built inside a
  /// block, all their tiles at once).
  void bakeBlocks(std::span<const TileBlock> blocks, int blockLevel, BakedTiles& out);

  /// The tiles of `level` (>= 1) from `out.shares` (of level - 1), which become their shares for
  /// level + 1.
  void buildLevel(int level, BakedTiles& out);

 private:
  BakeWorker& worker();

  const PreparedBake& bake_;
  std::filesystem::path tilesDir_;
  KeptTiles& journal_;
  Progress& progress_;
  tbb::task_arena arena_;
  tbb::enumerable_thread_specific<std::unique_ptr<BakeWorker>> workers_;
};

/// The tiles of levels `from` .. `to` over `levelZero` (the distinct ancestors of each level).
int tilesAtLevels(const std::vector<TileAddress>& levelZero, int from, int to);

/// Threads for `requested` (0: all cores).
int workerThreads(int requested);

/// Makes tiles/0 .. tiles/top under `tilesDir`. Throws BakeError(OutputUnwritable).
void makeLevelDirectories(const std::filesystem::path& tilesDir, int topLevel);

/// Sorts records (and their kept flags) by level, then by address (y, then x): the order
/// tileset.json lists them in.
void sortRecords(BakedTiles& baked);

}  // namespace clearroute::bake
