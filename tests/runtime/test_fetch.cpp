// The HTTP client (fetch.h) and the tile stream over it, against the fault-injecting server on
// loopback that each test starts itself (tests/support/fault_http_server.py): 404 and 500
// answers, delays, trickled and stalled bodies, truncated bodies and wrong Content-Lengths
// (resumed with Range requests), redirects to another port or scheme, a body far larger than any
// tile, a server that dies and comes back, per-tile backoff against a 404 server, shutdown with
// transfers in flight, and tampered tiles. Every test is bounded in time and stops its servers.
#include "processes.h"
#include "small_bake.h"
#include "test_support.h"

#include <clearroute/fetch.h>
#include <clearroute/tile_cache.h>

#include <gtest/gtest.h>

#include <chrono>
#include <fstream>
#include <random>
#include <thread>

using namespace clearroute;
namespace fs = std::filesystem;

namespace {

using Clock = std::chrono::steady_clock;

double secondsSince(Clock::time_point t0) {
  return std::chrono::duration<double>(Clock::now() - t0).count();
}

// The small bake (5 x 4 tiles of 16 cells, small_bake.h) plus blob.glb: `blobBytes` random bytes for the
// transfer tests (the server applies its faults to .glb files only).
fs::path servedDir(std::size_t blobBytes = 100000) {
  const fs::path out = test::bakeSmallRegion(test::scratchDirForThisTest("fetch"));
  std::vector<char> blob(blobBytes);
  std::mt19937 rng(1);
  for (char& c : blob) c = static_cast<char>(rng() & 0xff);
  std::ofstream(out / "blob.glb", std::ios::binary).write(blob.data(), static_cast<std::streamsize>(blob.size()));
  return out;
}

// Quick options for tests: a stalled transfer is cut off after 1 s.
HttpOptions quick() {
  HttpOptions o;
  o.connectTimeoutMs = 1000;
  o.lowSpeedBytesPerS = 1024;
  o.lowSpeedTimeS = 1;
  return o;
}

std::string errorsOf(const Result<std::vector<std::uint8_t>>& r) {
  return r.ok() ? std::string() : r.errors.joinedErrors();
}

}  // namespace

TEST(HttpFetch, StatusesOtherThan200AreErrors) {
  const fs::path dir = servedDir();
  test::FaultHttpServer server(dir);
  ASSERT_TRUE(server.waitUntilUp());
  HttpFetcher f(server.url(), quick());
  for (const int status : {404, 500, 503}) {
    const std::string path = "status-" + std::to_string(status) + "/blob.glb";
    const auto r = f.fetch(path);
    EXPECT_NE(errorsOf(r).find("HTTP status " + std::to_string(status)), std::string::npos) << errorsOf(r);
    EXPECT_EQ(server.requests("/" + path), 1);  // the fetcher itself does not retry statuses
  }
  const auto ok = f.fetch("blob.glb");
  ASSERT_TRUE(ok.ok()) << errorsOf(ok);
  EXPECT_EQ(*ok.value, test::readBytes(dir / "blob.glb"));
}

TEST(HttpFetch, DelaysAndSlowButSteadyBodiesComplete) {
  // No total timeout: 100 KB at 6 KB/s takes about 17 s, which the old fixed 15 s timeout cut
  // off; a 1.5 s delay before the answer is within the low-speed window of 5 s (wide enough for
  // a test server slowed down by a busy machine).
  const fs::path dir = servedDir(100000);
  test::FaultHttpServer server(dir);
  ASSERT_TRUE(server.waitUntilUp());
  HttpOptions o = quick();
  o.lowSpeedTimeS = 5;
  HttpFetcher f(server.url(), o);
  const auto expected = test::readBytes(dir / "blob.glb");
  auto t0 = Clock::now();
  const auto delayed = f.fetch("delay-1500/blob.glb");
  ASSERT_TRUE(delayed.ok()) << errorsOf(delayed);
  EXPECT_EQ(*delayed.value, expected);
  EXPECT_GE(secondsSince(t0), 1.4);
  t0 = Clock::now();
  const auto slow = f.fetch("trickle-6000/blob.glb");
  ASSERT_TRUE(slow.ok()) << errorsOf(slow);
  EXPECT_EQ(*slow.value, expected);
  EXPECT_GT(secondsSince(t0), 15.0);
  EXPECT_EQ(server.rangeRequests("/trickle-6000/blob.glb"), 0);  // one transfer, never cut off
}

TEST(HttpFetch, AStalledTransferIsCutOffByTheLowSpeedLimit) {
  const fs::path dir = servedDir();
  test::FaultHttpServer server(dir);
  ASSERT_TRUE(server.waitUntilUp());
  HttpOptions o = quick();
  o.maxResumes = 1;
  HttpFetcher f(server.url(), o);
  const auto t0 = Clock::now();
  const auto r = f.fetch("stall/blob.glb");
  EXPECT_NE(errorsOf(r).find("too slow"), std::string::npos) << errorsOf(r);
  EXPECT_LT(secondsSince(t0), 10.0);
}

TEST(HttpFetch, TruncatedBodiesAreResumedWithARangeRequest) {
  const fs::path dir = servedDir();
  test::FaultHttpServer server(dir);
  ASSERT_TRUE(server.waitUntilUp());
  HttpFetcher f(server.url(), quick());
  const auto expected = test::readBytes(dir / "blob.glb");
  // Half the body, then the connection closes: the rest comes with "Range: bytes=50000-".
  const auto resumed = f.fetch("truncate-once/blob.glb");
  ASSERT_TRUE(resumed.ok()) << errorsOf(resumed);
  EXPECT_EQ(*resumed.value, expected);
  EXPECT_EQ(server.requests("/truncate-once/blob.glb"), 2);
  EXPECT_EQ(server.rangeRequests("/truncate-once/blob.glb"), 1);
  // A server without Range support sends the whole file again: it replaces the partial body.
  const auto replaced = f.fetch("truncate-once/norange/blob.glb");
  ASSERT_TRUE(replaced.ok()) << errorsOf(replaced);
  EXPECT_EQ(*replaced.value, expected);
  // Truncated every time: an error after maxResumes resumed transfers.
  const auto broken = f.fetch("truncate-always/norange/blob.glb");
  EXPECT_NE(errorsOf(broken).find("after 3 resumed transfers"), std::string::npos) << errorsOf(broken);
  EXPECT_EQ(server.requests("/truncate-always/norange/blob.glb"), 4);
}

TEST(HttpFetch, WrongContentLengthsAreCaught) {
  const fs::path dir = servedDir();
  test::FaultHttpServer server(dir);
  ASSERT_TRUE(server.waitUntilUp());
  HttpFetcher f(server.url(), quick());
  // Announced longer than sent: the transfer is short, its resumption asks past the end (416).
  const auto longer = f.fetch("length-plus-100/blob.glb");
  EXPECT_FALSE(longer.ok());
  // Announced shorter: HTTP sees a complete body; the tileset's size and hash catch it (below).
  const auto shorter = f.fetch("length-minus-100/blob.glb");
  ASSERT_TRUE(shorter.ok()) << errorsOf(shorter);
  EXPECT_EQ(shorter.value->size(), test::readBytes(dir / "blob.glb").size() - 100);

  TileCacheOptions o;
  o.synchronous = true;
  auto stream = TileStream::open(std::make_unique<HttpFetcher>(server.url() + "/length-minus-100", quick()), o);
  ASSERT_TRUE(stream.ok()) << stream.errors.joinedErrors();
  const auto tiles = test::tileAddresses((*stream.value)->tileset());
  const auto r = (*stream.value)->acquire(tiles);
  EXPECT_TRUE(r.tiles.empty());
  ASSERT_EQ(r.errors.errors.size(), tiles.size());
  EXPECT_NE(r.errors.errors[0].find("bytes, the tileset records"), std::string::npos) << r.errors.errors[0];
}

TEST(HttpFetch, RedirectsStayWithinTheOriginAndHttp) {
  const fs::path dir = servedDir();
  test::FaultHttpServer server(dir), other(dir);
  ASSERT_TRUE(server.waitUntilUp());
  ASSERT_TRUE(other.waitUntilUp());
  const auto expected = test::readBytes(dir / "blob.glb");
  HttpFetcher f(server.url(), quick());
  const auto same = f.fetch("redirect-same/blob.glb");
  ASSERT_TRUE(same.ok()) << errorsOf(same);
  EXPECT_EQ(*same.value, expected);
  const std::string toOther = "redirect-port-" + std::to_string(other.port()) + "/blob.glb";
  EXPECT_NE(errorsOf(f.fetch(toOther)).find("another origin"), std::string::npos) << errorsOf(f.fetch(toOther));
  EXPECT_EQ(other.requests("/blob.glb"), 0);  // nothing was sent there
  for (const char* scheme : {"ftp", "file", "https"}) {
    const auto r = f.fetch(std::string("redirect-scheme-") + scheme + "/blob.glb");
    EXPECT_FALSE(r.ok()) << scheme;
    const bool refused = errorsOf(r).find("only http and https") != std::string::npos ||
                         errorsOf(r).find("another origin") != std::string::npos;
    EXPECT_TRUE(refused) << errorsOf(r);
  }
  HttpOptions open = quick();
  open.allowCrossOriginRedirects = true;
  HttpFetcher any(server.url(), open);
  const auto followed = any.fetch(toOther);
  ASSERT_TRUE(followed.ok()) << errorsOf(followed);
  EXPECT_EQ(*followed.value, expected);
  EXPECT_EQ(other.requests("/blob.glb"), 1);
  EXPECT_FALSE(any.fetch("redirect-scheme-ftp/blob.glb").ok());  // still http and https only
}

TEST(HttpFetch, ResponsesAreBoundedByTheTilesetsLargestTile) {
  // A server announcing and sending 1 GiB for every tile: each is cut off at twice the largest
  // tile the tileset records (a few tens of KB here), at once.
  const fs::path dir = servedDir();
  test::FaultHttpServer server(dir);
  ASSERT_TRUE(server.waitUntilUp());
  TileCacheOptions o;
  o.synchronous = true;
  auto stream = TileStream::open(std::make_unique<HttpFetcher>(server.url() + "/huge", quick()), o);
  ASSERT_TRUE(stream.ok()) << stream.errors.joinedErrors();
  const std::size_t limit = maxTileFileBytes((*stream.value)->tileset());
  EXPECT_LT(limit, std::size_t{1} << 20);
  const TileAddress a = test::smallRegionTile(0, 0);
  const auto t0 = Clock::now();
  const auto r = (*stream.value)->acquire(std::span(&a, 1));
  EXPECT_LT(secondsSince(t0), 5.0);
  ASSERT_EQ(r.errors.errors.size(), 1u);
  EXPECT_NE(r.errors.errors[0].find("larger than " + std::to_string(limit) + " bytes"), std::string::npos)
      << r.errors.errors[0];
  // Without a Content-Length the body is counted as it arrives.
  HttpFetcher f(server.url(), quick());
  const auto unannounced = f.fetch("huge-unannounced/blob.glb", 100000);
  EXPECT_NE(errorsOf(unannounced).find("larger than 100000 bytes"), std::string::npos) << errorsOf(unannounced);
}

TEST(HttpFetch, ShutdownAbortsTransfersInFlight) {
  // Tiles trickling in at 100 bytes/s: the stream's destructor returns at once instead of
  // waiting for them (it took 15 s before: the fixed timeout).
  const fs::path dir = servedDir();
  test::FaultHttpServer server(dir);
  ASSERT_TRUE(server.waitUntilUp());
  TileCacheOptions o;
  o.prefetchThreads = 2;
  auto stream = TileStream::open(std::make_unique<HttpFetcher>(server.url() + "/trickle-100", quick()), o);
  ASSERT_TRUE(stream.ok()) << stream.errors.joinedErrors();
  (*stream.value)->prefetch(test::tileAddresses((*stream.value)->tileset()));
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  const auto t0 = Clock::now();
  stream.value->reset();
  EXPECT_LT(secondsSince(t0), 1.0);
  HttpFetcher f(server.url(), quick());
  f.shutdown();
  EXPECT_NE(errorsOf(f.fetch("blob.glb")).find("shut down"), std::string::npos);
}

TEST(HttpFetch, AServerThatDiesAndComesBack) {
  const fs::path dir = servedDir();
  test::FaultHttpServer server(dir);
  ASSERT_TRUE(server.waitUntilUp());
  TileCacheOptions o;
  o.retryBackoffMs = 100;
  o.retryBackoffMaxMs = 200;
  o.waitBudgetMs = 20;
  auto opened = TileStream::open(std::make_unique<HttpFetcher>(server.url(), quick()), o);
  ASSERT_TRUE(opened.ok()) << opened.errors.joinedErrors();
  auto& stream = *opened.value;
  const auto tiles = test::tileAddresses(stream->tileset());
  server.stop();  // the tileset was read; now the server is gone
  ErrorList seen;
  auto end = Clock::now() + std::chrono::seconds(10);
  while (stream->stats().failed < tiles.size() && Clock::now() < end) {
    seen.merge(stream->acquire(tiles).errors);
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  seen.merge(stream->acquire(tiles).errors);
  ASSERT_GE(seen.errors.size(), tiles.size()) << seen.joinedErrors();
  EXPECT_NE(seen.errors[0].find("connect"), std::string::npos) << seen.errors[0];
  server.start();  // back on the same port
  ASSERT_TRUE(server.waitUntilUp());
  end = Clock::now() + std::chrono::seconds(20);
  TileRequestResult r;
  do {
    r = stream->acquire(tiles);
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  } while (r.tiles.size() < tiles.size() && Clock::now() < end);
  EXPECT_EQ(r.tiles.size(), tiles.size()) << r.errors.joinedErrors();
}

TEST(HttpFetch, A404ServerIsAskedWithBackoffNotEveryFrame) {
  // A drive against a server answering 404 once made 639 requests in 767 frames. With a
  // backoff of 100 ms doubling to 400 ms, 200 frames over 2 s ask about 7 times.
  const fs::path dir = servedDir();
  test::FaultHttpServer server(dir);
  ASSERT_TRUE(server.waitUntilUp());
  TileCacheOptions o;
  o.retryBackoffMs = 100;
  o.retryBackoffMaxMs = 400;
  auto opened = TileStream::open(std::make_unique<HttpFetcher>(server.url() + "/status-404", quick()), o);
  ASSERT_TRUE(opened.ok()) << opened.errors.joinedErrors();
  auto& stream = *opened.value;
  const TileAddress a = test::smallRegionTile(2, 1);
  int frames = 0, errors = 0;
  const auto end = Clock::now() + std::chrono::seconds(2);
  while (Clock::now() < end) {
    errors += static_cast<int>(stream->acquire(std::span(&a, 1)).errors.errors.size());
    ++frames;
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  const int requests = server.requests("/status-404/tiles/" + tileName(a) + ".glb");
  EXPECT_GT(frames, 100);
  EXPECT_GE(requests, 4);
  EXPECT_LE(requests, 9);
  EXPECT_LE(errors, requests);
}

TEST(HttpFetch, TamperedTilesAreRejectedOverHttp) {
  const fs::path dir = servedDir();
  const std::string tampered = tileName(test::smallRegionTile(1, 1));
  auto bytes = test::readBytes(dir / "tiles" / (tampered + ".glb"));
  bytes[bytes.size() / 2] ^= 0x01;
  std::ofstream(dir / "tiles" / (tampered + ".glb"), std::ios::binary | std::ios::trunc)
      .write(reinterpret_cast<const char*>(bytes.data()), static_cast<std::streamsize>(bytes.size()));
  test::FaultHttpServer server(dir);
  ASSERT_TRUE(server.waitUntilUp());
  TileCacheOptions o;
  o.synchronous = true;
  auto stream = TileStream::open(makeFetcher(server.url()), o);
  ASSERT_TRUE(stream.ok()) << stream.errors.joinedErrors();
  const std::vector<TileAddress> two = {test::smallRegionTile(0, 1), test::smallRegionTile(1, 1)};
  const auto r = (*stream.value)->acquire(two);
  EXPECT_EQ(r.tiles.size(), 1u);
  ASSERT_EQ(r.errors.errors.size(), 1u);
  EXPECT_NE(r.errors.errors[0].find("tile " + tampered + " (tiles/" + tampered + ".glb): SHA-256 differs"), std::string::npos)
      << r.errors.errors[0];
}
