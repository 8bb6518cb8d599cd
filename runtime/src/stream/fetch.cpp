// Fetchers: a directory on disk and HTTP(S) with libcurl. Never throw.
//
// HttpFetcher drives each transfer through a curl multi handle polled every 50 ms, so shutdown()
// aborts a transfer in flight within that time; redirects are followed by hand, so each target
// is checked (http or https, same origin) before anything is sent to it.
#include <clearroute/fetch.h>

#include <curl/curl.h>

#include <algorithm>
#include <cctype>
#include <fstream>
#include <mutex>
#include <new>
#include <optional>
#include <string_view>
#include <system_error>

namespace clearroute {
namespace {

using Bytes = std::vector<std::uint8_t>;
using R = Result<Bytes>;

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

void curlGlobalInitOnce() {
  static std::once_flag once;
  std::call_once(once, [] { curl_global_init(CURL_GLOBAL_DEFAULT); });
}

std::string lower(std::string s) {
  std::transform(s.begin(), s.end(), s.begin(), [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return s;
}

// Scheme, host and port of a URL (the port filled in from the scheme when absent).
struct Origin {
  std::string scheme, host, port;
  friend bool operator==(const Origin&, const Origin&) = default;
};

std::optional<Origin> originOf(const std::string& url) {
  CURLU* u = curl_url();
  if (u == nullptr) return std::nullopt;
  std::optional<Origin> out;
  if (curl_url_set(u, CURLUPART_URL, url.c_str(), 0) == CURLUE_OK) {
    char *scheme = nullptr, *host = nullptr, *port = nullptr;
    if (curl_url_get(u, CURLUPART_SCHEME, &scheme, 0) == CURLUE_OK &&
        curl_url_get(u, CURLUPART_HOST, &host, 0) == CURLUE_OK &&
        curl_url_get(u, CURLUPART_PORT, &port, CURLU_DEFAULT_PORT) == CURLUE_OK)
      out = Origin{lower(scheme), lower(host), port};
    curl_free(scheme);
    curl_free(host);
    curl_free(port);
  }
  curl_url_cleanup(u);
  return out;
}

// Bytes of an error page (a non-2xx body) read before the transfer is cut off.
constexpr std::size_t kMaxErrorBodyBytes = 64 * 1024;

// One HTTP request and its response, as the curl callbacks see them.
struct Transfer {
  CURL* curl = nullptr;
  Bytes* body = nullptr;  // the file so far, kept across resumed transfers
  std::size_t maxBytes = 0;
  std::size_t resumeFrom = 0;               // offset asked for with a Range header; 0: none
  std::optional<std::uint64_t> rangeStart;  // from the response's Content-Range
  bool decided = false;                     // the first body bytes arrived: status known
  bool keep = false;                        // status 200 or 206: the body bytes are the file's
  bool tooLarge = false;
  bool badRange = false;      // a 206 that does not start where we asked
  std::size_t received = 0;   // bytes of the file received by this request
  std::size_t discarded = 0;  // bytes of an error page
};

std::size_t onHeader(char* data, std::size_t size, std::size_t count, void* user) {
  auto* t = static_cast<Transfer*>(user);
  const std::size_t n = size * count;
  const std::string line = lower(std::string(data, n));
  if (line.starts_with("http/")) t->rangeStart.reset();  // a new response (after 100 Continue or a 3xx)
  constexpr std::string_view kRange = "content-range: bytes ";
  if (line.starts_with(kRange)) {
    std::uint64_t start = 0;
    std::size_t at = kRange.size();
    bool digits = false;
    while (at < line.size() && std::isdigit(static_cast<unsigned char>(line[at])) && start < (std::uint64_t{1} << 60)) {
      start = start * 10 + static_cast<std::uint64_t>(line[at++] - '0');
      digits = true;
    }
    if (digits) t->rangeStart = start;
  }
  return n;
}

std::size_t onBody(char* data, std::size_t size, std::size_t count, void* user) {
  auto* t = static_cast<Transfer*>(user);
  const std::size_t n = size * count;
  if (!t->decided) {
    t->decided = true;
    long status = 0;
    curl_easy_getinfo(t->curl, CURLINFO_RESPONSE_CODE, &status);
    if (status == 206) {
      if (t->resumeFrom == 0 || t->rangeStart != t->resumeFrom) {
        t->badRange = true;
        return 0;  // aborts the transfer (CURLE_WRITE_ERROR)
      }
      t->keep = true;
    } else if (status == 200) {
      t->body->clear();  // the whole file (again, when the server ignored our Range)
      t->keep = true;
    }
  }
  if (!t->keep) {
    t->discarded += n;
    return t->discarded > kMaxErrorBodyBytes ? 0 : n;
  }
  if (n > t->maxBytes - std::min(t->maxBytes, t->body->size())) {
    t->tooLarge = true;
    return 0;
  }
  const auto* p = reinterpret_cast<const std::uint8_t*>(data);
  try {
    t->body->insert(t->body->end(), p, p + n);
    t->received += n;
  } catch (const std::bad_alloc&) {
    t->tooLarge = true;
    return 0;  // no exception may cross libcurl's C frames
  }
  return n;
}

// What one request gave.
struct Attempt {
  CURLcode code = CURLE_OK;
  long status = 0;
  std::string redirect;  // absolute target of a 3xx
  std::string error;     // curl's message when code != CURLE_OK
  bool aborted = false;  // shut down while in flight
  bool tooLarge = false;
  bool badRange = false;
  std::size_t received = 0;  // bytes of the file this request brought
};

Attempt perform(const std::string& url, std::size_t resumeFrom, Bytes& body, std::size_t maxBytes, const HttpOptions& o,
                const Fetcher& owner) {
  Attempt a;
  CURL* curl = curl_easy_init();
  CURLM* multi = curl_multi_init();
  if (curl == nullptr || multi == nullptr) {
    curl_easy_cleanup(curl);
    curl_multi_cleanup(multi);
    a.code = CURLE_FAILED_INIT;
    a.error = "curl initialisation failed";
    return a;
  }
  Transfer t;
  t.curl = curl;
  t.body = &body;
  t.maxBytes = maxBytes;
  t.resumeFrom = resumeFrom;
  char errorBuffer[CURL_ERROR_SIZE] = {};
  const std::string range = std::to_string(resumeFrom) + "-";
  curl_easy_setopt(curl, CURLOPT_URL, url.c_str());
  curl_easy_setopt(curl, CURLOPT_NOSIGNAL, 1L);  // required with threads
  curl_easy_setopt(curl, CURLOPT_PROTOCOLS_STR, "http,https");
  curl_easy_setopt(curl, CURLOPT_FOLLOWLOCATION, 0L);  // followed by hand, checked first
  curl_easy_setopt(curl, CURLOPT_CONNECTTIMEOUT_MS, o.connectTimeoutMs);
  curl_easy_setopt(curl, CURLOPT_LOW_SPEED_LIMIT, o.lowSpeedBytesPerS);
  curl_easy_setopt(curl, CURLOPT_LOW_SPEED_TIME, o.lowSpeedTimeS);
  curl_easy_setopt(curl, CURLOPT_MAXFILESIZE_LARGE, static_cast<curl_off_t>(maxBytes));
  if (resumeFrom > 0) curl_easy_setopt(curl, CURLOPT_RANGE, range.c_str());
  curl_easy_setopt(curl, CURLOPT_HEADERFUNCTION, &onHeader);
  curl_easy_setopt(curl, CURLOPT_HEADERDATA, &t);
  curl_easy_setopt(curl, CURLOPT_WRITEFUNCTION, &onBody);
  curl_easy_setopt(curl, CURLOPT_WRITEDATA, &t);
  curl_easy_setopt(curl, CURLOPT_ERRORBUFFER, errorBuffer);
  curl_multi_add_handle(multi, curl);

  int running = 1;
  while (running > 0) {
    if (curl_multi_perform(multi, &running) != CURLM_OK) break;
    if (running == 0) break;
    if (owner.isShutDown()) {
      a.aborted = true;
      break;
    }
    if (curl_multi_poll(multi, nullptr, 0, 50, nullptr) != CURLM_OK) break;
  }
  a.code = CURLE_RECV_ERROR;
  int queued = 0;
  while (CURLMsg* m = curl_multi_info_read(multi, &queued))
    if (m->msg == CURLMSG_DONE) a.code = m->data.result;
  if (running > 0 && !a.aborted) a.error = "curl multi interface failed";
  curl_easy_getinfo(curl, CURLINFO_RESPONSE_CODE, &a.status);
  char* location = nullptr;
  if (curl_easy_getinfo(curl, CURLINFO_REDIRECT_URL, &location) == CURLE_OK && location != nullptr)
    a.redirect = location;
  if (a.code == CURLE_OK && a.status == 200 && !t.decided) body.clear();  // an empty file
  if (a.code != CURLE_OK && a.error.empty())
    a.error = errorBuffer[0] != '\0' ? std::string(errorBuffer) : curl_easy_strerror(a.code);
  a.tooLarge = t.tooLarge || a.code == CURLE_FILESIZE_EXCEEDED;  // Content-Length over the limit
  a.badRange = t.badRange;
  a.received = t.received;
  curl_multi_remove_handle(multi, curl);
  curl_easy_cleanup(curl);
  curl_multi_cleanup(multi);
  return a;
}

// Transfers that broke off after they started and are worth resuming.
bool resumable(CURLcode code) {
  return code == CURLE_PARTIAL_FILE || code == CURLE_OPERATION_TIMEDOUT || code == CURLE_RECV_ERROR ||
         code == CURLE_GOT_NOTHING || code == CURLE_SEND_ERROR;
}

}  // namespace

Result<std::vector<std::uint8_t>> Fetcher::fetch(const std::string& relativePath, std::size_t maxBytes) {
  if (!safeRelativePath(relativePath)) return R::failure("refused path '" + relativePath + "'");
  if (isShutDown()) return R::failure(location() + "/" + relativePath + ": fetcher shut down");
  return fetchChecked(relativePath, maxBytes);
}

FileFetcher::FileFetcher(std::filesystem::path root) : root_(std::move(root)) {}

std::string FileFetcher::location() const { return root_.string(); }

Result<std::vector<std::uint8_t>> FileFetcher::fetchChecked(const std::string& relativePath, std::size_t maxBytes) {
  const std::filesystem::path path = root_ / relativePath;
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec))
    return R::failure(path.string() + ": " + (ec ? ec.message() : "not a regular file"));
  const auto size = std::filesystem::file_size(path, ec);
  if (ec) return R::failure(path.string() + ": " + ec.message());
  if (size > maxBytes)
    return R::failure(path.string() + ": " + std::to_string(size) + " bytes, more than the limit of " +
                      std::to_string(maxBytes));
  std::ifstream in(path, std::ios::binary);
  if (!in) return R::failure(path.string() + ": cannot open");
  Bytes bytes;
  try {
    bytes.resize(static_cast<std::size_t>(size));
  } catch (const std::bad_alloc&) {
    return R::failure(path.string() + ": too large to read");
  }
  in.read(reinterpret_cast<char*>(bytes.data()), static_cast<std::streamsize>(bytes.size()));
  if (in.gcount() != static_cast<std::streamsize>(bytes.size())) return R::failure(path.string() + ": short read");
  R r;
  r.value = std::move(bytes);
  return r;
}

HttpFetcher::HttpFetcher(std::string baseUrl, HttpOptions options)
    : baseUrl_(std::move(baseUrl)), options_(options) {
  while (!baseUrl_.empty() && baseUrl_.back() == '/') baseUrl_.pop_back();
  curlGlobalInitOnce();
}

std::string HttpFetcher::location() const { return baseUrl_; }

Result<std::vector<std::uint8_t>> HttpFetcher::fetchChecked(const std::string& relativePath, std::size_t maxBytes) {
  std::string url = baseUrl_ + "/" + relativePath;
  const auto home = originOf(baseUrl_);
  if (!home || (home->scheme != "http" && home->scheme != "https"))
    return R::failure(baseUrl_ + ": not an http or https URL");
  Bytes body;
  int redirects = 0, resumes = 0;
  while (true) {
    const std::size_t from = body.size();  // resume from here (0: the whole file)
    const Attempt a = perform(url, from, body, maxBytes, options_, *this);
    if (a.aborted) return R::failure(url + ": aborted (fetcher shut down)");
    if (a.tooLarge) return R::failure(url + ": response larger than " + std::to_string(maxBytes) + " bytes");
    if (a.code == CURLE_OK && a.status >= 300 && a.status < 400) {
      if (a.redirect.empty())
        return R::failure(url + ": HTTP status " + std::to_string(a.status) + " without a Location");
      if (++redirects > options_.maxRedirects)
        return R::failure(url + ": more than " + std::to_string(options_.maxRedirects) + " redirects");
      const auto target = originOf(a.redirect);
      if (!target || (target->scheme != "http" && target->scheme != "https"))
        return R::failure(url + ": redirect to " + a.redirect + " refused (only http and https are followed)");
      if (!options_.allowCrossOriginRedirects && !(*target == *home))
        return R::failure(url + ": redirect to " + a.redirect +
                          " refused (another origin; see HttpOptions::allowCrossOriginRedirects)");
      url = a.redirect;
      body.clear();
      continue;
    }
    if (a.code == CURLE_OK) {
      if (a.status == 200 || (a.status == 206 && from > 0)) {
        R r;
        r.value = std::move(body);
        return r;
      }
      return R::failure(url + ": HTTP status " + std::to_string(a.status));
    }
    if (a.badRange) {  // a 206 that does not continue what we have: start again from byte 0
      body.clear();
      if (resumes++ < options_.maxResumes) continue;
    } else if (a.received > 0 && resumable(a.code) && resumes < options_.maxResumes) {
      ++resumes;  // broke off after bringing bytes: ask for the rest
      continue;
    }
    return R::failure(url + ": " + a.error +
                      (resumes > 0 ? " (after " + std::to_string(resumes) + " resumed transfers)" : ""));
  }
}

std::unique_ptr<Fetcher> makeFetcher(const std::string& location) {
  const std::string_view s = location;
  if (s.starts_with("http://") || s.starts_with("https://")) return std::make_unique<HttpFetcher>(location);
  return std::make_unique<FileFetcher>(location);
}

Result<RoutingGraph> fetchRoutingGraph(const std::string& location) {
  Result<RoutingGraph> out;
  const auto bytes = makeFetcher(location)->fetch("routing_graph.bin");
  if (!bytes.ok()) {
    out.errors.addError(location + ": no routing graph (bake with --roads): " + bytes.errors.joinedErrors());
    return out;
  }
  auto graph = parseRoutingGraph(*bytes.value);
  if (!graph.ok()) {
    out.errors.addError(location + "/routing_graph.bin: " + graph.errors.joinedErrors());
    return out;
  }
  return graph;
}

}  // namespace clearroute
