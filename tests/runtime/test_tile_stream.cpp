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
#include "tile_compare.h"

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

fs::path bakeSmall(const std::string& name, int tileCells = 16, int widthPx = 120, int heightPx = 100,
                   double west = 380000, double north = 4703000) {
  return test::bakeSmallRegion(test::scratchDir("tile_stream_" + name), tileCells, widthPx, heightPx, west, north);
}

// The tile dx east and dy north of bakeSmall's south-west tile.
TileAddress at(int dx, int dy) { return test::smallRegionTile(dx, dy); }

fs::path tilePath(const fs::path& dir, TileAddress a) { return dir / "tiles" / (tileName(a) + ".glb"); }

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
  test::expectSameOverlay(a, b);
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
  const auto first = decodeTile(test::readBytes(tilePath(dir, at(1, 1))));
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
    o.retryBackoffMs = 100;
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
    EXPECT_TRUE(stream->cached(at(0, 0)));
  }
}

TEST(TileStream, FailedTilesBackOffExponentially) {
  // A missing tile asked for by every frame: fetched at 0, 0.1, 0.3, 0.7, 1.1, 1.5, 1.9 s (backoff
  // 100 ms doubling to 400 ms), not 200 times as before the backoff.
  const fs::path dir = bakeSmall("backoff");
  fs::remove(tilePath(dir, at(1, 1)));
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
    const TileAddress a = at(1, 1);
    int errors = 0, frames = 0;
    const auto end = Clock::now() + std::chrono::milliseconds(2000);
    while (Clock::now() < end) {
      const auto r = stream->acquire(std::span(&a, 1));
      errors += static_cast<int>(r.errors.errors.size());
      EXPECT_EQ(r.missing.size(), 1u);
      ++frames;
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
    const int n = fetches.count("tiles/" + tileName(at(1, 1)) + ".glb");
    EXPECT_GT(frames, 100);
    EXPECT_GE(n, 4);       // it is retried...
    EXPECT_LE(n, 9);       // ...but not every frame
    EXPECT_LE(errors, n);  // each failure reported at most once
    EXPECT_GE(errors, n - 1);
  }
}

TEST(TileStream, ATileLargerThanTheBudgetIsOneErrorAndNeverDecodedAgain) {
  const fs::path dir = bakeSmall("overbudget");
  const auto one = decodeTile(test::readBytes(tilePath(dir, at(1, 1))));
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
    const TileAddress a = at(1, 1);
    ErrorList all;
    for (int frame = 0; frame < 100; ++frame) {
      const auto r = stream->acquire(std::span(&a, 1));
      all.merge(r.errors);
      EXPECT_TRUE(r.tiles.empty());
      std::this_thread::sleep_for(std::chrono::milliseconds(2));
    }
    ASSERT_EQ(all.errors.size(), 1u) << all.joinedErrors();
    EXPECT_NE(all.errors[0].find("tile " + tileName(at(1, 1)) + " decodes to"), std::string::npos) << all.errors[0];
    EXPECT_NE(all.errors[0].find("more than the cache budget of"), std::string::npos) << all.errors[0];
    EXPECT_EQ(fetches.count("tiles/" + tileName(at(1, 1)) + ".glb"), 1);  // remembered, not re-decoded in a loop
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
  const std::vector<TileAddress> six = {at(0, 0), at(1, 0), at(2, 0), at(3, 0), at(4, 0), at(0, 1)};
  const auto r = stream->acquire(six);
  ASSERT_EQ(r.tiles.size(), 4u);
  EXPECT_EQ(r.missing, (std::vector<TileAddress>{at(4, 0), at(0, 1)}));
  ASSERT_EQ(r.errors.errors.size(), 1u) << r.errors.joinedErrors();
  EXPECT_NE(r.errors.errors[0].find("6 tiles asked, more than the 4"), std::string::npos) << r.errors.errors[0];
  EXPECT_FALSE(stream->cached(at(4, 0)));  // not even loaded
}

TEST(TileStream, TamperedMixedUpAndForeignTilesAreRejected) {
  const fs::path dir = bakeSmall("integrity");
  // 0_0: one byte of its texture changed (it still decodes); 1_0: a copy of 2_0 (mixed up);
  // 3_0: carries another bake's id (the tileset's hash updated to match, so only bake_id differs).
  auto bytes = test::readBytes(tilePath(dir, at(0, 0)));
  bytes[bytes.size() - 40] ^= 0x20;
  std::ofstream(tilePath(dir, at(0, 0)), std::ios::binary | std::ios::trunc)
      .write(reinterpret_cast<const char*>(bytes.data()), static_cast<std::streamsize>(bytes.size()));
  EXPECT_TRUE(decodeTile(bytes).ok()) << "the tampering must be invisible to the decoder";
  fs::copy_file(tilePath(dir, at(2, 0)), tilePath(dir, at(1, 0)), fs::copy_options::overwrite_existing);
  nlohmann::json doc = nlohmann::json::parse(test::readText(dir / "tileset.json"));
  std::vector<nlohmann::json*> nodes = {&doc["root"]};  // every node of the pyramid
  while (!nodes.empty()) {
    nlohmann::json& node = *nodes.back();
    nodes.pop_back();
    if (node.contains("content") && node["extras"]["clearroute"]["level"] == 0 &&
        node["extras"]["clearroute"]["tile"] == nlohmann::json::array({at(3, 0).x, at(3, 0).y}))
      node["content"]["extras"]["clearroute"]["bake_id"] = std::string(64, 'e');
    if (node.contains("children"))
      for (auto& child : node["children"]) nodes.push_back(&child);
  }
  std::ofstream(dir / "tileset.json", std::ios::trunc) << doc.dump(1);

  TileCacheOptions o;
  o.synchronous = true;
  auto stream = openStream(dir, o);
  ASSERT_TRUE(stream);
  const std::vector<TileAddress> row = {at(0, 0), at(1, 0), at(2, 0), at(3, 0), at(4, 0)};
  const auto r = stream->acquire(row);
  EXPECT_EQ(r.tiles.size(), 2u);
  ASSERT_EQ(r.errors.errors.size(), 3u) << r.errors.joinedErrors();
  EXPECT_NE(r.errors.errors[0].find("tile " + tileName(at(0, 0)) + " (tiles/" + tileName(at(0, 0)) + ".glb): SHA-256 differs"), std::string::npos)
      << r.errors.errors[0];
  EXPECT_NE(r.errors.errors[1].find("tile " + tileName(at(1, 0))), std::string::npos) << r.errors.errors[1];
  EXPECT_NE(r.errors.errors[2].find("tile " + tileName(at(3, 0)) + " (tiles/" + tileName(at(3, 0)) + ".glb): bake_id"), std::string::npos) << r.errors.errors[2];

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
  for (const auto& e : fs::recursive_directory_iterator(s.outDir / "tiles")) {
    if (!e.is_regular_file()) continue;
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

TEST(TileStream, FrameTilesAreTheDrawnOnesFirstThenTheDeformationsArea) {
  const fs::path dir = bakeSmall("frame_tiles");
  const auto ts = parseTileset(test::readText(dir / "tileset.json"));
  ASSERT_TRUE(ts.ok());
  const TilesetInfo& info = *ts.value;
  const TilesetTile* t21 = nullptr;
  for (const auto& t : info.tiles)
    if (t.address == at(2, 1)) t21 = &t;
  ASSERT_NE(t21, nullptr);
  const Enu centre{t21->box[0], t21->box[1], 0};
  // Straight down on tile at(2, 1) with an orthographic view 400 m wide: only that tile (800 m a side)
  // is in the frustum.
  CameraView down;
  down.view = lookAt(Enu{centre.e, centre.n, 5000}, centre, Enu{0, 1, 0});
  down.projection = orthographic(-200, 200, -200, 200, 1, 10000);
  down.width = down.height = 100;
  const FrameTiles drawnOnly = frameTiles(info, down, centre, 1e6, 0);
  EXPECT_EQ(drawnOnly.tiles, (std::vector<TileAddress>{at(2, 1)}));
  EXPECT_EQ(drawnOnly.drawn, 1u);
  // The deformation's area adds the ring around it, nearest first, each tile once.
  const double ring = 16 * 50.0 * 0.75;
  const FrameTiles withArea = frameTiles(info, down, centre, 1e6, ring);
  std::vector<TileAddress> expected = {at(2, 1)};
  for (const TileAddress& a : tilesAround(info, centre, ring))
    if (!(a == at(2, 1))) expected.push_back(a);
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

TEST(TileStream, TilesMovedIntoTheStreamsFrameKeepBordersBitIdentical) {
  // Format 4 tiles come in their own frames; the stream moves them into one ENU frame of its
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
    const auto r = stream->acquire(test::tileAddresses(ts));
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

TEST(TileStream, CoarseTilesComeWithTheirSkirtAndTheHorizonFrameLoadsWithinTheBudget) {
  const fs::path dir = bakeSmall("horizon");
  TileCacheOptions o;
  o.synchronous = true;
  auto stream = openStream(dir, o);
  ASSERT_TRUE(stream);
  const TilesetInfo& info = stream->tileset();
  ASSERT_FALSE(info.coarseTiles.empty());
  // Level 0 has no skirt; a level-1 tile has its wall, 4 cells of 100 m deep, in both windings.
  const TileAddress levelZero = at(1, 1);
  TileAddress levelOne{0, 0, -1};
  for (const TilesetTile& t : info.coarseTiles)
    if (t.address.level == 1) levelOne = t.address;
  ASSERT_EQ(levelOne.level, 1);
  const std::array<TileAddress, 2> wanted = {levelZero, levelOne};
  const TileRequestResult got = stream->acquire(wanted);
  ASSERT_EQ(got.tiles.size(), 2u) << got.errors.joinedErrors();
  EXPECT_TRUE(got.tiles[0]->skirt.indices.empty());
  const TileMesh& coarse = *got.tiles[1];
  const TileSurface& skirt = coarse.skirt;
  ASSERT_FALSE(skirt.indices.empty());
  ASSERT_EQ(skirt.indices.size() % 6, 0u);
  const std::size_t half = skirt.indices.size() / 2;
  for (std::size_t k = 0; k < half; k += 3) {
    EXPECT_EQ(skirt.indices[half + k], skirt.indices[k]);
    EXPECT_EQ(skirt.indices[half + k + 1], skirt.indices[k + 2]);
    EXPECT_EQ(skirt.indices[half + k + 2], skirt.indices[k + 1]);
  }
  EXPECT_EQ(skirt.normals.size(), skirt.positions.size());
  EXPECT_EQ(skirt.texcoords.size() * 3, skirt.positions.size() * 2);
  // Every skirt vertex is a surface vertex (the wall's top, the same float triple) or 400 m
  // below one (its bottom; "below" along the tile's own vertical, within a metre in this ENU).
  int tops = 0, bottoms = 0;
  for (std::size_t v = 0; v < skirt.positions.size() / 3; ++v) {
    const float* p = &skirt.positions[3 * v];
    bool top = false, bottom = false;
    for (std::size_t s = 0; s < coarse.vertexCount() && !top; ++s) {
      const float* q = &coarse.positions[3 * s];
      top = p[0] == q[0] && p[1] == q[1] && p[2] == q[2];
      bottom = bottom || (std::hypot(p[0] - q[0], p[1] - q[1]) < 1.0 && std::abs(q[2] - p[2] - 400.0) < 1.0);
    }
    tops += top ? 1 : 0;
    bottoms += !top && bottom ? 1 : 0;
    EXPECT_TRUE(top || bottom) << "skirt vertex " << v;
  }
  EXPECT_EQ(tops, bottoms);
  // The decoded size counts the skirt.
  TileMesh withoutSkirt = coarse;
  withoutSkirt.skirt = {};
  EXPECT_EQ(tileByteSize(coarse) - tileByteSize(withoutSkirt),
            skirt.positions.size() / 3 * 8 * sizeof(float) + skirt.indices.size() * sizeof(std::uint32_t));

  // A frame to the horizon: level 0 under a low camera, coarse tiles beyond, all acquired, the
  // cache within its budget.
  TileCacheOptions small;
  small.synchronous = true;
  small.budgetBytes = 4 * tileByteSize(*got.tiles[0]);
  auto bounded = openStream(dir, small);
  ASSERT_TRUE(bounded);
  const TilesetInfo& ts = bounded->tileset();
  const TilesetTile* sw = nullptr;
  for (const auto& t : ts.tiles)
    if (t.address == at(0, 0)) sw = &t;
  ASSERT_NE(sw, nullptr);
  const Enu car{sw->box[0], sw->box[1], sw->box[2]};
  CameraView cam;
  cam.eye = {car.e, car.n, car.u + 300};
  cam.view = lookAt(Enu{cam.eye[0], cam.eye[1], cam.eye[2]}, Enu{car.e + 3000, car.n + 3000, car.u}, Enu{0, 0, 1});
  cam.fovyDeg = 45;
  cam.projection = perspective(45, 4.0 / 3.0, 10, 100000);
  HorizonOptions horizon;
  horizon.horizonM = 1e5;
  horizon.levels.maxTriangles = 1;  // nothing beyond the level-0 area is refined
  const FrameTiles frame = frameTiles(ts, cam, car, 500, 0, horizon);
  ASSERT_TRUE(frame.selection.has_value());
  int coarseCount = 0;
  for (const TileAddress& a : frame.tiles) coarseCount += a.level > 0 ? 1 : 0;
  EXPECT_GT(coarseCount, 0);
  EXPECT_EQ(frame.tiles.front(), at(0, 0));
  for (int pass = 0; pass < 3; ++pass) {
    const TileRequestResult r = bounded->acquire(frame.tiles);
    EXPECT_EQ(r.tiles.size(), frame.tiles.size()) << r.errors.joinedErrors();
    EXPECT_TRUE(r.missing.empty());
    EXPECT_LE(bounded->stats().bytes, small.budgetBytes);
  }
}
