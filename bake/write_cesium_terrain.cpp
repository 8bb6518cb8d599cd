#include "write_cesium_terrain.h"

#include "bake_error.h"
#include "encode_quantized_mesh.h"
#include "write_file.h"

#include <clearroute/geodesy.h>

#include <nlohmann/json.hpp>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <numbers>
#include <set>

namespace clearroute::bake {
namespace {

using nlohmann::json;
constexpr const char* kStage = "write_cesium_terrain";
constexpr double kWgs84A = 6378137.0, kWgs84B = 6356752.3142451793;
constexpr double kEnuFrameMaxDeg = 2.8125;  // level 6 and finer
// The horizon occlusion point of a tile too wide for EllipsoidalOccluder's construction (some
// vertex 90 degrees or more from its centre's direction: levels 0 and 1): far out along that
// direction, where it is hidden only from cameras in the earth's shadow cylinder about it, which
// see nothing within 90 degrees of the direction (a quadtree tile of level >= 1 lies within it;
// a root is that hemisphere). At 1000 radii the shadow narrows by ~12 km at the earth: a margin
// for terrain heights above the ellipsoid.
constexpr double kFarHorizonMagnitude = 1000.0;

std::array<double, 3> ecefOf(const GeoPoint& p) {
  const Ecef e = geodeticToEcef({p.latDeg, p.lonDeg, p.heightM});
  return {e.x, e.y, e.z};
}

double norm(const std::array<double, 3>& v) {
  return std::sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
}

// EllipsoidalOccluder.computeMagnitude: the scale along `direction` (unit, scaled space) at which
// the horizon plane of `scaled` passes; negative when the point faces away.
double horizonMagnitude(const std::array<double, 3>& scaled, const std::array<double, 3>& direction) {
  const double m2 = std::max(1.0, scaled[0] * scaled[0] + scaled[1] * scaled[1] + scaled[2] * scaled[2]);
  const double m = std::sqrt(m2);
  const double len = norm(scaled);
  const std::array<double, 3> d{scaled[0] / len, scaled[1] / len, scaled[2] / len};
  const double cosAlpha = d[0] * direction[0] + d[1] * direction[1] + d[2] * direction[2];
  const std::array<double, 3> c{d[1] * direction[2] - d[2] * direction[1], d[2] * direction[0] - d[0] * direction[2],
                                d[0] * direction[1] - d[1] * direction[0]};
  const double sinAlpha = norm(c);
  const double cosBeta = 1.0 / m;
  const double sinBeta = std::sqrt(m2 - 1.0) * cosBeta;
  return 1.0 / (cosAlpha * cosBeta - sinAlpha * sinBeta);
}

struct Bits {
  std::vector<std::uint8_t> bytes;
  std::uint64_t count = 0;
  explicit Bits(std::uint64_t n) : bytes((n + 7) / 8, 0) {}
  void set(std::uint64_t bit) {
    bytes[bit / 8] |= static_cast<std::uint8_t>(1u << (bit % 8));
    ++count;
  }
};

std::string tilePath(GeoTile t, const char* dir, const char* ext) {
  return std::string(dir) + "/" + std::to_string(t.root) + "/" + std::to_string(t.level) + "/" + std::to_string(t.x) +
         "/" + std::to_string(t.y) + ext;
}

json metadataSchema() {
  auto scalar = [](const char* semantic) {
    return json{{"type", "SCALAR"}, {"componentType", "FLOAT64"}, {"semantic", semantic}};
  };
  json sphere = scalar("TILE_BOUNDING_SPHERE");
  sphere["array"] = true;
  sphere["count"] = 4;
  const json horizon = {{"type", "VEC3"}, {"componentType", "FLOAT64"}, {"semantic", "TILE_HORIZON_OCCLUSION_POINT"}};
  return {{"id", "clearroute_terrain"},
          {"classes",
           {{"tile",
             {{"properties",
               {{"minimumHeight", scalar("TILE_MINIMUM_HEIGHT")},
                {"maximumHeight", scalar("TILE_MAXIMUM_HEIGHT")},
                {"boundingSphere", sphere},
                {"horizonOcclusionPoint", horizon},
                {"geometricError", scalar("TILE_GEOMETRIC_ERROR")}}}}}}}};
}

}  // namespace

TerrainTileMetadata terrainTileMetadata(const TerrainSurface& surface, double geometricErrorM) {
  TerrainTileMetadata m;
  m.geometricErrorM = geometricErrorM;
  m.minimumHeightM = 1e300;
  m.maximumHeightM = -1e300;
  std::vector<std::array<double, 3>> ecef;
  ecef.reserve(surface.points.size());
  std::array<double, 3> lo{1e300, 1e300, 1e300}, hi{-1e300, -1e300, -1e300};
  for (const GeoPoint& p : surface.points) {
    m.minimumHeightM = std::min(m.minimumHeightM, p.heightM);
    m.maximumHeightM = std::max(m.maximumHeightM, p.heightM);
    ecef.push_back(ecefOf(p));
    for (int a = 0; a < 3; ++a) lo[a] = std::min(lo[a], ecef.back()[a]), hi[a] = std::max(hi[a], ecef.back()[a]);
  }
  const std::array<double, 3> centre{0.5 * (lo[0] + hi[0]), 0.5 * (lo[1] + hi[1]), 0.5 * (lo[2] + hi[2])};
  double radius = 0;
  for (const auto& e : ecef) radius = std::max(radius, norm({e[0] - centre[0], e[1] - centre[1], e[2] - centre[2]}));
  m.boundingSphere = {centre[0], centre[1], centre[2], radius};

  // The horizon occlusion point, in the ellipsoid's scaled space, along the centre's direction.
  const std::array<double, 3> sc{centre[0] / kWgs84A, centre[1] / kWgs84A, centre[2] / kWgs84B};
  const double len = norm(sc);
  if (len < 0.1)
    throw BakeError(ExitCode::Internal, kStage, "", "a terrain tile's bounding sphere is centred on the earth's");
  const std::array<double, 3> direction{sc[0] / len, sc[1] / len, sc[2] / len};
  double magnitude = 0;
  for (const auto& e : ecef) {
    const double k = horizonMagnitude({e[0] / kWgs84A, e[1] / kWgs84A, e[2] / kWgs84B}, direction);
    if (!(k > 0) || !std::isfinite(k)) {  // some point faces away: the tile is too wide
      magnitude = kFarHorizonMagnitude;
      break;
    }
    magnitude = std::max(magnitude, k);
  }
  m.horizonOcclusionPoint = {direction[0] * magnitude, direction[1] * magnitude, direction[2] * magnitude};
  return m;
}

int subtreeLevelsFor(int availableLevels) {
  return std::max(1, (availableLevels + 1) / 2);
}

std::vector<std::uint8_t> makeSubtree(GeoTile root, int levels, const std::map<GeoTile, TerrainTileMetadata>& tiles) {
  Bits tileBits(quadtreeTileCount(levels)), childBits(std::uint64_t{1} << (2 * levels));
  std::vector<std::pair<std::uint64_t, const TerrainTileMetadata*>> rows;
  for (const auto& [t, meta] : tiles) {
    if (!isAncestorOrSelf(root, t)) continue;
    if (t.level < root.level + levels) {
      const std::uint64_t bit = subtreeTileBit(root, t);
      tileBits.set(bit);
      rows.push_back({bit, &meta});
    } else if (t.level == root.level + levels) {
      childBits.set(childSubtreeBit(root, t));
    }
  }
  std::sort(rows.begin(), rows.end(), [](const auto& a, const auto& b) { return a.first < b.first; });

  std::vector<std::uint8_t> bin;
  json views = json::array();
  auto view = [&](const void* data, std::size_t bytes) {
    bin.resize((bin.size() + 7) & ~std::size_t{7}, 0);  // every bufferView 8-byte aligned
    const std::size_t offset = bin.size();
    bin.insert(bin.end(), static_cast<const std::uint8_t*>(data), static_cast<const std::uint8_t*>(data) + bytes);
    views.push_back({{"buffer", 0}, {"byteOffset", offset}, {"byteLength", bytes}});
    return static_cast<int>(views.size()) - 1;
  };
  auto column = [&](auto get, int width) {
    std::vector<double> v;
    for (const auto& row : rows) {
      const auto values = get(*row.second);
      v.insert(v.end(), values.begin(), values.begin() + width);
    }
    return view(v.data(), v.size() * sizeof(double));
  };
  json doc;
  const int tileView = view(tileBits.bytes.data(), tileBits.bytes.size());
  doc["tileAvailability"] = {{"bitstream", tileView}, {"availableCount", tileBits.count}};
  doc["contentAvailability"] = {
      {{"bitstream", tileView}, {"availableCount", tileBits.count}}};  // every tile has content
  if (childBits.count == 0)
    doc["childSubtreeAvailability"] = {{"constant", 0}};
  else
    doc["childSubtreeAvailability"] = {{"bitstream", view(childBits.bytes.data(), childBits.bytes.size())},
                                       {"availableCount", childBits.count}};
  json properties = {
      {"minimumHeight",
       {{"values", column([](const TerrainTileMetadata& m) { return std::array{m.minimumHeightM}; }, 1)}}},
      {"maximumHeight",
       {{"values", column([](const TerrainTileMetadata& m) { return std::array{m.maximumHeightM}; }, 1)}}},
      {"boundingSphere", {{"values", column([](const TerrainTileMetadata& m) { return m.boundingSphere; }, 4)}}},
      {"horizonOcclusionPoint",
       {{"values", column([](const TerrainTileMetadata& m) { return m.horizonOcclusionPoint; }, 3)}}},
      {"geometricError",
       {{"values", column([](const TerrainTileMetadata& m) { return std::array{m.geometricErrorM}; }, 1)}}}};
  doc["propertyTables"] = {{{"class", "tile"}, {"count", rows.size()}, {"properties", properties}}};
  doc["tileMetadata"] = 0;
  bin.resize((bin.size() + 7) & ~std::size_t{7}, 0);
  doc["buffers"] = {{{"byteLength", bin.size()}}};
  doc["bufferViews"] = views;

  std::string text = doc.dump();
  text.resize((text.size() + 7) & ~std::size_t{7}, ' ');
  const std::uint32_t magic = 0x74627573, version = 1;  // "subt"
  const std::uint64_t jsonBytes = text.size(), binBytes = bin.size();
  std::vector<std::uint8_t> out(24 + text.size() + bin.size());
  std::memcpy(out.data(), &magic, 4);
  std::memcpy(out.data() + 4, &version, 4);
  std::memcpy(out.data() + 8, &jsonBytes, 8);
  std::memcpy(out.data() + 16, &binBytes, 8);
  std::memcpy(out.data() + 24, text.data(), text.size());
  if (!bin.empty()) std::memcpy(out.data() + 24 + text.size(), bin.data(), bin.size());
  return out;
}

TerrainWriteReport writeCesiumTerrain(const std::filesystem::path& outDir, const std::map<GeoTile, TerrainTile>& tiles,
                                      int availableLevels, const std::string& extrasJson) {
  TerrainWriteReport report;
  std::map<GeoTile, TerrainTileMetadata> metadata;
  double minH = 0, maxH = 0;
  for (const auto& [t, tile] : tiles) {
    const TerrainTileMetadata meta = terrainTileMetadata(tile.surface, tile.geometricErrorM);
    metadata[t] = meta;
    minH = std::min(minH, meta.minimumHeightM);
    maxH = std::max(maxH, meta.maximumHeightM);

    // Positions in the ENU frame of the rectangle's centre (on the ellipsoid), so that the
    // 16-bit steps along up are the height range's; tiles wider than kEnuFrameMaxDeg keep ECEF
    // axes and one step for all three (per-axis scales of thousands of kilometres fail the glTF
    // validator's TRS check).
    const LonLatRect r = tileRectangle(t);
    const bool useEnu = r.east - r.west <= kEnuFrameMaxDeg;
    const LocalFrame enu(Geodetic{0.5 * (r.south + r.north), 0.5 * (r.west + r.east), 0.0});
    std::vector<double> xyz;
    xyz.reserve(tile.surface.points.size() * 3);
    for (const GeoPoint& p : tile.surface.points) {
      if (useEnu) {
        const Enu e = enu.toEnu({p.latDeg, p.lonDeg, p.heightM});
        xyz.insert(xyz.end(), {e.e, e.n, e.u});
      } else {
        const auto e = ecefOf(p);
        xyz.insert(xyz.end(), e.begin(), e.end());
      }
    }
    QuantizedMeshInput input;
    input.positions = xyz;
    input.indices = tile.surface.indices;
    for (int s = 0; s < 4; ++s) input.edges[s] = tile.surface.edges[s];
    input.uniformScale = !useEnu;
    input.frameToEcef =
        useEnu ? enu.enuToEcefColumnMajor() : ColumnMajor4{1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1};
    input.extrasJson =
        json{{"clearroute",
              {{"terrain_tile", {t.root, t.level, t.x, t.y}}, {"geometric_error_m", tile.geometricErrorM}}}}
            .dump();
    const QuantizedGlb glb = encodeQuantizedMesh(input);
    const std::filesystem::path path = outDir / tilePath(t, "tiles", ".glb");
    ensureWritableDirectory(path.parent_path());
    writeFileAtomically(path, glb.glb);
    report.bytes += glb.glb.size();
    report.quantizationErrorByLevel[t.level] =
        std::max(report.quantizationErrorByLevel[t.level], glb.maxQuantizationErrorM);
    ++report.tiles;
    ++report.tilesByLevel[t.level];
    report.geometricErrorByLevel[t.level] = std::max(report.geometricErrorByLevel[t.level], tile.geometricErrorM);
  }

  // Subtrees: one at every available tile whose level is a multiple of subtreeLevels.
  const int levels = subtreeLevelsFor(availableLevels);
  for (const auto& [t, meta] : metadata) {
    if (t.level % levels != 0) continue;
    const std::vector<std::uint8_t> bytes = makeSubtree(t, levels, metadata);
    const std::filesystem::path path = outDir / tilePath(t, "subtrees", ".subtree");
    ensureWritableDirectory(path.parent_path());
    writeFileAtomically(path, bytes);
    report.bytes += bytes.size();
    ++report.subtrees;
  }

  // tileset.json: the globe, its two quadtree roots as implicit tilesets.
  const double pi = std::numbers::pi;
  double rootError = 0;
  for (const auto& [t, meta] : metadata)
    if (t.level == 0) rootError = std::max(rootError, meta.geometricErrorM);
  auto rootJson = [&](int root) {
    const std::string r = std::to_string(root);
    return json{{"boundingVolume", {{"region", {-pi + pi * root, -pi / 2, pi * root, pi / 2, minH, maxH}}}},
                {"geometricError", rootError},
                {"refine", "REPLACE"},
                {"content", {{"uri", "tiles/" + r + "/{level}/{x}/{y}.glb"}}},
                {"implicitTiling",
                 {{"subdivisionScheme", "QUADTREE"},
                  {"subtreeLevels", levels},
                  {"availableLevels", availableLevels},
                  {"subtrees", {{"uri", "subtrees/" + r + "/{level}/{x}/{y}.subtree"}}}}}};
  };
  json tileset = {{"asset", {{"version", "1.1"}, {"generator", "clearroute-bake"}}},
                  {"schema", metadataSchema()},
                  {"geometricError", 2 * rootError},
                  {"root",
                   {{"boundingVolume", {{"region", {-pi, -pi / 2, pi, pi / 2, minH, maxH}}}},
                    {"geometricError", 2 * rootError},
                    {"refine", "REPLACE"},
                    {"children", {rootJson(0), rootJson(1)}}}},
                  {"extras", {{"clearroute", json::parse(extrasJson)}}}};
  const std::string text = tileset.dump(1);
  writeFileAtomically(outDir / "tileset.json", text);
  report.bytes += text.size();
  return report;
}

}  // namespace clearroute::bake
