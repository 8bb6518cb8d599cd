// Tile streaming (fetch.h, tile_cache.h) on a small analytic bake: the LRU budget and order,
// corrupt/missing tiles (reported, retried, never a crash), a malformed tileset, HTTP against
// python3's http.server (same data as disk, 404 as an error), the loader thread, the frame wait
// budget, the tile selection helpers, and a decode-time measurement on a 257 x 257 tile.
#include "bake.h"
#include "test_support.h"
#include "tile_compare.h"

#include <clearroute/fetch.h>
#include <clearroute/tile_cache.h>

#include <gtest/gtest.h>

#include <arpa/inet.h>
#include <fcntl.h>
#include <netinet/in.h>
#include <signal.h>
#include <spawn.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <map>
#include <thread>

extern char** environ;

using namespace clearroute;
namespace fs = std::filesystem;

namespace {

using Clock = std::chrono::steady_clock;

// A tilted plane with a hill, in UTM 31N; 3.6 x 3.0 km at 50 m with 16-cell tiles: 5 x 4 tiles,
// tiles 475..479 x 5875..5878 of the grid anchored to the CRS origin (at(0, 0) is the south-west one).
fs::path bakeSmall(const std::string& name, int tileCells = 16, int widthPx = 120, int heightPx = 100,
                   double west = 380000, double north = 4703000) {
  const fs::path dir = test::scratchDir("tile_stream_" + name);
  test::writeRaster(dir / "dem.tif", widthPx, heightPx, {west, 30, 0, north, 0, -30}, 32631, [=](int c, int r) {
    const double e = west + 30 * (c + 0.5), n = north - 30 * (r + 0.5);
    const double de = e - 381500, dn = n - 4701200;
    return 900.0 + 0.05 * (e - 380000) + 600.0 * std::exp(-(de * de + dn * dn) / (2 * 600.0 * 600.0));
  });
  bake::BakeSettings s;
  s.demPaths = {dir / "dem.tif"};
  s.outDir = dir / "out";
  s.tileCells = tileCells;
  s.progressBar = false;
  s.threads = 1;
  const auto report = bake::runBake(s);
  EXPECT_EQ(report.tilesWritten, report.tilesTotal);
  return dir / "out";
}

// The tile dx east and dy north of bakeSmall's south-west tile.
TileAddress at(int dx, int dy) { return {475 + dx, 5875 + dy}; }

fs::path tilePath(const fs::path& dir, TileAddress a) { return dir / "tiles" / (tileName(a) + ".glb"); }

std::unique_ptr<TileStream> openStream(const fs::path& dir, TileCacheOptions o) {
  auto r = TileStream::open(std::make_unique<FileFetcher>(dir), o);
  EXPECT_TRUE(r.ok()) << r.errors.joinedErrors();
  return r.ok() ? std::move(*r.value) : nullptr;
}

std::vector<TileAddress> allTiles(const TilesetInfo& ts) {
  std::vector<TileAddress> out;
  for (const auto& t : ts.tiles) out.push_back(t.address);
  return out;
}

void expectSameTile(const TileMesh& a, const TileMesh& b) {
  EXPECT_EQ(a.address, b.address);
  EXPECT_EQ(a.positions, b.positions);
  EXPECT_EQ(a.normals, b.normals);
  EXPECT_EQ(a.texcoords, b.texcoords);
  EXPECT_EQ(a.indices, b.indices);
  EXPECT_EQ(a.texturePng, b.texturePng);
  EXPECT_EQ(a.bakeId, b.bakeId);
  test::expectSameOverlay(a, b);
  EXPECT_EQ(tileByteSize(a), tileByteSize(b));
}

bool contains(const std::vector<TileAddress>& v, TileAddress a) { return std::find(v.begin(), v.end(), a) != v.end(); }

// A fetcher that delays every tile (not tileset.json) by a fixed time: a slow network.
class SlowFetcher final : public Fetcher {
 public:
  SlowFetcher(fs::path root, std::chrono::milliseconds delay) : inner_(std::move(root)), delay_(delay) {}
  Result<std::vector<std::uint8_t>> fetch(const std::string& path) override {
    if (path != "tileset.json") std::this_thread::sleep_for(delay_);
    return inner_.fetch(path);
  }
  [[nodiscard]] std::string location() const override { return "slow " + inner_.location(); }

 private:
  FileFetcher inner_;
  std::chrono::milliseconds delay_;
};

// python3 -m http.server on a free loopback port, stopped (bounded) on destruction.
class HttpServer {
 public:
  explicit HttpServer(const fs::path& dir) {
    port_ = freePort();
    const std::string portText = std::to_string(port_), dirText = dir.string();
    std::vector<std::string> args = {"python3", "-m", "http.server", "--bind", "127.0.0.1", portText,
                                     "--directory", dirText};
    std::vector<char*> argv;
    for (auto& a : args) argv.push_back(a.data());
    argv.push_back(nullptr);
    posix_spawn_file_actions_t actions;
    posix_spawn_file_actions_init(&actions);
    posix_spawn_file_actions_addopen(&actions, 1, "/dev/null", O_WRONLY, 0);
    posix_spawn_file_actions_addopen(&actions, 2, "/dev/null", O_WRONLY, 0);
    if (posix_spawnp(&pid_, "python3", &actions, nullptr, argv.data(), environ) != 0) pid_ = -1;
    posix_spawn_file_actions_destroy(&actions);
  }
  ~HttpServer() {
    if (pid_ <= 0) return;
    kill(pid_, SIGTERM);
    for (int i = 0; i < 50; ++i) {  // at most 5 s, then SIGKILL
      if (waitpid(pid_, nullptr, WNOHANG) == pid_) return;
      std::this_thread::sleep_for(std::chrono::milliseconds(100));
    }
    kill(pid_, SIGKILL);
    waitpid(pid_, nullptr, 0);
  }
  HttpServer(const HttpServer&) = delete;
  HttpServer& operator=(const HttpServer&) = delete;

  [[nodiscard]] bool started() const { return pid_ > 0; }
  [[nodiscard]] std::string url() const { return "http://127.0.0.1:" + std::to_string(port_); }

  /// Polls until the server answers (at most `timeout`).
  [[nodiscard]] bool waitUntilUp(std::chrono::seconds timeout) const {
    HttpOptions o;
    o.connectTimeoutMs = 500;
    o.totalTimeoutMs = 1000;
    HttpFetcher f(url(), o);
    const auto end = Clock::now() + timeout;
    while (Clock::now() < end) {
      if (f.fetch("tileset.json").ok()) return true;
      if (waitpid(pid_, nullptr, WNOHANG) == pid_) return false;  // exited: port taken?
      std::this_thread::sleep_for(std::chrono::milliseconds(100));
    }
    return false;
  }

 private:
  static int freePort() {
    const int fd = socket(AF_INET, SOCK_STREAM, 0);
    sockaddr_in addr{};
    addr.sin_family = AF_INET;
    addr.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    addr.sin_port = 0;
    bind(fd, reinterpret_cast<sockaddr*>(&addr), sizeof addr);
    socklen_t len = sizeof addr;
    getsockname(fd, reinterpret_cast<sockaddr*>(&addr), &len);
    close(fd);
    return ntohs(addr.sin_port);
  }

  pid_t pid_ = -1;
  int port_ = 0;
};

}  // namespace

TEST(TileStream, CacheStaysWithinATinyBudget) {
  const fs::path dir = bakeSmall("budget");
  TileCacheOptions o;
  o.synchronous = true;
  // Room for about two tiles.
  const auto first = decodeTile(test::readBytes(tilePath(dir, at(1, 1))));
  ASSERT_TRUE(first.ok());
  o.budgetBytes = 2 * tileByteSize(*first.value) + 100;
  auto stream = openStream(dir, o);
  ASSERT_TRUE(stream);
  const auto tiles = allTiles(stream->tileset());
  ASSERT_EQ(tiles.size(), 20u);
  for (int round = 0; round < 3; ++round) {
    for (const TileAddress a : tiles) {
      const auto r = stream->acquire(std::span(&a, 1));
      ASSERT_EQ(r.tiles.size(), 1u) << r.errors.joinedErrors();
      EXPECT_EQ(r.tiles[0]->address, a);
      EXPECT_TRUE(r.missing.empty());
      EXPECT_LE(stream->stats().bytes, o.budgetBytes);
    }
  }
  const CacheStats st = stream->stats();
  EXPECT_LE(st.peakBytes, o.budgetBytes);
  EXPECT_GT(st.evictions, 50u);
  EXPECT_EQ(st.hits + st.misses, 60u);
  EXPECT_EQ(st.failed, 0u);

  // A request bigger than the budget still returns every tile (the caller holds them).
  const auto r = stream->acquire(tiles);
  EXPECT_EQ(r.tiles.size(), tiles.size());
  EXPECT_LE(stream->stats().bytes, o.budgetBytes);
}

TEST(TileStream, LruEvictsTheLeastRecentlyUsed) {
  const fs::path dir = bakeSmall("lru");
  // Four tiles; B is the largest, so inserting D after touching A evicts exactly B.
  std::vector<std::pair<std::size_t, TileAddress>> sized;
  for (const TileAddress a : {at(0, 0), at(1, 0), at(2, 0), at(1, 1)}) {
    const auto t = decodeTile(test::readBytes(tilePath(dir, a)));
    ASSERT_TRUE(t.ok());
    sized.emplace_back(tileByteSize(*t.value), a);
  }
  std::sort(sized.begin(), sized.end(), [](const auto& p, const auto& q) { return p.first < q.first; });
  const TileAddress A = sized[0].second, C = sized[1].second, D = sized[2].second, B = sized[3].second;
  TileCacheOptions o;
  o.synchronous = true;
  o.budgetBytes = sized[0].first + sized[1].first + sized[3].first;  // A + C + B exactly
  auto stream = openStream(dir, o);
  ASSERT_TRUE(stream);
  for (const TileAddress a : {A, B, C, A}) ASSERT_EQ(stream->acquire(std::span(&a, 1)).tiles.size(), 1u);
  EXPECT_EQ(stream->stats().evictions, 0u);
  EXPECT_EQ(stream->stats().hits, 1u);
  ASSERT_EQ(stream->acquire(std::span(&D, 1)).tiles.size(), 1u);
  EXPECT_EQ(stream->stats().evictions, 1u);
  EXPECT_TRUE(stream->cached(A));
  EXPECT_FALSE(stream->cached(B));
  EXPECT_TRUE(stream->cached(C));
  EXPECT_TRUE(stream->cached(D));
  EXPECT_EQ(stream->stats().bytes, sized[0].first + sized[1].first + sized[2].first);
}

// at(0, 0) truncated to half, at(1, 0) deleted, at(2, 0) empty, at(3, 0) garbage; at(4, 0) stays good.
static void damageRow(const fs::path& dir) {
  fs::resize_file(tilePath(dir, at(0, 0)), fs::file_size(tilePath(dir, at(0, 0))) / 2);
  fs::remove(tilePath(dir, at(1, 0)));
  fs::resize_file(tilePath(dir, at(2, 0)), 0);
  std::ofstream f(tilePath(dir, at(3, 0)), std::ios::binary | std::ios::trunc);
  for (int i = 0; i < 5000; ++i) f.put(static_cast<char>((i * 7919) & 0xff));
}

static void repair(const fs::path& dir, const fs::path& good) {
  fs::copy(good / "tiles", dir / "tiles", fs::copy_options::recursive | fs::copy_options::overwrite_existing);
}

TEST(TileStream, CorruptAndMissingTilesAreReportedAndRetried) {
  const fs::path dir = bakeSmall("corrupt");
  const fs::path good = dir.parent_path() / "good";
  fs::copy(dir, good, fs::copy_options::recursive);
  const std::vector<TileAddress> row = {at(0, 0), at(1, 0), at(2, 0), at(3, 0), at(4, 0), at(9, 9)};
  const std::vector<TileAddress> good5(row.begin(), row.begin() + 5);

  for (const bool synchronous : {true, false}) {
    SCOPED_TRACE(synchronous ? "synchronous" : "loader thread");
    damageRow(dir);
    TileCacheOptions o;
    o.synchronous = synchronous;
    o.waitBudgetMs = 50;
    auto stream = openStream(dir, o);
    ASSERT_TRUE(stream);
    // With the loader thread: prefetch, then wait (bounded) until every load has finished; the
    // failures are kept for the next acquire() to report.
    auto end = Clock::now() + std::chrono::seconds(20);
    if (!synchronous) {
      stream->prefetch(row);
      while ((stream->stats().failed < 4 || !stream->cached(at(4, 0))) && Clock::now() < end)
        std::this_thread::sleep_for(std::chrono::milliseconds(5));
    }
    TileRequestResult r = stream->acquire(row);
    ASSERT_EQ(r.tiles.size(), 1u) << r.errors.joinedErrors();
    EXPECT_EQ(r.tiles[0]->address, at(4, 0));
    EXPECT_EQ(r.missing.size(), 5u);
    ASSERT_EQ(r.errors.errors.size(), 5u) << r.errors.joinedErrors();  // four bad tiles + one unknown
    for (const TileAddress a : row)
      if (a != at(4, 0)) {
        EXPECT_NE(r.errors.joinedErrors().find("tile " + tileName(a)), std::string::npos) << tileName(a);
      }
    EXPECT_EQ(stream->stats().failed, 4u);
    EXPECT_FALSE(stream->cached(at(0, 0)));
    // Still broken: asked again, they fail again (retried, not remembered as good or bad).
    if (synchronous) {
      r = stream->acquire(good5);
      EXPECT_EQ(r.errors.errors.size(), 4u);
      EXPECT_EQ(stream->stats().failed, 8u);
    }

    // Repaired on disk: a later request loads them, and the good tile stayed cached.
    repair(dir, good);
    end = Clock::now() + std::chrono::seconds(20);
    do {
      r = stream->acquire(good5);
    } while (!synchronous && r.tiles.size() < 5 && Clock::now() < end);
    EXPECT_EQ(r.tiles.size(), 5u) << r.errors.joinedErrors();
    EXPECT_TRUE(r.missing.empty());
    EXPECT_TRUE(r.errors.errors.empty()) << r.errors.joinedErrors();
    EXPECT_TRUE(stream->cached(at(0, 0)));
  }
}

TEST(TileStream, MalformedOrMissingTilesetFailsToOpen) {
  const fs::path dir = test::scratchDir("tile_stream_badtileset");
  {
    auto r = TileStream::open(std::make_unique<FileFetcher>(dir), {});
    EXPECT_FALSE(r.ok());
    EXPECT_NE(r.errors.joinedErrors().find("tileset.json"), std::string::npos) << r.errors.joinedErrors();
  }
  for (const char* text : {"{ not json", "{\"asset\": {\"version\": \"1.1\"}}", "[]", ""}) {
    std::ofstream(dir / "tileset.json", std::ios::trunc) << text;
    auto r = TileStream::open(std::make_unique<FileFetcher>(dir), {});
    EXPECT_FALSE(r.ok()) << text;
    EXPECT_TRUE(r.errors.hasErrors()) << text;
  }
  TileCacheOptions zero;
  zero.budgetBytes = 0;
  EXPECT_FALSE(TileStream::open(std::make_unique<FileFetcher>(dir), zero).ok());
}

TEST(TileStream, FileFetcherRefusesPathsOutsideTheRoot) {
  const fs::path dir = test::scratchDir("tile_stream_paths");
  std::ofstream(dir / "a.bin") << "x";
  FileFetcher f(dir / "sub");
  fs::create_directories(dir / "sub");
  EXPECT_FALSE(f.fetch("../a.bin").ok());
  EXPECT_FALSE(f.fetch("/etc/passwd").ok());
  EXPECT_FALSE(f.fetch("").ok());
  FileFetcher root(dir);
  const auto ok = root.fetch("a.bin");
  ASSERT_TRUE(ok.ok());
  EXPECT_EQ(ok.value->size(), 1u);
}

TEST(TileStream, HttpGivesTheSameTilesAsDiskAnd404IsAnError) {
  const fs::path dir = bakeSmall("http");
  HttpServer server(dir);
  ASSERT_TRUE(server.started()) << "could not start python3 -m http.server";
  ASSERT_TRUE(server.waitUntilUp(std::chrono::seconds(15))) << "http.server did not answer at " << server.url();

  TileCacheOptions o;
  o.synchronous = true;
  auto overHttp = TileStream::open(makeFetcher(server.url() + "/"), o);
  ASSERT_TRUE(overHttp.ok()) << overHttp.errors.joinedErrors();
  auto fromDisk = TileStream::open(makeFetcher(dir.string()), o);
  ASSERT_TRUE(fromDisk.ok()) << fromDisk.errors.joinedErrors();
  const auto tiles = allTiles((*fromDisk.value)->tileset());
  EXPECT_EQ((*overHttp.value)->tileset().tiles.size(), tiles.size());
  const auto a = (*overHttp.value)->acquire(tiles);
  const auto b = (*fromDisk.value)->acquire(tiles);
  ASSERT_EQ(a.tiles.size(), tiles.size()) << a.errors.joinedErrors();
  ASSERT_EQ(b.tiles.size(), tiles.size()) << b.errors.joinedErrors();
  for (std::size_t i = 0; i < tiles.size(); ++i) expectSameTile(*a.tiles[i], *b.tiles[i]);

  // Raw bytes too, from several threads at once (the fetcher is thread-safe).
  HttpFetcher http(server.url());
  std::vector<std::thread> threads;
  std::vector<int> same(tiles.size(), 0);
  for (std::size_t i = 0; i < tiles.size(); ++i) {
    threads.emplace_back([&, i] {
      const std::string path = "tiles/" + tileName(tiles[i]) + ".glb";
      const auto got = http.fetch(path);
      same[i] = got.ok() && *got.value == test::readBytes(dir / path) ? 1 : 0;
    });
  }
  for (auto& t : threads) t.join();
  EXPECT_EQ(std::count(same.begin(), same.end(), 1), static_cast<long>(tiles.size()));

  const auto missing = http.fetch("tiles/0/99_99.glb");
  EXPECT_FALSE(missing.ok());
  EXPECT_NE(missing.errors.joinedErrors().find("404"), std::string::npos) << missing.errors.joinedErrors();
  auto noTileset = TileStream::open(makeFetcher(server.url() + "/tiles"), o);
  EXPECT_FALSE(noTileset.ok());
  EXPECT_NE(noTileset.errors.joinedErrors().find("404"), std::string::npos) << noTileset.errors.joinedErrors();
}

TEST(TileStream, UnreachableServerIsAnError) {
  HttpOptions o;
  o.connectTimeoutMs = 1000;
  o.totalTimeoutMs = 2000;
  // Nothing listens on the port just released.
  const int fd = socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in addr{};
  addr.sin_family = AF_INET;
  addr.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  bind(fd, reinterpret_cast<sockaddr*>(&addr), sizeof addr);
  socklen_t len = sizeof addr;
  getsockname(fd, reinterpret_cast<sockaddr*>(&addr), &len);
  close(fd);
  HttpFetcher f("http://127.0.0.1:" + std::to_string(ntohs(addr.sin_port)), o);
  const auto t0 = Clock::now();
  const auto r = f.fetch("tileset.json");
  EXPECT_FALSE(r.ok());
  EXPECT_TRUE(r.errors.hasErrors());
  EXPECT_LT(Clock::now() - t0, std::chrono::seconds(5));
}

TEST(TileStream, PrefetchThreadLoadsTiles) {
  const fs::path dir = bakeSmall("prefetch");
  TileCacheOptions o;
  o.prefetchThreads = 2;
  auto stream = openStream(dir, o);
  ASSERT_TRUE(stream);
  const auto tiles = allTiles(stream->tileset());
  stream->prefetch(tiles);
  const auto end = Clock::now() + std::chrono::seconds(20);
  while (Clock::now() < end && !std::all_of(tiles.begin(), tiles.end(), [&](TileAddress a) { return stream->cached(a); }))
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  const auto r = stream->acquire(tiles);
  EXPECT_EQ(r.tiles.size(), tiles.size());
  EXPECT_TRUE(r.missing.empty());
  EXPECT_EQ(stream->stats().hits, tiles.size());
  EXPECT_EQ(stream->stats().misses, 0u);
  // Same data as a direct decode.
  auto direct = decodeTile(test::readBytes(tilePath(dir, at(2, 1))));
  ASSERT_TRUE(direct.ok());
  toLocalFrame(*direct.value, stream->tileset().frame, stream->tileset().frame);  // what the stream does on load
  for (const auto& t : r.tiles)
    if (t->address == at(2, 1)) expectSameTile(*t, *direct.value);
}

TEST(TileStream, AcquireWaitsNoLongerThanItsBudget) {
  const fs::path dir = bakeSmall("waitbudget");
  TileCacheOptions o;
  o.waitBudgetMs = 5;
  o.prefetchThreads = 2;
  // Each tile takes 1.5 s to arrive; the bounds below leave slack for a loaded test machine.
  auto opened = TileStream::open(std::make_unique<SlowFetcher>(dir, std::chrono::milliseconds(1500)), o);
  ASSERT_TRUE(opened.ok()) << opened.errors.joinedErrors();
  auto& stream = *opened.value;
  const std::vector<TileAddress> want = {at(0, 0), at(1, 0)};
  // Not in flight yet: queued and missing at once.
  auto t0 = Clock::now();
  auto r = stream->acquire(want);
  EXPECT_LT(Clock::now() - t0, std::chrono::milliseconds(500));
  EXPECT_TRUE(r.tiles.empty());
  EXPECT_EQ(r.missing.size(), 2u);
  EXPECT_TRUE(r.errors.errors.empty());
  // In flight: waited for at most the budget (plus scheduling slack), still missing.
  t0 = Clock::now();
  r = stream->acquire(want);
  EXPECT_LT(Clock::now() - t0, std::chrono::milliseconds(500));
  EXPECT_GE(r.waitMs, 4.0);  // it did wait for the tiles in flight
  EXPECT_LE(r.waitMs, 500.0);
  EXPECT_EQ(r.missing.size(), 2u);
  // Eventually there (bounded poll).
  const auto end = Clock::now() + std::chrono::seconds(10);
  do {
    r = stream->acquire(want);
  } while (r.tiles.size() < 2 && Clock::now() < end);
  EXPECT_EQ(r.tiles.size(), 2u);
}

TEST(TileStream, TilesAroundAndAlong) {
  const fs::path dir = bakeSmall("select");
  const auto ts = parseTileset(test::readText(dir / "tileset.json"));
  ASSERT_TRUE(ts.ok());
  const TilesetInfo& info = *ts.value;
  const TilesetTile* t21 = nullptr;
  for (const auto& t : info.tiles)
    if (t.address == at(2, 1)) t21 = &t;
  ASSERT_NE(t21, nullptr);
  const Enu centre{t21->box[0], t21->box[1], 0};
  const auto one = tilesAround(info, centre, 1.0);
  ASSERT_EQ(one.size(), 1u);
  EXPECT_EQ(one[0], (at(2, 1)));
  // One tile side (16 x 50 m) reaches the 8 neighbours' boxes (and no further): 9 tiles.
  const auto ring = tilesAround(info, centre, 16 * 50.0 * 0.75);
  EXPECT_EQ(ring.size(), 9u);
  EXPECT_EQ(ring[0], (at(2, 1)));
  EXPECT_EQ(tilesAround(info, centre, 1e6).size(), info.tiles.size());

  // A route along the southern row from west to east, then north: row y=0 in order, then x=4 up.
  const TilesetTile *t00 = nullptr, *t40 = nullptr, *t43 = nullptr;
  for (const auto& t : info.tiles) {
    if (t.address == at(0, 0)) t00 = &t;
    if (t.address == at(4, 0)) t40 = &t;
    if (t.address == at(4, 3)) t43 = &t;
  }
  ASSERT_TRUE(t00 && t40 && t43);
  const std::vector<Enu> route = {{t00->box[0], t00->box[1], 0}, {t40->box[0], t40->box[1], 0}, {t43->box[0], t43->box[1], 0}};
  const auto along = tilesAlong(info, route, 1.0);
  const std::vector<TileAddress> expected = {at(0, 0), at(1, 0), at(2, 0), at(3, 0), at(4, 0), at(4, 1), at(4, 2), at(4, 3)};
  EXPECT_EQ(along, expected);
  // A segment crossing a tile without a point inside it still selects it.
  const std::vector<Enu> diagonal = {{t00->box[0], t00->box[1], 0}, {t43->box[0], t43->box[1], 0}};
  const auto diag = tilesAlong(info, diagonal, 0.0);
  EXPECT_TRUE(contains(diag, at(0, 0)));
  EXPECT_TRUE(contains(diag, at(4, 3)));
  EXPECT_TRUE(contains(diag, at(2, 1)) || contains(diag, at(2, 2)));
  EXPECT_TRUE(tilesAlong(info, {}, 100.0).empty());
}

TEST(TileStream, TilesMovedIntoTheStreamsFrameKeepBordersBitIdentical) {
  // Format 3 tiles come in their own frames; the stream moves them into one ENU frame of its
  // choosing through their exact ECEF points, so a vertex two tiles share gets the same floats in
  // both, whichever frame. Boxes are restated in that frame.
  const fs::path dir = bakeSmall("frame");
  for (const bool own : {false, true}) {
    SCOPED_TRACE(own ? "a frame 7 km away" : "the tileset's frame");
    TileCacheOptions o;
    o.synchronous = true;
    if (own) o.frameOrigin = Geodetic{42.40, 1.60, 300.0};
    auto stream = openStream(dir, o);
    ASSERT_TRUE(stream);
    const TilesetInfo& ts = stream->tileset();
    if (own) {
      EXPECT_EQ(ts.frame.origin().latDeg, 42.40);
    }
    const auto r = stream->acquire(allTiles(ts));
    ASSERT_EQ(r.tiles.size(), 20u) << r.errors.joinedErrors();
    std::map<std::pair<int, int>, const TileMesh*> byAddress;
    for (const auto& t : r.tiles) {
      EXPECT_EQ(t->frame.kind, TileFrame::Kind::Enu);
      byAddress[{t->address.x, t->address.y}] = t.get();
    }
    int shared = 0;
    for (const auto& [key, tile] : byAddress) {
      std::map<std::pair<float, float>, std::array<float, 4>> mine;
      for (std::size_t v = 0; v < tile->vertexCount(); ++v)
        mine[{tile->positions[v * 3], tile->positions[v * 3 + 1]}] = {tile->positions[v * 3 + 2], tile->normals[v * 3],
                                                                      tile->normals[v * 3 + 1], tile->normals[v * 3 + 2]};
      for (const auto& [dx, dy] : {std::pair{1, 0}, std::pair{0, 1}}) {
        const auto other = byAddress.find({key.first + dx, key.second + dy});
        if (other == byAddress.end()) continue;
        int common = 0;
        for (std::size_t v = 0; v < other->second->vertexCount(); ++v) {
          const float* p = &other->second->positions[v * 3];
          const auto it = mine.find({p[0], p[1]});
          if (it == mine.end()) continue;
          ++common;
          const float* n = &other->second->normals[v * 3];
          EXPECT_EQ(it->second, (std::array<float, 4>{p[2], n[0], n[1], n[2]}));
        }
        // The whole shared column (row) matched by its plan floats.
        const auto& g = tile->gridRange;
        EXPECT_EQ(common, dx == 1 ? g[3] - g[1] + 1 : g[2] - g[0] + 1);
        shared += common;
      }
      // The tile lies inside its box, in the stream's frame.
      const TilesetTile* entry = nullptr;
      for (const auto& t : ts.tiles)
        if (t.address == tile->address) entry = &t;
      ASSERT_NE(entry, nullptr);
      for (std::size_t v = 0; v < tile->vertexCount(); ++v)
        for (int a = 0; a < 3; ++a)
          EXPECT_LE(std::abs(tile->positions[v * 3 + a] - entry->box[a]), entry->box[3 + a * 4] + 0.01);
    }
    EXPECT_GT(shared, 100);
  }
}

// Measurement, not a check: decode time of a full 257 x 257-vertex tile.
TEST(TileStream, DecodeTimeOfA257Tile) {
  // 13.2 x 13.2 km at 30 m around tile 30_367 (384 .. 396.8 km east, 4697.6 .. 4710.4 km north):
  // one full 256-cell tile at 50 m.
  const fs::path dir = bakeSmall("decode257", 256, 440, 440, 383980, 4710420);
  const auto bytes = test::readBytes(tilePath(dir, {30, 367}));
  auto first = decodeTile(bytes);
  ASSERT_TRUE(first.ok()) << first.errors.joinedErrors();
  ASSERT_EQ(first.value->vertexCount(), 257u * 257u);
  constexpr int kRuns = 20;
  const auto t0 = Clock::now();
  std::size_t checksum = 0;
  for (int i = 0; i < kRuns; ++i) checksum += decodeTile(bytes).value->indices.size();
  const double ms = std::chrono::duration<double, std::milli>(Clock::now() - t0).count() / kRuns;
  EXPECT_EQ(checksum, kRuns * first.value->indices.size());
  const double nsPerVertex = ms * 1e6 / static_cast<double>(first.value->vertexCount());
  std::cout << "decodeTile 257x257: " << bytes.size() << " bytes, " << ms << " ms per tile, " << nsPerVertex
            << " ns per vertex, decoded size " << tileByteSize(*first.value) << " bytes ("
            << first.value->terrainLandmarks.size() << " terrain landmarks)\n";
  RecordProperty("decode_ms", std::to_string(ms));
  RecordProperty("decode_ns_per_vertex", std::to_string(nsPerVertex));
}
