// Benchmark: tile decode time per vertex of both codecs, side by side (targets: Draco <= 150 ns,
// meshopt <= 30 ns). Prints numbers; not a test.
//
//   bench_decode [DIR ...] [--runs N] [--passes P]
//
// DIR: a bake (its level-0 tiles, tiles/0/*.glb, are read) or a folder of .glb files; default: the
// Andorra fixture bakes $CLEARROUTE_TEST_SCRATCH/andorra (Draco) and andorra_meshopt (meshopt).
// Each DIR's codec is read from its first tile. Skipped with a message when no tiles are found.
//
// For every DIR, with the tiles' bytes read into memory first and the decoded tiles dropped one by
// one (as a stream whose cache evicts them), decodeTile with one TileDecodeWorkspace:
//  * fresh process: N runs (default 5) of this program as a child process that decodes every
//    tile once, glibc's default malloc, no tuning; runs of the DIRs alternate, so machine noise
//    falls on both; minor page faults per run are shown;
//  * warm loop: P passes (default 10) over all tiles in this process, after one untimed pass.
// For meshopt DIRs also meshoptimizer's own decode of the same surface streams into buffers
// allocated once (meshopt_decodeVertexBuffer, the filters, meshopt_decodeIndexBuffer: no JSON, no
// conversion to floats, no overlay): the floor of what the reader can reach.
// Figures: CPU time of the process per decoded vertex (other jobs on the machine do not inflate
// it), best and median over the runs or passes; wall time beside it.
#include <clearroute/glb.h>
#include <clearroute/tile.h>

#include <meshoptimizer.h>
#include <nlohmann/json.hpp>
#include <sys/resource.h>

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
  if (fs::is_directory(dir / "tiles" / "0")) dir /= "tiles/0";  // format 3 and up: level 0, full detail
  else if (fs::is_directory(dir / "tiles")) dir /= "tiles";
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
  std::vector<std::uint32_t> position(bytes / 4 + 1), normal(bytes / 4 + 1), texcoord(bytes / 4 + 1), index(bytes / 4 + 1);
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
    failures += meshopt_decodeIndexBuffer(index.data(), s.indices.count, 4, s.indices.bytes.data(), s.indices.bytes.size()) != 0;
    vertices += s.position.count;
  }
  const double n = static_cast<double>(vertices);
  t = {(cpuSeconds() - cpu0) * 1e9 / n, (wallSeconds() - wall0) * 1e9 / n, minorFaults() - faults0};
  if (failures > 0) std::fprintf(stderr, "bench_decode: meshopt streams failed to decode\n");
  return failures == 0;
}

const char* kReuseNames[] = {"plain", "workspace", "recycle"};

// Child process: one pass over DIR ("floor", or decodeTile with the reuse named), printed as
// "cpu_ns wall_ns faults".
int child(const std::string& what, const std::string& dir) {
  Bake b = loadBake(dir);
  if (b.tiles.empty()) return 1;
  Timing t;
  if (what == "floor") {
    if (!floorPass(surfaceStreams(b), t)) return 1;
  } else {
    const Reuse reuse = what == "plain" ? Reuse::Plain : what == "workspace" ? Reuse::Workspace : Reuse::Recycle;
    clearroute::TileDecodeWorkspace workspace;
    if (!decodePass(b, workspace, reuse, t)) return 1;
  }
  std::printf("%.3f %.3f %ld\n", t.cpuNs, t.wallNs, t.faults);
  return 0;
}

bool runChild(const std::string& self, const std::string& what, const std::string& dir, Timing& t) {
  const std::string command = "'" + self + "' --child " + what + " '" + dir + "'";
  FILE* p = popen(command.c_str(), "r");
  if (p == nullptr) return false;
  const int got = std::fscanf(p, "%lf %lf %ld", &t.cpuNs, &t.wallNs, &t.faults);
  return pclose(p) == 0 && got == 3;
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
    std::snprintf(s, sizeof s, "%6.1f %6.1f  (wall %6.1f %6.1f, faults %7.0f)", *std::min_element(cpu.begin(), cpu.end()),
                  median(cpu), *std::min_element(wall.begin(), wall.end()), median(wall), median(faults));
    return s;
  }
};

}  // namespace

int main(int argc, char** argv) {
  std::vector<std::string> dirs;
  int runs = 5, passes = 10;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--child" && i + 2 < argc) return child(argv[i + 1], argv[i + 2]);
    if (a == "--runs" && i + 1 < argc) runs = std::max(1, std::atoi(argv[++i]));
    else if (a == "--passes" && i + 1 < argc) passes = std::max(1, std::atoi(argv[++i]));
    else dirs.push_back(a);
  }
  if (dirs.empty()) dirs = {CLEARROUTE_TEST_SCRATCH "/andorra", CLEARROUTE_TEST_SCRATCH "/andorra_meshopt"};
  std::vector<Bake> bakes;
  for (const auto& d : dirs) {
    Bake b = loadBake(d);
    if (b.tiles.empty()) {
      std::printf("bench_decode: skipped %s: no tiles there (bake Andorra there, or pass a bake directory)\n", d.c_str());
      continue;
    }
    bakes.push_back(std::move(b));
  }
  if (bakes.empty()) return 0;
  const std::string self = fs::canonical("/proc/self/exe").string();

  // Per bake and way of calling: fresh-process runs and warm passes; for meshopt the floor too.
  constexpr int kWays = 4;  // Reuse::Plain, Workspace, Recycle, then the floor
  std::vector<std::array<Summary, kWays>> fresh(bakes.size()), warm(bakes.size());
  for (int r = 0; r < runs; ++r) {
    for (std::size_t k = 0; k < bakes.size(); ++k) {
      for (int way = 0; way < kWays; ++way) {
        if (way == 3 && bakes[k].codec != "meshopt") continue;
        Timing t;
        if (!runChild(self, way == 3 ? "floor" : kReuseNames[way], bakes[k].dir, t)) {
          std::fprintf(stderr, "bench_decode: the child process failed on %s\n", bakes[k].dir.c_str());
          return 1;
        }
        fresh[k][static_cast<std::size_t>(way)].runs.push_back(t);
      }
    }
  }
  for (std::size_t k = 0; k < bakes.size(); ++k) {
    for (int way = 0; way < 3; ++way) {
      clearroute::TileDecodeWorkspace workspace;
      Timing t;
      const auto reuse = static_cast<Reuse>(way);
      if (!decodePass(bakes[k], workspace, reuse, t)) return 1;  // untimed: warms the heap and the workspace
      for (int p = 0; p < passes; ++p) {
        if (!decodePass(bakes[k], workspace, reuse, t)) return 1;
        warm[k][static_cast<std::size_t>(way)].runs.push_back(t);
      }
    }
    if (bakes[k].codec == "meshopt") {
      const auto streams = surfaceStreams(bakes[k]);
      Timing t;
      floorPass(streams, t);
      for (int p = 0; p < passes; ++p)
        if (floorPass(streams, t)) warm[k][3].runs.push_back(t);
    }
  }

  std::printf("bench_decode: ns per decoded vertex, CPU time: best median (wall best median, median minor page faults)\n");
  const char* rows[kWays] = {"decodeTile(bytes)                    ", "decodeTile(bytes, workspace)         ",
                             "decodeTile(bytes, workspace) + recycle", "meshoptimizer alone (floor)          "};
  for (std::size_t k = 0; k < bakes.size(); ++k) {
    const Bake& b = bakes[k];
    std::printf("%s: %s, %zu tiles, %zu vertices, %.1f MB\n", b.codec.c_str(), b.dir.c_str(), b.tiles.size(), b.vertices,
                static_cast<double>(b.bytes) / 1e6);
    for (int way = 0; way < kWays; ++way) {
      if (way == 3 && b.codec != "meshopt") continue;
      const auto w = static_cast<std::size_t>(way);
      std::printf("  %s  fresh process (%d runs): %s\n", rows[way], runs, fresh[k][w].text().c_str());
      std::printf("  %s  warm loop (%d passes):   %s\n", rows[way], passes, warm[k][w].text().c_str());
    }
  }
  return 0;
}
