// Level-of-detail selection by screen-space error (level_selection.h).
#include <clearroute/level_selection.h>

#include <clearroute/tile_index.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <queue>
#include <tuple>
#include <unordered_map>

namespace clearroute {
namespace {


// Eye to the nearest point of an axis-aligned box (centre, half-extents as TilesetTile::box).
double boxDistance(const std::array<double, 12>& b, const std::array<double, 3>& eye) {
  double d2 = 0;
  for (int a = 0; a < 3; ++a) {
    const double half = std::abs(b[3 + a * 4]);
    const double off = std::max(0.0, std::abs(eye[static_cast<std::size_t>(a)] - b[static_cast<std::size_t>(a)]) - half);
    d2 += off * off;
  }
  return std::sqrt(d2);
}

// Plan (east, north) distance from `centre` to the box's plan rectangle, metres (0 inside).
double planDistance(const TileBox& box, const Enu& centre) {
  const PlanRect r = planRectOfBox(box);
  const double de = std::max({r.e0 - centre.e, 0.0, centre.e - r.e1});
  const double dn = std::max({r.n0 - centre.n, 0.0, centre.n - r.n1});
  return std::hypot(de, dn);
}

// The output order: coarse levels first, then by row (y) and column (x).
bool before(TileAddress a, TileAddress b) { return std::tuple(-a.level, a.y, a.x) < std::tuple(-b.level, b.y, b.x); }

}  // namespace

double screenSpaceError(const CameraView& camera, double errorM, double distanceM) {
  if (!(errorM > 0)) return 0;
  if (!(distanceM > 0)) return std::numeric_limits<double>::infinity();
  const double halfFov = camera.fovyDeg * std::numbers::pi / 360.0;
  return errorM * camera.height / (2 * distanceM * std::tan(halfFov));
}

LevelSelection selectLevels(const TilesetInfo& tileset, const CameraView& camera, const LevelSelectionOptions& options) {
  std::unordered_map<std::uint64_t, const TilesetTile*> byAddress;
  for (const auto* list : {&tileset.tiles, &tileset.coarseTiles})
    for (const TilesetTile& t : *list) byAddress.emplace(tileKey(t.address), &t);

  struct Candidate {
    double pixelError;
    const TilesetTile* tile;
    bool levelZero;  // in the level-0 area: refined whatever its error and the triangle bound
  };
  // The level-0 area first, then the largest error; ties by address, so the order never depends
  // on hashing.
  const auto lower = [](const Candidate& a, const Candidate& b) {
    if (a.levelZero != b.levelZero) return b.levelZero;
    if (a.pixelError != b.pixelError) return a.pixelError < b.pixelError;
    return before(a.tile->address, b.tile->address);
  };
  std::priority_queue<Candidate, std::vector<Candidate>, decltype(lower)> open(lower);
  LevelSelection out;
  auto visit = [&](const TilesetTile& t) {
    const double plan = planDistance(t.box, options.centre);
    const bool levelZero = options.levelZeroRadiusM > 0 && plan <= options.levelZeroRadiusM;
    // In the level-0 area a coarse tile is refined even out of view: its children's boxes can
    // reach into the frustum where its own does not (a peak the coarse grid misses).
    const bool inView = boxInView(camera, t.box);
    if (!(plan <= options.maxDistanceM) || (!inView && !(levelZero && t.address.level > 0))) {
      ++out.culled;
      return;
    }
    open.push({screenSpaceError(camera, t.geometricError, boxDistance(t.box, camera.eye)), &t, levelZero});
    out.triangles += static_cast<std::size_t>(t.triangles);
  };
  // Roots: tiles whose parent is not in the tileset.
  for (const auto& [k, t] : byAddress) {
    const TileAddress a = t->address;
    if (!byAddress.count(tileKey({a.x >> 1, a.y >> 1, a.level + 1}))) visit(*t);
  }
  std::vector<const TilesetTile*> kept;
  bool areaDone = !(options.levelZeroRadiusM > 0);
  while (!open.empty()) {
    const Candidate c = open.top();
    open.pop();
    if (!areaDone && !c.levelZero) {  // the level-0 area's candidates all come first
      out.levelZeroAreaTriangles = out.triangles;
      areaDone = true;
    }
    const TileAddress a = c.tile->address;
    std::vector<const TilesetTile*> children;
    bool complete = a.level > 0;
    for (int dy = 0; dy < 2 && complete; ++dy)
      for (int dx = 0; dx < 2; ++dx) {
        const TileAddress child{2 * a.x + dx, 2 * a.y + dy, a.level - 1};
        const auto range = tileGridRange(tileset, child);
        if (range[2] <= range[0] || range[3] <= range[1]) continue;  // no cell of terrain there
        const auto it = byAddress.find(tileKey(child));
        if (it == byAddress.end()) {
          complete = false;  // refining would leave a hole
          break;
        }
        children.push_back(it->second);
      }
    std::size_t added = 0;
    for (const TilesetTile* ch : children) added += static_cast<std::size_t>(ch->triangles);
    const std::size_t after = out.triangles - static_cast<std::size_t>(c.tile->triangles) + added;
    const bool refine =
        c.levelZero || (c.pixelError > options.maxPixelError &&
                        !(after > options.maxTriangles && added > static_cast<std::size_t>(c.tile->triangles)));
    if (!refine || !complete || children.empty()) {
      kept.push_back(c.tile);
      out.largestPixelError = std::max(out.largestPixelError, c.pixelError);
      continue;
    }
    out.triangles -= static_cast<std::size_t>(c.tile->triangles);
    for (const TilesetTile* ch : children) visit(*ch);
  }
  if (!areaDone) out.levelZeroAreaTriangles = out.triangles;
  std::sort(kept.begin(), kept.end(), [](const TilesetTile* a, const TilesetTile* b) { return before(a->address, b->address); });
  for (const TilesetTile* t : kept) out.tiles.push_back(t->address);
  return out;
}

}  // namespace clearroute
