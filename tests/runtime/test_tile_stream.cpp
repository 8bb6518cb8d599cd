// Tile streaming (fetch.h, tile_cache.h) on a small analytic bake: the LRU budget and order,
// corrupt/missing tiles (reported once, retried after a backoff, never a crash), tampered,
// mixed-up and foreign tiles (the tileset's size, SHA-256 and bake_id), a tile larger than the
// budget, the cap on tiles per acquire, a malformed tileset, HTTP from the loopback test server
// (same data as disk, 404 as an error), the loader thread, the frame wait budget, the tile
// selection helpers, and a decode-time measurement on a 257 x 257 tile. The HTTP client's faults
// are in test_fetch.cpp.
#include "bake.h"
#include "processes.h"
#include "small_bake.h"
#include "test_support.h"

#include <clearroute/fetch.h>
#include <clearroute/tile_cache.h>

#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <map>
#include <mutex>
#include <nlohmann/json.hpp>
#include <thread>

using namespace clearroute;
namespace fs = std::filesystem;

namespace {

using Clock = std::chrono::steady_clock;

fs::path bakeSmall(const std::string& name, int tileCells = 16, int widthPx = 120, int heightPx = 100) {
  return test::bakeSmallRegion(test::scratchDir("tile_stream_" + name), tileCells, widthPx, heightPx);
}

std::unique_ptr<TileStream> openStream(const fs::path& dir, TileCacheOptions o) {
  auto r = TileStream::open(std::make_unique<FileFetcher>(dir), o);
  EXPECT_TRUE(r.ok()) << r.errors.joinedErrors();
  return r.ok() ? std::move(*r.value) : nullptr;
}

void expectSameTile(const TileMesh& a, const TileMesh& b) {
  EXPECT_EQ(a.address, b.address);
  EXPECT_EQ(a.positions, b.positions);
  EXPECT_EQ(a.normals, b.normals);
  EXPECT_EQ(a.texcoords, b.texcoords);
  EXPECT_EQ(a.indices, b.indices);
  EXPECT_EQ(a.texturePng, b.texturePng);
  EXPECT_EQ(a.bakeId, b.bakeId);
  ASSERT_EQ(a.terrainLandmarks.size(), b.terrainLandmarks.size());
  for (std::size_t i = 0; i < a.terrainLandmarks.size(); ++i) {
    EXPECT_EQ(a.terrainLandmarks[i].id, b.terrainLandmarks[i].id);
    EXPECT_EQ(a.terrainLandmarks[i].position, b.terrainLandmarks[i].position);
    EXPECT_EQ(a.terrainLandmarks[i].viewMask, b.terrainLandmarks[i].viewMask);
  }
  EXPECT_EQ(a.roadLandmarks.size(), b.roadLandmarks.size());
  EXPECT_EQ(a.landmarkLinks, b.landmarkLinks);
  EXPECT_EQ(a.roads.size(), b.roads.size());
  EXPECT_EQ(tileByteSize(a), tileByteSize(b));
}

bool contains(const std::vector<TileAddress>& v, TileAddress a) { return std::find(v.begin(), v.end(), a) != v.end(); }

// A fetcher that delays every tile (not tileset.json) by a fixed time: a slow network.
class SlowFetcher final : public Fetcher {
 public:
  SlowFetcher(fs::path root, std::chrono::milliseconds delay) : inner_(std::move(root)), delay_(delay) {}
  [[nodiscard]] std::string location() const override { return "slow " + inner_.location(); }

 protected:
  Result<std::vector<std::uint8_t>> fetchChecked(const std::string& path, std::size_t maxBytes) override {
    if (path != "tileset.json") std::this_thread::sleep_for(delay_);
    return inner_.fetch(path, maxBytes);
  }

 private:
  FileFetcher inner_;
  std::chrono::milliseconds delay_;
};

// Counts fetches per path (a tile fetched again is a retry).
class CountingFetcher final : public Fetcher {
 public:
  explicit CountingFetcher(fs::path root) : inner_(std::move(root)) {}
  [[nodiscard]] std::string location() const override { return inner_.location(); }
  [[nodiscard]] int count(const std::string& path) const {
    std::lock_guard lock(mutex_);
    const auto it = counts_.find(path);
    return it == counts_.end() ? 0 : it->second;
  }

 protected:
  Result<std::vector<std::uint8_t>> fetchChecked(const std::string& path, std::size_t maxBytes) override {
    {
      std::lock_guard lock(mutex_);
      ++counts_[path];
    }
    return inner_.fetch(path, maxBytes);
  }

 private:
  FileFetcher inner_;
  mutable std::mutex mutex_;
  std::map<std::string, int> counts_;
};

}  // namespace

TEST(TileStream, CacheStaysWithinATinyBudget) {
  const fs::path dir = bakeSmall("budget");
  TileCacheOptions o;
  o.synchronous = true;
  // Room for about two tiles.
  const auto first = decodeTile(test::readBytes(dir / "tiles" / "1_1.glb"));
  ASSERT_TRUE(first.ok());
  o.budgetBytes = 2 * tileByteSize(*first.value) + 100;
  auto stream = openStream(dir, o);
  ASSERT_TRUE(stream);
  const auto tiles = test::tileAddresses(stream->tileset());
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
  for (const TileAddress a : {TileAddress{0, 0}, TileAddress{1, 0}, TileAddress{2, 0}, TileAddress{1, 1}}) {
    const auto t = decodeTile(test::readBytes(dir / "tiles" / (tileName(a) + ".glb")));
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

// 0_0 truncated to half, 1_0 deleted, 2_0 empty, 3_0 garbage; 4_0 stays good.
static void damageRow(const fs::path& dir) {
  fs::resize_file(dir / "tiles" / "0_0.glb", fs::file_size(dir / "tiles" / "0_0.glb") / 2);
  fs::remove(dir / "tiles" / "1_0.glb");
  fs::resize_file(dir / "tiles" / "2_0.glb", 0);
  std::ofstream f(dir / "tiles" / "3_0.glb", std::ios::binary | std::ios::trunc);
  for (int i = 0; i < 5000; ++i) f.put(static_cast<char>((i * 7919) & 0xff));
}

static void repair(const fs::path& dir, const fs::path& good) {
  for (const auto& p : fs::directory_iterator(good / "tiles"))
    fs::copy_file(p.path(), dir / "tiles" / p.path().filename(), fs::copy_options::overwrite_existing);
}

TEST(TileStream, CorruptAndMissingTilesAreReportedAndRetried) {
  const fs::path dir = bakeSmall("corrupt");
  const fs::path good = dir.parent_path() / "good";
  fs::copy(dir, good, fs::copy_options::recursive);
  const std::vector<TileAddress> row = {{0, 0}, {1, 0}, {2, 0}, {3, 0}, {4, 0}, {9, 9}};
  const std::vector<TileAddress> good5(row.begin(), row.begin() + 5);

  for (const bool synchronous : {true, false}) {
    SCOPED_TRACE(synchronous ? "synchronous" : "loader thread");
    damageRow(dir);
    TileCacheOptions o;
    o.synchronous = synchronous;
    o.waitBudgetMs = 50;
    o.retryBackoffMs = 100;
    auto stream = openStream(dir, o);
    ASSERT_TRUE(stream);
    // With the loader thread: prefetch, then wait (bounded) until every load has finished; the
    // failures are kept for the next acquire() to report.
    auto end = Clock::now() + std::chrono::seconds(20);
    if (!synchronous) {
      stream->prefetch(row);
      while ((stream->stats().failed < 4 || !stream->cached({4, 0})) && Clock::now() < end)
        std::this_thread::sleep_for(std::chrono::milliseconds(5));
    }
    TileRequestResult r = stream->acquire(row);
    ASSERT_EQ(r.tiles.size(), 1u) << r.errors.joinedErrors();
    EXPECT_EQ(r.tiles[0]->address, (TileAddress{4, 0}));
    EXPECT_EQ(r.missing.size(), 5u);
    ASSERT_EQ(r.errors.errors.size(), 5u) << r.errors.joinedErrors();  // four bad tiles + one unknown
    for (const std::string name : {"0_0", "1_0", "2_0", "3_0", "9_9"})
      EXPECT_NE(r.errors.joinedErrors().find("tile " + name), std::string::npos) << name;
    EXPECT_EQ(stream->stats().failed, 4u);
    EXPECT_FALSE(stream->cached({0, 0}));
    // Remembered: asked again at once, they are missing, without a new load or a repeated error.
    r = stream->acquire(good5);
    EXPECT_TRUE(r.errors.errors.empty()) << r.errors.joinedErrors();
    EXPECT_EQ(r.missing.size(), 4u);
    EXPECT_EQ(stream->stats().failed, 4u);
    // After their backoff (100 ms) they are tried again: still broken, failed and reported again.
    std::this_thread::sleep_for(std::chrono::milliseconds(150));
    r = stream->acquire(good5);
    end = Clock::now() + std::chrono::seconds(20);
    while (!synchronous && stream->stats().failed < 8 && Clock::now() < end)
      std::this_thread::sleep_for(std::chrono::milliseconds(5));
    if (!synchronous) r = stream->acquire(good5);
    EXPECT_EQ(r.errors.errors.size(), 4u) << r.errors.joinedErrors();
    EXPECT_EQ(stream->stats().failed, 8u);

    // Repaired on disk: once the (doubled, 200 ms) backoff is over, a request loads them, and the
    // good tile stayed cached.
    repair(dir, good);
    std::this_thread::sleep_for(std::chrono::milliseconds(250));
    end = Clock::now() + std::chrono::seconds(20);
    do {
      r = stream->acquire(good5);
    } while (!synchronous && r.tiles.size() < 5 && Clock::now() < end);
    EXPECT_EQ(r.tiles.size(), 5u) << r.errors.joinedErrors();
    EXPECT_TRUE(r.missing.empty());
    EXPECT_TRUE(r.errors.errors.empty()) << r.errors.joinedErrors();
    EXPECT_TRUE(stream->cached({0, 0}));
  }
}

TEST(TileStream, FailedTilesBackOffExponentially) {
  // A missing tile asked for by every frame: fetched at 0, 0.1, 0.3, 0.7, 1.1, 1.5, 1.9 s (backoff
  // 100 ms doubling to 400 ms), not 200 times as before the backoff.
  const fs::path dir = bakeSmall("backoff");
  fs::remove(dir / "tiles" / "1_1.glb");
  for (const bool synchronous : {true, false}) {
    SCOPED_TRACE(synchronous ? "synchronous" : "loader thread");
    TileCacheOptions o;
    o.synchronous = synchronous;
    o.retryBackoffMs = 100;
    o.retryBackoffMaxMs = 400;
    auto counting = std::make_unique<CountingFetcher>(dir);
    CountingFetcher& fetches = *counting;
    auto opened = TileStream::open(std::move(counting), o);
    ASSERT_TRUE(opened.ok()) << opened.errors.joinedErrors();
    auto& stream = *opened.value;
    const TileAddress a{1, 1};
    int errors = 0, frames = 0;
    const auto end = Clock::now() + std::chrono::milliseconds(2000);
    while (Clock::now() < end) {
      const auto r = stream->acquire(std::span(&a, 1));
      errors += static_cast<int>(r.errors.errors.size());
      EXPECT_EQ(r.missing.size(), 1u);
      ++frames;
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
    const int n = fetches.count("tiles/1_1.glb");
    EXPECT_GT(frames, 100);
    EXPECT_GE(n, 4);       // it is retried...
    EXPECT_LE(n, 9);       // ...but not every frame
    EXPECT_LE(errors, n);  // each failure reported at most once
    EXPECT_GE(errors, n - 1);
  }
}

TEST(TileStream, ATileLargerThanTheBudgetIsOneErrorAndNeverDecodedAgain) {
  const fs::path dir = bakeSmall("overbudget");
  const auto one = decodeTile(test::readBytes(dir / "tiles" / "1_1.glb"));
  ASSERT_TRUE(one.ok());
  for (const bool synchronous : {true, false}) {
    SCOPED_TRACE(synchronous ? "synchronous" : "loader thread");
    TileCacheOptions o;
    o.synchronous = synchronous;
    o.budgetBytes = tileByteSize(*one.value) / 2;  // no tile fits
    o.retryBackoffMs = 1;
    auto counting = std::make_unique<CountingFetcher>(dir);
    CountingFetcher& fetches = *counting;
    auto opened = TileStream::open(std::move(counting), o);
    ASSERT_TRUE(opened.ok());
    auto& stream = *opened.value;
    const TileAddress a{1, 1};
    ErrorList all;
    for (int frame = 0; frame < 100; ++frame) {
      const auto r = stream->acquire(std::span(&a, 1));
      all.merge(r.errors);
      EXPECT_TRUE(r.tiles.empty());
      std::this_thread::sleep_for(std::chrono::milliseconds(2));
    }
    ASSERT_EQ(all.errors.size(), 1u) << all.joinedErrors();
    EXPECT_NE(all.errors[0].find("tile 1_1 decodes to"), std::string::npos) << all.errors[0];
    EXPECT_NE(all.errors[0].find("more than the cache budget of"), std::string::npos) << all.errors[0];
    EXPECT_EQ(fetches.count("tiles/1_1.glb"), 1);  // remembered, not re-decoded in a loop
    EXPECT_EQ(stream->stats().failed, 1u);
    EXPECT_EQ(stream->stats().bytes, 0u);
  }
}

TEST(TileStream, AcquireHandlesAtMostItsCap) {
  const fs::path dir = bakeSmall("cap");
  TileCacheOptions o;
  o.synchronous = true;
  o.maxTilesPerAcquire = 4;
  auto stream = openStream(dir, o);
  ASSERT_TRUE(stream);
  const std::vector<TileAddress> six = {{0, 0}, {1, 0}, {2, 0}, {3, 0}, {4, 0}, {0, 1}};
  const auto r = stream->acquire(six);
  ASSERT_EQ(r.tiles.size(), 4u);
  EXPECT_EQ(r.missing, (std::vector<TileAddress>{{4, 0}, {0, 1}}));
  ASSERT_EQ(r.errors.errors.size(), 1u) << r.errors.joinedErrors();
  EXPECT_NE(r.errors.errors[0].find("6 tiles asked, more than the 4"), std::string::npos) << r.errors.errors[0];
  EXPECT_FALSE(stream->cached({4, 0}));  // not even loaded
}

TEST(TileStream, TamperedMixedUpAndForeignTilesAreRejected) {
  const fs::path dir = bakeSmall("integrity");
  // 0_0: one byte of its texture changed (it still decodes); 1_0: a copy of 2_0 (mixed up);
  // 3_0: carries another bake's id (the tileset's hash updated to match, so only bake_id differs).
  auto bytes = test::readBytes(dir / "tiles" / "0_0.glb");
  bytes[bytes.size() - 40] ^= 0x20;
  std::ofstream(dir / "tiles" / "0_0.glb", std::ios::binary | std::ios::trunc)
      .write(reinterpret_cast<const char*>(bytes.data()), static_cast<std::streamsize>(bytes.size()));
  EXPECT_TRUE(decodeTile(bytes).ok()) << "the tampering must be invisible to the decoder";
  fs::copy_file(dir / "tiles" / "2_0.glb", dir / "tiles" / "1_0.glb", fs::copy_options::overwrite_existing);
  nlohmann::json doc = nlohmann::json::parse(test::readText(dir / "tileset.json"));
  for (auto& child : doc["root"]["children"])
    if (child["extras"]["clearroute"]["tile"] == nlohmann::json::array({3, 0}))
      child["content"]["extras"]["clearroute"]["bake_id"] = std::string(64, 'e');
  std::ofstream(dir / "tileset.json", std::ios::trunc) << doc.dump(1);

  TileCacheOptions o;
  o.synchronous = true;
  auto stream = openStream(dir, o);
  ASSERT_TRUE(stream);
  const std::vector<TileAddress> row = {{0, 0}, {1, 0}, {2, 0}, {3, 0}, {4, 0}};
  const auto r = stream->acquire(row);
  EXPECT_EQ(r.tiles.size(), 2u);
  ASSERT_EQ(r.errors.errors.size(), 3u) << r.errors.joinedErrors();
  EXPECT_NE(r.errors.errors[0].find("tile 0_0 (tiles/0_0.glb): SHA-256 differs"), std::string::npos)
      << r.errors.errors[0];
  EXPECT_NE(r.errors.errors[1].find("tile 1_0"), std::string::npos) << r.errors.errors[1];
  EXPECT_NE(r.errors.errors[2].find("tile 3_0 (tiles/3_0.glb): bake_id"), std::string::npos) << r.errors.errors[2];

  // clearroute-bake inspect verifies the same records: exit 9, the three tiles named.
  const auto inspect = test::runProcess({CLEARROUTE_BAKE_EXE, "inspect", dir.string()});
  EXPECT_EQ(inspect.exitCode, 9) << inspect.output;
  EXPECT_NE(inspect.output.find("SHA-256 differs"), std::string::npos) << inspect.output;
  EXPECT_NE(inspect.output.find("bake_id"), std::string::npos) << inspect.output;
  EXPECT_NE(inspect.output.find("3 tiles could not be read"), std::string::npos) << inspect.output;
}

TEST(TileStream, BakeWarnsAboutTilesOverItsBudget) {
  // --tile-budget-mb between the smallest and largest tile: exactly the tiles whose decoded size
  // (the runtime's tileByteSize) is over it get a warning.
  bake::BakeSettings s = test::smallRegionSettings(test::scratchDir("tile_stream_budget_warning"));
  s.tileBudgetMb = 1e9;
  EXPECT_TRUE(bake::runBake(s).warnings.empty());
  std::vector<std::pair<std::size_t, std::string>> sizes;
  for (const auto& e : fs::directory_iterator(s.outDir / "tiles")) {
    const auto t = decodeTile(test::readBytes(e.path()));
    ASSERT_TRUE(t.ok());
    sizes.emplace_back(tileByteSize(*t.value), tileName(t.value->address));
  }
  std::sort(sizes.begin(), sizes.end());
  ASSERT_LT(sizes.front().first, sizes.back().first);
  s.tileBudgetMb = static_cast<double>(sizes.front().first + sizes.back().first) / 2 / 1048576.0;
  const auto report = bake::runBake(s);
  std::size_t over = 0;
  for (const auto& [bytes, name] : sizes) {
    const bool warned = std::any_of(report.warnings.begin(), report.warnings.end(), [&](const std::string& w) {
      return w.find("tile " + name + " decodes to") != std::string::npos;
    });
    EXPECT_EQ(warned, static_cast<double>(bytes) > s.tileBudgetMb * 1048576.0) << name << " " << bytes;
    over += warned ? 1 : 0;
  }
  EXPECT_EQ(report.warnings.size(), over);
  EXPECT_GT(over, 0u);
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
  test::FaultHttpServer server(dir);
  ASSERT_TRUE(server.waitUntilUp()) << "the test HTTP server did not answer at " << server.url();

  TileCacheOptions o;
  o.synchronous = true;
  auto overHttp = TileStream::open(makeFetcher(server.url() + "/"), o);
  ASSERT_TRUE(overHttp.ok()) << overHttp.errors.joinedErrors();
  auto fromDisk = TileStream::open(makeFetcher(dir.string()), o);
  ASSERT_TRUE(fromDisk.ok()) << fromDisk.errors.joinedErrors();
  const auto tiles = test::tileAddresses((*fromDisk.value)->tileset());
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

  const auto missing = http.fetch("tiles/99_99.glb");
  EXPECT_FALSE(missing.ok());
  EXPECT_NE(missing.errors.joinedErrors().find("404"), std::string::npos) << missing.errors.joinedErrors();
  auto noTileset = TileStream::open(makeFetcher(server.url() + "/tiles"), o);
  EXPECT_FALSE(noTileset.ok());
  EXPECT_NE(noTileset.errors.joinedErrors().find("404"), std::string::npos) << noTileset.errors.joinedErrors();
}

TEST(TileStream, UnreachableServerIsAnError) {
  HttpOptions o;
  o.connectTimeoutMs = 1000;
  // Nothing listens on the port just released.
  HttpFetcher f("http://127.0.0.1:" + std::to_string(test::freeLoopbackPort()), o);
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
  const auto tiles = test::tileAddresses(stream->tileset());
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
  const auto direct = decodeTile(test::readBytes(dir / "tiles" / "2_1.glb"));
  ASSERT_TRUE(direct.ok());
  for (const auto& t : r.tiles)
    if (t->address == TileAddress{2, 1}) expectSameTile(*t, *direct.value);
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
  const std::vector<TileAddress> want = {{0, 0}, {1, 0}};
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
    if (t.address == TileAddress{2, 1}) t21 = &t;
  ASSERT_NE(t21, nullptr);
  const Enu centre{t21->box[0], t21->box[1], 0};
  const auto one = tilesAround(info, centre, 1.0);
  ASSERT_EQ(one.size(), 1u);
  EXPECT_EQ(one[0], (TileAddress{2, 1}));
  // One tile side (16 x 50 m) reaches the 8 neighbours' boxes (and no further): 9 tiles.
  const auto ring = tilesAround(info, centre, 16 * 50.0 * 0.75);
  EXPECT_EQ(ring.size(), 9u);
  EXPECT_EQ(ring[0], (TileAddress{2, 1}));
  EXPECT_EQ(tilesAround(info, centre, 1e6).size(), info.tiles.size());

  // A route along the southern row from west to east, then north: row y=0 in order, then x=4 up.
  const TilesetTile *t00 = nullptr, *t40 = nullptr, *t43 = nullptr;
  for (const auto& t : info.tiles) {
    if (t.address == TileAddress{0, 0}) t00 = &t;
    if (t.address == TileAddress{4, 0}) t40 = &t;
    if (t.address == TileAddress{4, 3}) t43 = &t;
  }
  ASSERT_TRUE(t00 && t40 && t43);
  const std::vector<Enu> route = {{t00->box[0], t00->box[1], 0}, {t40->box[0], t40->box[1], 0}, {t43->box[0], t43->box[1], 0}};
  const auto along = tilesAlong(info, route, 1.0);
  const std::vector<TileAddress> expected = {{0, 0}, {1, 0}, {2, 0}, {3, 0}, {4, 0}, {4, 1}, {4, 2}, {4, 3}};
  EXPECT_EQ(along, expected);
  // A segment crossing a tile without a point inside it still selects it.
  const std::vector<Enu> diagonal = {{t00->box[0], t00->box[1], 0}, {t43->box[0], t43->box[1], 0}};
  const auto diag = tilesAlong(info, diagonal, 0.0);
  EXPECT_TRUE(contains(diag, {0, 0}));
  EXPECT_TRUE(contains(diag, {4, 3}));
  EXPECT_TRUE(contains(diag, {2, 1}) || contains(diag, {2, 2}));
  EXPECT_TRUE(tilesAlong(info, {}, 100.0).empty());
}

TEST(TileStream, FrameTilesAreTheDrawnOnesFirstThenTheDeformationsArea) {
  const fs::path dir = bakeSmall("select");
  const auto ts = parseTileset(test::readText(dir / "tileset.json"));
  ASSERT_TRUE(ts.ok());
  const TilesetInfo& info = *ts.value;
  const TilesetTile* t21 = nullptr;
  for (const auto& t : info.tiles)
    if (t.address == TileAddress{2, 1}) t21 = &t;
  ASSERT_NE(t21, nullptr);
  const Enu centre{t21->box[0], t21->box[1], 0};
  // Straight down on tile 2_1 with an orthographic view 400 m wide: only that tile (800 m a side)
  // is in the frustum.
  CameraView down;
  down.view = lookAt(Enu{centre.e, centre.n, 5000}, centre, Enu{0, 1, 0});
  down.projection = orthographic(-200, 200, -200, 200, 1, 10000);
  down.width = down.height = 100;
  const FrameTiles drawnOnly = frameTiles(info, down, centre, 1e6, 0);
  EXPECT_EQ(drawnOnly.tiles, (std::vector<TileAddress>{{2, 1}}));
  EXPECT_EQ(drawnOnly.drawn, 1u);
  // The deformation's area adds the ring around it, nearest first, each tile once.
  const double ring = 16 * 50.0 * 0.75;
  const FrameTiles withArea = frameTiles(info, down, centre, 1e6, ring);
  std::vector<TileAddress> expected = {{2, 1}};
  for (const TileAddress& a : tilesAround(info, centre, ring))
    if (!(a == TileAddress{2, 1})) expected.push_back(a);
  EXPECT_EQ(withArea.tiles, expected);
  EXPECT_EQ(withArea.tiles.size(), 9u);
  EXPECT_EQ(withArea.drawn, 1u);
  // Beyond the draw radius nothing is drawn, in the frustum or not.
  const Enu far{centre.e + 5000, centre.n, 0};
  const FrameTiles outOfReach = frameTiles(info, down, far, 100, 0);
  EXPECT_TRUE(outOfReach.tiles.empty());
  // Looking up at the sky: nothing drawn, the area still wanted.
  CameraView up = down;
  up.view = lookAt(Enu{centre.e, centre.n, 5000}, Enu{centre.e, centre.n, 10000}, Enu{0, 1, 0});
  const FrameTiles sky = frameTiles(info, up, centre, 1e6, ring);
  EXPECT_EQ(sky.drawn, 0u);
  EXPECT_EQ(sky.tiles, tilesAround(info, centre, ring));
}

// Measurement, not a check: decode time of a full 257 x 257-vertex tile.
TEST(TileStream, DecodeTimeOfA257Tile) {
  // 14.4 x 14.4 km at 30 m: one full 256-cell tile at 50 m (tile 0_0).
  const fs::path dir = bakeSmall("decode257", 256, 480, 480);
  const auto bytes = test::readBytes(dir / "tiles" / "0_0.glb");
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
