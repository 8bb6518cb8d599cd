// Stage "keep_tiles" (--resume): which tiles a bake may keep instead of baking them again. A tile
// is kept only when it read exactly what the tile we want reads (its fingerprint,
// fingerprint_tile.h, equals the record's), its file's size and SHA-256 equal the record made
// when it was written, and it decodes as the tile we want carrying that fingerprint. The records
// are the previous bake's tileset.json, whatever its inputs (a tile the edit of a DEM file or a
// road does not reach is kept; its file is hard-linked into the staging directory, so it is not
// rewritten and keeps its mtime), and the staging directory's journal, one line per tile as it is
// finished (an interrupted bake's tiles). A tile that decodes but differs by one byte from its
// record is baked again.
#pragma once

#include "publish_bake.h"
#include "write_tileset.h"

#include <clearroute/tile.h>

#include <cstdint>
#include <map>
#include <mutex>
#include <optional>
#include <string>
#include <tuple>

namespace clearroute::bake {

/// The journal of the tiles finished in a staging directory; removed when the bake is published.
inline constexpr const char* kJournalFileName = ".tiles.journal";

/// Thread-safe: keep() reads only what the constructor read; record() appends under a mutex.
class KeptTiles {
 public:
  /// Reads the records: when `resume`, the previous bake's tileset.json in staging.outDir and the
  /// staging journal; without `resume` keep() keeps nothing. Unreadable records are no records.
  KeptTiles(const Staging& staging, bool resume);

  /// The tile's record when a previous or interrupted bake left intact a tile of this address
  /// that read what `fingerprint` says (it is then in the staging directory); nullopt: bake it.
  /// Throws BakeError(OutputUnwritable) when a previous tile cannot be put into the staging
  /// directory.
  std::optional<TileRecord> keep(TileAddress address, const std::string& fingerprint);

  /// Appends a tile to the journal; called before its file is renamed into the staging directory.
  void record(const TileRecord& tile);

 private:
  struct FileRecord {
    std::string fingerprint;
    std::uint64_t bytes = 0;
    std::string sha256;
  };
  using Key = std::tuple<int, int, int>;  // level, x, y
  static std::optional<TileRecord> verified(const std::filesystem::path& path, TileAddress address,
                                            const FileRecord& expected);

  Staging staging_;
  std::map<Key, FileRecord> staged_;    ///< from the journal
  std::map<Key, FileRecord> previous_;  ///< from the previous tileset.json
  std::mutex journalMutex_;
};

}  // namespace clearroute::bake
