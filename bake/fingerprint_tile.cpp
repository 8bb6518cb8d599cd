#include "fingerprint_tile.h"

#include <clearroute/sha256.h>

#include <algorithm>
#include <cstring>
#include <type_traits>
#include <vector>

namespace clearroute::bake {
namespace {

// Fixed-size values enter the hash as their bytes (little-endian on every platform we build),
// vectors with their length first, so that no two inputs run together.
template <typename T>
void add(Sha256& h, const T& value) {
  static_assert(std::is_trivially_copyable_v<T>);
  h.update(std::span(reinterpret_cast<const std::uint8_t*>(&value), sizeof value));
}
template <typename T>
void addVector(Sha256& h, const std::vector<T>& values) {
  add(h, static_cast<std::uint64_t>(values.size()));
  if (!values.empty())
    h.update(std::span(reinterpret_cast<const std::uint8_t*>(values.data()), values.size() * sizeof(T)));
}
void addText(Sha256& h, const std::string& text) {
  add(h, static_cast<std::uint64_t>(text.size()));
  h.update(text);
}
void addAddress(Sha256& h, TileAddress a) {
  add(h, a.level);
  add(h, a.x);
  add(h, a.y);
}

}  // namespace

std::string settingsFingerprint(int formatVersion, const std::string& bakeParametersJson) {
  Sha256 h;
  addText(h, "clearroute tile settings");
  add(h, formatVersion);
  addText(h, bakeParametersJson);
  return h.hexDigest();
}

std::string terrainFingerprint(const std::string& settings, TileAddress address, bool partial,
                               const VertexWindow& window) {
  Sha256 h;
  addText(h, "clearroute level-0 terrain");
  addText(h, settings);
  addAddress(h, address);
  add(h, static_cast<std::uint8_t>(partial));
  add(h, window.range.i0);
  add(h, window.range.j0);
  add(h, window.range.i1);
  add(h, window.range.j1);
  addVector(h, window.heightM);
  addVector(h, window.state);
  return h.hexDigest();
}

std::string levelZeroFingerprint(const std::string& terrain, const TileOverlay& overlay) {
  Sha256 h;
  addText(h, "clearroute level-0 tile");
  addText(h, terrain);
  add(h, static_cast<std::uint64_t>(overlay.roadLandmarks.size()));
  for (const RoadLandmarkPoint& l : overlay.roadLandmarks) {
    add(h, l.id);
    add(h, l.position);
    add(h, l.kind);
    add(h, l.roadClass);
    add(h, l.wayId);
    add(h, l.osmNodeId);
    add(h, static_cast<std::uint8_t>(l.owned));
  }
  addVector(h, overlay.landmarkLinks);
  add(h, static_cast<std::uint64_t>(overlay.roads.size()));
  for (const TileRoad& r : overlay.roads) {
    add(h, r.wayId);
    add(h, r.roadClass);
    add(h, r.flags);
    addVector(h, r.points);
  }
  return h.hexDigest();
}

std::string coarseFingerprint(const std::string& settings, TileAddress address, int topLevel,
                              std::span<const std::string> children) {
  std::vector<std::string> sorted(children.begin(), children.end());
  std::sort(sorted.begin(), sorted.end());
  Sha256 h;
  addText(h, "clearroute coarse tile");
  addText(h, settings);
  addAddress(h, address);
  add(h, topLevel);
  add(h, static_cast<std::uint64_t>(sorted.size()));
  for (const std::string& c : sorted) addText(h, c);
  return h.hexDigest();
}

}  // namespace clearroute::bake
