#include "coordinate_transform.h"
#include "plan_grid.h"

#include "bake_error.h"

#include <GeographicLib/UTMUPS.hpp>
#include <ogr_spatialref.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <memory>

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

VertexRange tileVertices(const GridPlan& plan, TileAddress tile) {
  VertexRange r;
  r.i0 = tile.x * plan.tileCells;
  r.j0 = tile.y * plan.tileCells;
  r.i1 = std::min(r.i0 + plan.tileCells, plan.verticesX - 1);
  r.j1 = std::min(r.j0 + plan.tileCells, plan.verticesY - 1);
  return r;
}

OwnedRange ownedRange(const GridPlan& plan, TileAddress tile) {
  const VertexRange r = tileVertices(plan, tile);
  return {r.i0, r.j0, r.i1 == plan.verticesX - 1 ? plan.verticesX : r.i1,
          r.j1 == plan.verticesY - 1 ? plan.verticesY : r.j1};
}

TileAddress owningTile(const GridPlan& plan, double easting, double northing) {
  const double fi = (easting - plan.originE) / plan.spacingM, fj = (northing - plan.originN) / plan.spacingM;
  return {std::clamp(static_cast<int>(std::floor(fi / plan.tileCells)), 0, plan.tilesX - 1),
          std::clamp(static_cast<int>(std::floor(fj / plan.tileCells)), 0, plan.tilesY - 1)};
}

VertexRange grownRange(const GridPlan& plan, const VertexRange& range, int margin) {
  return {std::max(0, range.i0 - margin), std::max(0, range.j0 - margin),
          std::min(plan.verticesX - 1, range.i1 + margin), std::min(plan.verticesY - 1, range.j1 + margin)};
}

GridPlan planGrid(const DemSource& dem, const DemStats& stats, const BakeSettings& settings) {
  if (!(settings.gridSpacingM > 0)) throw BakeError(ExitCode::Usage, kStage, "", "--grid must be positive");
  if (settings.tileCells < 1) throw BakeError(ExitCode::Usage, kStage, "", "--tile-cells must be at least 1");
  if (!(settings.positionStepM > 0 && settings.positionStepM <= 0.5))
    throw BakeError(ExitCode::Usage, kStage, "", "--position-step must be in (0, 0.5] metres");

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
  if (settings.bboxDeg) {
    const auto& b = *settings.bboxDeg;
    if (!(b[0] < b[2] && b[1] < b[3]))
      throw BakeError(ExitCode::Usage, kStage, "", "--bbox must be west,south,east,north with west < east, south < north");
    // The bbox's projected bounding rectangle, from its densified boundary.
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
    xmin = std::max(xmin, bx0);
    xmax = std::min(xmax, bx1);
    ymin = std::max(ymin, by0);
    ymax = std::min(ymax, by1);
  }

  const double g = settings.gridSpacingM;
  const double e0 = std::ceil(xmin / g) * g, e1 = std::floor(xmax / g) * g;
  const double n0 = std::ceil(ymin / g) * g, n1 = std::floor(ymax / g) * g;
  if (!(e1 > e0) || !(n1 > n0))
    throw BakeError(ExitCode::EmptyIntersection, kStage, dem.displayName,
                    settings.bboxDeg ? "the --bbox and the DEM do not overlap" : "the DEM covers less than one grid cell");
  // The size caps come before anything walks the grid: a typo in --grid must fail at once.
  const double cellsX = std::round((e1 - e0) / g), cellsY = std::round((n1 - n0) / g);
  if (cellsX * cellsY > static_cast<double>(settings.maxGridCells) || cellsX >= std::numeric_limits<int>::max() ||
      cellsY >= std::numeric_limits<int>::max()) {
    char text[320];
    std::snprintf(text, sizeof text,
                  "the grid would have %.4g cells (%.0f x %.0f at --grid %g m), more than --max-cells %lld; use a "
                  "coarser --grid or a smaller --bbox, or raise --max-cells",
                  cellsX * cellsY, cellsX, cellsY, g, static_cast<long long>(settings.maxGridCells));
    throw BakeError(ExitCode::Usage, kStage, dem.displayName, text);
  }
  plan.spacingM = g;
  plan.originE = e0;
  plan.originN = n0;
  plan.verticesX = static_cast<int>(std::llround((e1 - e0) / g)) + 1;
  plan.verticesY = static_cast<int>(std::llround((n1 - n0) / g)) + 1;
  plan.tileCells = settings.tileCells;
  plan.tilesX = (plan.verticesX - 2) / plan.tileCells + 1;
  plan.tilesY = (plan.verticesY - 2) / plan.tileCells + 1;

  // The ENU frame sits on the ellipsoid below the grid centre.
  const auto targetToGeo = makeTransform(target, geo);
  double cx = 0.5 * (e0 + e1), cy = 0.5 * (n0 + n1);
  targetToGeo->Transform(1, &cx, &cy);
  plan.frame = LocalFrame(Geodetic{cy, cx, 0.0});

  // Bounds of every vertex in glTF coordinates (x = e, y = u, z = -n). East and north extremes
  // lie on the grid boundary; the lowest up value is on the boundary at the lowest height (the
  // ellipsoid falls away from the origin) and the highest is at most the highest height.
  double lo[3] = {std::numeric_limits<double>::infinity(), std::numeric_limits<double>::infinity(),
                  std::numeric_limits<double>::infinity()};
  double hi[3] = {-lo[0], -lo[1], -lo[2]};
  auto include = [&](double e, double n, double h) {
    double x = e, y = n;
    targetToGeo->Transform(1, &x, &y);
    const Enu p = plan.frame.toEnu(Geodetic{y, x, h});
    const double v[3] = {p.e, p.u, -p.n};
    for (int a = 0; a < 3; ++a) {
      lo[a] = std::min(lo[a], v[a]);
      hi[a] = std::max(hi[a], v[a]);
    }
  };
  for (int i = 0; i < plan.verticesX; ++i)
    for (double n : {n0, n1}) {
      include(e0 + i * g, n, stats.minM);
      include(e0 + i * g, n, stats.maxM);
    }
  for (int j = 0; j < plan.verticesY; ++j)
    for (double e : {e0, e1}) {
      include(e, n0 + j * g, stats.minM);
      include(e, n0 + j * g, stats.maxM);
    }
  hi[1] = std::max(hi[1], stats.maxM);
  constexpr double kPadM = 16.0;  // keeps rounding at the extremes inside the range
  Quantization& q = plan.quantization;
  q.stepM = settings.positionStepM;
  double extent = 0;
  for (int a = 0; a < 3; ++a) {
    q.origin[a] = std::floor((lo[a] - kPadM) / q.stepM) * q.stepM;
    extent = std::max(extent, hi[a] + kPadM - q.origin[a]);
  }
  q.bits = quantizationBits(extent, q.stepM);
  q.rangeM = q.stepM * (std::ldexp(1.0, q.bits) - 1.0);
  if (q.rangeM < extent)
    throw BakeError(ExitCode::Usage, kStage, "", "the region is too large for 30-bit positions at --position-step");
  return plan;
}

}  // namespace clearroute::bake
