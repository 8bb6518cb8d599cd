// clearroute runtime: streaming tiles from a tileset into a memory-bounded cache.
//
// TileStream owns a Fetcher (fetch.h), the parsed tileset.json and an LRU cache of decoded tiles
// (tile.h). The frame thread calls acquire() with the tiles it needs now; prefetch() queues tiles
// it will need soon (along the route, tilesAlong()). Loader threads fetch and decode off the
// frame thread, each load through a reused TileDecodeWorkspace; an evicted tile that nobody holds
// any more gives its buffers to the next decode (at most one such tile per loader thread plus
// one, outside the budget), so a long drive does not fault in fresh memory for every tile.
//
// Tile load states (per tile address, internal):
//   absent  -> queued   (prefetch(), or acquire() of a tile not in the cache)
//   queued  -> loading  (a loader thread took it)
//   loading -> ready    (decoded and inserted in the LRU; evictable)
//   loading -> failed   (fetch or decode error; the errors are kept until the next acquire()
//                        that asks for the tile reports them, which also drops the entry, so a
//                        later request fetches it again: failures are never cached as good)
//   ready   -> absent   (evicted, least recently used first)
//
// Threads: every public member function may be called from any thread; they are serialised by one
// internal mutex, which is never held during I/O or decoding. acquire() waits at most
// TileCacheOptions::waitBudgetMs (in total, per call) for tiles that are already loading; it
// never starts blocking I/O itself unless TileCacheOptions::synchronous is set.
// Errors: never throws on bad data (result.h); a corrupt, truncated or missing tile file comes
// back in TileRequestResult::errors and the tile in `missing`.
#pragma once

#include <clearroute/fetch.h>
#include <clearroute/geodesy.h>
#include <clearroute/result.h>
#include <clearroute/tile.h>
#include <clearroute/tileset.h>

#include <cstddef>
#include <cstdint>
#include <memory>
#include <optional>
#include <span>
#include <vector>

namespace clearroute {

struct TileCacheOptions {
  /// Upper bound of the decoded bytes the cache keeps (tileByteSize()), bytes. 64 MiB is the
  /// head-unit default: about 17 tiles of 257 x 257 vertices (3.7 MB decoded each, measured), enough for the
  /// view plus the prefetch ring of a typical drive.
  std::size_t budgetBytes = std::size_t{64} << 20;
  /// Loader threads (fetch + decode). At least 1 unless `synchronous`.
  int prefetchThreads = 1;
  /// Longest time one acquire() call waits, in total, for tiles already being loaded, milliseconds.
  double waitBudgetMs = 2.0;
  /// Deterministic mode for tests and measurements: no threads; acquire() and prefetch() load and
  /// decode missing tiles inline, in request order, so a drive is reproducible.
  bool synchronous = false;
  /// Origin of the ENU frame every tile is moved into on load (toLocalFrame, tile.h), for
  /// example near the car; empty: the tileset's own frame (TilesetInfo::frame), in which the
  /// routing graph is stored too. tileset() then describes the tiles in this frame.
  std::optional<Geodetic> frameOrigin;
};

/// Counters since open(). Plain value (a snapshot).
struct CacheStats {
  std::uint64_t hits = 0;       ///< requested tiles that were already decoded in the cache
  std::uint64_t misses = 0;     ///< requested tiles that were not (returned after a wait, inline, or missing)
  std::uint64_t evictions = 0;  ///< tiles dropped from the cache to stay within the budget
  std::uint64_t failed = 0;     ///< tile loads that failed (fetch or decode), retries included
  std::size_t bytes = 0;        ///< decoded bytes held by the cache now (<= budgetBytes, always)
  std::size_t peakBytes = 0;    ///< highest `bytes` seen
};

/// What acquire() returns for one frame.
struct TileRequestResult {
  /// The wanted tiles that are available, in the order asked. Holding a pointer keeps the tile
  /// alive after the cache evicts it: memory in use may then exceed the budget transiently, while
  /// CacheStats::bytes (what the cache itself keeps) never does.
  std::vector<std::shared_ptr<const TileMesh>> tiles;
  /// Wanted tiles not available in time, failed, or not in the tileset; in the order asked.
  std::vector<TileAddress> missing;
  /// Why tiles failed (one message per failure, naming the tile) or are unknown.
  ErrorList errors;
  /// Time spent in acquire() waiting for tiles in flight (or loading inline when synchronous), ms.
  double waitMs = 0;
};

/// Decoded size of a tile as the cache counts it: positions, normals, uvs, indices, texture bytes,
/// landmarks, landmark links, roads and the bake id, in bytes (element sizes, not capacities).
std::size_t tileByteSize(const TileMesh& tile);

class TileStream {
 public:
  /// Fetches and parses "tileset.json" through `fetcher`. Errors: the fetch failed, the tileset is
  /// malformed, or the options are invalid (budget 0, no threads while not synchronous).
  static Result<std::unique_ptr<TileStream>> open(std::unique_ptr<Fetcher> fetcher, TileCacheOptions options = {});

  /// Stops the loader threads: waits for loads in progress (at most a fetch's timeout), drops the queue.
  ~TileStream();
  TileStream(const TileStream&) = delete;
  TileStream& operator=(const TileStream&) = delete;

  /// The parsed tileset, in the stream's frame (TileCacheOptions::frameOrigin): its `frame` is
  /// the frame of every tile the stream hands out, and its boxes are in it. Immutable, so safe
  /// to read from any thread without locking.
  [[nodiscard]] const TilesetInfo& tileset() const;

  /// Queues tiles not in the cache for loading, behind tiles acquire() queued; tiles already in the
  /// cache become most recently used. Addresses not in the tileset are ignored. Returns at once
  /// (when synchronous: after loading them inline; their failures are reported by the next
  /// acquire() that asks for them).
  void prefetch(std::span<const TileAddress> tiles);

  /// The wanted tiles from the cache. Tiles already loading are waited for, at most waitBudgetMs
  /// in total; others are queued (ahead of prefetches) and reported missing, or loaded inline when
  /// synchronous. Never throws.
  TileRequestResult acquire(std::span<const TileAddress> wanted);

  /// True when the tile is decoded in the cache now. Does not change the LRU order.
  [[nodiscard]] bool cached(TileAddress address) const;

  [[nodiscard]] CacheStats stats() const;

 private:
  struct State;
  explicit TileStream(std::unique_ptr<State> state);
  std::unique_ptr<State> state_;
};

/// Level-0 tiles (TilesetInfo::tiles) whose box (TilesetTile::box, ENU metres) comes within
/// `radiusM` of `centre` in plan (east, north), nearest first (ties by address). Pure.
std::vector<TileAddress> tilesAround(const TilesetInfo& tileset, const Enu& centre, double radiusM);

/// Level-0 tiles whose box comes within `radiusM` (plan distance, metres) of the polyline through `points`
/// (ENU metres; one point is a circle), each once, in route order: by the first segment that
/// reaches the tile, then by distance from that segment's start. For prefetching along a route. Pure.
std::vector<TileAddress> tilesAlong(const TilesetInfo& tileset, std::span<const Enu> points, double radiusM);

}  // namespace clearroute
