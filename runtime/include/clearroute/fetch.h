// clearroute runtime: where tileset bytes come from (the runtime's asset accessor).
//
// A Fetcher maps a path relative to the tileset's location ("tileset.json", "tiles/3_4.glb") to
// its bytes. Two implementations: a directory on disk and an HTTP(S) server (libcurl). Both are
// thread-safe: TileStream's loader threads call fetch() concurrently. Errors (a missing file, an
// unreachable server, an HTTP status other than 200, a body over its size limit, a refused
// redirect, shutdown()) come back in the Result; fetch() never throws (result.h).
//
// Deployment: the supported way to serve tiles to a head unit is https, with the per-tile SHA-256
// the tileset records (tileset.h), which TileStream checks for every tile whatever the fetcher.
// http works the same way (loopback tests, a trusted network); its hashes still catch tampered or
// mixed-up tiles, but not a tampered tileset.json. Rationale: docs/design/untrusted-input.md.
#pragma once

#include <clearroute/stream_export.h>
#include <clearroute/result.h>
#include <clearroute/routing_graph.h>

#include <atomic>
#include <cstdint>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

namespace clearroute {

/// Size limit of a fetch that names none, bytes (tileset.json has its own, TilesetLimits; tiles
/// are limited by the sizes the tileset records, TileCacheOptions::maxTileBytes).
inline constexpr std::size_t kDefaultFetchLimitBytes = std::size_t{256} << 20;

/// Source of the tileset's files. Implementations must be safe to call from several threads at once.
class CLEARROUTE_STREAM_EXPORT Fetcher {
 public:
  virtual ~Fetcher() = default;

  /// The bytes of the file at `relativePath` ('/'-separated, relative to the tileset's location).
  /// Paths that are absolute or contain a ".." component are refused (they come from tileset.json,
  /// which is untrusted data), and so are files larger than `maxBytes`. Blocks the calling thread
  /// until done, failed or shut down.
  Result<std::vector<std::uint8_t>> fetch(const std::string& relativePath,
                                          std::size_t maxBytes = kDefaultFetchLimitBytes);

  /// Aborts fetches in flight (they return an error within about 50 ms) and makes every later
  /// fetch fail at once. For shutting down (TileStream's destructor). Thread-safe, idempotent.
  void shutdown() { shutDown_.store(true); }
  [[nodiscard]] bool isShutDown() const { return shutDown_.load(); }

  /// Where the files come from (directory or base URL), for messages.
  [[nodiscard]] virtual std::string location() const = 0;

 protected:
  /// fetch() once the path has been checked and the fetcher is not shut down.
  virtual Result<std::vector<std::uint8_t>> fetchChecked(const std::string& relativePath, std::size_t maxBytes) = 0;

 private:
  std::atomic<bool> shutDown_{false};
};

/// Reads regular files under a root directory (FIFOs and devices are refused: they could block
/// forever). Stateless after construction, so thread-safe.
class CLEARROUTE_STREAM_EXPORT FileFetcher final : public Fetcher {
 public:
  explicit FileFetcher(std::filesystem::path root);
  [[nodiscard]] std::string location() const override;

 protected:
  Result<std::vector<std::uint8_t>> fetchChecked(const std::string& relativePath, std::size_t maxBytes) override;

 private:
  std::filesystem::path root_;
};

/// Timeouts and policies of HttpFetcher. There is no total timeout: a slow but steady link is
/// never cut off, a stalled one is (low-speed limit), and shutdown() aborts at once.
struct HttpOptions {
  long connectTimeoutMs = 3000;  ///< TCP/TLS connection set-up, milliseconds
  /// A transfer averaging under lowSpeedBytesPerS for lowSpeedTimeS seconds is cut off (and then
  /// resumed, below). 1 KB/s for 10 s: a 40 KB/s link passes, a stalled server does not.
  long lowSpeedBytesPerS = 1024;
  long lowSpeedTimeS = 10;
  /// A transfer that breaks off (cut off, stalled, or shorter than its Content-Length) is resumed
  /// with a Range request from the bytes already received, at most this many times per fetch. A
  /// server that ignores Range sends the whole file again, which replaces the partial body.
  int maxResumes = 3;
  int maxRedirects = 5;  ///< 3xx answers followed per fetch
  /// Redirects are followed only to http and https URLs, and only within the base URL's origin
  /// (scheme, host and port) unless this is set.
  bool allowCrossOriginRedirects = false;
};

/// GETs `baseUrl + "/" + relativePath` with libcurl. Thread-safe: one curl handle per call, no
/// shared mutable state but the shutdown flag (libcurl's global initialisation happens once, on
/// first construction). Only http and https; a final status other than 200 (or 206 for a resumed
/// transfer) is an error.
class CLEARROUTE_STREAM_EXPORT HttpFetcher final : public Fetcher {
 public:
  explicit HttpFetcher(std::string baseUrl, HttpOptions options = {});
  [[nodiscard]] std::string location() const override;

 protected:
  Result<std::vector<std::uint8_t>> fetchChecked(const std::string& relativePath, std::size_t maxBytes) override;

 private:
  std::string baseUrl_;  ///< without a trailing '/'
  HttpOptions options_;
};

/// "http://..." or "https://..." gives an HttpFetcher, anything else a FileFetcher of that directory.
CLEARROUTE_STREAM_EXPORT std::unique_ptr<Fetcher> makeFetcher(const std::string& location);

/// The routing graph beside the tileset at `location` (routing_graph.bin, through makeFetcher),
/// decoded and validated. Errors name the location: "LOCATION: no routing graph (bake with
/// --roads): ..." when it cannot be fetched, "LOCATION/routing_graph.bin: ..." when it is malformed.
CLEARROUTE_STREAM_EXPORT Result<RoutingGraph> fetchRoutingGraph(const std::string& location);

}  // namespace clearroute
