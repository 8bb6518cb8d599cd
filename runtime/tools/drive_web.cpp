// clearroute-drive --export-web (drive_web.h; the format: schemas/web-drive.md).
#include "drive_web.h"

#include "drive_scene.h"

#include <clearroute/car_wedge.h>
#include <clearroute/deform_shader.h>
#include <clearroute/fetch.h>

#include <zlib.h>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <map>
#include <sstream>

namespace clearroute::tools {
namespace {

using nlohmann::json;
namespace fs = std::filesystem;

constexpr const char* kFormat = "clearroute-web-drive";
constexpr int kFormatVersion = 1;

// drive.bin is little-endian; the writer copies host values as they are.
static_assert(std::endian::native == std::endian::little, "drive.bin is written from a little-endian host");

// Appends plain values to a byte buffer.
struct Bytes {
  std::vector<std::uint8_t> data;

  template <typename T>
  void put(const T& v) {
    const auto* p = reinterpret_cast<const std::uint8_t*>(&v);
    data.insert(data.end(), p, p + sizeof v);
  }
  template <typename T>
  void putAll(std::span<const T> v) {
    const auto* p = reinterpret_cast<const std::uint8_t*>(v.data());
    data.insert(data.end(), p, p + v.size_bytes());
  }
  void padTo(std::size_t alignment) {
    while (data.size() % alignment != 0) data.push_back(0);
  }
};

bool isPreviousExport(const fs::path& dir) {
  std::ifstream in(dir / "drive.json");
  if (!in) return false;
  const json j = json::parse(in, nullptr, false);
  return !j.is_discarded() && j.is_object() && j.value("format", "") == kFormat;
}

bool writeFile(const fs::path& path, std::span<const std::uint8_t> bytes) {
  std::ofstream out(path, std::ios::binary);
  out.write(reinterpret_cast<const char*>(bytes.data()), static_cast<std::streamsize>(bytes.size()));
  return static_cast<bool>(out.flush());
}

bool writeText(const fs::path& path, const std::string& text) {
  return writeFile(path, std::span(reinterpret_cast<const std::uint8_t*>(text.data()), text.size()));
}

// The quantised field as drive.bin stores it: per row, each value minus the one before it (mod
// 2^16; the first against 0), the low bytes of all of them, then the high bytes, compressed with
// zlib (RFC 1950; the browser's DecompressionStream("deflate") reads it). Smooth fields give small
// differences, so the high-byte plane is mostly 0 and 255: 4 times smaller than the raw samples on
// Andorra. False when zlib fails.
bool packField(const QuantisedField& f, int nx, std::vector<std::uint8_t>& planes, std::vector<std::uint8_t>& out) {
  const std::size_t n = f.q.size();
  planes.resize(2 * n);
  for (std::size_t k = 0; k < n; ++k) {
    const std::uint16_t before = k % static_cast<std::size_t>(nx) == 0 ? 0 : f.q[k - 1];
    const auto d = static_cast<std::uint16_t>(f.q[k] - before);
    planes[k] = static_cast<std::uint8_t>(d & 255);
    planes[n + k] = static_cast<std::uint8_t>(d >> 8);
  }
  uLongf size = compressBound(static_cast<uLong>(planes.size()));
  out.resize(size);
  if (compress2(out.data(), &size, planes.data(), static_cast<uLong>(planes.size()), 6) != Z_OK) return false;
  out.resize(size);
  return true;
}

json rgbJson(const Rgb8& c) {
  return json::array({c[0], c[1], c[2]});
}

json lineJson(const DriveLineStyle& s) {
  return {{"rgb", rgbJson(s.rgb)}, {"width_px", s.widthPx}};
}

}  // namespace

float QuantisedField::value(std::size_t k) const {
  return lo + static_cast<float>(q[k]) * ((hi - lo) / 65535.0f);
}

void quantiseField(std::span<const float> v, QuantisedField& out) {
  out.lo = 0;
  out.hi = 0;
  bool any = false;
  for (const float x : v) {
    if (!std::isfinite(x)) continue;
    out.lo = any ? std::min(out.lo, x) : x;
    out.hi = any ? std::max(out.hi, x) : x;
    any = true;
  }
  out.lo = std::min(out.lo, 0.0f);  // 0 (no flattening) stays exact
  out.hi = std::max(out.hi, 0.0f);
  out.q.resize(v.size());
  const double range = static_cast<double>(out.hi) - out.lo;
  for (std::size_t k = 0; k < v.size(); ++k) {
    const double x = std::isfinite(v[k]) ? v[k] : 0.0;
    const double t = range > 0 ? (x - out.lo) / range * 65535.0 : 0.0;
    out.q[k] = static_cast<std::uint16_t>(std::clamp(std::lround(t), 0L, 65535L));
  }
}

fs::path defaultWebAssets() {
  if (const char* env = std::getenv("CLEARROUTE_WEB_ASSETS"); env != nullptr && *env != '\0') return env;
  return CLEARROUTE_WEB_ASSETS_DIR;
}

struct WebExport::State {
  WebExportSettings settings;
  fs::path partial;
  std::ofstream bin;
  std::uint64_t binBytes = 0;
  std::vector<std::uint64_t> routeBlock;  // [offset, bytes]
  std::vector<std::uint64_t> frameOffsets;
  std::vector<TileAddress> tiles;  // in order of first use
  std::map<std::pair<int, int>, std::uint32_t> tileIndex;
  bool finished = false;
  Bytes record;  // reused from frame to frame
  QuantisedField quantised;
  std::vector<std::uint8_t> planes, packed;

  ErrorList append(const Bytes& b) {
    ErrorList e;
    bin.write(reinterpret_cast<const char*>(b.data.data()), static_cast<std::streamsize>(b.data.size()));
    if (!bin) e.addError((partial / "drive.bin").string() + ": cannot write");
    binBytes += b.data.size();
    return e;
  }
};

WebExport::WebExport(std::unique_ptr<State> state) : state_(std::move(state)) {}

WebExport::~WebExport() {
  if (state_ && !state_->finished) {
    state_->bin.close();
    std::error_code ec;
    fs::remove_all(state_->partial, ec);
  }
}

Result<std::unique_ptr<WebExport>> WebExport::create(const WebExportSettings& settings) {
  using R = Result<std::unique_ptr<WebExport>>;
  const std::string dirName = settings.dir.string();
  if (settings.tileset == nullptr || settings.route == nullptr || settings.tiles.empty())
    return R::failure("--export-web: no tileset or route");
  if (settings.dir.empty()) return R::failure("--export-web: no directory given");
  for (const char* asset : {"index.html", "player.js", "lib/three/build/three.module.js"})
    if (!fs::is_regular_file(settings.assets / asset))
      return R::failure("--export-web: " + (settings.assets / asset).string() +
                        " is missing (three.js comes from tests/js/node_modules at build time: run scripts/setup, "
                        "then rebuild; or point CLEARROUTE_WEB_ASSETS at a built player)");
  std::error_code ec;
  if (fs::exists(settings.dir, ec) &&
      (!fs::is_directory(settings.dir, ec) || (!fs::is_empty(settings.dir, ec) && !isPreviousExport(settings.dir))))
    return R::failure(dirName + ": exists and is not an empty directory or a previous --export-web page");

  auto state = std::make_unique<State>();
  state->settings = settings;
  state->partial = fs::path(dirName + ".partial");
  fs::remove_all(state->partial, ec);
  fs::create_directories(state->partial / "tiles", ec);
  if (!ec) fs::create_directories(state->partial / "shaders", ec);
  if (ec) return R::failure(state->partial.string() + ": cannot create: " + ec.message());
  state->bin.open(state->partial / "drive.bin", std::ios::binary);
  if (!state->bin) return R::failure((state->partial / "drive.bin").string() + ": cannot write");
  auto web = std::unique_ptr<WebExport>(new WebExport(std::move(state)));

  // The route: per point ENU east, north, up and the distance along it (float64), then one byte
  // per point, 1 in a tunnel.
  const Route& route = *settings.route;
  Bytes b;
  for (std::size_t k = 0; k < route.points.size(); ++k) {
    const Enu& p = route.points[k];
    b.put(p.e), b.put(p.n), b.put(p.u);
    b.put(k < route.distanceM.size() ? route.distanceM[k] : 0.0);
  }
  for (std::size_t k = 0; k < route.points.size(); ++k)
    b.put(static_cast<std::uint8_t>(k < route.tunnel.size() && route.tunnel[k] != 0 ? 1 : 0));
  b.padTo(8);
  web->state_->routeBlock = {0, b.data.size()};
  if (ErrorList e = web->state_->append(b); e.hasErrors()) {
    R r;
    r.errors = e;
    return r;
  }
  return {std::move(web), {}};
}

ErrorList WebExport::addFrame(const WebFrame& f) {
  State& s = *state_;
  ErrorList errors;
  if (f.camera.width != s.settings.width || f.camera.height != s.settings.height) {
    errors.addError("--export-web: frame " + std::to_string(f.index) + " has a " + std::to_string(f.camera.width) +
                    " x " + std::to_string(f.camera.height) + " viewport, the export " +
                    std::to_string(s.settings.width) + " x " + std::to_string(s.settings.height));
    return errors;
  }
  // The shader's uniforms exactly as the GL renderer uploads them (packDeformation refuses a field
  // made for another camera).
  const auto packed = packDeformation(f.camera, f.field);
  if (!packed.ok()) {
    errors.addError("--export-web: frame " + std::to_string(f.index) + ": " + packed.errors.joinedErrors());
    return errors;
  }
  const DeformShaderValues& v = *packed.value;

  Bytes& b = s.record;
  b.data.clear();
  for (const double x : {f.timeS, f.distanceM, f.car.e, f.car.n, f.car.u, f.headingRad}) b.put(x);
  b.putAll(std::span<const double>(f.camera.view));
  b.putAll(std::span<const double>(f.camera.projection));
  b.putAll(std::span<const float>(v.eyeHigh));
  b.putAll(std::span<const float>(v.eyeLow));
  b.putAll(std::span<const float>(v.viewRotation));
  b.putAll(std::span<const float>(v.viewOffset));
  b.putAll(std::span<const float>(v.projection));
  for (const Enu& c : carWedgeCorners(Enu{0, 0, 0}, f.headingRad)) {
    b.put(static_cast<float>(c.e));
    b.put(static_cast<float>(c.n));
  }
  b.put(static_cast<std::uint32_t>(f.tiles.size()));
  for (const auto& tile : f.tiles) {
    const std::pair<int, int> key{tile->address.x, tile->address.y};
    auto it = s.tileIndex.find(key);
    if (it == s.tileIndex.end()) {
      it = s.tileIndex.emplace(key, static_cast<std::uint32_t>(s.tiles.size())).first;
      s.tiles.push_back(tile->address);
    }
    b.put(it->second);
  }
  // The field: its size, the packed placement, then the quantised samples (row 0 the southernmost),
  // compressed (packField).
  const bool hasField = v.fieldSize[0] >= 2 && v.fieldSize[1] >= 2;
  s.packed.clear();
  if (hasField) {
    quantiseField(v.texels, s.quantised);
    if (!packField(s.quantised, v.fieldSize[0], s.planes, s.packed)) {
      errors.addError("--export-web: frame " + std::to_string(f.index) + ": zlib failed on the field");
      return errors;
    }
  }
  b.put(static_cast<std::uint32_t>(hasField ? v.fieldSize[0] : 0));
  b.put(static_cast<std::uint32_t>(hasField ? v.fieldSize[1] : 0));
  for (const float x : {v.fieldOrigin[0], v.fieldOrigin[1], v.fieldStep, v.planeHeight, v.flatteningRange[0],
                        v.flatteningRange[1], hasField ? s.quantised.lo : 0.0f, hasField ? s.quantised.hi : 0.0f})
    b.put(x);
  b.put(static_cast<std::uint32_t>(s.packed.size()));
  b.putAll(std::span<const std::uint8_t>(s.packed));
  b.padTo(4);
  // The route as the occlusion-free view draws it: the points that differ from the route's, as
  // one run first .. first + count - 1 (float32 ENU, as the GL renderer uploads line points).
  const Route& route = *s.settings.route;
  std::uint32_t first = 0, count = 0;
  if (f.placedRoute != nullptr && f.placedRoute->points.size() == route.points.size()) {
    std::size_t lo = route.points.size(), hi = 0;
    for (std::size_t k = 0; k < route.points.size(); ++k) {
      const Enu& a = route.points[k];
      const Enu& p = f.placedRoute->points[k];
      if (a.e != p.e || a.n != p.n || a.u != p.u) lo = std::min(lo, k), hi = k + 1;
    }
    if (lo < hi) first = static_cast<std::uint32_t>(lo), count = static_cast<std::uint32_t>(hi - lo);
  }
  b.put(first);
  b.put(count);
  for (std::uint32_t k = first; k < first + count; ++k) {
    const Enu& p = f.placedRoute->points[k];
    b.put(static_cast<float>(p.e)), b.put(static_cast<float>(p.n)), b.put(static_cast<float>(p.u));
  }
  b.padTo(8);
  s.frameOffsets.push_back(s.binBytes);
  return s.append(b);
}

ErrorList WebExport::finish(const fs::path& metricsJson) {
  State& s = *state_;
  ErrorList errors;
  auto fail = [&](const std::string& message) {
    errors.addError("--export-web: " + message);
    return errors;
  };
  s.frameOffsets.push_back(s.binBytes);  // the end of the last frame
  s.bin.close();
  if (!s.bin) return fail((s.partial / "drive.bin").string() + ": cannot write");

  // The player and three.js, then the library's shader programs.
  std::error_code ec;
  fs::copy(s.settings.assets, s.partial, fs::copy_options::recursive | fs::copy_options::overwrite_existing, ec);
  if (ec) return fail(s.settings.assets.string() + ": cannot copy into " + s.partial.string() + ": " + ec.message());
  const std::pair<const char*, GlslProgram> programs[] = {
      {"terrain", terrainProgram()}, {"line", lineProgram()}, {"car", carProgram()}};
  json shaders = json::object();
  for (const auto& [name, program] : programs) {
    const std::string vertex = std::string("shaders/") + name + ".vert";
    const std::string fragment = std::string("shaders/") + name + ".frag";
    if (!writeText(s.partial / vertex, program.vertex) || !writeText(s.partial / fragment, program.fragment))
      return fail((s.partial / vertex).string() + ": cannot write");
    shaders[name] = {{"vertex", vertex}, {"fragment", fragment}};
  }

  // The tiles the frames draw, through the drive's fetcher (a directory or a server).
  std::map<std::pair<int, int>, std::string> uris;
  for (const TilesetTile& t : s.settings.tileset->tiles) uris[{t.address.x, t.address.y}] = t.uri;
  auto fetcher = makeFetcher(s.settings.tiles);
  json tiles = json::array();
  for (const TileAddress& a : s.tiles) {
    const auto uri = uris.find({a.x, a.y});
    if (uri == uris.end()) return fail("tile " + tileName(a) + " is not in the tileset");
    const auto bytes = fetcher->fetch(uri->second);
    if (!bytes.ok()) return fail(s.settings.tiles + "/" + uri->second + ": " + bytes.errors.joinedErrors());
    const std::string name = "tiles/" + tileName(a) + ".glb";
    fs::create_directories((s.partial / name).parent_path(), ec);  // tiles/{level}/
    if (ec || !writeFile(s.partial / name, *bytes.value)) return fail((s.partial / name).string() + ": cannot write");
    tiles.push_back(name);
  }

  fs::copy_file(metricsJson, s.partial / "metrics.json", fs::copy_options::overwrite_existing, ec);
  if (ec) return fail(metricsJson.string() + ": cannot copy: " + ec.message());

  const WebExportSettings& o = s.settings;
  json views = json::array();
  if (o.perspective) views.push_back("perspective");
  if (o.occlusionFree) views.push_back("occlusion-free");
  const json drive = {
      {"format", kFormat},
      {"version", kFormatVersion},
      {"width", o.width},
      {"height", o.height},
      {"fps", o.framesPerSecond},
      {"frames", s.frameOffsets.size() - 1},
      {"views", views},
      {"tiles", tiles},
      {"shaders", shaders},
      {"metrics", "metrics.json"},
      {"shading",
       {{"sky", rgbJson(o.shading.sky)},
        {"base_color", rgbJson(o.shading.baseColor)},
        {"sun_direction", o.shading.sunDirection},
        {"ambient", std::clamp(o.shading.ambient, 0.0, 1.0)},
        {"cull_back_faces", o.shading.cullBackFaces}}},
      {"lines",
       {{"road", lineJson(kRoadLine)},
        {"past_route", lineJson(kPastRouteLine)},
        {"route_ahead", lineJson(kRouteAheadLine)},
        {"car", {{"rgb", rgbJson(kCarColor)}}}}},
      {"visibility",
       {{"sample_spacing_m", o.visibility.sampleSpacingM},
        {"look_ahead_m", o.visibility.lookAheadM},
        {"depth_bias_m", o.visibility.depthBiasM},
        {"depth_slope_bias_px", o.visibility.depthSlopeBiasPx}}},
      {"route", {{"points", o.route->points.size()}, {"offset", s.routeBlock[0]}, {"bytes", s.routeBlock[1]}}},
      {"frame_offsets", s.frameOffsets},
      // The frame of the field, the camera and the route, for tiles stored in their own frames
      // (tile format 4: ECEF offsets from the tile's lattice origin, asset.extras.clearroute.frame).
      {"enu_to_ecef", s.settings.tileset->frame.enuToEcefColumnMajor()},
      {"binary", "drive.bin"}};
  if (!writeText(s.partial / "drive.json", drive.dump(1) + "\n"))
    return fail((s.partial / "drive.json").string() + ": cannot write");

  // Into place: a previous export at DIR goes (create checked that DIR is one, or empty).
  fs::remove_all(o.dir, ec);
  if (!ec) fs::rename(s.partial, o.dir, ec);
  if (ec) return fail(s.partial.string() + ": cannot rename to " + o.dir.string() + ": " + ec.message());
  s.finished = true;
  return errors;
}

}  // namespace clearroute::tools
