// Benchmark: simplification of the pyramid's coarse levels (build_pyramid.h, simplify_mesh.h),
// compared by measured error per byte. Prints a table; not a test (docs/design/lod.md).
//   bench_lod [DIR] [--levels 3] [--tiles N]
//   DIR: a format 3 bake (default: the Andorra fixture, $CLEARROUTE_TEST_SCRATCH/andorra).
// For every coarse tile of levels 1 to --levels whose descendants are all complete level-0 tiles,
// the tile's regular grid is rebuilt from the decoded level-0 tiles exactly as the bake builds it
// (levelZeroGrid, makePatch, assembleGrid), then simplified by each method at several stated
// errors. Per method and error: triangles, bytes of the encoded tile (Draco, as the bake writes
// it, without texture or skirt), the largest and the mean vertical distance from the level-0
// vertices under the tile (every one of them, interpolated on the simplified surface), and the
// simplification's CPU time (simplifyLevel: simplification, the vertical check, compaction). "grid/2" and "grid/4" are grid decimation: the level's grid with every
// second (fourth) point kept.
#include "build_pyramid.h"
#include "encode_tile.h"
#include "simplify_mesh.h"

#include <clearroute/tile.h>
#include <clearroute/tileset.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <map>
#include <string>
#include <vector>

using namespace clearroute;
using namespace clearroute::bake;

namespace {

std::vector<std::uint8_t> readBytes(const std::filesystem::path& p) {
  std::ifstream in(p, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

struct Level0 {
  TileMesh raw;  // decoded: ECEF offsets, row-major grid (sequential Draco keeps the bake's order)
  TileGeometry geometry;
};

// The grid of `grid`'s points kept with stride `stride` (grid decimation), as a LevelGrid.
LevelGrid decimate(const LevelGrid& g, int stride) {
  LevelGrid out = g;
  const VertexRange r = g.range;
  out.range = {0, 0, (r.width() - 1) / stride, (r.height() - 1) / stride};
  const int w = out.range.width(), h = out.range.height();
  out.positions.assign(3 * static_cast<std::size_t>(w * h), 0);
  out.normals.assign(3 * static_cast<std::size_t>(w * h), 0);
  out.valid.assign(static_cast<std::size_t>(w * h), 0);
  for (int j = 0; j < h; ++j)
    for (int i = 0; i < w; ++i) {
      const std::size_t from = g.index(r.i0 + i * stride, r.j0 + j * stride), to = static_cast<std::size_t>(j * w + i);
      out.valid[to] = g.valid[from];
      for (int k = 0; k < 3; ++k) {
        out.positions[to * 3 + static_cast<std::size_t>(k)] = g.positions[from * 3 + static_cast<std::size_t>(k)];
        out.normals[to * 3 + static_cast<std::size_t>(k)] = g.normals[from * 3 + static_cast<std::size_t>(k)];
      }
    }
  return out;
}

struct Row {
  std::string method;
  double bound = 0;
  double triangles = 0, bytes = 0, maxError = 0, meanError = 0, ms = 0;
  int tiles = 0;
};

}  // namespace

int main(int argc, char** argv) {
  std::filesystem::path dir = std::filesystem::path(CLEARROUTE_TEST_SCRATCH) / "andorra";
  int maxLevel = 3, maxTiles = 1000;
  for (int i = 1; i < argc; ++i) {
    if (std::strcmp(argv[i], "--levels") == 0 && i + 1 < argc) maxLevel = std::atoi(argv[++i]);
    else if (std::strcmp(argv[i], "--tiles") == 0 && i + 1 < argc) maxTiles = std::atoi(argv[++i]);
    else dir = argv[i];
  }
  const auto text = readBytes(dir / "tileset.json");
  const auto ts = parseTileset(std::string_view(reinterpret_cast<const char*>(text.data()), text.size()));
  if (!ts.ok() || ts.value->formatVersion < 3) {
    std::printf("bench_lod: skipped: no format 3 tileset at %s\n", dir.c_str());
    return 0;
  }
  const TilesetInfo& info = *ts.value;
  GridPlan plan;
  plan.spacingM = info.gridSpacingM;
  plan.tileCells = info.tileCells;
  plan.data = {info.gridRange[0], info.gridRange[1], info.gridRange[2], info.gridRange[3]};

  // Level 0, complete tiles only, and the lattices of every coarse tile (from their files).
  std::map<std::pair<int, int>, Level0> level0;
  for (const TilesetTile& t : info.tiles) {
    if (t.partial) continue;
    auto tile = decodeTile(readBytes(dir / t.uri));
    if (!tile.ok()) continue;
    Level0 l;
    l.raw = std::move(*tile.value);
    l.geometry.range = {l.raw.gridRange[0], l.raw.gridRange[1], l.raw.gridRange[2], l.raw.gridRange[3]};
    l.geometry.positions = l.raw.positions;
    l.geometry.normals = l.raw.normals;
    if (l.geometry.positions.size() != 3 * static_cast<std::size_t>(l.geometry.range.width() * l.geometry.range.height()))
      continue;
    level0.emplace(std::make_pair(t.address.x, t.address.y), std::move(l));
  }
  std::map<std::tuple<int, int, int>, TileLattice> lattices;
  for (const TilesetTile& t : info.coarseTiles) {
    auto tile = decodeTile(readBytes(dir / t.uri));
    if (!tile.ok()) continue;
    const TileAddress a = t.address;
    lattices[{a.level, a.x, a.y}] = {tile.value->frame.ecefOrigin, tile.value->frame.latticeStepM,
                                     LocalFrame(ecefToGeodetic(tile.value->frame.ecefOrigin))};
  }

  std::printf("bench_lod: %s, %zu complete level-0 tiles\n", dir.c_str(), level0.size());
  std::printf("%-5s %-9s %8s %6s %10s %10s %9s %9s %8s\n", "level", "method", "bound_m", "tiles", "triangles", "bytes",
              "max_err_m", "mean_err", "ms/tile");
  const std::vector<double> boundCells = {0.1, 0.25, 0.5, 1.0};
  for (int level = 1; level <= maxLevel; ++level) {
    const int span = 1 << level;
    std::map<std::string, Row> rows;
    std::vector<std::string> order;
    int done = 0;
    for (const auto& [key, lattice] : lattices) {
      if (std::get<0>(key) != level || done >= maxTiles) continue;
      const TileAddress parent{std::get<1>(key), std::get<2>(key), level};
      // Every level-0 descendant complete, or skip.
      std::vector<const Level0*> leaves;
      for (int dy = 0; dy < span; ++dy)
        for (int dx = 0; dx < span; ++dx) {
          const auto it = level0.find({parent.x * span + dx, parent.y * span + dy});
          if (it != level0.end()) leaves.push_back(&it->second);
        }
      if (static_cast<int>(leaves.size()) != span * span) continue;
      ++done;
      // The level's grid as the bake builds it, level by level.
      std::map<std::tuple<int, int, int>, std::vector<LevelGrid>> shares;
      for (const Level0* l : leaves) {
        const TileAddress a = l->raw.address;
        const TileLattice own{l->raw.frame.ecefOrigin, l->raw.frame.latticeStepM, LocalFrame(ecefToGeodetic(l->raw.frame.ecefOrigin))};
        std::vector<std::uint8_t> rgb(3 * l->geometry.positions.size() / 3, 128);
        const TileAddress up = ancestor(a, 1);
        shares[{1, up.x, up.y}].push_back(makePatch(levelZeroGrid(l->geometry, rgb, own, a, false, level), up,
                                                    lattices.at({1, up.x, up.y})));
      }
      LevelGrid grid;
      for (int l = 1; l <= level; ++l) {
        std::map<std::tuple<int, int, int>, std::vector<LevelGrid>> next;
        for (auto& [k, patches] : shares) {
          const TileAddress a{std::get<1>(k), std::get<2>(k), l};
          LevelGrid g = assembleGrid(plan, a, lattices.at({l, a.x, a.y}), patches);
          if (l == level) grid = std::move(g);
          else {
            const TileAddress up = ancestor(a, l + 1);
            next[{l + 1, up.x, up.y}].push_back(makePatch(g, up, lattices.at({l + 1, up.x, up.y})));
          }
        }
        shares = std::move(next);
      }
      // Level-0 vertices under the tile, in the tile's frame: the truth, on the level-0 grid
      // (index (j - tj0) * tw + (i - ti0)); NaN where no level-0 tile has the vertex.
      const int ti0 = parent.x * plan.tileCells * span, tj0 = parent.y * plan.tileCells * span;
      const int tw = plan.tileCells * span + 1;
      std::vector<double> truth(static_cast<std::size_t>(tw) * static_cast<std::size_t>(tw), std::nan(""));
      for (const Level0* l : leaves) {
        const auto& r = l->raw.gridRange;
        const int w = r[2] - r[0] + 1;
        for (std::size_t v = 0; v < l->raw.vertexCount(); ++v) {
          const int i = r[0] + static_cast<int>(v % static_cast<std::size_t>(w)), j = r[1] + static_cast<int>(v / static_cast<std::size_t>(w));
          const Ecef x{l->raw.frame.ecefOrigin.x + l->raw.positions[v * 3], l->raw.frame.ecefOrigin.y + l->raw.positions[v * 3 + 1],
                       l->raw.frame.ecefOrigin.z + l->raw.positions[v * 3 + 2]};
          truth[static_cast<std::size_t>(j - tj0) * static_cast<std::size_t>(tw) + static_cast<std::size_t>(i - ti0)] = lattice.enu.fromEcef(x).u;
        }
      }
      // Every truth point against the triangle of `tris` (indices of g's points, g's stride
      // `stride` level-L points) over it.
      auto measure = [&](const LevelGrid& g, const std::vector<std::uint32_t>& tris, int stride, Row& row) {
        const int w = g.range.width();
        const Ecef up = lattice.enu.rotateToEcef({0, 0, 1});
        auto upOf = [&](std::uint32_t v) {
          const float* p = &g.positions[v * 3];
          return up.x * p[0] + up.y * p[1] + up.z * p[2];
        };
        const int step = stride * span;  // level-0 vertices per g point
        const int gi0 = grid.range.i0 * span - ti0, gj0 = grid.range.j0 * span - tj0;
        double worst = 0, sum = 0;
        std::size_t n = 0;
        std::vector<char> seen(truth.size(), 0);
        for (std::size_t t = 0; t + 2 < tris.size(); t += 3) {
          long px[3], py[3];
          double pu[3];
          for (int k = 0; k < 3; ++k) {
            const std::uint32_t v = tris[t + static_cast<std::size_t>(k)];
            px[k] = gi0 + static_cast<long>(v % static_cast<std::uint32_t>(w)) * step;
            py[k] = gj0 + static_cast<long>(v / static_cast<std::uint32_t>(w)) * step;
            pu[k] = upOf(v);
          }
          const long det = (px[1] - px[0]) * (py[2] - py[0]) - (px[2] - px[0]) * (py[1] - py[0]);
          if (det == 0) continue;
          for (long y = std::min({py[0], py[1], py[2]}); y <= std::max({py[0], py[1], py[2]}); ++y)
            for (long x = std::min({px[0], px[1], px[2]}); x <= std::max({px[0], px[1], px[2]}); ++x) {
              const long wb = (x - px[0]) * (py[2] - py[0]) - (px[2] - px[0]) * (y - py[0]);
              const long wc = (px[1] - px[0]) * (y - py[0]) - (x - px[0]) * (py[1] - py[0]);
              const bool inside = det > 0 ? (wb >= 0 && wc >= 0 && wb + wc <= det) : (wb <= 0 && wc <= 0 && wb + wc >= det);
              if (!inside || x < 0 || y < 0 || x >= tw || y >= tw) continue;
              const std::size_t q = static_cast<std::size_t>(y) * static_cast<std::size_t>(tw) + static_cast<std::size_t>(x);
              if (seen[q] || std::isnan(truth[q])) continue;
              seen[q] = 1;
              const double lb = double(wb) / double(det), lc = double(wc) / double(det);
              const double e = std::abs(pu[0] + lb * (pu[1] - pu[0]) + lc * (pu[2] - pu[0]) - truth[q]);
              worst = std::max(worst, e);
              sum += e;
              ++n;
            }
        }
        row.maxError = std::max(row.maxError, worst);
        row.meanError += n ? sum / static_cast<double>(n) : 0;
      };
      auto bytesOf = [&](const CoarseTile& c) {
        TileEncoding encoding;
        const EncodedTile e = encodeTile(c.geometry, {}, lattice, encoding, {parent, "bench", 0, 0, false});
        return static_cast<double>(e.glb.size());
      };
      auto run = [&](const std::string& name, double boundM, const LevelGrid& g, SimplifyMethod method, int stride) {
        if (!rows.count(name)) order.push_back(name);
        Row& row = rows[name];
        row.method = name.substr(0, name.find('@'));
        row.bound = boundM;
        const std::clock_t t0 = std::clock();  // CPU time: the machine may be busy
        const CoarseTile c = simplifyLevel(g, lattice.enu, method, boundM);
        const double ms = 1000.0 * static_cast<double>(std::clock() - t0) / CLOCKS_PER_SEC;
        row.ms += ms;
        std::fprintf(stderr, "  level %d tile %d,%d %s: %.0f ms CPU\n", level, parent.x, parent.y, name.c_str(), ms);
        // The same simplification, in g's point indices, for the measurement.
        const std::vector<std::uint32_t> regular = gridTriangles(g);
        const std::vector<std::uint32_t> tris = simplifyGrid(gridMeshOf(g, regular, lattice.enu), method, boundM).triangles;
        measure(g, tris, stride, row);
        row.triangles += static_cast<double>(c.geometry.indices.size() / 3);
        row.bytes += bytesOf(c);
        ++row.tiles;
      };
      for (const double cells : boundCells) {
        const double boundM = cells * plan.spacingM * span;
        char name[64];
        std::snprintf(name, sizeof name, "meshopt@%g", cells);
        run(name, boundM, grid, SimplifyMethod::Meshopt, 1);
        std::snprintf(name, sizeof name, "openmesh@%g", cells);
        run(name, boundM, grid, SimplifyMethod::OpenMesh, 1);
      }
      run("grid@1", 0, grid, SimplifyMethod::Grid, 1);
      run("grid/2@2", 0, decimate(grid, 2), SimplifyMethod::Grid, 2);
      run("grid/4@4", 0, decimate(grid, 4), SimplifyMethod::Grid, 4);
    }
    for (const std::string& name : order) {
      const Row& r = rows[name];
      if (r.tiles == 0) continue;
      std::printf("%-5d %-9s %8.1f %6d %10.0f %10.0f %9.1f %9.2f %8.1f\n", level, r.method.c_str(), r.bound, r.tiles,
                  r.triangles / r.tiles, r.bytes / r.tiles, r.maxError, r.meanError / r.tiles, r.ms / r.tiles);
      std::fflush(stdout);
    }
  }
  return 0;
}
