// Benchmark: tile decode time per vertex of both codecs, side by side (targets: Draco <= 150 ns,
// meshopt <= 30 ns). Prints numbers; not a test.
//
//   bench_decode [DIR ...] [--runs N] [--passes P]   (about 2 minutes on Andorra)
//
// DIR: a bake (its level-0 tiles, tiles/0/*.glb, are read) or a folder of .glb files; default: the
// Andorra fixture bakes $CLEARROUTE_TEST_SCRATCH/andorra (Draco) and andorra_meshopt (meshopt).
// Each DIR's codec is read from its first tile. Skipped with a message when no tiles are found.
//
// For every DIR, with the tiles' bytes read into memory first and the decoded tiles dropped one by
// one (as a stream whose cache evicts them), decodeTile with one TileDecodeWorkspace:
//  * fresh process: N runs (default 5) of this program as a child process (glibc's default
//    malloc, no tuning), whose first pass over the tiles is the fresh figure;
//  * warm loop: the same child's P further passes (default 4), so every way of calling has a
//    heap of its own history; runs of the DIRs and ways alternate, so machine noise falls on
//    all of them; minor page faults per pass are shown.
// Ways of calling: decodeTile(bytes) (a workspace per call), decodeTile(bytes, workspace), and
// the same with every decoded tile given back (TileDecodeWorkspace::recycle, as TileStream does).
// For meshopt DIRs also meshoptimizer's own decode of the same surface streams into buffers
// allocated once (meshopt_decodeVertexBuffer, the filters, meshopt_decodeIndexBuffer: no JSON, no
// conversion to floats, no overlay): the floor of what the reader can reach.
// Bytes: the tiles' total and the terrain geometry's (surface and skirt: Draco's bitstreams and
// plain texture coordinates, or meshopt's compressed streams), raw and deflated with zlib level 6
// (what gzip -6 and HTTP compression do, without their few header bytes).
// Figures: CPU time of the process per decoded vertex (other jobs on the machine do not inflate
// it), best and median over the runs or passes; wall time beside it.
#include <clearroute/glb.h>
#include <clearroute/tile.h>

#include <meshoptimizer.h>
#include <sys/resource.h>
#include <zlib.h>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <array>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>
#include <vector>

namespace {

namespace fs = std::filesystem;
using nlohmann::json;

struct Bake {
  std::string dir;
  std::string codec;
  std::vector<std::vector<std::uint8_t>> tiles;
  std::size_t vertices = 0, bytes = 0;
};

Bake loadBake(const std::string& path) {
  Bake b;
  b.dir = path;
  fs::path dir = path;
  if (fs::is_directory(dir / "tiles" / "0"))
    dir /= "tiles/0";  // format 3 and up: level 0, full detail
  else if (fs::is_directory(dir / "tiles"))
    dir /= "tiles";
  std::vector<fs::path> files;
  if (fs::is_regular_file(dir)) {
    files.push_back(dir);
  } else if (fs::is_directory(dir)) {
    for (const auto& e : fs::directory_iterator(dir))
      if (e.path().extension() == ".glb") files.push_back(e.path());
  }
  std::sort(files.begin(), files.end());
  for (const auto& f : files) {
    std::ifstream in(f, std::ios::binary);
    b.tiles.emplace_back(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
    b.bytes += b.tiles.back().size();
  }
  if (!b.tiles.empty()) {
    const auto glb = clearroute::parseGlb(b.tiles.front());
    const bool meshopt = glb.ok() && glb.value->json.find("EXT_meshopt_compression") != std::string_view::npos;
    b.codec = meshopt ? "meshopt" : "draco";
  }
  return b;
}

double cpuSeconds() {
  timespec t{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &t);
  return static_cast<double>(t.tv_sec) + static_cast<double>(t.tv_nsec) * 1e-9;
}

double wallSeconds() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

long minorFaults() {
  rusage u{};
  getrusage(RUSAGE_SELF, &u);
  return u.ru_minflt;
}

struct Timing {
  double cpuNs = 0, wallNs = 0;  // per vertex
  long faults = 0;
};

// How decodeTile is called: without a workspace of the caller's (plain), with one, or with one
// that also gets every decoded tile back (recycle: what TileStream does with evicted tiles).
enum class Reuse { Plain, Workspace, Recycle };

// One pass of decodeTile over every tile; returns false (and says why) if a tile does not decode.
bool decodePass(Bake& b, clearroute::TileDecodeWorkspace& workspace, Reuse reuse, Timing& t) {
  const bool plain = reuse == Reuse::Plain, recycle = reuse == Reuse::Recycle;
  const long faults0 = minorFaults();
  const double cpu0 = cpuSeconds(), wall0 = wallSeconds();
  std::size_t vertices = 0;
  for (const auto& bytes : b.tiles) {
    auto tile = plain ? clearroute::decodeTile(bytes) : clearroute::decodeTile(bytes, workspace);
    if (!tile.ok()) {
      std::fprintf(stderr, "bench_decode: a tile of %s does not decode: %s\n", b.dir.c_str(),
                   tile.errors.joinedErrors().c_str());
      return false;
    }
    vertices += tile.value->vertexCount();
    if (recycle) workspace.recycle(std::move(*tile.value));
  }
  const double n = static_cast<double>(vertices);
  t = {(cpuSeconds() - cpu0) * 1e9 / n, (wallSeconds() - wall0) * 1e9 / n, minorFaults() - faults0};
  b.vertices = vertices;
  return true;
}

std::size_t deflatedSize(std::span<const std::uint8_t> bytes) {
  uLongf size = compressBound(static_cast<uLong>(bytes.size()));
  std::vector<Bytef> out(size);
  if (compress2(out.data(), &size, bytes.data(), static_cast<uLong>(bytes.size()), 6) != Z_OK) return 0;
  return size;
}

struct Bytes {
  std::size_t tiles = 0, tilesDeflated = 0, geometry = 0, geometryDeflated = 0;
};

// The terrain primitives' compressed geometry of every tile, concatenated per tile.
Bytes measureBytes(const Bake& b) {
  Bytes out;
  for (const auto& bytes : b.tiles) {
    out.tiles += bytes.size();
    out.tilesDeflated += deflatedSize(bytes);
    const auto glb = clearroute::parseGlb(bytes);
    const json doc = json::parse(glb.value->json);
    std::vector<std::uint8_t> geometry;
    auto append = [&](std::size_t offset, std::size_t length) {
      const auto part = glb.value->bin.subspan(offset, length);
      geometry.insert(geometry.end(), part.begin(), part.end());
    };
    auto view = [&](std::size_t accessor) -> const json& {
      return doc["bufferViews"][doc["accessors"][accessor]["bufferView"].get<std::size_t>()];
    };
    for (const json& prim : doc["meshes"][0]["primitives"]) {
      if (prim.contains("extensions") && prim["extensions"].contains("KHR_draco_mesh_compression")) {
        const json& v =
            doc["bufferViews"][prim["extensions"]["KHR_draco_mesh_compression"]["bufferView"].get<std::size_t>()];
        append(v.value("byteOffset", std::size_t{0}), v["byteLength"].get<std::size_t>());
        const json& uv = view(prim["attributes"]["TEXCOORD_0"].get<std::size_t>());
        append(uv.value("byteOffset", std::size_t{0}), uv["byteLength"].get<std::size_t>());
        continue;
      }
      std::vector<std::size_t> accessors = {prim["indices"].get<std::size_t>()};
      for (const auto& [name, a] : prim["attributes"].items()) accessors.push_back(a.get<std::size_t>());
      for (const std::size_t a : accessors) {
        const json& ext = view(a)["extensions"]["EXT_meshopt_compression"];
        append(ext.value("byteOffset", std::size_t{0}), ext["byteLength"].get<std::size_t>());
      }
    }
    out.geometry += geometry.size();
    out.geometryDeflated += deflatedSize(geometry);
  }
  return out;
}

// The surface primitive's four meshopt streams of a tile, for the floor.
struct SurfaceStreams {
  struct Stream {
    std::span<const std::uint8_t> bytes;
    std::size_t count = 0, stride = 0;
    std::string filter;
  };
  Stream position, normal, texcoord, indices;
};

std::vector<SurfaceStreams> surfaceStreams(const Bake& b) {
  std::vector<SurfaceStreams> out;
  for (const auto& bytes : b.tiles) {
    const auto glb = clearroute::parseGlb(bytes);
    const json doc = json::parse(glb.value->json);
    const json& prim = doc["meshes"][0]["primitives"][0];
    auto stream = [&](std::size_t accessor) {
      const json& ext = doc["bufferViews"][doc["accessors"][accessor]["bufferView"].get<std::size_t>()]["extensions"]
                           ["EXT_meshopt_compression"];
      SurfaceStreams::Stream s;
      s.bytes = glb.value->bin.subspan(ext.value("byteOffset", std::size_t{0}), ext["byteLength"].get<std::size_t>());
      s.count = ext["count"].get<std::size_t>();
      s.stride = ext["byteStride"].get<std::size_t>();
      s.filter = ext.value("filter", std::string("NONE"));
      return s;
    };
    const json& a = prim["attributes"];
    out.push_back({stream(a["POSITION"].get<std::size_t>()), stream(a["NORMAL"].get<std::size_t>()),
                   stream(a["TEXCOORD_0"].get<std::size_t>()), stream(prim["indices"].get<std::size_t>())});
  }
  return out;
}

// meshoptimizer alone: every tile's four surface streams decoded (and filtered) into buffers
// allocated once, at the largest tile's size.
bool floorPass(const std::vector<SurfaceStreams>& tiles, Timing& t) {
  std::size_t bytes = 0;
  for (const auto& s : tiles)
    bytes = std::max({bytes, s.position.count * s.position.stride, s.normal.count * s.normal.stride,
                      s.texcoord.count * s.texcoord.stride, s.indices.count * 4});
  std::vector<std::uint32_t> position(bytes / 4 + 1), normal(bytes / 4 + 1), texcoord(bytes / 4 + 1),
      index(bytes / 4 + 1);
  const long faults0 = minorFaults();
  const double cpu0 = cpuSeconds(), wall0 = wallSeconds();
  std::size_t vertices = 0;
  int failures = 0;
  for (const auto& s : tiles) {
    auto attribute = [&](const SurfaceStreams::Stream& a, std::vector<std::uint32_t>& into) {
      failures += meshopt_decodeVertexBuffer(into.data(), a.count, a.stride, a.bytes.data(), a.bytes.size()) != 0;
      if (a.filter == "EXPONENTIAL") meshopt_decodeFilterExp(into.data(), a.count, a.stride);
      if (a.filter == "OCTAHEDRAL") meshopt_decodeFilterOct(into.data(), a.count, a.stride);
    };
    attribute(s.position, position);
    attribute(s.normal, normal);
    attribute(s.texcoord, texcoord);
    failures += meshopt_decodeIndexBuffer(index.data(), s.indices.count, 4, s.indices.bytes.data(),
                                          s.indices.bytes.size()) != 0;
    vertices += s.position.count;
  }
  const double n = static_cast<double>(vertices);
  t = {(cpuSeconds() - cpu0) * 1e9 / n, (wallSeconds() - wall0) * 1e9 / n, minorFaults() - faults0};
  if (failures > 0) std::fprintf(stderr, "bench_decode: meshopt streams failed to decode\n");
  return failures == 0;
}

const char* kReuseNames[] = {"plain", "workspace", "recycle"};

// Child process: 1 + `passes` passes over DIR ("floor", or decodeTile with the reuse named), one
// line "cpu_ns wall_ns faults" each: the first is the fresh process's, the others the warm loop's.
int child(const std::string& what, const std::string& dir, int passes) {
  Bake b = loadBake(dir);
  if (b.tiles.empty()) return 1;
  const Reuse reuse = what == "plain" ? Reuse::Plain : what == "workspace" ? Reuse::Workspace : Reuse::Recycle;
  clearroute::TileDecodeWorkspace workspace;
  std::vector<SurfaceStreams> streams;
  if (what == "floor") streams = surfaceStreams(b);
  for (int p = 0; p <= passes; ++p) {
    Timing t;
    if (what == "floor" ? !floorPass(streams, t) : !decodePass(b, workspace, reuse, t)) return 1;
    std::printf("%.3f %.3f %ld\n", t.cpuNs, t.wallNs, t.faults);
  }
  return 0;
}

// Runs a child; its first pass goes to `fresh`, the others to `warm`.
bool runChild(const std::string& self, const std::string& what, const std::string& dir, int passes,
              std::vector<Timing>& fresh, std::vector<Timing>& warm) {
  const std::string command = "'" + self + "' --child " + what + " '" + dir + "' " + std::to_string(passes);
  FILE* p = popen(command.c_str(), "r");
  if (p == nullptr) return false;
  Timing t;
  int lines = 0;
  while (std::fscanf(p, "%lf %lf %ld", &t.cpuNs, &t.wallNs, &t.faults) == 3) (lines++ == 0 ? fresh : warm).push_back(t);
  return pclose(p) == 0 && lines == passes + 1;
}

struct Summary {
  std::vector<Timing> runs;
  [[nodiscard]] std::string text() const {
    if (runs.empty()) return "-";
    std::vector<double> cpu, wall, faults;
    for (const auto& r : runs) {
      cpu.push_back(r.cpuNs);
      wall.push_back(r.wallNs);
      faults.push_back(static_cast<double>(r.faults));
    }
    auto median = [](std::vector<double> v) {
      std::sort(v.begin(), v.end());
      const std::size_t m = v.size() / 2;
      return v.size() % 2 == 1 ? v[m] : (v[m - 1] + v[m]) / 2;
    };
    char s[160];
    std::snprintf(s, sizeof s, "%6.1f %6.1f  (wall %6.1f %6.1f, faults %7.0f)",
                  *std::min_element(cpu.begin(), cpu.end()), median(cpu), *std::min_element(wall.begin(), wall.end()),
                  median(wall), median(faults));
    return s;
  }
};

}  // namespace

int main(int argc, char** argv) {
  std::vector<std::string> dirs;
  int runs = 5, passes = 4;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--child" && i + 3 < argc) return child(argv[i + 1], argv[i + 2], std::atoi(argv[i + 3]));
    if (a == "--runs" && i + 1 < argc)
      runs = std::max(1, std::atoi(argv[++i]));
    else if (a == "--passes" && i + 1 < argc)
      passes = std::max(1, std::atoi(argv[++i]));
    else
      dirs.push_back(a);
  }
  if (dirs.empty()) dirs = {CLEARROUTE_TEST_SCRATCH "/andorra", CLEARROUTE_TEST_SCRATCH "/andorra_meshopt"};
  std::vector<Bake> bakes;
  for (const auto& d : dirs) {
    Bake b = loadBake(d);
    if (b.tiles.empty()) {
      std::printf("bench_decode: skipped %s: no tiles there (bake Andorra there, or pass a bake directory)\n",
                  d.c_str());
      continue;
    }
    bakes.push_back(std::move(b));
  }
  if (bakes.empty()) return 0;
  const std::string self = fs::canonical("/proc/self/exe").string();

  // Per bake and way of calling, `runs` child processes (alternating between the bakes and the
  // ways, so that machine noise falls on all of them), each a fresh pass and `passes` warm ones.
  constexpr int kWays = 4;  // Reuse::Plain, Workspace, Recycle, then the floor
  std::vector<std::array<Summary, kWays>> fresh(bakes.size()), warm(bakes.size());
  for (int r = 0; r < runs; ++r) {
    for (std::size_t k = 0; k < bakes.size(); ++k) {
      for (int way = 0; way < kWays; ++way) {
        if (way == 3 && bakes[k].codec != "meshopt") continue;
        const auto w = static_cast<std::size_t>(way);
        if (!runChild(self, way == 3 ? "floor" : kReuseNames[way], bakes[k].dir, passes, fresh[k][w].runs,
                      warm[k][w].runs)) {
          std::fprintf(stderr, "bench_decode: the child process failed on %s\n", bakes[k].dir.c_str());
          return 1;
        }
      }
    }
  }
  for (auto& b : bakes) {  // the vertex count, for the report
    clearroute::TileDecodeWorkspace workspace;
    Timing t;
    if (!decodePass(b, workspace, Reuse::Recycle, t)) return 1;
  }

  std::printf("bench_decode: bytes of the level-0 tiles (deflate: zlib level 6)\n");
  std::printf("  %-8s %12s %12s %14s %14s\n", "codec", "tiles", "deflated", "geometry", "deflated");
  for (const Bake& b : bakes) {
    const Bytes m = measureBytes(b);
    std::printf("  %-8s %12zu %12zu %14zu %14zu\n", b.codec.c_str(), m.tiles, m.tilesDeflated, m.geometry,
                m.geometryDeflated);
  }
  std::printf(
      "bench_decode: ns per decoded vertex, CPU time: best median (wall best median, median minor page faults)\n");
  const char* rows[kWays] = {"decodeTile(bytes)                    ", "decodeTile(bytes, workspace)         ",
                             "decodeTile(bytes, workspace) + recycle", "meshoptimizer alone (floor)          "};
  for (std::size_t k = 0; k < bakes.size(); ++k) {
    const Bake& b = bakes[k];
    std::printf("%s: %s, %zu tiles, %zu vertices, %.1f MB\n", b.codec.c_str(), b.dir.c_str(), b.tiles.size(),
                b.vertices, static_cast<double>(b.bytes) / 1e6);
    for (int way = 0; way < kWays; ++way) {
      if (way == 3 && b.codec != "meshopt") continue;
      const auto w = static_cast<std::size_t>(way);
      std::printf("  %s  fresh process (%d runs):    %s\n", rows[way], runs, fresh[k][w].text().c_str());
      std::printf("  %s  warm loop (%d x %d passes): %s\n", rows[way], runs, passes, warm[k][w].text().c_str());
    }
  }
  return 0;
}
