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
//   loading -> ready    (fetched, checked against the tileset, decoded and inserted in the LRU;
//                        evictable)
//   loading -> failed   (fetch, size, hash, bake_id or decode error; the errors are reported
//                        once, by the next acquire() that asks for the tile. The failure is
//                        remembered: requests for the tile return it missing, without a new
//                        fetch, until its retry time (exponential backoff per tile, capped), and
//                        a tile that decodes to more than the whole budget is never retried)
//   failed  -> queued   (asked for again after its retry time)
//   ready   -> absent   (evicted, least recently used first)
//
// Checks on every tile, whatever the fetcher (tileset.h): its byte size and SHA-256 against the
// tileset's record, its bake_id against the tileset's, its positions against its bounding box
// (tile.h), its decoded size against the budget. A tile file larger than TileCacheOptions::
// maxTileBytes is not even read.
//
// Threads: every public member function may be called from any thread; they are serialised by one
// internal mutex, which is never held during I/O, hashing or decoding. acquire() waits at most
// TileCacheOptions::waitBudgetMs (in total, per call) for tiles that are already loading; it
// never starts blocking I/O itself unless TileCacheOptions::synchronous is set. The destructor
// aborts fetches in flight (Fetcher::shutdown), so it does not wait for a slow server.
// Cost per call: acquire() grows with the tiles asked (at most maxTilesPerAcquire) and the load
// queue, never with the tiles of the tileset; tilesAround() and tilesAlong() use the tileset's
// index (tile_index.h). Why each limit: docs/design/untrusted-input.md.
// Errors: never throws on bad data (result.h); a corrupt, truncated or missing tile file comes
// back in TileRequestResult::errors and the tile in `missing`.
#pragma once

#include <clearroute/fetch.h>
#include <clearroute/geodesy.h>
#include <clearroute/level_selection.h>
#include <clearroute/projection.h>
#include <clearroute/result.h>
#include <clearroute/stream_export.h>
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
  /// decode missing tiles inline, in request order, so a drive is reproducible (as long as no tile
  /// fails: retry times are wall-clock times).
  bool synchronous = false;
  /// Most tiles one acquire() handles: the rest come back in `missing`, with one error. A drive's
  /// frame asks for 2 to 9 tiles of 256 cells; a 16 km view of 16-cell tiles (800 m) about 400.
  std::size_t maxTilesPerAcquire = 1024;
  /// A tile that failed is not fetched again before retryBackoffMs, doubled after each further
  /// failure, at most retryBackoffMaxMs (milliseconds). 0.5 s to 30 s: a tile a server answers 404
  /// for costs about 10 requests over a minute of driving, not one per frame.
  double retryBackoffMs = 500;
  double retryBackoffMaxMs = 30000;
  /// Largest tile file fetched, bytes; 0: maxTileFileBytes(tileset) (tileset.h).
  std::size_t maxTileBytes = 0;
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
  std::uint64_t failed = 0;     ///< tile loads that failed (fetch, checks or decode), retries included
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

/// Decoded size of a tile as the cache counts it: positions, normals, uvs, indices (the surface's
/// and a coarse tile's skirt's), texture bytes,
/// landmarks, landmark links, roads and the bake id, in bytes (element sizes, not capacities).
CLEARROUTE_STREAM_EXPORT std::size_t tileByteSize(const TileMesh& tile);

/// The counts tileByteSize() is made of, for code that knows them before a tile is decoded (the
/// bake's budget warning).
struct TileSizeCounts {
  std::size_t vertices = 0, indices = 0, textureBytes = 0, bakeIdBytes = 0;
  std::size_t terrainLandmarks = 0, roadLandmarks = 0, landmarkLinks = 0;
  std::size_t roadPieces = 0, roadPoints = 0;
  /// A coarse tile's skirt as the reader keeps it (TileMesh::skirt): its vertices and triangles
  /// as stored, which the reader keeps in both windings. 0 for level 0.
  std::size_t skirtVertices = 0, skirtTriangles = 0;
};
CLEARROUTE_STREAM_EXPORT std::size_t tileByteSize(const TileSizeCounts& counts);

class CLEARROUTE_STREAM_EXPORT TileStream {
 public:
  /// Fetches and parses "tileset.json" through `fetcher` (at most TilesetLimits::maxBytes).
  /// Errors: the fetch failed, the tileset is malformed or implausible (tileset.h), or the options
  /// are invalid (budget 0, no threads while not synchronous, no tiles per acquire).
  static Result<std::unique_ptr<TileStream>> open(std::unique_ptr<Fetcher> fetcher, TileCacheOptions options = {});

  /// Stops the loader threads: aborts their fetches (Fetcher::shutdown), waits for a decode in
  /// progress (milliseconds), drops the queue. Does not wait for a slow server.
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
  /// synchronous. Failed tiles are reported once and missing until their retry time. Tiles past
  /// the first maxTilesPerAcquire are missing, with one error. Never throws.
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
/// `radiusM` of `centre` in plan
/// (east, north), nearest first (ties by address). Pure; uses tileset.index, so its cost grows
/// with the tiles near the circle, not with the tileset.
CLEARROUTE_STREAM_EXPORT std::vector<TileAddress> tilesAround(const TilesetInfo& tileset, const Enu& centre, double radiusM);

/// The view to the horizon with the pyramid (frameTiles). Plain value.
struct HorizonOptions {
  /// Tiles whose box comes within this plan distance of the car are drawn, metres; beyond the
  /// level-0 area coarser tiles are chosen by screen-space error within the triangle bound
  /// (selectLevels, level_selection.h). Not above the draw radius (0): level 0 within the draw
  /// radius only, no pyramid.
  double horizonM = 0;
  /// The screen-space error budget and the triangle bound (level_selection.h); frameTiles sets
  /// their centre, levelZeroRadiusM and maxDistanceM.
  LevelSelectionOptions levels;
};

/// The tiles one frame wants, in the order to acquire() them: first those it draws, then the
/// others within extraRadiusM of the car (the deformation's area, OcclusionFreeView::wantedRadiusM;
/// <= 0: none), level 0, nearest first.
/// Drawn without the pyramid: the level-0 tiles whose box (TilesetTile::box) comes within
/// drawRadiusM of the car in plan (metres) and lies at least partly in the camera's frustum
/// (boxInView), nearest first.
/// Drawn to the horizon (horizon.horizonM > drawRadiusM), in two layers. The near layer: the
/// level-0 tiles in the frustum within R, the larger of drawRadiusM and extraRadiusM (the area
/// the deformation and the route-visibility metric work on), drawn with the frame's camera; when
/// drawRadiusM >= extraRadiusM these are the tiles drawn without the pyramid, in the same order,
/// so the near layer's pixels and depth are the same. The distant layer: the rest of
/// selectLevels' choice out to horizonM (coarser tiles by screen-space error within the triangle
/// bound, and any level-0 tile beyond R), drawn first with `distantCamera`, the frame's camera
/// with its own depth range (near plane half-way from the eye to R's edge, far plane at twice
/// horizonM: withDepthRange, projection.h), so the distant terrain keeps its depth resolution
/// and the near layer's depth buffer is the frame's own (render.h's DistantLayer). No tile with
/// its ancestor, no holes; the distant layer's level-0 tiles nearest first, then its coarse
/// ones (coarse first, then by row and column). Assumes a perspective camera whose eye lies
/// within R of the car in plan (the navigation camera's 1 km). Pure.
struct FrameTiles {
  std::vector<TileAddress> tiles;
  std::size_t drawn = 0;  ///< tiles[0 .. drawn) are drawn
  /// tiles[0 .. nearDrawn) are drawn with the frame's camera, tiles[nearDrawn .. drawn) with
  /// distantCamera (without the pyramid: all of them, nearDrawn == drawn).
  std::size_t nearDrawn = 0;
  /// To the horizon only: the camera of the distant layer, and what selectLevels reported
  /// (triangles drawn in both layers, largest error, culled).
  std::optional<CameraView> distantCamera;
  std::optional<LevelSelection> selection;
};
CLEARROUTE_STREAM_EXPORT FrameTiles frameTiles(const TilesetInfo& tileset, const CameraView& camera, const Enu& car,
                                               double drawRadiusM, double extraRadiusM,
                                               const HorizonOptions& horizon = {});

/// Level-0 tiles whose box comes within `radiusM` (plan distance, metres) of the polyline through `points`
/// (ENU metres; one point is a circle), each once, in route order: by the first segment that
/// reaches the tile, then by distance from that segment's start. For prefetching along a route.
/// Pure; uses tileset.index like tilesAround().
CLEARROUTE_STREAM_EXPORT std::vector<TileAddress> tilesAlong(const TilesetInfo& tileset, std::span<const Enu> points, double radiusM);

}  // namespace clearroute
