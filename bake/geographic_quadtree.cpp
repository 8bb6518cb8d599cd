#include "geographic_quadtree.h"

#include <algorithm>
#include <cmath>

namespace clearroute::bake {

LonLatRect tileRectangle(GeoTile t) {
  const double size = std::ldexp(180.0, -t.level);  // exact: 180 times a power of two
  LonLatRect r;
  r.west = -180.0 + 180.0 * t.root + size * t.x;
  r.east = -180.0 + 180.0 * t.root + size * (t.x + 1);
  r.south = -90.0 + size * t.y;
  r.north = -90.0 + size * (t.y + 1);
  return r;
}

GeoTile tileAt(int level, double lonDeg, double latDeg) {
  const double n = std::ldexp(1.0, level);
  const int root = lonDeg < 0.0 ? 0 : 1;
  const int last = static_cast<int>(n) - 1;
  const int x = std::clamp(static_cast<int>(std::floor((lonDeg + 180.0 - 180.0 * root) / 180.0 * n)), 0, last);
  const int y = std::clamp(static_cast<int>(std::floor((latDeg + 90.0) / 180.0 * n)), 0, last);
  return {root, level, x, y};
}

GeoTile parentTile(GeoTile t) {
  return {t.root, t.level - 1, t.x >> 1, t.y >> 1};
}

GeoTile childTile(GeoTile t, int k) {
  return {t.root, t.level + 1, 2 * t.x + (k & 1), 2 * t.y + (k >> 1)};
}

bool isAncestorOrSelf(GeoTile a, GeoTile t) {
  if (a.root != t.root || a.level > t.level) return false;
  const int d = t.level - a.level;
  return (t.x >> d) == a.x && (t.y >> d) == a.y;
}

std::array<int, 2> cesiumTileXY(GeoTile t) {
  const int n = 1 << t.level;
  return {t.root * n + t.x, n - 1 - t.y};
}

std::uint64_t mortonIndex(std::uint32_t x, std::uint32_t y) {
  std::uint64_t m = 0;
  for (int b = 0; b < 32; ++b) {
    m |= static_cast<std::uint64_t>((x >> b) & 1u) << (2 * b);
    m |= static_cast<std::uint64_t>((y >> b) & 1u) << (2 * b + 1);
  }
  return m;
}

std::uint64_t quadtreeTileCount(int levels) {
  return ((std::uint64_t{1} << (2 * levels)) - 1) / 3;
}

std::uint64_t subtreeTileBit(GeoTile root, GeoTile t) {
  const int local = t.level - root.level;
  const auto x = static_cast<std::uint32_t>(t.x - (root.x << local));
  const auto y = static_cast<std::uint32_t>(t.y - (root.y << local));
  return quadtreeTileCount(local) + mortonIndex(x, y);
}

std::uint64_t childSubtreeBit(GeoTile root, GeoTile child) {
  const int local = child.level - root.level;
  return mortonIndex(static_cast<std::uint32_t>(child.x - (root.x << local)),
                     static_cast<std::uint32_t>(child.y - (root.y << local)));
}

int levelForTileHeight(double targetM) {
  constexpr double kMetresPerDegreeLatitude = 111'133.0;
  int level = 0;
  while (level < kMaxGeoLevel && std::ldexp(180.0, -level) * kMetresPerDegreeLatitude > targetM) ++level;
  return level;
}

std::string geoTileName(GeoTile t) {
  return std::to_string(t.root) + "/" + std::to_string(t.level) + "/" + std::to_string(t.x) + "/" + std::to_string(t.y);
}

}  // namespace clearroute::bake
