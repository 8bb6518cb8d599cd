// clearroute-panorama, top to bottom: region, features, camera, feature map, solve, measure,
// render, write. See panorama_tool.h.
#include "panorama_tool.h"

#include "bake_error.h"
#include "coordinate_transform.h"
#include "open_dem.h"
#include "paint_texture.h"
#include "read_roads.h"

#include <clearroute/fetch.h>
#include <clearroute/glb_write.h>
#include <clearroute/render.h>
#include <clearroute/route.h>
#include <clearroute/routing_graph.h>

#include <gdal.h>
#include <nlohmann/json.hpp>
#include <ogr_spatialref.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <fstream>
#include <map>
#include <numbers>

namespace clearroute::panorama {
namespace {

using nlohmann::json;
using Clock = std::chrono::steady_clock;
using cli::ExitCode;

// Feature samples along every polyline, this many per grid cell of length.
constexpr double kSamplesPerCell = 4;

std::string latLonText(double lat, double lon) {
  char text[64];
  std::snprintf(text, sizeof text, "%.6f,%.6f", lat, lon);
  return text;
}

double roadWeight(RoadClass c, const FeatureWeights& w) {
  switch (c) {
    case RoadClass::Motorway: case RoadClass::Trunk: case RoadClass::Primary: case RoadClass::Secondary:
    case RoadClass::MotorwayLink: case RoadClass::TrunkLink: case RoadClass::PrimaryLink:
    case RoadClass::SecondaryLink:
      return w.majorRoad;
    default: return w.minorRoad;
  }
}

// ENU polylines -> region grid features (clipped to the region).
std::vector<GridFeature> enuToRegion(const std::vector<std::vector<Enu>>& lines, FeatureKind kind,
                                     const std::vector<double>& weights, const std::vector<std::string>& names,
                                     const GridGeoref& georef, const Region& region) {
  std::vector<GridFeature> grid;
  for (std::size_t k = 0; k < lines.size(); ++k) {
    GridFeature g{kind, weights[k], names[k], {}};
    for (const Enu& p : lines[k]) {
      const auto ij = georef.enuToGrid(p);
      if (std::isfinite(ij[0])) g.ij.push_back({ij[0] - region.i0, ij[1] - region.j0});
    }
    if (g.ij.size() >= 2) grid.push_back(std::move(g));
  }
  return clipToGrid(grid, region.nx, region.ny);
}

// Points along a feature every 1 / samplesPerCell cells (grid coordinates), ends included.
std::vector<std::array<double, 2>> resample(const GridFeature& f, double samplesPerCell) {
  std::vector<std::array<double, 2>> out;
  for (std::size_t k = 0; k + 1 < f.ij.size(); ++k) {
    const auto& a = f.ij[k];
    const auto& b = f.ij[k + 1];
    const int steps = std::max(1, static_cast<int>(std::ceil(std::hypot(b[0] - a[0], b[1] - a[1]) * samplesPerCell)));
    for (int s = 0; s < steps; ++s) {
      const double t = double(s) / steps;
      out.push_back({a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1])});
    }
  }
  if (!f.ij.empty()) out.push_back(f.ij.back());
  return out;
}

// One sample's visibility on a rendered terrain-only frame. `onScreen` is set when it projects
// inside the viewport in front of the near plane.
bool sampleVisible(const CameraView& camera, bool orthographic, const std::array<double, 3>& viewDir,
                   const FrameBuffers& terrain, const SurfacePoint& sp, double biasM, bool& onScreen) {
  const ScreenPoint s = projectToScreen(camera, sp.position);
  onScreen = s.beyondNear && s.depthNdc <= 1 && s.x >= 0 && s.y >= 0 && s.x < camera.width && s.y < camera.height;
  if (!onScreen) return false;
  // Front-facing: the surface normal points towards the eye (perspective) or against the view
  // direction (orthographic).
  std::array<double, 3> toEye{};
  if (orthographic) {
    toEye = {-viewDir[0], -viewDir[1], -viewDir[2]};
  } else {
    toEye = {camera.eye[0] - sp.position.e, camera.eye[1] - sp.position.n, camera.eye[2] - sp.position.u};
  }
  const double facing = sp.normal[0] * toEye[0] + sp.normal[1] * toEye[1] + sp.normal[2] * toEye[2];
  if (!(facing > 0)) return false;
  return biasedDepth01(camera, sp.position, biasM) <= terrainDepthAt(terrain, s.x, s.y);
}

struct KindCounts {
  std::map<std::string, VisibleCount> byKind;
  VisibleCount all;
};

// The terrain the images draw: the context region (undeformed) with the solver region inside it,
// region vertex (i, j) at context vertex (i + di, j + dj). `positions` are the context's, with the
// region's vertices deformed or not.
struct DrawnTerrain {
  const Region* context = nullptr;
  int di = 0, dj = 0;
  std::vector<float> positions;

  [[nodiscard]] SurfacePoint at(const std::array<double, 2>& regionIj) const {
    return surfacePoint(positions, context->nx, context->ny, regionIj[0] + di, regionIj[1] + dj);
  }
};

// The context's positions with the region's vertices replaced by `regionPositions`.
DrawnTerrain drawnTerrain(const Region& context, int di, int dj, const Region& region, std::span<const float> regionPositions) {
  DrawnTerrain t{&context, di, dj, context.positions};
  for (int j = 0; j < region.ny; ++j)
    for (int i = 0; i < region.nx; ++i) {
      const std::size_t from = 3 * (static_cast<std::size_t>(j) * region.nx + i);
      const std::size_t to = 3 * (static_cast<std::size_t>(j + dj) * context.nx + (i + di));
      for (std::size_t c = 0; c < 3; ++c) t.positions[to + c] = regionPositions[from + c];
    }
  return t;
}

// The feature samples counted in the undeformed view (onScreenBefore), and how many are
// visible on `terrain` (see runPanorama in the header).
KindCounts countVisible(const CameraView& camera, bool orthographic, const std::array<double, 3>& viewDir,
                        const DrawnTerrain& terrain, const FrameBuffers& depth,
                        const std::vector<GridFeature>& features, const std::vector<std::vector<std::uint8_t>>& counted,
                        double biasM) {
  KindCounts c;
  for (std::size_t f = 0; f < features.size(); ++f) {
    const auto samples = resample(features[f], kSamplesPerCell);
    VisibleCount& kind = c.byKind[featureKindName(features[f].kind)];
    for (std::size_t s = 0; s < samples.size(); ++s) {
      if (!counted[f][s]) continue;
      bool onScreen = false;
      const SurfacePoint sp = terrain.at(samples[s]);
      const bool visible = sampleVisible(camera, orthographic, viewDir, depth, sp, biasM, onScreen);
      ++kind.samples;
      ++c.all.samples;
      kind.visible += visible;
      c.all.visible += visible;
    }
  }
  return c;
}

Rgb8 kindColor(FeatureKind k) {
  switch (k) {
    case FeatureKind::Route: return {220, 20, 20};   // the route's red (render.h)
    case FeatureKind::Road: return {110, 110, 110};
    case FeatureKind::Piste: return {20, 70, 220};
    case FeatureKind::Lift: return {15, 15, 15};
    case FeatureKind::File: return {200, 0, 200};
  }
  return {200, 0, 200};
}

// Features draped on `terrain`, a point every half cell so the line follows the surface.
std::vector<std::vector<Enu>> drape(const std::vector<GridFeature>& features, const DrawnTerrain& terrain) {
  std::vector<std::vector<Enu>> out;
  for (const GridFeature& f : features) {
    std::vector<Enu> line;
    for (const auto& ij : resample(f, 2)) line.push_back(terrain.at(ij).position);
    out.push_back(std::move(line));
  }
  return out;
}

Image renderView(const CameraView& camera, const DrawnTerrain& terrain, const std::vector<GridFeature>& features,
                 FrameBuffers& frame, double biasM) {
  // The texture already carries a hillshade; the renderer's Lambert term is kept light, as in
  // clearroute-drive. Normals are the ORIGINAL ones: the map keeps its shading when deformed.
  ShadingOptions shading;
  shading.ambient = 0.65;
  const Region& c = *terrain.context;
  const RenderMesh mesh{terrain.positions, c.normals, c.texcoords, c.indices, &c.texture};
  renderTerrain(camera, std::span<const RenderMesh>(&mesh, 1), frame, shading);
  FrameBuffers withLines = frame;  // `frame` keeps the terrain-only depth for the metric
  std::vector<RenderLine> lines;
  const auto draped = drape(features, terrain);
  for (std::size_t k = 0; k < features.size(); ++k) {
    // The route as thick as clearroute-drive draws it; roads thinner than the features they serve.
    const FeatureKind kind = features[k].kind;
    const double widthPx = kind == FeatureKind::Route ? 5.0 : kind == FeatureKind::Road ? 2.0 : 3.0;
    lines.push_back({draped[k], kindColor(kind), widthPx, true, biasM});
  }
  drawLines(camera, lines, withLines);
  return withLines.color;
}

// Inclusive bake-grid vertex box.
struct GridBox {
  int i0 = 0, j0 = 0, i1 = -1, j1 = -1;
  [[nodiscard]] bool contains(const GridBox& o) const { return o.i0 >= i0 && o.j0 >= j0 && o.i1 <= i1 && o.j1 <= j1; }
};

// The bake-grid box of the ground the camera can see: every ray through the viewport's border
// pixels (every 8 px) between where it comes down to the highest ground (topM; its start when it
// starts below) and where it meets the lowest (groundM), stopped at maxDistanceM horizontally
// from its start (rays that never come down stop there too), grown by two vertices. Terrain
// between the two heights that such a ray can hit lies inside, so the frame shows no sky below
// the terrain's edge except beyond maxDistanceM.
GridBox visibleGround(const CameraView& camera, bool orthographic, double orthoHalfH, double groundM, double topM,
                      double maxDistanceM, const GridGeoref& georef) {
  const Mat4& v = camera.view;  // column-major: rows of the rotation are right, up, back
  const std::array<double, 3> right{v[0], v[4], v[8]}, up{v[1], v[5], v[9]}, forward{-v[2], -v[6], -v[10]};
  const double aspect = double(camera.width) / camera.height;
  const double tanY = std::tan(camera.fovyDeg * std::numbers::pi / 360);
  double i0 = 1e300, j0 = 1e300, i1 = -1e300, j1 = -1e300;
  auto ray = [&](double px, double py) {
    const double nx = 2 * px / camera.width - 1, ny = 1 - 2 * py / camera.height;  // NDC, y up
    std::array<double, 3> o = camera.eye, d = forward;
    for (std::size_t a = 0; a < 3; ++a) {
      if (orthographic) {
        o[a] += nx * orthoHalfH * aspect * right[a] + ny * orthoHalfH * up[a];
      } else {
        d[a] += nx * tanY * aspect * right[a] + ny * tanY * up[a];
      }
    }
    const double horizontal = std::hypot(d[0], d[1]);
    if (!(horizontal > 1e-12)) {  // straight down: the point below
      if (d[2] >= 0) return;
      d = {0, 0, -1};
    }
    const double tMax = horizontal > 1e-12 ? maxDistanceM / horizontal : 1e300;
    double tLow = tMax, tHigh = 0;
    if (d[2] < 0) {
      tLow = std::min(tMax, std::max(0.0, (groundM - o[2]) / d[2]));
      tHigh = std::min(tLow, std::max(0.0, (topM - o[2]) / d[2]));
    } else if (o[2] > topM) {
      tHigh = tLow;  // it never comes down to the terrain: only its far end counts
    }
    for (double t : {tHigh, tLow}) {
      if (!(t < 1e299)) continue;
      const auto ij = georef.enuToGrid(Enu{o[0] + t * d[0], o[1] + t * d[1], groundM});
      if (!std::isfinite(ij[0]) || !std::isfinite(ij[1])) continue;
      i0 = std::min(i0, ij[0]);
      j0 = std::min(j0, ij[1]);
      i1 = std::max(i1, ij[0]);
      j1 = std::max(j1, ij[1]);
    }
  };
  constexpr int kStepPx = 8;
  for (int x = 0; x <= camera.width; x += kStepPx) {
    ray(x, 0);
    ray(x, camera.height);
  }
  for (int y = 0; y <= camera.height; y += kStepPx) {
    ray(0, y);
    ray(camera.width, y);
  }
  if (!(i0 <= i1 && j0 <= j1)) return {};
  constexpr double kGrowVertices = 2;
  const auto clampInt = [](double x) { return static_cast<int>(std::clamp(x, -1e9, 1e9)); };
  return {clampInt(std::floor(i0 - kGrowVertices)), clampInt(std::floor(j0 - kGrowVertices)),
          clampInt(std::ceil(i1 + kGrowVertices)), clampInt(std::ceil(j1 + kGrowVertices))};
}

// WGS84 latitude, longitude of bake-grid vertex (i, j).
std::optional<std::array<double, 2>> gridToGeodetic(const ExtractedRegion& ex, double spacingM, double i, double j) {
  OGRSpatialReference crs, geo;
  if (crs.importFromWkt(ex.crsWkt.c_str()) != OGRERR_NONE) return std::nullopt;
  geo.importFromEPSG(4326);
  crs.SetAxisMappingStrategy(OAMS_TRADITIONAL_GIS_ORDER);
  geo.SetAxisMappingStrategy(OAMS_TRADITIONAL_GIS_ORDER);
  bake::TransformPtr t(OGRCreateCoordinateTransformation(&crs, &geo));
  double x = ex.originE + i * spacingM, y = ex.originN + j * spacingM;
  if (!t || !t->Transform(1, &x, &y)) return std::nullopt;
  return std::array<double, 2>{y, x};
}

json energiesJson(const PanoramaEnergies& e) {
  return {{"curvature", e.curvature}, {"tangential", e.tangential}, {"screen", e.screen},
          {"back_face", e.backFace},  {"occlusion", e.occlusion},   {"anchor", e.anchor},
          {"total", e.total}};
}

json countsJson(const KindCounts& c) {
  json kinds = json::object();
  for (const auto& [name, v] : c.byKind) kinds[name] = {{"samples", v.samples}, {"visible", v.visible}, {"fraction", v.fraction()}};
  return {{"samples", c.all.samples}, {"visible", c.all.visible}, {"fraction", c.all.fraction()}, {"by_kind", kinds}};
}

json matrixJson(const Mat4& m) { return json(std::vector<double>(m.begin(), m.end())); }

bool writeText(const std::filesystem::path& path, const std::string& text) {
  std::ofstream out(path, std::ios::binary);
  out << text;
  out.close();
  return static_cast<bool>(out);
}

}  // namespace

Result<PanoramaToolSummary> runPanorama(const PanoramaToolOptions& o, ExitCode* failureClass) {
  Result<PanoramaToolSummary> result;
  auto fail = [&](ExitCode code, const std::string& message) {
    if (failureClass != nullptr) *failureClass = code;
    result.errors.addError(message);
    result.value.reset();
    return result;
  };
  const auto started = Clock::now();
  const bool fromTiles = !o.tiles.empty();
  const std::string terrainName = fromTiles ? o.tiles.string() : o.dem.string();
  {
    const ErrorList solverErrors = validate(o.solver);
    if (solverErrors.hasErrors()) return fail(ExitCode::Usage, "solver options: " + solverErrors.joinedErrors());
  }
  if (o.regionVertices < 8) return fail(ExitCode::Usage, "--region: at least 8 vertices per side");
  if (!(o.fovDeg > 0 && o.fovDeg < 180)) return fail(ExitCode::Usage, "--fov: must be in (0, 180) degrees");
  if (o.width < 16 || o.height < 16 || o.width > kMaxViewportPx || o.height > kMaxViewportPx)
    return fail(ExitCode::Usage, "--width/--height: must be in [16, " + std::to_string(kMaxViewportPx) + "] pixels");
  if (o.features.empty()) return fail(ExitCode::Usage, "--features: give at least one of route, roads, pistes, lifts or a file");

  // The terrain source, before anything reads it: a missing tileset or a DEM GDAL cannot use is
  // its own failure class, as in the bake.
  if (fromTiles) {
    std::error_code ec;
    if (!std::filesystem::is_regular_file(o.tiles / "tileset.json", ec))
      return fail(ExitCode::InputMissing, o.tiles.string() + ": no tileset.json (not a baked tileset directory)");
  } else {
    try {
      GDALAllRegister();
      (void)bake::openDem({o.dem});
    } catch (const bake::BakeError& e) {
      return fail(e.code(), e.what());
    }
  }

  // --- 1. the region.
  RegionRequest request;
  request.centreLatDeg = o.regionCentreLatLon ? (*o.regionCentreLatLon)[0] : o.lookAtLatDeg;
  request.centreLonDeg = o.regionCentreLatLon ? (*o.regionCentreLatLon)[1] : o.lookAtLonDeg;
  request.nx = request.ny = o.regionVertices;
  auto extract = [&](const RegionRequest& r) {
    return fromTiles ? extractRegionFromTiles(o.tiles, r) : extractRegionFromDem(o.dem, o.gridSpacingM, r);
  };
  auto extracted = extract(request);
  if (!extracted.ok()) return fail(ExitCode::BadData, extracted.errors.joinedErrors());
  ExtractedRegion& ex = *extracted.value;
  const Region& region = ex.region;
  std::vector<std::string> warnings = ex.warnings;
  auto georefMade = GridGeoref::make(ex.frame, ex.crsWkt, ex.originE, ex.originN, region.spacingM);
  if (!georefMade.ok()) return fail(ExitCode::BadData, terrainName + ": " + georefMade.errors.joinedErrors());
  const GridGeoref& georef = *georefMade.value;

  // --- 2. the camera (before the features, so a camera that cannot see the region fails first).
  const Enu eye = ex.frame.toEnu(o.eye);
  const auto lookIj = georef.geodeticToGrid(o.lookAtLatDeg, o.lookAtLonDeg);
  const double li = lookIj[0] - region.i0, lj = lookIj[1] - region.j0;
  if (!(li >= 0 && lj >= 0 && li <= region.nx - 1 && lj <= region.ny - 1))
    return fail(ExitCode::EmptyIntersection, "--look-at " + latLonText(o.lookAtLatDeg, o.lookAtLonDeg) +
                                                 ": outside the region (the camera looks away from it)");
  const Enu target = surfacePoint(region.positions, region.nx, region.ny, li, lj).position;
  {
    const auto eyeIj = georef.enuToGrid(eye);
    const double ei = eyeIj[0] - region.i0, ej = eyeIj[1] - region.j0;
    if (ei >= 0 && ej >= 0 && ei <= region.nx - 1 && ej <= region.ny - 1 &&
        surfacePoint(region.positions, region.nx, region.ny, ei, ej).position.u >= eye.u)
      return fail(ExitCode::Usage, "--eye " + latLonText(o.eye.latDeg, o.eye.lonDeg) + "," + std::to_string(o.eye.heightM) +
                                       ": the eye is under the terrain of " + terrainName);
  }
  const double dx = target.e - eye.e, dy = target.n - eye.n, dz = target.u - eye.u;
  const double lookDistance = std::sqrt(dx * dx + dy * dy + dz * dz);
  if (!(lookDistance > 1)) return fail(ExitCode::Usage, "--eye and --look-at: the eye is at the look-at point");
  const std::array<double, 3> viewDir{dx / lookDistance, dy / lookDistance, dz / lookDistance};
  CameraView camera;
  camera.width = o.width;
  camera.height = o.height;
  camera.fovyDeg = o.fovDeg;
  camera.eye = {eye.e, eye.n, eye.u};
  camera.view = lookAt(eye, target, Enu{0, 0, 1});
  const double aspect = double(o.width) / o.height;
  const double orthoHalfH = lookDistance * std::tan(o.fovDeg * std::numbers::pi / 360);  // frame height at the look-at

  // The terrain drawn around the region (undeformed): the ground the camera sees out to the
  // region's far distance, so the region's edges never show (see the header). Its lowest ground
  // is not known before it is extracted: grow it until its own lowest height is covered.
  double farthestHorizontal = 0, lowest = 1e300, highest = -1e300;
  for (std::size_t v = 0; v < region.positions.size() / 3; ++v) {
    farthestHorizontal = std::max(farthestHorizontal, std::hypot(region.positions[3 * v] - eye.e, region.positions[3 * v + 1] - eye.n));
    lowest = std::min(lowest, static_cast<double>(region.positions[3 * v + 2]));
    highest = std::max(highest, static_cast<double>(region.positions[3 * v + 2]));
  }
  const GridBox regionBox{region.i0, region.j0, region.i0 + region.nx - 1, region.j0 + region.ny - 1};
  const int maxContextSide = std::max(1024, 4 * std::max(region.nx, region.ny));
  std::optional<ExtractedRegion> context;
  bool contextClipped = false;
  for (int round = 0; round < 3; ++round) {
    GridBox box = visibleGround(camera, o.orthographic, orthoHalfH, lowest, highest, farthestHorizontal, georef);
    box = {std::min(box.i0, regionBox.i0), std::min(box.j0, regionBox.j0), std::max(box.i1, regionBox.i1),
           std::max(box.j1, regionBox.j1)};
    // At most maxContextSide a side (around the region), and inside the terrain.
    box.i0 = std::max(box.i0, regionBox.i1 - maxContextSide + 1);
    box.j0 = std::max(box.j0, regionBox.j1 - maxContextSide + 1);
    box.i1 = std::min(box.i1, regionBox.i0 + maxContextSide - 1);
    box.j1 = std::min(box.j1, regionBox.j0 + maxContextSide - 1);
    const GridBox clamped{std::max(box.i0, 0), std::max(box.j0, 0), std::min(box.i1, ex.gridVertices[0] - 1),
                          std::min(box.j1, ex.gridVertices[1] - 1)};
    contextClipped = !(clamped.i0 == box.i0 && clamped.j0 == box.j0 && clamped.i1 == box.i1 && clamped.j1 == box.j1);
    box = clamped;
    if (context && GridBox{context->region.i0, context->region.j0, context->region.i0 + context->region.nx - 1,
                           context->region.j0 + context->region.ny - 1}
                       .contains(box))
      break;
    // centredWindow puts a window of n vertices at round(centre) - n / 2.
    const int nx = box.i1 - box.i0 + 1, ny = box.j1 - box.j0 + 1;
    const auto centre = gridToGeodetic(ex, region.spacingM, box.i0 + nx / 2, box.j0 + ny / 2);
    if (!centre) return fail(ExitCode::BadData, terrainName + ": the grid CRS cannot be transformed to WGS84");
    RegionRequest wanted;
    wanted.centreLatDeg = (*centre)[0];
    wanted.centreLonDeg = (*centre)[1];
    // The same level as the region, so that their indices agree.
    wanted.level = ex.level;
    wanted.nx = nx << ex.level;
    wanted.ny = ny << ex.level;
    auto got = extract(wanted);
    if (!got.ok()) return fail(ExitCode::BadData, got.errors.joinedErrors());
    context = std::move(*got.value);
    for (std::size_t v = 0; v < context->region.positions.size() / 3; ++v) {
      lowest = std::min(lowest, static_cast<double>(context->region.positions[3 * v + 2]));
      highest = std::max(highest, static_cast<double>(context->region.positions[3 * v + 2]));
    }
  }
  const Region& around = context->region;
  const int di = region.i0 - around.i0, dj = region.j0 - around.j0;
  if (di < 0 || dj < 0 || di + region.nx > around.nx || dj + region.ny > around.ny)
    return fail(ExitCode::Internal, terrainName + ": the drawn terrain does not contain the region");
  if (contextClipped)
    warnings.push_back("the terrain of " + terrainName + " ends inside the view: its edge shows in the images");
  const DrawnTerrain rest = drawnTerrain(around, di, dj, region, region.positions);

  // Clip planes from the drawn terrain's depth range along the view direction: everything of it
  // is drawn, and the depth buffer's precision is spent on it.
  double nearest = 1e300, farthest = -1e300;
  for (std::size_t v = 0; v < around.positions.size() / 3; ++v) {
    const double d = (around.positions[3 * v] - eye.e) * viewDir[0] + (around.positions[3 * v + 1] - eye.n) * viewDir[1] +
                     (around.positions[3 * v + 2] - eye.u) * viewDir[2];
    nearest = std::min(nearest, d);
    farthest = std::max(farthest, d);
  }
  if (!(farthest > 0))
    return fail(ExitCode::EmptyIntersection, "--eye/--look-at: the camera looks away from the region (all of it is behind the eye)");
  const double farM = farthest * 1.5 + 100;
  if (o.orthographic) {
    camera.projection = orthographic(-orthoHalfH * aspect, orthoHalfH * aspect, -orthoHalfH, orthoHalfH,
                                     std::max(1.0, nearest - 100), farM);
  } else {
    const double nearM = std::clamp(0.5 * nearest, 1.0, 0.05 * lookDistance);
    camera.projection = perspective(o.fovDeg, aspect, nearM, farM);
  }
  {
    std::size_t seen = 0;
    for (std::size_t v = 0; v < region.positions.size() / 3 && seen == 0; ++v) {
      const ScreenPoint p = projectToScreen(camera, Enu{region.positions[3 * v], region.positions[3 * v + 1], region.positions[3 * v + 2]});
      seen += p.beyondNear && p.depthNdc <= 1 && p.x >= 0 && p.y >= 0 && p.x < o.width && p.y < o.height;
    }
    if (seen == 0)
      return fail(ExitCode::EmptyIntersection, "--eye/--look-at: the camera looks away from the region (no part of it is in view)");
  }

  // --- 3. the features, each kind from its source, in region grid coordinates.
  std::vector<GridFeature> features;
  json featureCounts = json::object();
  const bool wantPistes = std::count(o.features.begin(), o.features.end(), "pistes") > 0;
  const bool wantLifts = std::count(o.features.begin(), o.features.end(), "lifts") > 0;
  for (const std::string& kind : o.features) {
    std::vector<GridFeature> got;
    std::string what = kind;
    if (kind == "route") {
      if (!fromTiles) return fail(ExitCode::Usage, "--features route: needs --tiles (the baked routing graph)");
      const bool byNode = o.routeFromNode != 0 && o.routeToNode != 0;
      if (!byNode && !(o.routeFrom && o.routeTo))
        return fail(ExitCode::Usage, "--features route: give --route-from-node/--route-to-node or --route-from/--route-to");
      auto bytes = FileFetcher(o.tiles).fetch("routing_graph.bin");
      if (!bytes.ok())
        return fail(ExitCode::InputMissing, o.tiles.string() + ": no routing graph (bake with --roads): " + bytes.errors.joinedErrors());
      const auto graph = parseRoutingGraph(*bytes.value);
      if (!graph.ok()) return fail(ExitCode::BadData, o.tiles.string() + "/routing_graph.bin: " + graph.errors.joinedErrors());
      std::int64_t from = o.routeFromNode, to = o.routeToNode;
      if (!byNode) {
        const auto a = nearestNode(*graph.value, ex.frame.toEnu(*o.routeFrom));
        const auto b = nearestNode(*graph.value, ex.frame.toEnu(*o.routeTo));
        if (!a || !b) return fail(ExitCode::BadData, o.tiles.string() + "/routing_graph.bin: the routing graph has no nodes");
        from = graph.value->nodes[*a].id;
        to = graph.value->nodes[*b].id;
      }
      const auto route = findRoute(*graph.value, from, to);
      if (!route.ok())
        return fail(ExitCode::BadData, "--features route: no route from node " + std::to_string(from) + " to " +
                                           std::to_string(to) + ": " + route.errors.joinedErrors());
      got = enuToRegion({route.value->points}, FeatureKind::Route, {o.weights.route},
                        {"route " + std::to_string(from) + " -> " + std::to_string(to)}, georef, region);
    } else if (kind == "roads") {
      if (fromTiles) {
        std::vector<std::vector<Enu>> lines;
        std::vector<double> weights;
        std::vector<std::string> names;
        for (const TileRoad& road : ex.tileRoads) {
          std::vector<Enu> pts;
          for (const auto& p : road.points) pts.push_back({p[0], p[1], p[2]});
          lines.push_back(std::move(pts));
          weights.push_back(roadWeight(road.roadClass, o.weights));
          names.push_back("way " + std::to_string(road.wayId));
        }
        got = enuToRegion(lines, FeatureKind::Road, weights, names, georef, region);
      } else {
        if (o.roads.empty()) return fail(ExitCode::Usage, "--features roads: needs --roads FILE with --dem");
        const auto read = bake::tryReadRoads(o.roads);
        if (read.error) return fail(read.error->code(), read.error->what());
        std::vector<GeoFeature> geo;
        for (const auto& way : read.roads->ways) {
          GeoFeature f{FeatureKind::Road, roadWeight(way.roadClass, o.weights), way.name.empty() ? "way " + std::to_string(way.id) : way.name, {}};
          for (std::uint32_t n : way.nodes) f.lonLat.push_back({read.roads->nodes[n].lonDeg, read.roads->nodes[n].latDeg});
          geo.push_back(std::move(f));
        }
        got = toRegionGrid(geo, georef, region);
      }
    } else if (kind == "pistes" || kind == "lifts") {
      const std::filesystem::path osm = !o.osm.empty() ? o.osm : (!fromTiles && bake::isOsmFile(o.roads) ? o.roads : std::filesystem::path{});
      if (osm.empty())
        return fail(ExitCode::Usage, "--features " + kind + ": needs OSM data: give --osm FILE" + (fromTiles ? "" : " or an OSM --roads file"));
      // Both kinds come from one read of the file, so only the first of them reads it.
      if (kind == "lifts" && wantPistes) continue;
      try {
        const auto geo = readOsmFeatures(osm, wantPistes, wantLifts, o.weights);
        got = toRegionGrid(geo, georef, region);
      } catch (const bake::BakeError& e) {
        return fail(e.code(), e.what());
      } catch (const std::exception& e) {
        return fail(ExitCode::BadData, e.what());
      }
      what = wantPistes && wantLifts ? "pistes and lifts" : kind;
    } else {
      std::error_code ec;
      if (!std::filesystem::is_regular_file(kind, ec))
        return fail(ExitCode::InputMissing, "--features " + kind + ": neither route, roads, pistes, lifts nor an existing file");
      try {
        const auto geo = readVectorFeatures(kind, o.weights);
        if (geo.empty()) return fail(ExitCode::BadData, kind + ": holds no line or polygon features");
        // Outside the whole terrain (DEM or tileset) is a different mistake from outside the region.
        bool anyOnTerrain = false;
        for (const auto& f : geo)
          for (const auto& p : f.lonLat) {
            const auto ij = georef.geodeticToGrid(p[1], p[0]);
            anyOnTerrain |= ij[0] >= 0 && ij[1] >= 0 && ij[0] <= ex.gridVertices[0] - 1 && ij[1] <= ex.gridVertices[1] - 1;
          }
        if (!anyOnTerrain)
          return fail(ExitCode::EmptyIntersection, kind + ": all its features lie outside the " +
                                                       std::string(fromTiles ? "tileset's terrain" : "DEM") + " (" + terrainName + ")");
        got = toRegionGrid(geo, georef, region);
        if (got.empty())
          return fail(ExitCode::EmptyIntersection, kind + ": none of its features lies inside the region around " +
                                                       latLonText(request.centreLatDeg, request.centreLonDeg));
      } catch (const std::exception& e) {
        return fail(ExitCode::BadData, e.what());
      }
    }
    featureCounts[what] = got.size();
    features.insert(features.end(), got.begin(), got.end());
  }
  if (features.empty()) {
    std::string kinds;
    for (const auto& k : o.features) kinds += (kinds.empty() ? "" : ",") + k;
    return fail(ExitCode::EmptyIntersection, "empty feature set: no features of the requested kinds (" + kinds +
                                                 ") in the region around " +
                                                 latLonText(request.centreLatDeg, request.centreLonDeg) + " of " + terrainName);
  }
  const std::vector<float> featureMap = rasterizeFeatures(region.nx, region.ny, features, o.falloffCells);

  const PanoramaRegion solverRegion{region.nx, region.ny, region.spacingM, region.positions, featureMap};
  {
    const ErrorList e = validate(solverRegion, camera, o.solver);
    if (e.hasErrors()) {
      const std::string text = e.joinedErrors();
      if (text.find("camera") != std::string::npos || text.find("frustum") != std::string::npos)
        return fail(ExitCode::EmptyIntersection, "--eye/--look-at: the camera does not see the region or its features: " + text);
      return fail(ExitCode::BadData, text);
    }
  }

  // --- 4. before: render, and which feature samples are in view.
  FrameBuffers beforeFrame;
  const Image beforeImage = renderView(camera, rest, features, beforeFrame, o.depthBiasM);
  std::vector<std::vector<std::uint8_t>> counted(features.size());
  for (std::size_t f = 0; f < features.size(); ++f) {
    const auto samples = resample(features[f], kSamplesPerCell);
    counted[f].resize(samples.size());
    for (std::size_t s = 0; s < samples.size(); ++s) {
      const ScreenPoint p = projectToScreen(camera, rest.at(samples[s]).position);
      counted[f][s] = p.beyondNear && p.depthNdc <= 1 && p.x >= 0 && p.y >= 0 && p.x < o.width && p.y < o.height;
    }
  }
  const KindCounts before = countVisible(camera, o.orthographic, viewDir, rest, beforeFrame, features, counted, o.depthBiasM);
  if (before.all.samples == 0)
    return fail(ExitCode::EmptyIntersection, "--eye/--look-at: none of the features in the region is in the camera's view");

  // --- 5. solve.
  auto solved = solvePanorama(solverRegion, camera, o.solver);
  if (!solved.ok()) return fail(ExitCode::Internal, "solver: " + solved.errors.joinedErrors());
  const PanoramaResult& pr = *solved.value;
  for (const auto& w : solved.errors.warnings) warnings.push_back("solver: " + w);

  // --- 6. after.
  const DrawnTerrain deformed = drawnTerrain(around, di, dj, region, pr.positions);
  FrameBuffers afterFrame;
  const Image afterImage = renderView(camera, deformed, features, afterFrame, o.depthBiasM);
  const KindCounts after = countVisible(camera, o.orthographic, viewDir, deformed, afterFrame, features, counted, o.depthBiasM);
  double maxDisplacement = 0, meanDisplacement = 0, borderDisplacement = 0;
  for (std::size_t v = 0; v < region.positions.size() / 3; ++v) {
    const double ddx = pr.positions[3 * v] - region.positions[3 * v], ddy = pr.positions[3 * v + 1] - region.positions[3 * v + 1],
                 ddz = pr.positions[3 * v + 2] - region.positions[3 * v + 2];
    const double d = std::sqrt(ddx * ddx + ddy * ddy + ddz * ddz);
    maxDisplacement = std::max(maxDisplacement, d);
    meanDisplacement += d;
    const int i = static_cast<int>(v) % region.nx, j = static_cast<int>(v) / region.nx;
    if (i == 0 || j == 0 || i == region.nx - 1 || j == region.ny - 1) borderDisplacement = std::max(borderDisplacement, d);
  }
  meanDisplacement /= double(region.positions.size() / 3);

  // --- 7. write everything into <out>.partial, then move the files into <out>.
  std::filesystem::path outDir = o.outDir;
  if (outDir.filename().empty()) outDir = outDir.parent_path();  // "out/" -> "out"
  std::filesystem::path staging = outDir;
  staging += ".partial";
  std::error_code ec;
  std::filesystem::remove_all(staging, ec);
  std::filesystem::create_directories(staging, ec);
  if (ec) return fail(ExitCode::OutputUnwritable, staging.string() + ": cannot create the output directory: " + ec.message());
  auto cleanup = [&](const std::string& message) {
    std::error_code ignored;
    std::filesystem::remove_all(staging, ignored);
    return fail(ExitCode::OutputUnwritable, message);
  };
  if (!writePng((staging / "before.png").string(), beforeImage) || !writePng((staging / "after.png").string(), afterImage))
    return cleanup(outDir.string() + ": cannot write the PNG images");

  GlbScene scene;
  const std::vector<std::uint8_t> texturePng = bake::encodePng(region.texture.rgb, region.texture.width, region.texture.height);
  scene.meshes.push_back({"deformed terrain", pr.positions, region.normals, region.texcoords, region.indices, texturePng, {}, true});
  std::map<FeatureKind, std::vector<GridFeature>> byKind;
  for (const GridFeature& f : features) byKind[f.kind].push_back(f);
  for (const auto& [kind, list] : byKind) {
    const Rgb8 c = kindColor(kind);
    // sRGB bytes to linear glTF factors.
    auto linear = [](std::uint8_t v) { return static_cast<float>(std::pow(v / 255.0, 2.2)); };
    const DrawnTerrain regionOnly = drawnTerrain(region, 0, 0, region, pr.positions);
    scene.lines.push_back({featureKindName(kind), drape(list, regionOnly), {linear(c[0]), linear(c[1]), linear(c[2]), 1}});
  }
  scene.camera = camera;
  const ErrorList glbErrors = writeSceneGlb(staging / "panorama.glb", scene);
  if (glbErrors.hasErrors()) return cleanup(glbErrors.joinedErrors());

  PanoramaToolSummary& summary = result.value.emplace();
  summary.warnings = warnings;
  summary.contextVertices = {around.nx, around.ny};
  summary.borderDisplacementMaxM = borderDisplacement;
  summary.before = before.all;
  summary.after = after.all;
  summary.energiesBefore = pr.before;
  summary.energiesAfter = pr.after;
  summary.solverSeconds = pr.wallSeconds;
  for (int it : pr.iterationsPerLevel) summary.iterations += it;
  summary.totalSeconds = std::chrono::duration<double>(Clock::now() - started).count();
  const Geodetic corner = ex.frame.toGeodetic({region.positions[0], region.positions[1], region.positions[2]});
  const json metrics = {
      {"terrain", {{"source", terrainName}, {"kind", fromTiles ? "tiles" : "dem"}}},
      {"region",
       {{"vertices", {region.nx, region.ny}},
        {"spacing_m", region.spacingM},
        {"grid_first_vertex", {region.i0, region.j0}},
        {"south_west_corner_lat_lon", {corner.latDeg, corner.lonDeg}},
        {"border_taper_vertices", o.solver.borderTaperFraction * (std::min(region.nx, region.ny) - 1)},
        {"drawn_terrain",
         {{"definition", "the undeformed terrain the images draw around the region: the ground the camera sees out to the "
                         "region's far distance"},
          {"vertices", {around.nx, around.ny}},
          {"grid_first_vertex", {around.i0, around.j0}}}}}},
      {"camera",
       {{"frame", "tileset ENU (metres, z up); view and projection column-major, OpenGL clip space; screen pixels x right, y down"},
        {"eye_lat_lon_height", {o.eye.latDeg, o.eye.lonDeg, o.eye.heightM}},
        {"look_at_lat_lon", {o.lookAtLatDeg, o.lookAtLonDeg}},
        {"orthographic", o.orthographic},
        {"fov_deg", o.fovDeg},
        {"eye", {eye.e, eye.n, eye.u}},
        {"view", matrixJson(camera.view)},
        {"projection", matrixJson(camera.projection)},
        {"viewport", {0, 0, camera.width, camera.height}}}},
      {"features",
       {{"requested", o.features},
        {"polylines", featureCounts},
        {"falloff_cells", o.falloffCells},
        {"feature_vertices", std::count_if(featureMap.begin(), featureMap.end(), [](float v) { return v > 0; })}}},
      {"energies", {{"before", energiesJson(pr.before)}, {"after", energiesJson(pr.after)}}},
      {"visible_fraction",
       {{"definition", "feature samples every 1/4 cell that are in the undeformed view; visible = front-facing and "
                       "passing the depth test (biasedDepth01 <= terrainDepthAt) against the terrain-only depth buffer"},
        {"depth_bias_m", o.depthBiasM},
        {"before", countsJson(before)},
        {"after", countsJson(after)}}},
      {"solver",
       {{"iterations", summary.iterations},
        {"iterations_per_level", pr.iterationsPerLevel},
        {"evaluations_per_level", pr.evaluationsPerLevel},
        {"control_grid", {pr.controlNx, pr.controlNy}},
        {"seconds", pr.wallSeconds},
        {"weights",
         {{"curvature", o.solver.weights.curvature}, {"tangential", o.solver.weights.tangential},
          {"screen", o.solver.weights.screen}, {"back_face", o.solver.weights.backFace},
          {"occlusion", o.solver.weights.occlusion}, {"anchor", o.solver.weights.anchor}}},
        {"anchor_fraction", o.solver.anchorFraction},
        {"border_taper_fraction", o.solver.borderTaperFraction},
        {"levels", o.solver.levels},
        {"control_spacing_vertices", o.solver.controlSpacingVertices}}},
      {"displacement_m", {{"max", maxDisplacement}, {"mean", meanDisplacement}, {"border_max", borderDisplacement}}},
      {"time_s", summary.totalSeconds},
      {"warnings", summary.warnings}};
  if (!writeText(staging / "metrics.json", metrics.dump(1) + "\n")) return cleanup(outDir.string() + ": cannot write metrics.json");

  std::filesystem::create_directories(outDir, ec);
  if (ec) return cleanup(outDir.string() + ": cannot create the output directory: " + ec.message());
  for (const char* name : {"before.png", "after.png", "panorama.glb", "metrics.json"}) {
    std::filesystem::rename(staging / name, outDir / name, ec);
    if (ec) return cleanup(outDir.string() + ": cannot move " + name + " into place: " + ec.message());
  }
  std::filesystem::remove_all(staging, ec);
  summary.metrics = outDir / "metrics.json";
  return result;
}

}  // namespace clearroute::panorama
