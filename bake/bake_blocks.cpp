// Stage "bake_blocks" (bake_blocks.h): level-0 tiles (sample_dem, fill_voids, build_mesh,
// paint_texture, extract_terrain_landmarks, encode_tile, write_file) and coarse tiles
// (build_pyramid, simplify_mesh), block by block.
#include "bake_blocks.h"

#include "bake_error.h"
#include "build_mesh.h"
#include "checksum.h"
#include "encode_tile.h"
#include "fill_voids.h"
#include "fingerprint_tile.h"
#include "paint_texture.h"
#include "sample_dem.h"
#include "write_file.h"

#include <clearroute/sha256.h>
#include <clearroute/tile.h>
#include <clearroute/tile_cache.h>

#include <tbb/parallel_for.h>

#include <algorithm>
#include <cmath>
#include <numeric>
#include <set>
#include <thread>
#include <tuple>

namespace clearroute::bake {

// What one worker thread keeps between tiles: its DEM reader, its PROJ transformation and the
// storage of its window and landmarks (fresh buffers cost page faults, docs/design/bake-throughput.md).
struct BakeWorker {
  DemSampler sampler;
  GridProjection projection;
  VertexWindow window;
  TerrainLandmarkWorkspace landmarks;
  BakeWorker(const DemSource& dem, const GridPlan& plan) : sampler(dem, plan), projection(plan) {}
};

namespace {

// The margin a level-0 tile reads around itself, in vertices: one ring for the normals, the
// landmark margin for the silhouettes, and the void search on top (a filled height is final once
// all its search rays fit in the window).
int lookMargin(const BakeSettings& settings, const GridPlan& plan) {
  const bool silhouettes = settings.silhouettes.directionCount > 0;
  return silhouettes ? std::max(1, terrainLandmarkMarginCells(settings.silhouettes, plan.spacingM)) : 1;
}
int readMargin(const BakeSettings& settings, const GridPlan& plan) {
  return settings.voidSearchCells + lookMargin(settings, plan);
}

// Terrain silhouette landmarks owned by `tile`, from the filled heights around it, computed in the
// tile's ENU frame and stored on its lattice.
std::vector<TerrainLandmarkPoint> findTerrainLandmarks(const VertexWindow& window, const EcefGrid& ecef,
                                                       const OwnedRange& own, const GridPlan& plan,
                                                       const SilhouetteOptions& options, const TileLattice& lattice,
                                                       TerrainLandmarkWorkspace& workspace) {
  const VertexRange& r = ecef.range;
  std::vector<double>& heights = workspace.heightM;
  std::vector<double>& xyz = workspace.enu;
  heights.clear();
  xyz.clear();
  for (int j = r.j0; j <= r.j1; ++j)
    for (int i = r.i0; i <= r.i1; ++i) {
      heights.push_back(window.heightM[window.index(i, j)]);
      const Enu p = lattice.enu.fromEcef(ecef.at(i, j));
      xyz.insert(xyz.end(), {p.e, p.n, p.u});
    }
  TerrainWindow w;
  w.width = r.width();
  w.height = r.height();
  w.i0 = r.i0;
  w.j0 = r.j0;
  w.spacingM = plan.spacingM;
  w.heightM = heights;
  w.enu = xyz;
  std::vector<TerrainLandmarkPoint> out;
  for (const TerrainLandmark& l : extractTerrainLandmarks(w, own.i0, own.j0, own.i1, own.j1, options, workspace))
    out.push_back({l.id, latticeOffset(lattice, lattice.enu.toEcef({l.enu[0], l.enu[1], l.enu[2]})), l.viewMask});
  return out;
}

// What a tile job leaves: its record, whether the file was kept from an earlier bake, and its
// share of its parent's grid (empty at the top level).
struct TileResult {
  TileRecord record;
  bool kept = false;
  bool empty = false;  // a coarse tile holding one row or column of its level's vertices: no cell, no tile
  std::optional<LevelGrid> patch;
};

// The tile's encoding settings: its codec's, and the skirt of its level (BakeSettings::skirtCells).
TileEncoding tileEncoding(const BakeSettings& settings, const GridPlan& plan, int level) {
  TileEncoding encoding;
  encoding.codec = settings.codec;
  encoding.normalBits = settings.normalBits;
  encoding.texcoordBits = settings.texcoordBits;
  encoding.connectivity = settings.dracoConnectivity;
  encoding.normalPrediction = settings.dracoNormalPrediction;
  encoding.skirtDepthM = settings.skirtCells * std::ldexp(plan.spacingM, level);
  return encoding;
}

// What the runtime's cache will count for the tile once decoded (tileByteSize, tile_cache.h).
std::uint64_t decodedBytes(const EncodedTile& encoded, const std::vector<std::uint8_t>& png, const std::string& bakeId,
                           int level, const TileOverlay* overlay) {
  TileSizeCounts size;
  size.vertices = encoded.vertices;
  size.indices = encoded.triangles * 3;
  if (level > 0) {  // the runtime reads coarse tiles' skirts only (tile.h)
    size.skirtVertices = encoded.skirtVertices;
    size.skirtTriangles = encoded.skirtTriangles;
  }
  size.textureBytes = png.size();
  size.bakeIdBytes = bakeId.size();
  if (overlay) {
    size.terrainLandmarks = overlay->terrainLandmarks.size();
    size.roadLandmarks = overlay->roadLandmarks.size();
    size.landmarkLinks = overlay->landmarkLinks.size();
    size.roadPieces = overlay->roads.size();
    for (const TileRoad& r : overlay->roads) size.roadPoints += r.points.size();
  }
  return tileByteSize(size);
}

// Records the tile (size and SHA-256) in the journal, then puts its file in place: every tile a
// killed bake left under its name has its record (a record without its file is a tile to bake
// again).
void writeTile(const std::filesystem::path& path, const std::vector<std::uint8_t>& glb, TileRecord& record,
               KeptTiles& journal) {
  record.bytes = glb.size();
  record.sha256 = sha256Hex(glb);
  journal.record(record);
  writeFileAtomically(path, glb);
}

TileResult bakeTile(BakeWorker& worker, const GridPlan& plan, const BakeSettings& settings, TileAddress address,
                    const std::string& settingsId, const std::filesystem::path& path, TileOverlay overlay, int topLevel,
                    KeptTiles& journal) {
  const std::string name = tileName(address);
  const VertexRange tile = tileVertices(plan, address);
  const VertexRange around = grownRange(plan, tile, 1);
  const OwnedRange own = ownedRange(plan, address);
  const TileLattice lattice = tileLattice(plan, address, worker.projection);
  const bool silhouettes = settings.silhouettes.directionCount > 0;
  const int look = lookMargin(settings, plan);
  // WGS84 positions are needed where ECEF points are made: the tile and its look margin.
  VertexWindow& window = worker.window;
  worker.sampler.sample(grownRange(plan, tile, settings.voidSearchCells + look), grownRange(plan, tile, look), window);
  fillVoids(window.heightM, window.state, window.range.width(), window.range.height(), settings.voidSearchCells);

  TileResult result;
  TileRecord& record = result.record;
  record.address = address;
  record.partial = isPartial(plan, address, readMargin(settings, plan));
  for (int j = around.j0; j <= around.j1; ++j)
    for (int i = around.i0; i <= around.i1; ++i) {
      const std::uint8_t s = window.state[window.index(i, j)];
      if (s == kVoidCell) {
        throw BakeError(ExitCode::BadData, "fill_voids",
                        settings.demPaths.size() == 1 ? settings.demPaths[0].string() : "the DEM mosaic",
                        "a DEM void near grid vertex (" + std::to_string(i) + ", " + std::to_string(j) +
                            ") is larger than --void-search " + std::to_string(settings.voidSearchCells) +
                            " cells in every direction",
                        name);
      }
      if (s == kFilledCell && own.contains(i, j)) ++record.filledVertices;
    }

  // What the tile reads (fingerprint_tile.h): its terrain for the pyramid, and with its roads for
  // the tile itself.
  const std::string terrainId = terrainFingerprint(settingsId, address, record.partial, window);
  record.fingerprint = levelZeroFingerprint(terrainId, overlay);
  const EcefGrid ecef = toEcefGrid(window, grownRange(plan, tile, look));
  const TileGeometry geometry = buildMesh(window, ecef, tile, plan, lattice);
  const auto rgb = paintTexture(geometry.heightM, geometry.normalEnu, tile.width(), tile.height());
  if (address.level < topLevel) {
    const TileAddress parent = ancestor(address, 1);
    LevelGrid grid = levelZeroGrid(geometry, rgb, lattice, address, record.partial, topLevel);
    grid.fingerprint = terrainId;
    result.patch = makePatch(grid, parent, tileLattice(plan, parent, worker.projection));
  }
  // An earlier bake's intact tile that read the same is kept (keep_tiles.h); its share of the
  // parent was made above all the same: the pyramid needs it.
  if (auto kept = journal.keep(address, record.fingerprint)) {
    result.record = *kept;
    result.record.partial = record.partial;
    result.kept = true;
    return result;
  }
  if (silhouettes)
    overlay.terrainLandmarks =
        findTerrainLandmarks(window, ecef, own, plan, settings.silhouettes, lattice, worker.landmarks);
  record.terrainLandmarks = static_cast<std::int64_t>(overlay.terrainLandmarks.size());
  const auto png = encodePng(rgb, tile.width(), tile.height());
  TileMetadata meta{address, record.fingerprint, record.filledVertices, 0.0, record.partial};
  const EncodedTile encoded = encodeTile(geometry, png, lattice, tileEncoding(settings, plan, 0), meta, overlay);
  record.origin = lattice.origin;
  record.bounds = encoded.bounds;
  record.triangles = static_cast<std::int64_t>(encoded.triangles);
  record.decodedBytes = decodedBytes(encoded, png, record.fingerprint, address.level, &overlay);
  writeTile(path, encoded.glb, record, journal);
  return result;
}

// A tile of level 1 and up, from its children's shares (build_pyramid.h).
TileResult bakeCoarseTile(BakeWorker& worker, const GridPlan& plan, const BakeSettings& settings, TileAddress address,
                          const std::string& settingsId, const std::filesystem::path& path,
                          std::span<const LevelGrid> patches, int topLevel, KeptTiles& journal) {
  const TileLattice lattice = tileLattice(plan, address, worker.projection);
  LevelGrid grid = assembleGrid(plan, address, lattice, patches);
  std::vector<std::string> children;
  for (const LevelGrid& p : patches) children.push_back(p.fingerprint);
  grid.fingerprint = coarseFingerprint(settingsId, address, topLevel, children);
  TileResult result;
  if (address.level < topLevel) {
    const TileAddress parent = ancestor(address, address.level + 1);
    result.patch = makePatch(grid, parent, tileLattice(plan, parent, worker.projection));
  }
  if (grid.range.width() < 2 || grid.range.height() < 2) {  // its vertices are its neighbour's border
    result.empty = true;
    return result;
  }
  if (auto kept = journal.keep(address, grid.fingerprint)) {
    result.record = *kept;
    result.kept = true;
    return result;
  }
  const double maxErrorM = settings.lodMaxErrorCells * std::ldexp(plan.spacingM, address.level);
  const CoarseTile coarse = simplifyLevel(grid, lattice.enu, settings.simplify, maxErrorM);
  if (coarse.geometry.indices.empty()) {  // no cell of its grid has data (--bbox baked none under it)
    result.empty = true;
    return result;
  }
  const auto png = encodePng(grid.rgb, grid.range.width(), grid.range.height());
  const TileMetadata meta{address, grid.fingerprint, 0, coarse.geometricErrorM, grid.partial};
  const EncodedTile encoded =
      encodeTile(coarse.geometry, png, lattice, tileEncoding(settings, plan, address.level), meta);
  TileRecord& record = result.record;
  record.address = address;
  record.origin = lattice.origin;
  record.bounds = encoded.bounds;
  record.geometricErrorM = coarse.geometricErrorM;
  record.triangles = static_cast<std::int64_t>(encoded.triangles);
  record.partial = grid.partial;
  record.fingerprint = grid.fingerprint;
  record.decodedBytes = decodedBytes(encoded, png, grid.fingerprint, address.level, nullptr);
  writeTile(path, encoded.glb, record, journal);
  return result;
}

// Moves the results' records into `out` and their shares into `up`.
void keepResults(std::vector<TileResult>& results, BakedTiles& out, LevelShares& up) {
  for (TileResult& r : results) {
    if (!r.empty) {
      out.records.push_back(r.record);
      out.kept.push_back(r.kept ? 1 : 0);
    }
    if (r.patch) up[{r.patch->address.y, r.patch->address.x}].push_back(std::move(*r.patch));
  }
}

}  // namespace

std::vector<TileBlock> blocksOf(const std::vector<TileAddress>& tiles, int blockLevel) {
  std::map<std::pair<int, int>, TileBlock> blocks;
  for (const TileAddress& a : tiles) {
    const TileAddress b = ancestor(a, blockLevel);
    TileBlock& block = blocks[{b.y, b.x}];
    block.address = b;
    block.tiles.push_back(a);
  }
  std::vector<TileBlock> out;
  for (auto& [yx, block] : blocks) out.push_back(std::move(block));
  return out;
}

int tilesAtLevels(const std::vector<TileAddress>& levelZero, int from, int to) {
  std::size_t total = 0;
  for (int level = from; level <= to; ++level) {
    std::set<std::pair<int, int>> at;
    for (const TileAddress& a : levelZero) at.insert({ancestor(a, level).y, ancestor(a, level).x});
    total += at.size();
  }
  return static_cast<int>(total);
}

int workerThreads(int requested) {
  return requested > 0 ? requested : static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
}

void makeLevelDirectories(const std::filesystem::path& tilesDir, int topLevel) {
  for (int level = 0; level <= topLevel; ++level) ensureWritableDirectory(tilesDir / std::to_string(level));
}

void sortRecords(BakedTiles& baked) {
  std::vector<std::size_t> order(baked.records.size());
  std::iota(order.begin(), order.end(), std::size_t{0});
  std::sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) {
    const TileAddress p = baked.records[a].address, q = baked.records[b].address;
    return std::tuple(p.level, p.y, p.x) < std::tuple(q.level, q.y, q.x);
  });
  std::vector<TileRecord> records;
  std::vector<char> kept;
  for (const std::size_t k : order) {
    records.push_back(std::move(baked.records[k]));
    kept.push_back(baked.kept[k]);
  }
  baked.records = std::move(records);
  baked.kept = std::move(kept);
}

TileBaker::TileBaker(const PreparedBake& bake, std::filesystem::path tilesDir, KeptTiles& journal, Progress& progress,
                     int threads)
    : bake_(bake), tilesDir_(std::move(tilesDir)), journal_(journal), progress_(progress), arena_(threads) {}

TileBaker::~TileBaker() = default;

BakeWorker& TileBaker::worker() {
  auto& w = workers_.local();
  if (!w) w = std::make_unique<BakeWorker>(bake_.dem, bake_.plan);
  return *w;
}

void TileBaker::bakeBlock(std::span<const TileAddress> tiles, int blockLevel, BakedTiles& out) {
  std::vector<TileResult> results(tiles.size());
  arena_.execute([&] {
    tbb::parallel_for(std::size_t{0}, tiles.size(), [&](std::size_t k) {
      const TileAddress a = tiles[k];
      results[k] =
          bakeTile(worker(), bake_.plan, bake_.settings, a, bake_.settingsId, tilesDir_ / (tileName(a) + ".glb"),
                   bake_.overlays[tileSlot(bake_.plan, a)], bake_.topLevel, journal_);
      progress_.tick(tileName(a) + (results[k].kept ? " kept" : ""));
    });
  });
  BakedTiles block;
  keepResults(results, out, block.shares);
  for (int level = 1; level <= blockLevel; ++level) {
    buildLevel(level, block);
    for (std::size_t k = 0; k < block.records.size(); ++k) {
      out.records.push_back(std::move(block.records[k]));
      out.kept.push_back(block.kept[k]);
    }
    block.records.clear();
    block.kept.clear();
  }
  for (auto& [yx, patches] : block.shares)
    for (LevelGrid& p : patches) out.shares[yx].push_back(std::move(p));
}

void TileBaker::bakeBlocks(std::span<const TileBlock> blocks, int blockLevel, BakedTiles& out) {
  if (blockLevel == 0) {
    std::vector<TileAddress> tiles;
    for (const TileBlock& b : blocks) tiles.insert(tiles.end(), b.tiles.begin(), b.tiles.end());
    bakeBlock(tiles, 0, out);
    return;
  }
  for (const TileBlock& b : blocks) bakeBlock(b.tiles, blockLevel, out);
}

void TileBaker::buildLevel(int level, BakedTiles& out) {
  std::vector<std::pair<TileAddress, std::vector<LevelGrid>>> jobs;
  for (auto& [yx, patches] : out.shares) {
    // Children's shares overlap on their borders, where the last one wins: in the children's
    // order (south to north, west to east), whichever process or block made them.
    std::stable_sort(patches.begin(), patches.end(), [](const LevelGrid& a, const LevelGrid& b) {
      return std::pair(a.range.j0, a.range.i0) < std::pair(b.range.j0, b.range.i0);
    });
    jobs.push_back({{yx.second, yx.first, level}, std::move(patches)});
  }
  out.shares.clear();
  std::vector<TileResult> results(jobs.size());
  arena_.execute([&] {
    tbb::parallel_for(std::size_t{0}, jobs.size(), [&](std::size_t k) {
      const TileAddress a = jobs[k].first;
      results[k] = bakeCoarseTile(worker(), bake_.plan, bake_.settings, a, bake_.settingsId,
                                  tilesDir_ / (tileName(a) + ".glb"), jobs[k].second, bake_.topLevel, journal_);
      progress_.tick(tileName(a) + (results[k].kept ? " kept" : ""));
    });
  });
  keepResults(results, out, out.shares);
}

}  // namespace clearroute::bake
