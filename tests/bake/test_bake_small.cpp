// The whole bake on small analytic DEMs: seams (border vertices the same ECEF points and normals,
// to the bit, in both tiles), heights and georeference against the analytic surface, bakes with
// different --bbox giving byte-identical tiles, mosaics and ASCII grids as input, resume (kept
// only when a tile's hash matches its record), the output lock, the staged publication of a bake,
// unique temporary names, and an independent reader (tinygltf with Draco) of the same tiles.
#include "bake.h"
#include "bake_error.h"
#include "lock_output.h"
#include "test_support.h"
#include "write_file.h"

#include <clearroute/tile.h>
#include <clearroute/tileset.h>

#include <gdal_priv.h>
#include <gtest/gtest.h>
#include <ogr_spatialref.h>
#include <tiny_gltf.h>

#include <algorithm>
#include <cmath>
#include <map>
#include <set>
#include <string>
#include <thread>
#include <tuple>

using namespace clearroute;

namespace {

// A smooth hill on a tilted plane, in UTM 31N metres.
double surface(double e, double n) {
  const double de = e - 381500, dn = n - 4701200;
  return 900.0 + 0.05 * (e - 380000) + 600.0 * std::exp(-(de * de + dn * dn) / (2 * 600.0 * 600.0));
}

constexpr int kWidth = 120, kHeight = 100;
constexpr double kPixel = 30;
const std::array<double, 6> kTransform = {380000, kPixel, 0, 4703000, 0, -kPixel};

void writeSurface(const std::filesystem::path& path, int c0, int c1, const char* driver = "GTiff") {
  std::array<double, 6> gt = kTransform;
  gt[0] += c0 * kPixel;
  test::writeRaster(path, c1 - c0, kHeight, gt, 32631, [&](int c, int r) {
    return surface(gt[0] + kPixel * (c + 0.5), gt[3] - kPixel * (r + 0.5));
  }, {}, driver);
}

struct Baked {
  TilesetInfo tileset;
  std::map<std::pair<int, int>, TileMesh> raw;    ///< as decoded: ECEF offsets in each tile's frame
  std::map<std::pair<int, int>, TileMesh> tiles;  ///< moved into the tileset's ENU frame
};

Baked load(const std::filesystem::path& dir) {
  Baked b;
  const auto ts = parseTileset(test::readText(dir / "tileset.json"));
  EXPECT_TRUE(ts.ok()) << ts.errors.joinedErrors();
  b.tileset = *ts.value;
  for (const auto& t : b.tileset.tiles) {
    auto tile = decodeTile(test::readBytes(dir / t.uri));
    EXPECT_TRUE(tile.ok()) << t.uri << ": " << tile.errors.joinedErrors();
    b.raw.emplace(std::make_pair(t.address.x, t.address.y), *tile.value);
    toLocalFrame(*tile.value, b.tileset.frame, b.tileset.frame);
    b.tiles.emplace(std::make_pair(t.address.x, t.address.y), std::move(*tile.value));
  }
  return b;
}

bake::BakeSettings smallSettings(const std::filesystem::path& dem, const std::filesystem::path& out) {
  bake::BakeSettings s;
  s.demPaths = {dem};
  s.outDir = out;
  s.tileCells = 16;
  s.progressBar = false;
  return s;
}

std::map<std::pair<float, float>, std::array<float, 4>> byPlanPosition(const TileMesh& t) {
  std::map<std::pair<float, float>, std::array<float, 4>> m;  // (e, n) -> (u, normal)
  for (std::size_t v = 0; v < t.vertexCount(); ++v)
    m[{t.positions[v * 3], t.positions[v * 3 + 1]}] = {t.positions[v * 3 + 2], t.normals[v * 3], t.normals[v * 3 + 1],
                                                       t.normals[v * 3 + 2]};
  return m;
}

// Exact ECEF point (the tile's lattice origin plus the stored offset) -> the stored normal.
std::map<std::array<double, 3>, std::array<float, 3>> byEcefPoint(const TileMesh& t) {
  std::map<std::array<double, 3>, std::array<float, 3>> m;
  const Ecef& o = t.frame.ecefOrigin;
  for (std::size_t v = 0; v < t.vertexCount(); ++v)
    m[{o.x + t.positions[v * 3], o.y + t.positions[v * 3 + 1], o.z + t.positions[v * 3 + 2]}] = {
        t.normals[v * 3], t.normals[v * 3 + 1], t.normals[v * 3 + 2]};
  return m;
}

}  // namespace

TEST(BakeSmall, SeamsAreBitIdenticalAndHeightsMatchTheSurface) {
  const auto dir = test::scratchDir("bake_small");
  writeSurface(dir / "dem.tif", 0, kWidth);
  const bake::BakeReport report = bake::runBake(smallSettings(dir / "dem.tif", dir / "out"));
  EXPECT_EQ(report.tilesWritten, report.tilesTotal);
  const Baked b = load(dir / "out");
  ASSERT_EQ(b.tiles.size(), b.tileset.tiles.size());
  ASSERT_EQ(static_cast<int>(b.tiles.size()), report.levelZeroTiles);

  // Every vertex shared by two tiles decodes to the same ECEF point and normal, to the bit.
  int shared = 0;
  for (const auto& [key, tile] : b.raw) {
    ASSERT_EQ(tile.frame.kind, TileFrame::Kind::EcefOffset);
    const auto mine = byEcefPoint(tile);
    for (const auto& [dx, dy] : {std::pair{1, 0}, std::pair{0, 1}}) {
      const auto other = b.raw.find({key.first + dx, key.second + dy});
      if (other == b.raw.end()) continue;
      const auto theirs = byEcefPoint(other->second);
      int common = 0;
      for (const auto& [pos, normal] : mine) {
        const auto it = theirs.find(pos);
        if (it == theirs.end()) continue;
        ++common;
        EXPECT_EQ(normal, it->second) << "normal mismatch at a shared vertex";
      }
      // Neighbours share exactly one border: the column (row) their grid ranges have in common.
      const auto& r = tile.gridRange;
      const int rows = r[3] - r[1] + 1, columns = r[2] - r[0] + 1;
      EXPECT_EQ(common, dx == 1 ? rows : columns) << "tiles " << key.first << "," << key.second << " and their neighbour";
      shared += common;
    }
  }
  EXPECT_GT(shared, 0);

  // Georeference and height: each vertex maps back to a grid node of the CRS, with the surface's
  // height there (lattice step 1/128 m: within 7 mm, plus float rounding in the ENU frame).
  OGRSpatialReference geo, utm;
  geo.importFromEPSG(4326);
  utm.importFromEPSG(32631);
  geo.SetAxisMappingStrategy(OAMS_TRADITIONAL_GIS_ORDER);
  utm.SetAxisMappingStrategy(OAMS_TRADITIONAL_GIS_ORDER);
  auto* toUtm = OGRCreateCoordinateTransformation(&geo, &utm);
  for (const auto& [key, tile] : b.tiles)
    for (std::size_t v = 0; v < tile.vertexCount(); v += 37) {
      const Geodetic g = b.tileset.frame.toGeodetic({tile.positions[v * 3], tile.positions[v * 3 + 1], tile.positions[v * 3 + 2]});
      double x = g.lonDeg, y = g.latDeg;
      toUtm->Transform(1, &x, &y);
      const double nodeE = std::round(x / 50) * 50, nodeN = std::round(y / 50) * 50;
      EXPECT_LT(std::hypot(x - nodeE, y - nodeN), 0.01);
      // Reference: bilinear interpolation of the pixel-centre values around the node.
      const double fx = (nodeE - kTransform[0]) / kPixel - 0.5, fy = (kTransform[3] - nodeN) / kPixel - 0.5;
      const double c = std::floor(fx), r = std::floor(fy), tx = fx - c, ty = fy - r;
      auto post = [&](double cc, double rr) { return surface(kTransform[0] + kPixel * (cc + 0.5), kTransform[3] - kPixel * (rr + 0.5)); };
      const double reference = (post(c, r) * (1 - tx) + post(c + 1, r) * tx) * (1 - ty) +
                               (post(c, r + 1) * (1 - tx) + post(c + 1, r + 1) * tx) * ty;
      EXPECT_NEAR(g.heightM, reference, 0.01);
    }
  OGRCoordinateTransformation::DestroyCT(toUtm);

  // An independent reader: tinygltf (with its own Draco decoding) sees the same tile.
  tinygltf::TinyGLTF loader;
  // Built without stb_image: keep the image bytes undecoded, which is all this check needs.
  loader.SetImageLoader([](tinygltf::Image*, const int, std::string*, std::string*, int, int, const unsigned char*, int,
                           void*) { return true; },
                        nullptr);
  tinygltf::Model model;
  std::string err, warn;
  const auto first = b.tileset.tiles.front();
  ASSERT_TRUE(loader.LoadBinaryFromFile(&model, &err, &warn, (dir / "out" / first.uri).string())) << err << warn;
  const auto& prim = model.meshes.at(0).primitives.at(0);
  EXPECT_EQ(model.accessors.at(prim.attributes.at("POSITION")).count,
            b.tiles.at({first.address.x, first.address.y}).vertexCount());
  EXPECT_EQ(model.images.size(), 1u);
}

TEST(BakeSmall, MosaicAndAsciiGridGiveTheSameTerrain) {
  const auto dir = test::scratchDir("bake_mosaic");
  writeSurface(dir / "whole.tif", 0, kWidth);
  writeSurface(dir / "west.tif", 0, 64);
  writeSurface(dir / "east.tif", 64, kWidth);
  writeSurface(dir / "whole.asc", 0, kWidth, "AAIGrid");
  bake::runBake(smallSettings(dir / "whole.tif", dir / "out_whole"));
  auto mosaic = smallSettings(dir / "west.tif", dir / "out_mosaic");
  mosaic.demPaths.push_back(dir / "east.tif");
  bake::runBake(mosaic);
  bake::runBake(smallSettings(dir / "whole.asc", dir / "out_asc"));
  const Baked a = load(dir / "out_whole"), m = load(dir / "out_mosaic"), g = load(dir / "out_asc");
  ASSERT_EQ(a.tiles.size(), m.tiles.size());
  ASSERT_EQ(a.tiles.size(), g.tiles.size());
  for (const auto& [key, tile] : a.tiles) {
    EXPECT_EQ(byPlanPosition(tile), byPlanPosition(m.tiles.at(key))) << "mosaic differs in tile " << key.first << "," << key.second;
    // The ASCII grid stores values as text, so heights may differ by a float's last digits, and
    // so may the vertex's place on the lattice: vertices match to a centimetre.
    const TileMesh& ascii = g.tiles.at(key);
    ASSERT_EQ(ascii.vertexCount(), tile.vertexCount());
    for (std::size_t v = 0; v < tile.vertexCount(); ++v)
      for (int c = 0; c < 3; ++c) EXPECT_NEAR(ascii.positions[v * 3 + c], tile.positions[v * 3 + c], 0.02f);
  }
}

TEST(BakeSmall, BakesOfDifferentBboxesGiveByteIdenticalTiles) {
  // --bbox selects whole tiles of the grid anchored to the CRS origin; what is inside a tile does
  // not depend on it, so every tile two bakes share has the same bytes (and name).
  const auto dir = test::scratchDir("bake_bbox");
  writeSurface(dir / "dem.tif", 0, kWidth);
  bake::runBake(smallSettings(dir / "dem.tif", dir / "whole"));
  const Baked whole = load(dir / "whole");
  auto boxed = smallSettings(dir / "dem.tif", dir / "boxed");
  // Around CRS (381500, 4701000), the hill: tiles 476..477 x 5875..5876 of 800 m.
  OGRSpatialReference geo, utm;
  geo.importFromEPSG(4326);
  utm.importFromEPSG(32631);
  geo.SetAxisMappingStrategy(OAMS_TRADITIONAL_GIS_ORDER);
  utm.SetAxisMappingStrategy(OAMS_TRADITIONAL_GIS_ORDER);
  auto* toGeo = OGRCreateCoordinateTransformation(&utm, &geo);
  double xs[2] = {381300, 381700}, ys[2] = {4700500, 4701500};
  toGeo->Transform(2, xs, ys);
  OGRCoordinateTransformation::DestroyCT(toGeo);
  boxed.bboxDeg = std::array<double, 4>{xs[0], ys[0], xs[1], ys[1]};
  const bake::BakeReport report = bake::runBake(boxed);
  EXPECT_EQ(report.levelZeroTiles, 4);
  const Baked part = load(dir / "boxed");
  ASSERT_EQ(part.tileset.tiles.size(), 4u);
  EXPECT_LT(part.tileset.tiles.size(), whole.tileset.tiles.size());
  for (const auto& t : part.tileset.tiles) {
    EXPECT_TRUE(whole.tiles.count({t.address.x, t.address.y})) << t.uri;
    EXPECT_EQ(test::readBytes(dir / "boxed" / t.uri), test::readBytes(dir / "whole" / t.uri)) << t.uri;
  }
}

TEST(BakeSmall, PyramidNestsUpToOneTile) {
  // Levels of 2 x 2 parents at half resolution up to one tile on top; --levels 1 makes level 0
  // only, with the same level-0 tiles but for the bake id the setting changes.
  const auto dir = test::scratchDir("bake_pyramid_small");
  writeSurface(dir / "dem.tif", 0, kWidth);
  const bake::BakeReport report = bake::runBake(smallSettings(dir / "dem.tif", dir / "out"));
  const Baked b = load(dir / "out");
  EXPECT_EQ(report.levels, b.tileset.levels);
  ASSERT_GE(b.tileset.levels, 2);
  std::map<int, std::vector<TileAddress>> byLevel;
  for (const auto& t : b.tileset.coarseTiles) byLevel[t.address.level].push_back(t.address);
  ASSERT_EQ(byLevel[b.tileset.levels - 1].size(), 1u);
  for (const auto& t : b.tileset.coarseTiles) {
    auto tile = decodeTile(test::readBytes(dir / "out" / t.uri));
    ASSERT_TRUE(tile.ok()) << t.uri << ": " << tile.errors.joinedErrors();
    // Half the resolution: its grid range is its level's.
    EXPECT_EQ(tile.value->gridRange, tileGridRange(b.tileset, t.address)) << t.uri;
    EXPECT_GE(t.geometricError, 0.0);
    // Each level-L tile lies inside its parent's square.
    if (t.address.level + 1 < b.tileset.levels) {
      const TileAddress parent{t.address.x >> 1, t.address.y >> 1, t.address.level + 1};
      EXPECT_NE(std::find(byLevel[parent.level].begin(), byLevel[parent.level].end(), parent), byLevel[parent.level].end());
    }
  }
  auto flat = smallSettings(dir / "dem.tif", dir / "flat");
  flat.levels = 1;
  const bake::BakeReport one = bake::runBake(flat);
  EXPECT_EQ(one.levels, 1);
  const Baked f = load(dir / "flat");
  EXPECT_TRUE(f.tileset.coarseTiles.empty());
  EXPECT_EQ(f.tileset.tiles.size(), b.tileset.tiles.size());
}

namespace {

// The whole surface baked into scratchDir(name)/out; returns the settings of that bake.
bake::BakeSettings bakeWholeSurface(const std::string& name) {
  const auto dir = test::scratchDir(name);
  writeSurface(dir / "dem.tif", 0, kWidth);
  auto s = smallSettings(dir / "dem.tif", dir / "out");
  bake::runBake(s);
  return s;
}

}  // namespace

TEST(BakeSmall, ResumeKeepsCompleteTilesAndRebakesBrokenOnes) {
  auto s = bakeWholeSurface("bake_resume_small");
  const auto dir = s.outDir.parent_path();
  const auto original = test::readBytes(dir / "out" / "tileset.json");
  const Baked b = load(dir / "out");
  ASSERT_GE(b.tileset.tiles.size(), 2u);
  const auto broken = dir / "out" / b.tileset.tiles[1].uri, deleted = dir / "out" / b.tileset.tiles[0].uri;
  const auto tileBytes = test::readBytes(broken);
  // Truncate one tile and delete another: resume must remake exactly those two.
  {
    std::FILE* f = std::fopen(broken.c_str(), "wb");
    std::fwrite(tileBytes.data(), 1, tileBytes.size() / 2, f);
    std::fclose(f);
  }
  std::filesystem::remove(deleted);
  s.resume = true;
  const bake::BakeReport r = bake::runBake(s);
  EXPECT_EQ(r.tilesWritten, 2);
  EXPECT_EQ(r.tilesResumed, r.tilesTotal - 2);  // the coarse tiles too: their inputs are the same
  EXPECT_EQ(test::readBytes(dir / "out" / "tileset.json"), original);
  EXPECT_EQ(test::readBytes(broken), tileBytes);
}

// The issue: --resume kept a tile with one texture byte changed, because it still decoded.
TEST(BakeSmall, ResumeRebakesATileThatDecodesButDiffersFromItsRecord) {
  auto s = bakeWholeSurface("bake_resume_flipped");
  const auto dir = s.outDir.parent_path();
  const Baked b = load(dir / "out");
  ASSERT_GE(b.tileset.tiles.size(), 2u);
  const auto path = dir / "out" / b.tileset.tiles[1].uri;
  const auto original = test::readBytes(path);
  auto flipped = original;
  const std::string idat = "IDAT";
  const auto at = std::search(flipped.begin(), flipped.end(), idat.begin(), idat.end());
  ASSERT_NE(at, flipped.end()) << "no PNG data in the tile";
  at[12] ^= 0x01;  // one byte of the texture's compressed pixels
  ASSERT_TRUE(decodeTile(flipped).ok()) << "the changed tile must still decode, or the test proves nothing";
  bake::writeFileAtomically(path, std::span<const std::uint8_t>(flipped));
  s.resume = true;
  const bake::BakeReport r = bake::runBake(s);
  EXPECT_EQ(r.tilesWritten, 1);
  EXPECT_EQ(r.tilesResumed, r.tilesTotal - 1);
  EXPECT_EQ(test::readBytes(path), original);
}

// The issue: two bakes into one directory at once both exited 0, one's tileset over the other's tiles.
TEST(BakeSmall, ASecondBakeIntoALockedDirectoryFailsAtOnceAndChangesNothing) {
  auto s = bakeWholeSurface("bake_locked");
  const auto dir = s.outDir.parent_path();
  const auto tileset = test::readBytes(dir / "out" / "tileset.json");
  const bake::OutputLock held = bake::lockOutput(dir / "out");  // as another bake holds it
  s.silhouettes.minSpacingM = 250;                              // other settings
  try {
    bake::runBake(s);
    ADD_FAILURE() << "a bake into a locked directory succeeded";
  } catch (const bake::BakeError& e) {
    EXPECT_EQ(e.code(), bake::ExitCode::OutputUnwritable);
    EXPECT_NE(std::string(e.what()).find("another clearroute-bake (pid "), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find((dir / "out").string()), std::string::npos) << e.what();
  }
  EXPECT_EQ(test::readBytes(dir / "out" / "tileset.json"), tileset);
}

// Publishing replaces the output directory whole, so one holding anything else is refused.
TEST(BakeSmall, ABakeRefusesAnOutputDirectoryThatHoldsOtherFiles) {
  const auto dir = test::scratchDir("bake_foreign_out");
  writeSurface(dir / "dem.tif", 0, kWidth);
  std::filesystem::create_directories(dir / "out");
  bake::writeFileAtomically(dir / "out" / "notes.txt", std::string_view("mine"));
  try {
    bake::runBake(smallSettings(dir / "dem.tif", dir / "out"));
    ADD_FAILURE() << "a bake replaced a directory holding notes.txt";
  } catch (const bake::BakeError& e) {
    EXPECT_EQ(e.code(), bake::ExitCode::OutputUnwritable);
    EXPECT_NE(std::string(e.what()).find("'notes.txt'"), std::string::npos) << e.what();
  }
  EXPECT_TRUE(std::filesystem::exists(dir / "out" / "notes.txt"));
}

// The issue: two bakes collided on a shared temporary name. Writers of one path from several
// threads each use their own temporary file: every write succeeds and the file is always whole.
TEST(BakeSmall, WritersOfOnePathNeverShareATemporaryFile) {
  const auto dir = test::scratchDir("write_file_unique_temp");
  const auto path = dir / "same.bin";
  std::vector<std::thread> writers;
  std::vector<int> failures(4, 0);
  for (int t = 0; t < 4; ++t)
    writers.emplace_back([&, t] {
      const std::vector<std::uint8_t> bytes(static_cast<std::size_t>(1000 + t * 4096), static_cast<std::uint8_t>(t));
      for (int k = 0; k < 100; ++k) try {
          bake::writeFileAtomically(path, std::span<const std::uint8_t>(bytes));
        } catch (const bake::BakeError&) {
          ++failures[static_cast<std::size_t>(t)];
        }
    });
  for (auto& w : writers) w.join();
  EXPECT_EQ(failures, std::vector<int>(4, 0));
  const auto final = test::readBytes(path);
  ASSERT_FALSE(final.empty());
  EXPECT_EQ(final.size(), static_cast<std::size_t>(1000 + final[0] * 4096));
  EXPECT_NE(bake::temporaryPath(path), bake::temporaryPath(path));
  for (const auto& entry : std::filesystem::directory_iterator(dir))
    EXPECT_FALSE(entry.path().string().ends_with(".partial")) << entry.path();
}
