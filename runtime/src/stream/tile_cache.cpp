// TileStream: tileset.json, a load queue served by loader threads, and an LRU cache of decoded
// tiles bounded by decoded bytes. See tile_cache.h for the load states and the threading rules.
#include <clearroute/tile_cache.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <cstdio>
#include <deque>
#include <exception>
#include <list>
#include <mutex>
#include <string>
#include <thread>
#include <unordered_map>

namespace clearroute {
namespace {

using Clock = std::chrono::steady_clock;


double msSince(Clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
}

Clock::duration milliseconds(double ms) {
  return std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double, std::milli>(ms));
}

std::string megabytes(std::size_t bytes) {
  char text[32];
  std::snprintf(text, sizeof text, "%.1f MB", static_cast<double>(bytes) / 1048576.0);  // MiB, as --cache-mb
  return text;
}

enum class LoadState { Queued, Loading, Ready, Failed };

struct Entry {
  LoadState state = LoadState::Queued;
  const TilesetTile* tile = nullptr;          // its entry in the tileset
  std::shared_ptr<TileMesh> mesh;             // Ready (handed out as const; mutable only for recycling)
  std::size_t bytes = 0;                      // Ready
  std::list<std::uint64_t>::iterator lru;     // Ready: position in State::lru
  ErrorList errors;                           // Failed: not yet reported
  int failures = 0;                           // consecutive failed loads
  Clock::time_point retryAt{};                // Failed: not fetched again before
  bool permanent = false;                     // Failed: never retried (larger than the budget)
};

// Fetch, check and decode one tile (through the caller's workspace) and move it into the stream's
// frame, no lock held. Never throws.
Result<TileMesh> loadTile(Fetcher& fetcher, const TilesetTile& tile, const std::string& tilesetBakeId,
                          std::size_t maxBytes, const LocalFrame& frame, const LocalFrame& tilesetFrame,
                          TileDecodeWorkspace& workspace) {
  const std::string name = "tile " + tileName(tile.address) + " (" + tile.uri + ")";
  try {
    auto bytes = fetcher.fetch(tile.uri, maxBytes);
    if (!bytes.ok()) return Result<TileMesh>::failure(name + ": " + bytes.errors.joinedErrors());
    auto mesh = decodeTilesetTile(*bytes.value, tile, tilesetBakeId, &workspace);
    if (!mesh.ok()) return Result<TileMesh>::failure(name + ": " + mesh.errors.joinedErrors());
    toLocalFrame(*mesh.value, frame, tilesetFrame);
    return mesh;
  } catch (const std::exception& e) {  // bad_alloc on absurd sizes: reported, not thrown
    return Result<TileMesh>::failure(name + ": " + e.what());
  }
}

double pointRectDistance(double e, double n, const PlanRect& r) {
  const double de = std::max({r.e0 - e, 0.0, e - r.e1});
  const double dn = std::max({r.n0 - n, 0.0, n - r.n1});
  return std::hypot(de, dn);
}

double pointSegmentDistance(double e, double n, const Enu& a, const Enu& b) {
  const double se = b.e - a.e, sn = b.n - a.n;
  const double len2 = se * se + sn * sn;
  double t = len2 > 0 ? ((e - a.e) * se + (n - a.n) * sn) / len2 : 0.0;
  t = std::clamp(t, 0.0, 1.0);
  return std::hypot(e - (a.e + t * se), n - (a.n + t * sn));
}

bool segmentsCross(double ax, double ay, double bx, double by, double cx, double cy, double dx, double dy) {
  const auto orient = [](double px, double py, double qx, double qy, double rx, double ry) {
    return (qx - px) * (ry - py) - (qy - py) * (rx - px);
  };
  const double d1 = orient(cx, cy, dx, dy, ax, ay), d2 = orient(cx, cy, dx, dy, bx, by);
  const double d3 = orient(ax, ay, bx, by, cx, cy), d4 = orient(ax, ay, bx, by, dx, dy);
  return ((d1 > 0) != (d2 > 0)) && ((d3 > 0) != (d4 > 0));
}

// Plan distance between a segment and a rectangle (0 when they touch).
double segmentRectDistance(const Enu& a, const Enu& b, const PlanRect& r) {
  double d = std::min(pointRectDistance(a.e, a.n, r), pointRectDistance(b.e, b.n, r));
  if (d == 0) return 0;
  const double cornerE[4] = {r.e0, r.e1, r.e1, r.e0}, cornerN[4] = {r.n0, r.n0, r.n1, r.n1};
  for (int k = 0; k < 4; ++k) {
    const int j = (k + 1) % 4;
    if (segmentsCross(a.e, a.n, b.e, b.n, cornerE[k], cornerN[k], cornerE[j], cornerN[j])) return 0;
    d = std::min(d, pointSegmentDistance(cornerE[k], cornerN[k], a, b));
  }
  return d;
}

bool addressLess(TileAddress a, TileAddress b) { return a.x != b.x ? a.x < b.x : a.y < b.y; }

// Sorted, each once: the index's candidates hold a tile once per cell it overlaps.
void sortUnique(std::vector<std::uint32_t>& v) {
  std::sort(v.begin(), v.end());
  v.erase(std::unique(v.begin(), v.end()), v.end());
}

}  // namespace

std::size_t tileByteSize(const TileSizeCounts& c) {
  std::size_t n = sizeof(TileMesh);
  n += c.vertices * 8 * sizeof(float);  // positions, normals, uvs
  n += c.indices * sizeof(std::uint32_t);
  n += c.skirtVertices * 8 * sizeof(float) + c.skirtTriangles * 6 * sizeof(std::uint32_t);
  n += c.textureBytes + c.bakeIdBytes;
  n += c.terrainLandmarks * sizeof(TerrainLandmarkPoint);
  n += c.roadLandmarks * sizeof(RoadLandmarkPoint);
  n += c.landmarkLinks * sizeof(std::array<std::uint32_t, 2>);
  n += c.roadPieces * sizeof(TileRoad) + c.roadPoints * sizeof(std::array<float, 3>);
  return n;
}

std::size_t tileByteSize(const TileMesh& t) {
  TileSizeCounts c;
  c.vertices = t.vertexCount();
  c.indices = t.indices.size();
  c.skirtVertices = t.skirt.positions.size() / 3;
  c.skirtTriangles = t.skirt.indices.size() / 6;  // kept in both windings
  c.textureBytes = t.texturePng.size();
  c.bakeIdBytes = t.bakeId.size();
  c.terrainLandmarks = t.terrainLandmarks.size();
  c.roadLandmarks = t.roadLandmarks.size();
  c.landmarkLinks = t.landmarkLinks.size();
  c.roadPieces = t.roads.size();
  for (const auto& r : t.roads) c.roadPoints += r.points.size();
  return tileByteSize(c);
}

struct TileStream::State {
  std::unique_ptr<Fetcher> fetcher;
  TileCacheOptions options;
  TilesetInfo tileset;           // in the stream's frame
  LocalFrame tilesetFrame;       // the frame tileset.json states (format 1 to 3 tiles are in it)
  std::size_t maxTileBytes = 0;  // largest tile file fetched
  std::unordered_map<std::uint64_t, const TilesetTile*> coarseIndex;  // levels 1 and up

  // Guarded by `mutex`.
  mutable std::mutex mutex;
  std::condition_variable changed;  // a load finished, or stop
  std::condition_variable work;     // the queue grew, or stop
  std::unordered_map<std::uint64_t, Entry> entries;
  std::list<std::uint64_t> lru;     // front: most recently used (Ready entries only)
  std::deque<std::uint64_t> queue;  // Queued entries, front first
  CacheStats stats;
  bool stop = false;

  std::vector<std::thread> threads;
  // Decode workspaces not in use (tile.h): each load takes one and gives it back, so loader
  // threads and inline loads reuse their scratch memory from tile to tile.
  // Evicted tiles nobody holds any more, at most one per load that can be in flight: their
  // buffers are decoded into again, so a long drive stops faulting in fresh memory per tile.
  std::vector<std::unique_ptr<TileDecodeWorkspace>> spareWorkspaces;
  std::vector<TileMesh> recycledTiles;

  std::unique_ptr<TileDecodeWorkspace> takeWorkspace() {  // lock held
    std::unique_ptr<TileDecodeWorkspace> w;
    if (spareWorkspaces.empty()) {
      w = std::make_unique<TileDecodeWorkspace>();
    } else {
      w = std::move(spareWorkspaces.back());
      spareWorkspaces.pop_back();
    }
    if (!recycledTiles.empty()) {
      w->recycle(std::move(recycledTiles.back()));
      recycledTiles.pop_back();
    }
    return w;
  }

  const TilesetTile* find(TileAddress a) const {
    if (a.level > 0) {
      const auto it = coarseIndex.find(tileKey(a));
      return it == coarseIndex.end() ? nullptr : it->second;
    }
    const std::int32_t i = tileset.index.find(a);
    return i < 0 ? nullptr : &tileset.tiles[static_cast<std::size_t>(i)];
  }

  void touch(Entry& e) { lru.splice(lru.begin(), lru, e.lru); }

  Result<TileMesh> load(const TilesetTile& tile, TileDecodeWorkspace& workspace) {
    return loadTile(*fetcher, tile, tileset.bakeId, maxTileBytes, tileset.frame, tilesetFrame, workspace);
  }

  void fail(Entry& e, ErrorList errors, bool permanent) {
    e.state = LoadState::Failed;
    e.mesh.reset();
    e.errors = std::move(errors);
    e.permanent = permanent;
    ++e.failures;
    const double backoff =
        std::min(options.retryBackoffMaxMs, options.retryBackoffMs * std::ldexp(1.0, std::min(e.failures - 1, 30)));
    e.retryAt = Clock::now() + milliseconds(backoff);
    ++stats.failed;
  }

  // Stores a finished load (lock held) and wakes waiters. Ready tiles go to the LRU front, then
  // the least recently used are evicted until the budget holds. A tile larger than the whole
  // budget fails for good (decoding it again would give the same size). Returns the mesh, or null.
  std::shared_ptr<const TileMesh> finish(std::uint64_t k, TileAddress a, Result<TileMesh>&& loaded) {
    changed.notify_all();
    Entry& e = entries[k];
    if (!loaded.ok()) {
      fail(e, std::move(loaded.errors), false);
      return nullptr;
    }
    const std::size_t bytes = tileByteSize(*loaded.value);
    if (bytes > options.budgetBytes) {
      ErrorList errors;
      errors.addError("tile " + tileName(a) + " decodes to " + megabytes(bytes) + ", more than the cache budget of " +
                      megabytes(options.budgetBytes) + "; it is not drawn");
      fail(e, std::move(errors), true);
      return nullptr;
    }
    auto mesh = std::make_shared<TileMesh>(std::move(*loaded.value));
    e = Entry{};
    e.tile = find(a);
    e.mesh = mesh;
    e.bytes = bytes;
    e.state = LoadState::Ready;
    lru.push_front(k);
    e.lru = lru.begin();
    stats.bytes += e.bytes;
    while (stats.bytes > options.budgetBytes && !lru.empty()) {
      const std::uint64_t victim = lru.back();
      lru.pop_back();
      const auto it = entries.find(victim);
      stats.bytes -= it->second.bytes;
      // Nobody else holds the tile (checked under the lock, and copies are only made under it):
      // its buffers go to the next decode (TileDecodeWorkspace::recycle) instead of the heap.
      if (it->second.mesh.use_count() == 1 && recycledTiles.size() < threads.size() + 1)
        recycledTiles.push_back(std::move(*it->second.mesh));
      entries.erase(it);
      ++stats.evictions;
    }
    stats.peakBytes = std::max(stats.peakBytes, stats.bytes);
    return mesh;
  }

  void enqueue(const TilesetTile& tile, bool front) {
    const std::uint64_t k = tileKey(tile.address);
    entries[k].state = LoadState::Queued;
    entries[k].tile = &tile;
    if (front) queue.push_front(k);
    else queue.push_back(k);
    work.notify_one();
  }

  // A failed entry may be loaded again: not for good, and its retry time has come.
  static bool retryDue(const Entry& e) { return !e.permanent && Clock::now() >= e.retryAt; }

  void loaderLoop() {
    std::unique_lock lock(mutex);
    while (true) {
      work.wait(lock, [&] { return stop || !queue.empty(); });
      if (stop) return;
      const std::uint64_t k = queue.front();
      queue.pop_front();
      const auto it = entries.find(k);
      if (it == entries.end() || it->second.state != LoadState::Queued) continue;
      it->second.state = LoadState::Loading;
      const TilesetTile& tile = *it->second.tile;
      auto workspace = takeWorkspace();
      lock.unlock();
      Result<TileMesh> loaded = load(tile, *workspace);
      lock.lock();
      spareWorkspaces.push_back(std::move(workspace));
      finish(k, tile.address, std::move(loaded));
    }
  }

  // Synchronous mode: load inline, the lock released during I/O and decoding. A failure is kept
  // as Failed; with `errors`, it is reported there at once.
  std::shared_ptr<const TileMesh> loadInline(std::unique_lock<std::mutex>& lock, const TilesetTile& tile,
                                             ErrorList* errors) {
    const std::uint64_t k = tileKey(tile.address);
    entries[k].state = LoadState::Loading;
    auto workspace = takeWorkspace();
    lock.unlock();
    Result<TileMesh> loaded = load(tile, *workspace);
    lock.lock();
    spareWorkspaces.push_back(std::move(workspace));
    auto mesh = finish(k, tile.address, std::move(loaded));
    if (!mesh && errors != nullptr) {
      Entry& e = entries[k];
      errors->merge(e.errors);
      e.errors = {};
    }
    return mesh;
  }
};

TileStream::TileStream(std::unique_ptr<State> state) : state_(std::move(state)) {}

TileStream::~TileStream() {
  {
    std::lock_guard lock(state_->mutex);
    state_->stop = true;
  }
  state_->fetcher->shutdown();  // fetches in flight return within about 50 ms
  state_->work.notify_all();
  state_->changed.notify_all();
  for (auto& t : state_->threads) t.join();
}

Result<std::unique_ptr<TileStream>> TileStream::open(std::unique_ptr<Fetcher> fetcher, TileCacheOptions options) {
  using R = Result<std::unique_ptr<TileStream>>;
  if (!fetcher) return R::failure("no fetcher");
  if (options.budgetBytes == 0) return R::failure("tile cache budget must be > 0 bytes");
  if (!options.synchronous && options.prefetchThreads < 1)
    return R::failure("prefetchThreads must be >= 1 unless synchronous");
  if (!(options.waitBudgetMs >= 0)) return R::failure("waitBudgetMs must be >= 0");
  if (options.maxTilesPerAcquire == 0) return R::failure("maxTilesPerAcquire must be >= 1");
  if (!(options.retryBackoffMs >= 0) || !(options.retryBackoffMaxMs >= options.retryBackoffMs))
    return R::failure("retryBackoffMs must be >= 0 and at most retryBackoffMaxMs");
  try {
    const TilesetLimits limits;
    auto bytes = fetcher->fetch("tileset.json", limits.maxBytes);
    if (!bytes.ok()) return R::failure("tileset.json at " + fetcher->location() + ": " + bytes.errors.joinedErrors());
    const std::string_view text(reinterpret_cast<const char*>(bytes.value->data()), bytes.value->size());
    auto info = parseTileset(text, limits);
    if (!info.ok()) return R::failure("tileset.json at " + fetcher->location() + ": " + info.errors.joinedErrors());

    auto state = std::make_unique<State>();
    state->fetcher = std::move(fetcher);
    state->options = options;
    state->tilesetFrame = info.value->frame;
    state->tileset = options.frameOrigin ? inFrame(*info.value, LocalFrame(*options.frameOrigin)) : std::move(*info.value);
    state->maxTileBytes = options.maxTileBytes > 0 ? options.maxTileBytes : maxTileFileBytes(state->tileset);
    for (const TilesetTile& t : state->tileset.coarseTiles) state->coarseIndex.emplace(tileKey(t.address), &t);
    R result;
    result.errors = info.errors;  // warnings
    std::unique_ptr<TileStream> stream(new TileStream(std::move(state)));
    if (!options.synchronous) {
      State* s = stream->state_.get();
      for (int i = 0; i < options.prefetchThreads; ++i) s->threads.emplace_back([s] { s->loaderLoop(); });
    }
    result.value = std::move(stream);
    return result;
  } catch (const std::exception& e) {  // thread creation or allocation failure
    return R::failure(std::string("opening tile stream: ") + e.what());
  }
}

const TilesetInfo& TileStream::tileset() const { return state_->tileset; }

void TileStream::prefetch(std::span<const TileAddress> tiles) {
  State& s = *state_;
  std::unique_lock lock(s.mutex);
  for (const TileAddress a : tiles) {
    const TilesetTile* tile = s.find(a);
    if (tile == nullptr) continue;
    const std::uint64_t k = tileKey(a);
    const auto it = s.entries.find(k);
    if (it != s.entries.end()) {
      // Ready: keep it longer. Queued/Loading: already on its way. Failed: again once its retry
      // time has come (its errors wait for the next acquire() to report them).
      Entry& e = it->second;
      if (e.state == LoadState::Ready) s.touch(e);
      if (e.state != LoadState::Failed || !State::retryDue(e)) continue;
    }
    if (s.options.synchronous)
      s.loadInline(lock, *tile, nullptr);
    else
      s.enqueue(*tile, false);
  }
}

TileRequestResult TileStream::acquire(std::span<const TileAddress> wanted) {
  State& s = *state_;
  TileRequestResult out;
  const auto t0 = Clock::now();
  const auto deadline = t0 + milliseconds(s.options.waitBudgetMs);
  const std::size_t handled = std::min(wanted.size(), s.options.maxTilesPerAcquire);
  if (handled < wanted.size())
    out.errors.addError("acquire: " + std::to_string(wanted.size()) + " tiles asked, more than the " +
                        std::to_string(s.options.maxTilesPerAcquire) + " one call may hold; the last " +
                        std::to_string(wanted.size() - handled) + " are missing");
  std::vector<std::shared_ptr<const TileMesh>> got(handled);
  std::vector<std::uint8_t> wait(handled, 0);
  std::unique_lock lock(s.mutex);
  bool anyWait = false;
  double waitedMs = 0;

  // Pass 1: hits, failures to report, and tiles to queue or load.
  for (std::size_t i = 0; i < handled; ++i) {
    const TileAddress a = wanted[i];
    const TilesetTile* tile = s.find(a);
    if (tile == nullptr) {
      out.errors.addError("tile " + tileName(a) + " is not in the tileset");
      continue;
    }
    const std::uint64_t k = tileKey(a);
    auto it = s.entries.find(k);
    if (it != s.entries.end() && it->second.state == LoadState::Ready) {
      ++s.stats.hits;
      s.touch(it->second);
      got[i] = it->second.mesh;
      continue;
    }
    ++s.stats.misses;
    if (it != s.entries.end() && it->second.state == LoadState::Failed) {
      Entry& e = it->second;
      out.errors.merge(e.errors);  // reported once
      e.errors = {};
      if (!State::retryDue(e)) continue;
    } else if (it != s.entries.end()) {             // Queued or Loading
      if (it->second.state == LoadState::Queued) {  // needed now: move ahead of prefetches
        const auto q = std::find(s.queue.begin(), s.queue.end(), k);
        if (q != s.queue.end()) {
          s.queue.erase(q);
          s.queue.push_front(k);
        }
      }
      wait[i] = 1;
      anyWait = true;
      continue;
    }
    if (s.options.synchronous) {
      const auto t1 = Clock::now();
      got[i] = s.loadInline(lock, *tile, &out.errors);
      waitedMs += msSince(t1);
    } else {
      s.enqueue(*tile, true);
    }
  }

  // Pass 2: wait, within the budget, for tiles that were already in flight.
  if (anyWait) {
    const auto pending = [&] {
      for (std::size_t i = 0; i < handled; ++i) {
        if (!wait[i]) continue;
        const auto it = s.entries.find(tileKey(wanted[i]));
        if (it != s.entries.end() && (it->second.state == LoadState::Queued || it->second.state == LoadState::Loading))
          return true;
      }
      return false;
    };
    const auto t1 = Clock::now();
    s.changed.wait_until(lock, deadline, [&] { return s.stop || !pending(); });
    waitedMs += msSince(t1);
    for (std::size_t i = 0; i < handled; ++i) {
      if (!wait[i]) continue;
      const auto it = s.entries.find(tileKey(wanted[i]));
      if (it == s.entries.end()) continue;  // loaded and evicted by a later load already
      Entry& e = it->second;
      if (e.state == LoadState::Ready) {
        s.touch(e);
        got[i] = e.mesh;
      } else if (e.state == LoadState::Failed) {
        out.errors.merge(e.errors);
        e.errors = {};
      }
    }
  }
  lock.unlock();

  for (std::size_t i = 0; i < wanted.size(); ++i) {
    if (i < handled && got[i])
      out.tiles.push_back(std::move(got[i]));
    else out.missing.push_back(wanted[i]);
  }
  out.waitMs = waitedMs;
  return out;
}

bool TileStream::cached(TileAddress address) const {
  std::lock_guard lock(state_->mutex);
  const auto it = state_->entries.find(tileKey(address));
  return it != state_->entries.end() && it->second.state == LoadState::Ready;
}

CacheStats TileStream::stats() const {
  std::lock_guard lock(state_->mutex);
  return state_->stats;
}

namespace {

// The tileset's tiles within radiusM of centre in plan, nearest first (ties by address). Through
// tileset.index: its cost grows with the tiles near the circle, not with the tileset.
std::vector<const TilesetTile*> tileEntriesAround(const TilesetInfo& tileset, const Enu& centre, double radiusM) {
  const TileIndex& index = tileset.index;
  std::vector<std::uint32_t> candidates;
  index.appendCandidates({centre.e - radiusM, centre.n - radiusM, centre.e + radiusM, centre.n + radiusM}, candidates);
  sortUnique(candidates);
  std::vector<std::pair<double, const TilesetTile*>> found;
  for (const std::uint32_t t : candidates) {
    if (t >= tileset.tiles.size() || t >= index.rects.size()) continue;  // an index of other tiles
    const double d = pointRectDistance(centre.e, centre.n, index.rects[t]);
    if (d <= radiusM) found.emplace_back(d, &tileset.tiles[t]);
  }
  std::sort(found.begin(), found.end(), [](const auto& a, const auto& b) {
    return a.first != b.first ? a.first < b.first : addressLess(a.second->address, b.second->address);
  });
  std::vector<const TilesetTile*> out;
  out.reserve(found.size());
  for (const auto& f : found) out.push_back(f.second);
  return out;
}

}  // namespace

std::vector<TileAddress> tilesAround(const TilesetInfo& tileset, const Enu& centre, double radiusM) {
  std::vector<TileAddress> out;
  for (const TilesetTile* t : tileEntriesAround(tileset, centre, radiusM)) out.push_back(t->address);
  return out;
}

FrameTiles frameTiles(const TilesetInfo& tileset, const CameraView& camera, const Enu& car, double drawRadiusM,
                      double extraRadiusM, const HorizonOptions& horizon) {
  FrameTiles out;
  const auto range = perspectiveDepthRange(camera);
  if (horizon.horizonM > drawRadiusM && range) {
    const double levelZeroRadiusM = std::max(drawRadiusM, extraRadiusM);
    const double farM = std::max((*range)[1], 2 * horizon.horizonM);
    const double eyeToCarM = std::hypot(camera.eye[0] - car.e, camera.eye[1] - car.n);
    out.distantCamera = withDepthRange(camera, std::max((*range)[0], 0.5 * (levelZeroRadiusM - eyeToCarM)), farM);
    LevelSelectionOptions levels = horizon.levels;
    levels.centre = car;
    levels.levelZeroRadiusM = levelZeroRadiusM;
    levels.maxDistanceM = horizon.horizonM;
    LevelSelection selection = selectLevels(tileset, withDepthRange(camera, (*range)[0], farM), levels);
    // The near layer: the selected level-0 tiles within R that the frame's own camera sees, nearest
    // first, as without the pyramid; then the distant layer's level-0 tiles, nearest first, then
    // its coarse ones as selected.
    std::vector<std::pair<double, TileAddress>> nearTiles, distantLevelZero;
    for (const TileAddress& a : selection.tiles) {
      const std::int32_t i = a.level == 0 ? tileset.index.find(a) : -1;
      if (i < 0 || static_cast<std::size_t>(i) >= tileset.index.rects.size()) continue;
      const double d = pointRectDistance(car.e, car.n, tileset.index.rects[static_cast<std::size_t>(i)]);
      const bool nearLayer = d <= levelZeroRadiusM && boxInView(camera, tileset.tiles[static_cast<std::size_t>(i)].box);
      (nearLayer ? nearTiles : distantLevelZero).emplace_back(d, a);
    }
    const auto nearestFirst = [](const auto& a, const auto& b) {
      return a.first != b.first ? a.first < b.first : addressLess(a.second, b.second);
    };
    std::sort(nearTiles.begin(), nearTiles.end(), nearestFirst);
    std::sort(distantLevelZero.begin(), distantLevelZero.end(), nearestFirst);
    for (const auto& z : nearTiles) out.tiles.push_back(z.second);
    out.nearDrawn = out.tiles.size();
    for (const auto& z : distantLevelZero) out.tiles.push_back(z.second);
    for (const TileAddress& a : selection.tiles)
      if (a.level > 0) out.tiles.push_back(a);
    out.selection = std::move(selection);
  } else {
    for (const TilesetTile* t : tileEntriesAround(tileset, car, drawRadiusM))
      if (boxInView(camera, t->box)) out.tiles.push_back(t->address);
    out.nearDrawn = out.tiles.size();
  }
  out.drawn = out.tiles.size();
  if (!(extraRadiusM > 0)) return out;
  for (const TilesetTile* t : tileEntriesAround(tileset, car, extraRadiusM)) {
    const auto drawn = out.tiles.begin() + static_cast<std::ptrdiff_t>(out.drawn);
    if (std::find(out.tiles.begin(), drawn, t->address) == drawn) out.tiles.push_back(t->address);
  }
  return out;
}

std::vector<TileAddress> tilesAlong(const TilesetInfo& tileset, std::span<const Enu> points, double radiusM) {
  if (points.empty()) return {};
  if (points.size() == 1) return tilesAround(tileset, points[0], radiusM);
  const TileIndex& index = tileset.index;
  struct Hit {
    std::size_t segment;
    double distance;
    std::uint32_t tile;
  };
  std::vector<Hit> hits;
  std::vector<std::uint32_t> candidates;
  for (std::size_t s = 0; s + 1 < points.size(); ++s) {
    const Enu& a = points[s];
    const Enu& b = points[s + 1];
    candidates.clear();
    index.appendCandidates({std::min(a.e, b.e) - radiusM, std::min(a.n, b.n) - radiusM, std::max(a.e, b.e) + radiusM,
                            std::max(a.n, b.n) + radiusM},
                           candidates);
    sortUnique(candidates);
    for (const std::uint32_t t : candidates) {
      if (t >= tileset.tiles.size() || t >= index.rects.size()) continue;
      const PlanRect& r = index.rects[t];
      if (segmentRectDistance(a, b, r) <= radiusM) hits.push_back({s, pointRectDistance(a.e, a.n, r), t});
    }
  }
  // Each tile once, at the first segment that reaches it.
  std::sort(hits.begin(), hits.end(),
            [](const Hit& p, const Hit& q) { return p.tile != q.tile ? p.tile < q.tile : p.segment < q.segment; });
  hits.erase(std::unique(hits.begin(), hits.end(), [](const Hit& p, const Hit& q) { return p.tile == q.tile; }),
             hits.end());
  std::sort(hits.begin(), hits.end(), [&](const Hit& p, const Hit& q) {
    if (p.segment != q.segment) return p.segment < q.segment;
    if (p.distance != q.distance) return p.distance < q.distance;
    return addressLess(tileset.tiles[p.tile].address, tileset.tiles[q.tile].address);
  });
  std::vector<TileAddress> out;
  out.reserve(hits.size());
  for (const auto& h : hits) out.push_back(tileset.tiles[h.tile].address);
  return out;
}

}  // namespace clearroute
