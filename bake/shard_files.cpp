// The files of a shard's work directory (shard_files.h).
#include "shard_files.h"

#include "bake_error.h"

#include <clearroute/sha256.h>

#include <nlohmann/json.hpp>

#include <bit>
#include <cstring>

namespace clearroute::bake {
namespace {

using json = nlohmann::json;
constexpr const char* kStage = "merge_shards";
constexpr const char* kManifestFormat = "clearroute-bake-shard";
constexpr int kManifestVersion = 1;
constexpr char kSharesMagic[8] = {'C', 'R', 'S', 'H', 'A', 'R', 'E', 'S'};
constexpr std::uint32_t kSharesVersion = 1;
static_assert(std::endian::native == std::endian::little, "shares.bin is written in the host's (little-endian) order");

json recordJson(const TileRecord& t) {
  return {{"level", t.address.level},
          {"x", t.address.x},
          {"y", t.address.y},
          {"origin", {t.origin.x, t.origin.y, t.origin.z}},
          {"bounds_min", t.bounds.min},
          {"bounds_max", t.bounds.max},
          {"geometric_error_m", t.geometricErrorM},
          {"triangles", t.triangles},
          {"partial", t.partial},
          {"filled_vertices", t.filledVertices},
          {"terrain_landmarks", t.terrainLandmarks},
          {"bytes", t.bytes},
          {"sha256", t.sha256},
          {"fingerprint", t.fingerprint},
          {"decoded_bytes", t.decodedBytes}};
}

TileRecord recordFrom(const json& j) {
  TileRecord t;
  t.address = {j.at("x").get<int>(), j.at("y").get<int>(), j.at("level").get<int>()};
  const auto o = j.at("origin").get<std::array<double, 3>>();
  t.origin = {o[0], o[1], o[2]};
  t.bounds.min = j.at("bounds_min").get<std::array<double, 3>>();
  t.bounds.max = j.at("bounds_max").get<std::array<double, 3>>();
  t.geometricErrorM = j.at("geometric_error_m").get<double>();
  t.triangles = j.at("triangles").get<std::int64_t>();
  t.partial = j.at("partial").get<bool>();
  t.filledVertices = j.at("filled_vertices").get<std::int64_t>();
  t.terrainLandmarks = j.at("terrain_landmarks").get<std::int64_t>();
  t.bytes = j.at("bytes").get<std::uint64_t>();
  t.sha256 = j.at("sha256").get<std::string>();
  t.fingerprint = j.at("fingerprint").get<std::string>();
  t.decodedBytes = j.at("decoded_bytes").get<std::uint64_t>();
  return t;
}

// Appends the bytes of trivially copyable values and arrays.
struct Writer {
  std::vector<std::uint8_t> out;
  template <class T>
  void put(const T& v) {
    const auto* p = reinterpret_cast<const std::uint8_t*>(&v);
    out.insert(out.end(), p, p + sizeof(T));
  }
  template <class T>
  void putArray(const std::vector<T>& v) {
    put(static_cast<std::uint64_t>(v.size()));
    const auto* p = reinterpret_cast<const std::uint8_t*>(v.data());
    out.insert(out.end(), p, p + v.size() * sizeof(T));
  }
};

// Reads what Writer wrote; every read is bounds-checked.
struct Reader {
  std::span<const std::uint8_t> in;
  std::size_t at = 0;
  const std::filesystem::path& path;
  [[noreturn]] void fail(const std::string& what) const {
    throw BakeError(ExitCode::BadData, kStage, path.string(), "not a valid shares file: " + what);
  }
  template <class T>
  T get() {
    if (in.size() - at < sizeof(T)) fail("truncated at byte " + std::to_string(at));
    T v;
    std::memcpy(&v, in.data() + at, sizeof(T));
    at += sizeof(T);
    return v;
  }
  template <class T>
  std::vector<T> getArray(std::size_t expected) {
    const auto n = get<std::uint64_t>();
    if (n != expected)
      fail("an array of " + std::to_string(n) + " values where its range holds " + std::to_string(expected));
    if ((in.size() - at) / sizeof(T) < n) fail("truncated at byte " + std::to_string(at));
    std::vector<T> v(n);
    std::memcpy(v.data(), in.data() + at, n * sizeof(T));
    at += n * sizeof(T);
    return v;
  }
};

}  // namespace

std::string shardManifestText(const ShardManifest& m) {
  json inputs = json::array(), tiles = json::array();
  for (const InputRecord& in : m.inputs)
    inputs.push_back({{"path", in.path}, {"bytes", in.bytes}, {"sha256", in.sha256}});
  for (const TileRecord& t : m.tiles) tiles.push_back(recordJson(t));
  const json j = {{"format", kManifestFormat},
                  {"version", kManifestVersion},
                  {"shard", m.shard},
                  {"plan_sha256", m.planSha256},
                  {"bake_id", m.bakeId},
                  {"inputs", inputs},
                  {"shares", {{"path", kShardSharesName}, {"bytes", m.sharesBytes}, {"sha256", m.sharesSha256}}},
                  {"tiles", tiles}};
  return j.dump(1) + "\n";
}

ShardManifest parseShardManifest(const std::string& text, const std::filesystem::path& path) {
  ShardManifest m;
  try {
    const json j = json::parse(text);
    if (!j.is_object() || j.value("format", "") != kManifestFormat || j.at("version").get<int>() != kManifestVersion)
      throw BakeError(ExitCode::BadData, kStage, path.string(), "not a clearroute-bake shard manifest (version 1)");
    m.shard = j.at("shard").get<int>();
    m.planSha256 = j.at("plan_sha256").get<std::string>();
    m.bakeId = j.at("bake_id").get<std::string>();
    for (const json& i : j.at("inputs"))
      m.inputs.push_back(
          {i.at("path").get<std::string>(), i.at("bytes").get<std::uint64_t>(), i.at("sha256").get<std::string>()});
    for (const json& t : j.at("tiles")) m.tiles.push_back(recordFrom(t));
    m.sharesBytes = j.at("shares").at("bytes").get<std::uint64_t>();
    m.sharesSha256 = j.at("shares").at("sha256").get<std::string>();
  } catch (const json::exception& e) {
    throw BakeError(ExitCode::BadData, kStage, path.string(), std::string("not a valid shard manifest: ") + e.what());
  }
  return m;
}

std::vector<std::uint8_t> serializeLevelGrids(std::span<const LevelGrid> grids) {
  Writer w;
  w.out.insert(w.out.end(), std::begin(kSharesMagic), std::end(kSharesMagic));
  w.put(kSharesVersion);
  w.put(static_cast<std::uint32_t>(grids.size()));
  for (const LevelGrid& g : grids) {
    for (const int v : {g.address.x, g.address.y, g.address.level, g.range.i0, g.range.j0, g.range.i1, g.range.j1})
      w.put(static_cast<std::int32_t>(v));
    for (const double v : {g.origin.x, g.origin.y, g.origin.z, g.gridErrorM}) w.put(v);
    w.put(static_cast<std::uint8_t>(g.partial ? 1 : 0));
    w.putArray(std::vector<std::uint8_t>(g.fingerprint.begin(), g.fingerprint.end()));
    w.putArray(g.levelErrorsM);
    w.putArray(g.positions);
    w.putArray(g.normals);
    w.putArray(g.rgb);
    w.putArray(g.valid);
  }
  return w.out;
}

std::vector<LevelGrid> parseLevelGrids(std::span<const std::uint8_t> bytes, const std::filesystem::path& path) {
  Reader r{bytes, 0, path};
  if (bytes.size() < sizeof kSharesMagic || std::memcmp(bytes.data(), kSharesMagic, sizeof kSharesMagic) != 0)
    r.fail("no CRSHARES header");
  r.at = sizeof kSharesMagic;
  if (const auto version = r.get<std::uint32_t>(); version != kSharesVersion)
    r.fail("version " + std::to_string(version) + ", this clearroute-bake reads version 1");
  const auto count = r.get<std::uint32_t>();
  std::vector<LevelGrid> grids;
  for (std::uint32_t k = 0; k < count; ++k) {
    LevelGrid g;
    g.address.x = r.get<std::int32_t>();
    g.address.y = r.get<std::int32_t>();
    g.address.level = r.get<std::int32_t>();
    g.range.i0 = r.get<std::int32_t>();
    g.range.j0 = r.get<std::int32_t>();
    g.range.i1 = r.get<std::int32_t>();
    g.range.j1 = r.get<std::int32_t>();
    g.origin.x = r.get<double>();
    g.origin.y = r.get<double>();
    g.origin.z = r.get<double>();
    g.gridErrorM = r.get<double>();
    g.partial = r.get<std::uint8_t>() != 0;
    const std::vector<std::uint8_t> fingerprint = r.getArray<std::uint8_t>(64);  // SHA-256, hex
    g.fingerprint.assign(fingerprint.begin(), fingerprint.end());
    if (!isSha256Hex(g.fingerprint)) r.fail("grid " + std::to_string(k) + " has no fingerprint");
    if (g.address.level < 1 || g.address.level > kMaxTileLevel || g.range.width() > (1 << 16) ||
        g.range.height() > (1 << 16))
      r.fail("grid " + std::to_string(k) + " has an impossible address or range");
    const std::size_t n =
        g.range.empty() ? 0 : static_cast<std::size_t>(g.range.width()) * static_cast<std::size_t>(g.range.height());
    const auto levels = r.get<std::uint64_t>();
    if (levels > static_cast<std::uint64_t>(kMaxTileLevel) + 1)
      r.fail("grid " + std::to_string(k) + " has too many level errors");
    r.at -= sizeof(std::uint64_t);
    g.levelErrorsM = r.getArray<double>(static_cast<std::size_t>(levels));
    g.positions = r.getArray<float>(3 * n);
    g.normals = r.getArray<float>(3 * n);
    g.rgb = r.getArray<std::uint8_t>(3 * n);
    g.valid = r.getArray<std::uint8_t>(n);
    grids.push_back(std::move(g));
  }
  if (r.at != bytes.size()) r.fail(std::to_string(bytes.size() - r.at) + " bytes after the last grid");
  return grids;
}

}  // namespace clearroute::bake
