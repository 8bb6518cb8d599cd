// The whole bake on small analytic DEMs: seams (bit-identical border vertices and normals after
// Draco quantisation), heights and georeference against the analytic surface, mosaics and ASCII
// grids as input, resume (kept only when a tile's hash matches its record), the output lock, the
// staged publication of a bake, unique temporary names, and an independent reader (tinygltf with
// Draco) of the same tiles.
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
  std::map<std::pair<int, int>, TileMesh> tiles;
};

Baked load(const std::filesystem::path& dir) {
  Baked b;
  const auto ts = parseTileset(test::readText(dir / "tileset.json"));
  EXPECT_TRUE(ts.ok()) << ts.errors.joinedErrors();
  b.tileset = *ts.value;
  for (const auto& t : b.tileset.tiles) {
    auto tile = decodeTile(test::readBytes(dir / t.uri));
    EXPECT_TRUE(tile.ok()) << t.uri << ": " << tile.errors.joinedErrors();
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

}  // namespace

TEST(BakeSmall, SeamsAreBitIdenticalAndHeightsMatchTheSurface) {
  const auto dir = test::scratchDir("bake_small");
  writeSurface(dir / "dem.tif", 0, kWidth);
  const bake::BakeReport report = bake::runBake(smallSettings(dir / "dem.tif", dir / "out"));
  EXPECT_EQ(report.tilesWritten, report.tilesTotal);
  const Baked b = load(dir / "out");
  ASSERT_EQ(b.tiles.size(), static_cast<std::size_t>(b.tileset.tileCount[0] * b.tileset.tileCount[1]));

  // Every vertex shared by two tiles decodes to the same floats, normal included.
  int shared = 0;
  for (const auto& [key, tile] : b.tiles) {
    const auto mine = byPlanPosition(tile);
    for (const auto& [dx, dy] : {std::pair{1, 0}, std::pair{0, 1}}) {
      const auto other = b.tiles.find({key.first + dx, key.second + dy});
      if (other == b.tiles.end()) continue;
      const auto theirs = byPlanPosition(other->second);
      // The border's length in vertices follows from the grid (the last tiles are clipped).
      const int cells = b.tileset.tileCells;
      const int rows = std::min(cells, b.tileset.gridVertices[1] - 1 - key.second * cells) + 1;
      const int columns = std::min(cells, b.tileset.gridVertices[0] - 1 - key.first * cells) + 1;
      int common = 0;
      for (const auto& [pos, value] : mine) {
        const auto it = theirs.find(pos);
        if (it == theirs.end()) continue;
        ++common;
        EXPECT_EQ(value, it->second) << "seam mismatch at e=" << pos.first << " n=" << pos.second;
      }
      // Neighbours share exactly one border: a column of `rows` vertices or a row of `columns`.
      EXPECT_EQ(common, dx == 1 ? rows : columns)
          << "tiles " << key.first << "," << key.second << " and their neighbour";
      shared += common;
    }
  }
  EXPECT_GT(shared, 0);

  // Georeference and height: each vertex maps back to a grid node of the CRS, with the surface's
  // height there (quantisation step 0.25 m: error at most 0.125 m, plus float rounding).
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
      EXPECT_LT(std::hypot(x - nodeE, y - nodeN), 0.2);
      // Reference: bilinear interpolation of the pixel-centre values around the node.
      const double fx = (nodeE - kTransform[0]) / kPixel - 0.5, fy = (kTransform[3] - nodeN) / kPixel - 0.5;
      const double c = std::floor(fx), r = std::floor(fy), tx = fx - c, ty = fy - r;
      auto post = [&](double cc, double rr) { return surface(kTransform[0] + kPixel * (cc + 0.5), kTransform[3] - kPixel * (rr + 0.5)); };
      const double reference = (post(c, r) * (1 - tx) + post(c + 1, r) * tx) * (1 - ty) +
                               (post(c, r + 1) * (1 - tx) + post(c + 1, r + 1) * tx) * ty;
      EXPECT_NEAR(g.heightM, reference, 0.13);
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
    // The ASCII grid stores values as text, so heights may differ by a float's last digits.
    const auto fromAscii = byPlanPosition(g.tiles.at(key));
    for (const auto& [pos, value] : byPlanPosition(tile)) {
      ASSERT_TRUE(fromAscii.count(pos));
      EXPECT_NEAR(fromAscii.at(pos)[0], value[0], 0.26f);
    }
  }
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
  const auto tileBytes = test::readBytes(dir / "out" / "tiles" / "1_1.glb");
  // Truncate one tile and delete another: resume must remake exactly those two.
  {
    std::FILE* f = std::fopen((dir / "out" / "tiles" / "1_1.glb").c_str(), "wb");
    std::fwrite(tileBytes.data(), 1, tileBytes.size() / 2, f);
    std::fclose(f);
  }
  std::filesystem::remove(dir / "out" / "tiles" / "0_0.glb");
  s.resume = true;
  const bake::BakeReport r = bake::runBake(s);
  EXPECT_EQ(r.tilesWritten, 2);
  EXPECT_EQ(r.tilesResumed, r.tilesTotal - 2);
  EXPECT_EQ(test::readBytes(dir / "out" / "tileset.json"), original);
  EXPECT_EQ(test::readBytes(dir / "out" / "tiles" / "1_1.glb"), tileBytes);
}

// The issue: --resume kept a tile with one texture byte changed, because it still decoded.
TEST(BakeSmall, ResumeRebakesATileThatDecodesButDiffersFromItsRecord) {
  auto s = bakeWholeSurface("bake_resume_flipped");
  const auto dir = s.outDir.parent_path();
  const auto path = dir / "out" / "tiles" / "1_1.glb";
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
