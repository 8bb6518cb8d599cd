#include "plan_grid.h"

#include "bake_error.h"

#include <GeographicLib/UTMUPS.hpp>
#include <ogr_spatialref.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <memory>
#include <optional>

namespace clearroute::bake {
namespace {

constexpr const char* kStage = "plan_grid";


TransformPtr makeTransform(const OGRSpatialReference& from, const OGRSpatialReference& to) {
  TransformPtr t(OGRCreateCoordinateTransformation(&from, &to));
  if (!t) throw BakeError(ExitCode::Internal, kStage, "", "cannot create a coordinate transformation");
  return t;
}

OGRSpatialReference wgs84() {
  OGRSpatialReference s;
  s.importFromEPSG(4326);
  s.SetAxisMappingStrategy(OAMS_TRADITIONAL_GIS_ORDER);  // x = lon, y = lat
  return s;
}

}  // namespace

int utmEpsgFor(double latDeg, double lonDeg) {
  const int zone = GeographicLib::UTMUPS::StandardZone(latDeg, lonDeg);
  const bool north = latDeg >= 0;
  if (zone == GeographicLib::UTMUPS::UPS) return north ? 32661 : 32761;
  return (north ? 32600 : 32700) + zone;
}

int quantizationBits(double extentM, double stepM) {
  int bits = 1;
  while (bits < 30 && stepM * (std::ldexp(1.0, bits) - 1.0) < extentM) ++bits;
  return bits;
}

// The --max-cells cap: a grid of more cells is a slip in --grid or --bbox, refused before
// anything walks it.
void checkGridCells(double cellsX, double cellsY, const BakeSettings& settings, const std::string& dem) {
  if (!(cellsX * cellsY > static_cast<double>(settings.maxGridCells))) return;
  char text[320];
  std::snprintf(text, sizeof text,
                "the grid would have %.4g cells (%.0f x %.0f at --grid %g m), more than --max-cells %lld; use a "
                "coarser --grid or a smaller --bbox, or raise --max-cells",
                cellsX * cellsY, cellsX, cellsY, settings.gridSpacingM, static_cast<long long>(settings.maxGridCells));
  throw BakeError(ExitCode::Usage, "plan_grid", dem, text);
}

int floorDiv(int a, int b) { return a / b - ((a % b != 0) && ((a < 0) != (b < 0))); }

std::size_t tileSlot(const GridPlan& plan, TileAddress t) {
  return static_cast<std::size_t>(t.y - plan.tileRange.y0) * static_cast<std::size_t>(plan.tileRange.width()) +
         static_cast<std::size_t>(t.x - plan.tileRange.x0);
}

VertexRange levelData(const GridPlan& plan, int level) {
  // Level-L vertex i is level-0 vertex i * 2^L: the smallest and largest multiples inside.
  const int s = 1 << level;
  return {-floorDiv(-plan.data.i0, s), -floorDiv(-plan.data.j0, s), floorDiv(plan.data.i1, s), floorDiv(plan.data.j1, s)};
}

VertexRange tileVertices(const GridPlan& plan, TileAddress tile) {
  const VertexRange d = levelData(plan, tile.level);
  const int c = plan.tileCells;
  return {std::max(tile.x * c, d.i0), std::max(tile.y * c, d.j0), std::min(tile.x * c + c, d.i1),
          std::min(tile.y * c + c, d.j1)};
}

OwnedRange ownedRange(const GridPlan& plan, TileAddress tile) {
  const VertexRange r = tileVertices(plan, tile);
  return {r.i0, r.j0, r.i1 == plan.data.i1 ? r.i1 + 1 : r.i1, r.j1 == plan.data.j1 ? r.j1 + 1 : r.j1};
}

TileAddress owningTile(const GridPlan& plan, double easting, double northing) {
  // tileRange ends with the last tile holding a cell, so a point on the data's east (north)
  // edge clamps back into the tile that is closed there (ownedRange).
  const double size = plan.tileCells * plan.spacingM;
  const auto clampTile = [](double f, int lo, int hi) {
    return static_cast<int>(std::clamp(std::floor(f), static_cast<double>(lo), static_cast<double>(hi)));
  };
  return {clampTile(easting / size, plan.tileRange.x0, plan.tileRange.x1),
          clampTile(northing / size, plan.tileRange.y0, plan.tileRange.y1)};
}

VertexRange grownRange(const GridPlan& plan, const VertexRange& range, int margin, int level) {
  const VertexRange d = levelData(plan, level);
  return {std::max(d.i0, range.i0 - margin), std::max(d.j0, range.j0 - margin), std::min(d.i1, range.i1 + margin),
          std::min(d.j1, range.j1 + margin)};
}

bool isPartial(const GridPlan& plan, TileAddress tile, int margin) {
  const int s = 1 << tile.level, c = plan.tileCells;
  const VertexRange nominal{tile.x * c * s - margin, tile.y * c * s - margin, (tile.x + 1) * c * s + margin,
                            (tile.y + 1) * c * s + margin};
  return !plan.data.contains(nominal);
}

GridProjection::GridProjection(const GridPlan& plan) : plan_(plan) {
  OGRSpatialReference target, geo;
  target.importFromWkt(plan.crsWkt.c_str());
  geo.importFromEPSG(4326);
  target.SetAxisMappingStrategy(OAMS_TRADITIONAL_GIS_ORDER);
  geo.SetAxisMappingStrategy(OAMS_TRADITIONAL_GIS_ORDER);
  toGeo_.reset(OGRCreateCoordinateTransformation(&target, &geo));
  if (!toGeo_) throw BakeError(ExitCode::Internal, kStage, "", "cannot transform the bake CRS to WGS84");
}

Geodetic GridProjection::geodetic(double easting, double northing, double heightM) const {
  double x = easting, y = northing;
  toGeo_->Transform(1, &x, &y);
  return Geodetic{y, x, heightM};
}

Ecef GridProjection::ecef(double easting, double northing, double heightM) const {
  return geodeticToEcef(geodetic(easting, northing, heightM));
}

Enu GridProjection::enu(double easting, double northing, double heightM) const {
  return plan_.frame.toEnu(geodetic(easting, northing, heightM));
}

TileLattice tileLattice(const GridPlan& plan, TileAddress tile, const GridProjection& projection) {
  TileLattice t;
  t.stepM = std::ldexp(plan.positionStepM, tile.level);
  const double size = std::ldexp(plan.tileCells * plan.spacingM, tile.level);
  const Ecef c = projection.ecef((tile.x + 0.5) * size, (tile.y + 0.5) * size, 0.0);
  const double unit = std::max(1.0, t.stepM);
  t.origin = {std::round(c.x / unit) * unit, std::round(c.y / unit) * unit, std::round(c.z / unit) * unit};
  t.enu = LocalFrame(ecefToGeodetic(t.origin));
  return t;
}

std::array<float, 3> latticeOffset(const TileLattice& lattice, const Ecef& p) {
  // p - origin is exact in double (both under 2^23 m, the origin a whole multiple of the step),
  // so floor(. / step + 0.5) is the global lattice index minus the origin's.
  const double s = lattice.stepM;
  return {static_cast<float>(std::floor((p.x - lattice.origin.x) / s + 0.5) * s),
          static_cast<float>(std::floor((p.y - lattice.origin.y) / s + 0.5) * s),
          static_cast<float>(std::floor((p.z - lattice.origin.z) / s + 0.5) * s)};
}

GridPlan planGrid(const DemSource& dem, [[maybe_unused]] const DemStats& stats, const BakeSettings& settings) {
  if (!(settings.gridSpacingM > 0)) throw BakeError(ExitCode::Usage, kStage, "", "--grid must be positive");
  if (settings.tileCells < 1) throw BakeError(ExitCode::Usage, kStage, "", "--tile-cells must be at least 1");
  int stepExponent = 0;
  if (!(settings.positionStepM > 0 && settings.positionStepM <= 0.5) ||
      std::frexp(settings.positionStepM, &stepExponent) != 0.5 || stepExponent < -19)
    throw BakeError(ExitCode::Usage, kStage, "", "--position-step must be a power of two from 2^-20 to 0.5 metres");
  // meshopt stores positions as 24-bit lattice indices (encode_meshopt.h): offsets from the tile's
  // centre (at most its half-diagonal plus the relief, bounded here by 0.75 of its side) must stay
  // below 2^23 steps, at every level alike (the step doubles with the tile's size).
  if (settings.codec == TileCodec::Meshopt &&
      0.75 * settings.tileCells * settings.gridSpacingM / settings.positionStepM > 8388607.0)
    throw BakeError(
        ExitCode::Usage, kStage, "",
        "--codec meshopt holds a tile's offsets below 2^23 lattice steps: --tile-cells x --grid is too large "
        "for --position-step (use a coarser step, smaller tiles or --codec draco)");

  OGRSpatialReference source;
  source.importFromWkt(dem.srsWkt.c_str());
  source.SetAxisMappingStrategy(OAMS_TRADITIONAL_GIS_ORDER);
  const OGRSpatialReference geo = wgs84();

  // Post-centre footprint of the DEM in its own CRS.
  const auto& gt = dem.geoTransform;
  const double sx0 = gt[0] + 0.5 * gt[1], sx1 = gt[0] + (dem.width - 0.5) * gt[1];
  const double sy0 = gt[3] + (dem.height - 0.5) * gt[5], sy1 = gt[3] + 0.5 * gt[5];
  const double west = std::min(sx0, sx1), east = std::max(sx0, sx1);
  const double south = std::min(sy0, sy1), north = std::max(sy0, sy1);

  GridPlan plan;
  OGRSpatialReference target;
  if (settings.crs.empty()) {
    double cx = 0.5 * (west + east), cy = 0.5 * (south + north);
    makeTransform(source, geo)->Transform(1, &cx, &cy);
    plan.crsName = "EPSG:" + std::to_string(utmEpsgFor(cy, cx));
  } else {
    plan.crsName = settings.crs;
  }
  if (target.SetFromUserInput(plan.crsName.c_str()) != OGRERR_NONE)
    throw BakeError(ExitCode::Usage, kStage, "", "--crs " + plan.crsName + " is not a known CRS");
  target.SetAxisMappingStrategy(OAMS_TRADITIONAL_GIS_ORDER);
  if (!target.IsProjected() || std::abs(target.GetLinearUnits() - 1.0) > 1e-12)
    throw BakeError(ExitCode::Usage, kStage, "", "--crs " + plan.crsName + " is not a projected CRS in metres");
  {
    char* wkt = nullptr;
    const char* options[] = {"FORMAT=WKT2_2019", nullptr};
    target.exportToWkt(&wkt, options);
    plan.crsWkt = wkt ? wkt : "";
    CPLFree(wkt);
  }

  // Walk each edge of the footprint into the target CRS; the inscribed rectangle is bounded by
  // the innermost point of each edge.
  const auto toTarget = makeTransform(source, target);
  constexpr int kSteps = 256;
  double xmin = -std::numeric_limits<double>::infinity(), xmax = -xmin;
  double ymin = xmin, ymax = xmax;
  for (int k = 0; k <= kSteps; ++k) {
    const double t = static_cast<double>(k) / kSteps;
    double xs[4] = {west, east, west + t * (east - west), west + t * (east - west)};
    double ys[4] = {south + t * (north - south), south + t * (north - south), south, north};
    int ok[4] = {0, 0, 0, 0};
    toTarget->Transform(4, xs, ys, nullptr, ok);
    if (!(ok[0] && ok[1] && ok[2] && ok[3]))
      throw BakeError(ExitCode::EmptyIntersection, kStage, dem.displayName,
                      "the DEM cannot be projected into " + plan.crsName);
    xmin = std::max(xmin, xs[0]);
    xmax = std::min(xmax, xs[1]);
    ymin = std::max(ymin, ys[2]);
    ymax = std::min(ymax, ys[3]);
  }
  // The bbox's projected bounding rectangle, from its densified boundary: it selects tiles only.
  std::optional<std::array<double, 4>> bboxRect;
  if (settings.bboxDeg) {
    const auto& b = *settings.bboxDeg;
    if (!(b[0] < b[2] && b[1] < b[3]))
      throw BakeError(ExitCode::Usage, kStage, "", "--bbox must be west,south,east,north with west < east, south < north");
    const auto geoToTarget = makeTransform(geo, target);
    double bx0 = std::numeric_limits<double>::infinity(), bx1 = -bx0, by0 = bx0, by1 = -bx0;
    for (int k = 0; k <= kSteps; ++k) {
      const double t = static_cast<double>(k) / kSteps;
      double xs[4] = {b[0], b[2], b[0] + t * (b[2] - b[0]), b[0] + t * (b[2] - b[0])};
      double ys[4] = {b[1] + t * (b[3] - b[1]), b[1] + t * (b[3] - b[1]), b[1], b[3]};
      geoToTarget->Transform(4, xs, ys);
      for (int m = 0; m < 4; ++m) {
        bx0 = std::min(bx0, xs[m]);
        bx1 = std::max(bx1, xs[m]);
        by0 = std::min(by0, ys[m]);
        by1 = std::max(by1, ys[m]);
      }
    }
    if (!(bx0 <= xmax && bx1 >= xmin && by0 <= ymax && by1 >= ymin))
      throw BakeError(ExitCode::EmptyIntersection, kStage, dem.displayName, "the --bbox and the DEM do not overlap");
    bboxRect = std::array<double, 4>{bx0, by0, bx1, by1};
  }

  // Grid-aligned data range: vertices at whole multiples of the spacing from the CRS origin.
  const double g = settings.gridSpacingM;
  const double fi0 = std::ceil(xmin / g), fi1 = std::floor(xmax / g), fj0 = std::ceil(ymin / g), fj1 = std::floor(ymax / g);
  constexpr double kMaxIndex = 1 << 30;  // vertex indices must fit an int, with room for margins
  // A slip in --grid fails at once, with the cap it breaks (with --bbox the tiles it selects are
  // counted below instead).
  if (!settings.bboxDeg) checkGridCells(fi1 - fi0, fj1 - fj0, settings, dem.displayName);
  if (!(std::abs(fi0) < kMaxIndex && std::abs(fi1) < kMaxIndex && std::abs(fj0) < kMaxIndex && std::abs(fj1) < kMaxIndex))
    throw BakeError(ExitCode::Usage, kStage, "", "the DEM lies too far from the origin of " + plan.crsName + " for --grid " +
                                                     std::to_string(g));
  if (!(fi1 > fi0) || !(fj1 > fj0))
    throw BakeError(ExitCode::EmptyIntersection, kStage, dem.displayName,
                    settings.bboxDeg ? "the --bbox and the DEM do not overlap" : "the DEM covers less than one grid cell");
  plan.spacingM = g;
  plan.tileCells = settings.tileCells;
  plan.data = {static_cast<int>(fi0), static_cast<int>(fj0), static_cast<int>(fi1), static_cast<int>(fj1)};
  plan.originE = plan.data.i0 * g;
  plan.originN = plan.data.j0 * g;
  plan.verticesX = plan.data.width();
  plan.verticesY = plan.data.height();
  const int c = plan.tileCells;
  plan.tileRange = {floorDiv(plan.data.i0, c), floorDiv(plan.data.j0, c), floorDiv(plan.data.i1 - 1, c),
                    floorDiv(plan.data.j1 - 1, c)};

  // The tiles to bake: every tile of the data range, or those whose square meets the bbox.
  const double size = c * g;
  TileRange wanted = plan.tileRange;
  if (bboxRect) {
    auto clampedFloor = [&](double v) { return static_cast<int>(std::clamp(std::floor(v), -kMaxIndex, kMaxIndex)); };
    wanted.x0 = std::max(wanted.x0, clampedFloor((*bboxRect)[0] / size) - 1);
    wanted.y0 = std::max(wanted.y0, clampedFloor((*bboxRect)[1] / size) - 1);
    wanted.x1 = std::min(wanted.x1, clampedFloor((*bboxRect)[2] / size) + 1);
    wanted.y1 = std::min(wanted.y1, clampedFloor((*bboxRect)[3] / size) + 1);
  }
  // The size cap comes before anything walks the grid: a typo in --grid must fail at once.
  const double cellsX = std::min<double>(fi1 - fi0, (wanted.x1 - wanted.x0 + 1.0) * c);
  const double cellsY = std::min<double>(fj1 - fj0, (wanted.y1 - wanted.y0 + 1.0) * c);
  if (cellsX > 0 && cellsY > 0) checkGridCells(cellsX, cellsY, settings, dem.displayName);
  for (int y = wanted.y0; y <= wanted.y1; ++y)
    for (int x = wanted.x0; x <= wanted.x1; ++x) {
      const bool meets = !bboxRect || (x * size <= (*bboxRect)[2] && (x + 1) * size >= (*bboxRect)[0] &&
                                       y * size <= (*bboxRect)[3] && (y + 1) * size >= (*bboxRect)[1]);
      if (meets) plan.tiles.push_back({x, y});
    }
  if (plan.tiles.empty())
    throw BakeError(ExitCode::EmptyIntersection, kStage, dem.displayName, "the --bbox and the DEM do not overlap");

  // The tileset ENU frame sits on the ellipsoid below the data range's centre.
  const auto targetToGeo = makeTransform(target, geo);
  double cx = 0.5 * (plan.data.i0 + plan.data.i1) * g, cy = 0.5 * (plan.data.j0 + plan.data.j1) * g;
  targetToGeo->Transform(1, &cx, &cy);
  plan.frame = LocalFrame(Geodetic{cy, cx, 0.0});
  plan.positionStepM = settings.positionStepM;
  return plan;
}

}  // namespace clearroute::bake
