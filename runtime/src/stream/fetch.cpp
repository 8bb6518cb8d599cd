// Fetchers: a directory on disk and HTTP(S) with libcurl. Never throw.
#include <clearroute/fetch.h>

#include <curl/curl.h>

#include <fstream>
#include <new>
#include <mutex>
#include <string_view>
#include <system_error>

namespace clearroute {
namespace {

// Paths come from tileset.json (untrusted): relative, no "..", no NUL, no backslash.
bool safeRelativePath(std::string_view path) {
  if (path.empty() || path.front() == '/') return false;
  if (path.find('\0') != std::string_view::npos || path.find('\\') != std::string_view::npos) return false;
  std::size_t start = 0;
  while (start <= path.size()) {
    const std::size_t end = std::min(path.find('/', start), path.size());
    if (path.substr(start, end - start) == "..") return false;
    start = end + 1;
  }
  return true;
}

struct Body {
  std::vector<std::uint8_t> bytes;
  std::size_t maxBytes = 0;
  bool tooLarge = false;
};

std::size_t writeBody(char* data, std::size_t size, std::size_t count, void* user) {
  auto* body = static_cast<Body*>(user);
  const std::size_t n = size * count;
  if (body->bytes.size() + n > body->maxBytes) {
    body->tooLarge = true;
    return 0;  // aborts the transfer with CURLE_WRITE_ERROR
  }
  const auto* p = reinterpret_cast<const std::uint8_t*>(data);
  try {
    body->bytes.insert(body->bytes.end(), p, p + n);
  } catch (const std::bad_alloc&) {
    body->tooLarge = true;
    return 0;  // no exception may cross libcurl's C frames
  }
  return n;
}

void curlGlobalInitOnce() {
  static std::once_flag once;
  std::call_once(once, [] { curl_global_init(CURL_GLOBAL_DEFAULT); });
}

}  // namespace

FileFetcher::FileFetcher(std::filesystem::path root) : root_(std::move(root)) {}

std::string FileFetcher::location() const { return root_.string(); }

Result<std::vector<std::uint8_t>> FileFetcher::fetch(const std::string& relativePath) {
  if (!safeRelativePath(relativePath))
    return Result<std::vector<std::uint8_t>>::failure("refused path '" + relativePath + "'");
  const std::filesystem::path path = root_ / relativePath;
  std::error_code ec;
  const auto size = std::filesystem::file_size(path, ec);
  if (ec) return Result<std::vector<std::uint8_t>>::failure(path.string() + ": " + ec.message());
  std::ifstream in(path, std::ios::binary);
  if (!in) return Result<std::vector<std::uint8_t>>::failure(path.string() + ": cannot open");
  std::vector<std::uint8_t> bytes;
  try {
    bytes.resize(static_cast<std::size_t>(size));
  } catch (const std::bad_alloc&) {
    return Result<std::vector<std::uint8_t>>::failure(path.string() + ": too large to read");
  }
  in.read(reinterpret_cast<char*>(bytes.data()), static_cast<std::streamsize>(bytes.size()));
  if (in.gcount() != static_cast<std::streamsize>(bytes.size()))
    return Result<std::vector<std::uint8_t>>::failure(path.string() + ": short read");
  Result<std::vector<std::uint8_t>> r;
  r.value = std::move(bytes);
  return r;
}

HttpFetcher::HttpFetcher(std::string baseUrl, HttpOptions options)
    : baseUrl_(std::move(baseUrl)), options_(options) {
  while (!baseUrl_.empty() && baseUrl_.back() == '/') baseUrl_.pop_back();
  curlGlobalInitOnce();
}

std::string HttpFetcher::location() const { return baseUrl_; }

Result<std::vector<std::uint8_t>> HttpFetcher::fetch(const std::string& relativePath) {
  using R = Result<std::vector<std::uint8_t>>;
  if (!safeRelativePath(relativePath)) return R::failure("refused path '" + relativePath + "'");
  const std::string url = baseUrl_ + "/" + relativePath;
  // One easy handle per call: no state shared between threads. Connection reuse is lost, which
  // costs a TCP handshake per tile; tiles are large, so this is small next to the transfer.
  CURL* curl = curl_easy_init();
  if (curl == nullptr) return R::failure(url + ": curl_easy_init failed");
  Body body;
  body.maxBytes = options_.maxBytes;
  char errorBuffer[CURL_ERROR_SIZE] = {};
  curl_easy_setopt(curl, CURLOPT_URL, url.c_str());
  curl_easy_setopt(curl, CURLOPT_NOSIGNAL, 1L);  // required with threads (no SIGALRM for timeouts)
  curl_easy_setopt(curl, CURLOPT_FOLLOWLOCATION, 1L);
  curl_easy_setopt(curl, CURLOPT_MAXREDIRS, 5L);
  curl_easy_setopt(curl, CURLOPT_CONNECTTIMEOUT_MS, options_.connectTimeoutMs);
  curl_easy_setopt(curl, CURLOPT_TIMEOUT_MS, options_.totalTimeoutMs);
  curl_easy_setopt(curl, CURLOPT_WRITEFUNCTION, &writeBody);
  curl_easy_setopt(curl, CURLOPT_WRITEDATA, &body);
  curl_easy_setopt(curl, CURLOPT_ERRORBUFFER, errorBuffer);
  const CURLcode code = curl_easy_perform(curl);
  long status = 0;
  curl_easy_getinfo(curl, CURLINFO_RESPONSE_CODE, &status);
  curl_easy_cleanup(curl);

  if (body.tooLarge) return R::failure(url + ": response larger than " + std::to_string(body.maxBytes) + " bytes");
  if (code != CURLE_OK)
    return R::failure(url + ": " + (errorBuffer[0] != '\0' ? std::string(errorBuffer) : curl_easy_strerror(code)));
  if (status != 200) return R::failure(url + ": HTTP status " + std::to_string(status));
  R r;
  r.value = std::move(body.bytes);
  return r;
}

std::unique_ptr<Fetcher> makeFetcher(const std::string& location) {
  const std::string_view s = location;
  if (s.starts_with("http://") || s.starts_with("https://")) return std::make_unique<HttpFetcher>(location);
  return std::make_unique<FileFetcher>(location);
}

}  // namespace clearroute
