// TileStream: tileset.json, a load queue served by loader threads, and an LRU cache of decoded
// tiles bounded by decoded bytes. See tile_cache.h for the load states and the threading rules.
#include <clearroute/tile_cache.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <condition_variable>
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

// Level (5 bits: kMaxTileLevel is 24), then x and y, 29 bits each with their sign: far beyond any
// address a tileset can hold (2^28 tiles of 256 cells of 1 m along an axis).
std::uint64_t key(TileAddress a) {
  constexpr std::uint64_t kMask = (std::uint64_t{1} << 29) - 1;
  return (static_cast<std::uint64_t>(a.level) << 58) | ((static_cast<std::uint64_t>(a.x) & kMask) << 29) |
         (static_cast<std::uint64_t>(a.y) & kMask);
}

double msSince(Clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
}

enum class LoadState { Queued, Loading, Ready, Failed };

struct Entry {
  LoadState state = LoadState::Queued;
  std::shared_ptr<TileMesh> mesh;             // Ready (handed out as const; mutable only for recycling)
  std::size_t bytes = 0;                      // Ready
  std::list<std::uint64_t>::iterator lru;     // Ready: position in State::lru
  ErrorList errors;                           // Failed
};

// Fetch + decode one tile (through the caller's workspace) and move it into the stream's frame,
// no lock held. Never throws.
Result<TileMesh> loadTile(Fetcher& fetcher, const TilesetTile& tile, const LocalFrame& frame,
                          const LocalFrame& tilesetFrame, TileDecodeWorkspace& workspace) {
  const std::string name = tileName(tile.address);
  try {
    auto bytes = fetcher.fetch(tile.uri);
    if (!bytes.ok()) return Result<TileMesh>::failure("tile " + name + ": " + bytes.errors.joinedErrors());
    auto mesh = decodeTile(*bytes.value, workspace);
    if (!mesh.ok()) return Result<TileMesh>::failure("tile " + name + " (" + tile.uri + "): " + mesh.errors.joinedErrors());
    if (!(mesh.value->address == tile.address)) {
      return Result<TileMesh>::failure("tile " + name + " (" + tile.uri + "): holds tile " +
                                       tileName(mesh.value->address));
    }
    toLocalFrame(*mesh.value, frame, tilesetFrame);
    return mesh;
  } catch (const std::exception& e) {  // bad_alloc on absurd sizes: reported, not thrown
    return Result<TileMesh>::failure("tile " + name + ": " + e.what());
  }
}

// Plan (east, north) extent of a 3D Tiles oriented box.
struct Rect {
  double e0, n0, e1, n1;
};

Rect planRect(const std::array<double, 12>& b) {
  const double he = std::abs(b[3]) + std::abs(b[6]) + std::abs(b[9]);
  const double hn = std::abs(b[4]) + std::abs(b[7]) + std::abs(b[10]);
  return {b[0] - he, b[1] - hn, b[0] + he, b[1] + hn};
}

double pointRectDistance(double e, double n, const Rect& r) {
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
double segmentRectDistance(const Enu& a, const Enu& b, const Rect& r) {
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

}  // namespace

std::size_t tileByteSize(const TileMesh& t) {
  std::size_t n = sizeof(TileMesh);
  n += (t.positions.size() + t.normals.size() + t.texcoords.size()) * sizeof(float);
  n += t.indices.size() * sizeof(std::uint32_t);
  n += t.texturePng.size() + t.bakeId.size();
  n += t.terrainLandmarks.size() * sizeof(TerrainLandmarkPoint);
  n += t.roadLandmarks.size() * sizeof(RoadLandmarkPoint);
  n += t.landmarkLinks.size() * sizeof(t.landmarkLinks[0]);
  for (const auto& r : t.roads) n += sizeof(TileRoad) + r.points.size() * sizeof(r.points[0]);
  return n;
}

struct TileStream::State {
  std::unique_ptr<Fetcher> fetcher;
  TileCacheOptions options;
  TilesetInfo tileset;          // in the stream's frame
  LocalFrame tilesetFrame;      // the frame tileset.json states (format 1 and 2 tiles are in it)
  std::unordered_map<std::uint64_t, const TilesetTile*> tileIndex;  // every level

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
    const auto it = tileIndex.find(key(a));
    return it == tileIndex.end() ? nullptr : it->second;
  }

  void touch(Entry& e) { lru.splice(lru.begin(), lru, e.lru); }

  // Stores a finished load (lock held) and wakes waiters. Ready tiles go to the LRU front, then
  // the least recently used are evicted until the budget holds; a tile larger than the whole
  // budget is evicted at once. Returns the mesh (even if evicted) so the caller can hand it out.
  std::shared_ptr<const TileMesh> finish(std::uint64_t k, Result<TileMesh>&& loaded) {
    changed.notify_all();
    Entry& e = entries[k];
    if (!loaded.ok()) {
      e.state = LoadState::Failed;
      e.errors = std::move(loaded.errors);
      ++stats.failed;
      return nullptr;
    }
    auto mesh = std::make_shared<TileMesh>(std::move(*loaded.value));
    e.mesh = mesh;
    e.bytes = tileByteSize(*mesh);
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

  void enqueue(std::uint64_t k, bool front) {
    entries[k].state = LoadState::Queued;
    if (front) queue.push_front(k);
    else queue.push_back(k);
    work.notify_one();
  }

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
      const TilesetTile& tile = *tileIndex.at(k);
      auto workspace = takeWorkspace();
      lock.unlock();
      Result<TileMesh> loaded = loadTile(*fetcher, tile, tileset.frame, tilesetFrame, *workspace);
      lock.lock();
      spareWorkspaces.push_back(std::move(workspace));
      finish(k, std::move(loaded));
    }
  }

  // Synchronous mode: load inline, the lock released during I/O and decoding. With `errors`, a
  // failure is reported there and forgotten (the next request retries); without, it is kept as
  // Failed for the next acquire() to report.
  std::shared_ptr<const TileMesh> loadInline(std::unique_lock<std::mutex>& lock, std::uint64_t k, ErrorList* errors) {
    entries[k].state = LoadState::Loading;
    const TilesetTile& tile = *tileIndex.at(k);
    auto workspace = takeWorkspace();
    lock.unlock();
    Result<TileMesh> loaded = loadTile(*fetcher, tile, tileset.frame, tilesetFrame, *workspace);
    lock.lock();
    spareWorkspaces.push_back(std::move(workspace));
    if (!loaded.ok() && errors != nullptr) errors->merge(loaded.errors);
    auto mesh = finish(k, std::move(loaded));
    if (!mesh && errors != nullptr) entries.erase(k);
    return mesh;
  }
};

TileStream::TileStream(std::unique_ptr<State> state) : state_(std::move(state)) {}

TileStream::~TileStream() {
  {
    std::lock_guard lock(state_->mutex);
    state_->stop = true;
  }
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
  try {
    auto bytes = fetcher->fetch("tileset.json");
    if (!bytes.ok()) return R::failure("tileset.json at " + fetcher->location() + ": " + bytes.errors.joinedErrors());
    const std::string_view text(reinterpret_cast<const char*>(bytes.value->data()), bytes.value->size());
    auto info = parseTileset(text);
    if (!info.ok()) return R::failure("tileset.json at " + fetcher->location() + ": " + info.errors.joinedErrors());

    auto state = std::make_unique<State>();
    state->fetcher = std::move(fetcher);
    state->options = options;
    state->tilesetFrame = info.value->frame;
    state->tileset = options.frameOrigin ? inFrame(*info.value, LocalFrame(*options.frameOrigin)) : std::move(*info.value);
    R result;
    result.errors = info.errors;  // warnings
    for (const auto* list : {&state->tileset.tiles, &state->tileset.coarseTiles})
      for (const TilesetTile& t : *list) {
        const auto [it, inserted] = state->tileIndex.emplace(key(t.address), &t);
        if (!inserted) result.errors.addWarning("tileset.json: tile " + tileName(t.address) + " listed twice; the first entry is used");
      }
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
    if (s.find(a) == nullptr) continue;
    const std::uint64_t k = key(a);
    const auto it = s.entries.find(k);
    if (it != s.entries.end()) {
      // Ready: keep it longer. Queued/Loading: already on its way. Failed: the failure waits for
      // the next acquire() to report it, which then allows a retry.
      if (it->second.state == LoadState::Ready) s.touch(it->second);
      continue;
    }
    if (s.options.synchronous) s.loadInline(lock, k, nullptr);
    else s.enqueue(k, false);
  }
}

TileRequestResult TileStream::acquire(std::span<const TileAddress> wanted) {
  State& s = *state_;
  TileRequestResult out;
  const auto t0 = Clock::now();
  const auto deadline = t0 + std::chrono::duration_cast<Clock::duration>(
                                 std::chrono::duration<double, std::milli>(s.options.waitBudgetMs));
  std::vector<std::shared_ptr<const TileMesh>> got(wanted.size());
  std::vector<std::uint8_t> wait(wanted.size(), 0);
  std::unique_lock lock(s.mutex);
  bool anyWait = false;
  double waitedMs = 0;

  // Pass 1: hits, failures to report, and tiles to queue or load.
  for (std::size_t i = 0; i < wanted.size(); ++i) {
    const TileAddress a = wanted[i];
    if (s.find(a) == nullptr) {
      out.errors.addError("tile " + tileName(a) + " is not in the tileset");
      continue;
    }
    const std::uint64_t k = key(a);
    auto it = s.entries.find(k);
    if (it != s.entries.end() && it->second.state == LoadState::Ready) {
      ++s.stats.hits;
      s.touch(it->second);
      got[i] = it->second.mesh;
      continue;
    }
    ++s.stats.misses;
    if (it != s.entries.end() && it->second.state == LoadState::Failed) {
      out.errors.merge(it->second.errors);
      s.entries.erase(it);  // reported: a later request retries
      continue;
    }
    if (it != s.entries.end()) {  // Queued or Loading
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
      got[i] = s.loadInline(lock, k, &out.errors);
      waitedMs += msSince(t1);
    } else {
      s.enqueue(k, true);
    }
  }

  // Pass 2: wait, within the budget, for tiles that were already in flight.
  if (anyWait) {
    const auto pending = [&] {
      for (std::size_t i = 0; i < wanted.size(); ++i) {
        if (!wait[i]) continue;
        const auto it = s.entries.find(key(wanted[i]));
        if (it != s.entries.end() && (it->second.state == LoadState::Queued || it->second.state == LoadState::Loading))
          return true;
      }
      return false;
    };
    const auto t1 = Clock::now();
    s.changed.wait_until(lock, deadline, [&] { return s.stop || !pending(); });
    waitedMs += msSince(t1);
    for (std::size_t i = 0; i < wanted.size(); ++i) {
      if (!wait[i]) continue;
      const auto it = s.entries.find(key(wanted[i]));
      if (it == s.entries.end()) continue;  // loaded and evicted at once (bigger than the budget)
      if (it->second.state == LoadState::Ready) {
        s.touch(it->second);
        got[i] = it->second.mesh;
      } else if (it->second.state == LoadState::Failed) {
        out.errors.merge(it->second.errors);
        s.entries.erase(it);
      }
    }
  }
  lock.unlock();

  for (std::size_t i = 0; i < wanted.size(); ++i) {
    if (got[i]) out.tiles.push_back(std::move(got[i]));
    else out.missing.push_back(wanted[i]);
  }
  out.waitMs = waitedMs;
  return out;
}

bool TileStream::cached(TileAddress address) const {
  std::lock_guard lock(state_->mutex);
  const auto it = state_->entries.find(key(address));
  return it != state_->entries.end() && it->second.state == LoadState::Ready;
}

CacheStats TileStream::stats() const {
  std::lock_guard lock(state_->mutex);
  return state_->stats;
}

std::vector<TileAddress> tilesAround(const TilesetInfo& tileset, const Enu& centre, double radiusM) {
  std::vector<std::pair<double, TileAddress>> found;
  for (const auto& t : tileset.tiles) {
    const double d = pointRectDistance(centre.e, centre.n, planRect(t.box));
    if (d <= radiusM) found.emplace_back(d, t.address);
  }
  std::sort(found.begin(), found.end(), [](const auto& a, const auto& b) {
    return a.first != b.first ? a.first < b.first : addressLess(a.second, b.second);
  });
  std::vector<TileAddress> out;
  out.reserve(found.size());
  for (const auto& f : found) out.push_back(f.second);
  return out;
}

std::vector<TileAddress> tilesAlong(const TilesetInfo& tileset, std::span<const Enu> points, double radiusM) {
  if (points.empty()) return {};
  if (points.size() == 1) return tilesAround(tileset, points[0], radiusM);
  struct Hit {
    std::size_t segment;
    double distance;
    TileAddress address;
  };
  std::vector<Hit> hits;
  for (const auto& t : tileset.tiles) {
    const Rect r = planRect(t.box);
    for (std::size_t s = 0; s + 1 < points.size(); ++s) {
      if (segmentRectDistance(points[s], points[s + 1], r) <= radiusM) {
        hits.push_back({s, pointRectDistance(points[s].e, points[s].n, r), t.address});
        break;
      }
    }
  }
  std::sort(hits.begin(), hits.end(), [](const Hit& a, const Hit& b) {
    if (a.segment != b.segment) return a.segment < b.segment;
    if (a.distance != b.distance) return a.distance < b.distance;
    return addressLess(a.address, b.address);
  });
  std::vector<TileAddress> out;
  out.reserve(hits.size());
  for (const auto& h : hits) out.push_back(h.address);
  return out;
}

}  // namespace clearroute
