// clearroute runtime: where tileset bytes come from (the runtime's asset accessor).
//
// A Fetcher maps a path relative to the tileset's location ("tileset.json", "tiles/3_4.glb") to
// its bytes. Two implementations: a directory on disk and an HTTP(S) server (libcurl). Both are
// thread-safe: TileStream's loader threads call fetch() concurrently. Errors (a missing file, an
// unreachable server, an HTTP status other than 200, a timeout) come back in the Result; fetch()
// never throws (result.h).
#pragma once

#include <clearroute/stream_export.h>
#include <clearroute/result.h>

#include <cstdint>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

namespace clearroute {

/// Source of the tileset's files. Implementations must be safe to call from several threads at once.
class CLEARROUTE_STREAM_EXPORT Fetcher {
 public:
  virtual ~Fetcher() = default;

  /// The bytes of the file at `relativePath` ('/'-separated, relative to the tileset's location).
  /// Paths that are absolute or contain a ".." component are refused (they come from tileset.json,
  /// which is untrusted data). Blocks the calling thread until done or timed out.
  virtual Result<std::vector<std::uint8_t>> fetch(const std::string& relativePath) = 0;

  /// Where the files come from (directory or base URL), for messages.
  [[nodiscard]] virtual std::string location() const = 0;
};

/// Reads files under a root directory. Stateless after construction, so thread-safe.
class CLEARROUTE_STREAM_EXPORT FileFetcher final : public Fetcher {
 public:
  explicit FileFetcher(std::filesystem::path root);
  Result<std::vector<std::uint8_t>> fetch(const std::string& relativePath) override;
  [[nodiscard]] std::string location() const override;

 private:
  std::filesystem::path root_;
};

/// Timeouts and limits of HttpFetcher.
struct HttpOptions {
  long connectTimeoutMs = 3000;   ///< TCP/TLS connection set-up, milliseconds
  long totalTimeoutMs = 15000;    ///< whole transfer, milliseconds
  std::size_t maxBytes = 256u << 20;  ///< larger responses are aborted with an error, bytes
};

/// GETs `baseUrl + "/" + relativePath` with libcurl. Thread-safe: one curl easy handle per call,
/// no shared mutable state (libcurl's global initialisation happens once, on first construction).
/// Redirects are followed; any final status other than 200 is an error.
class CLEARROUTE_STREAM_EXPORT HttpFetcher final : public Fetcher {
 public:
  explicit HttpFetcher(std::string baseUrl, HttpOptions options = {});
  Result<std::vector<std::uint8_t>> fetch(const std::string& relativePath) override;
  [[nodiscard]] std::string location() const override;

 private:
  std::string baseUrl_;  ///< without a trailing '/'
  HttpOptions options_;
};

/// "http://..." or "https://..." gives an HttpFetcher, anything else a FileFetcher of that directory.
CLEARROUTE_STREAM_EXPORT std::unique_ptr<Fetcher> makeFetcher(const std::string& location);

}  // namespace clearroute
