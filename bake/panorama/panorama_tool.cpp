// clearroute-panorama, top to bottom: region, features, camera, feature map, solve, measure,
// render, write. See panorama_tool.h.
#include "panorama_tool.h"

#include "paint_texture.h"
#include "read_roads.h"

#include <clearroute/fetch.h>
#include <clearroute/glb_write.h>
#include <clearroute/render.h>
#include <clearroute/route.h>
#include <clearroute/routing_graph.h>

#include <nlohmann/json.hpp>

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

// The feature samples counted in the undeformed view (onScreenBefore), and how many are
// visible on `positions` (see runPanorama in the header).
KindCounts countVisible(const CameraView& camera, bool orthographic, const std::array<double, 3>& viewDir,
                        const Region& region, std::span<const float> positions, const FrameBuffers& terrain,
                        const std::vector<GridFeature>& features, const std::vector<std::vector<std::uint8_t>>& counted,
                        double biasM) {
  KindCounts c;
  for (std::size_t f = 0; f < features.size(); ++f) {
    const auto samples = resample(features[f], kSamplesPerCell);
    VisibleCount& kind = c.byKind[featureKindName(features[f].kind)];
    for (std::size_t s = 0; s < samples.size(); ++s) {
      if (!counted[f][s]) continue;
      bool onScreen = false;
      const SurfacePoint sp = surfacePoint(positions, region.nx, region.ny, samples[s][0], samples[s][1]);
      const bool visible = sampleVisible(camera, orthographic, viewDir, terrain, sp, biasM, onScreen);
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

// Features draped on `positions`, a point every half cell so the line follows the surface.
std::vector<std::vector<Enu>> drape(const std::vector<GridFeature>& features, const Region& region,
                                    std::span<const float> positions) {
  std::vector<std::vector<Enu>> out;
  for (const GridFeature& f : features) {
    std::vector<Enu> line;
    for (const auto& ij : resample(f, 2)) line.push_back(surfacePoint(positions, region.nx, region.ny, ij[0], ij[1]).position);
    out.push_back(std::move(line));
  }
  return out;
}

Image renderView(const CameraView& camera, const Region& region, std::span<const float> positions,
                 const std::vector<GridFeature>& features, FrameBuffers& frame, double biasM) {
  // The texture already carries a hillshade; the renderer's Lambert term is kept light, as in
  // clearroute-drive. Normals are the ORIGINAL ones: the map keeps its shading when deformed.
  ShadingOptions shading;
  shading.ambient = 0.65;
  const RenderMesh mesh{positions, region.normals, region.texcoords, region.indices, &region.texture};
  renderTerrain(camera, std::span<const RenderMesh>(&mesh, 1), frame, shading);
  FrameBuffers withLines = frame;  // `frame` keeps the terrain-only depth for the metric
  std::vector<RenderLine> lines;
  const auto draped = drape(features, region, positions);
  for (std::size_t k = 0; k < features.size(); ++k) {
    // The route as thick as clearroute-drive draws it; roads thinner than the features they serve.
    const FeatureKind kind = features[k].kind;
    const double widthPx = kind == FeatureKind::Route ? 5.0 : kind == FeatureKind::Road ? 2.0 : 3.0;
    lines.push_back({draped[k], kindColor(kind), widthPx, true, biasM});
  }
  drawLines(camera, lines, withLines);
  return withLines.color;
}

json energiesJson(const PanoramaEnergies& e) {
  return {{"curvature", e.curvature}, {"tangential", e.tangential}, {"screen", e.screen},
          {"back_face", e.backFace},  {"occlusion", e.occlusion},   {"total", e.total}};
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

Result<PanoramaToolSummary> runPanorama(const PanoramaToolOptions& o) {
  Result<PanoramaToolSummary> result;
  auto fail = [&](const std::string& message) {
    result.errors.addError(message);
    result.value.reset();
    return result;
  };
  const auto started = Clock::now();
  const bool fromTiles = !o.tiles.empty();
  const std::string terrainName = fromTiles ? o.tiles.string() : o.dem.string();
  {
    const ErrorList solverErrors = validate(o.solver);
    if (solverErrors.hasErrors()) return fail("solver options: " + solverErrors.joinedErrors());
  }
  if (o.regionVertices < 8) return fail("--region: at least 8 vertices per side");
  if (!(o.fovDeg > 0 && o.fovDeg < 180)) return fail("--fov: must be in (0, 180) degrees");
  if (o.width < 16 || o.height < 16 || o.width > kMaxViewportPx || o.height > kMaxViewportPx)
    return fail("--width/--height: must be in [16, " + std::to_string(kMaxViewportPx) + "] pixels");
  if (o.features.empty()) return fail("--features: give at least one of route, roads, pistes, lifts or a file");

  // --- 1. the region.
  RegionRequest request;
  request.centreLatDeg = o.regionCentreLatLon ? (*o.regionCentreLatLon)[0] : o.lookAtLatDeg;
  request.centreLonDeg = o.regionCentreLatLon ? (*o.regionCentreLatLon)[1] : o.lookAtLonDeg;
  request.nx = request.ny = o.regionVertices;
  auto extracted = fromTiles ? extractRegionFromTiles(o.tiles, request) : extractRegionFromDem(o.dem, o.gridSpacingM, request);
  if (!extracted.ok()) return fail(extracted.errors.joinedErrors());
  ExtractedRegion& ex = *extracted.value;
  const Region& region = ex.region;
  PanoramaToolSummary& summary = result.value.emplace();
  summary.warnings = ex.warnings;
  auto georefMade = GridGeoref::make(ex.frame, ex.crsWkt, ex.originE, ex.originN, region.spacingM);
  if (!georefMade.ok()) return fail(terrainName + ": " + georefMade.errors.joinedErrors());
  const GridGeoref& georef = *georefMade.value;

  // --- 2. the camera (before the features, so a camera that cannot see the region fails first).
  const Enu eye = ex.frame.toEnu(o.eye);
  const auto lookIj = georef.geodeticToGrid(o.lookAtLatDeg, o.lookAtLonDeg);
  const double li = lookIj[0] - region.i0, lj = lookIj[1] - region.j0;
  if (!(li >= 0 && lj >= 0 && li <= region.nx - 1 && lj <= region.ny - 1))
    return fail("--look-at " + latLonText(o.lookAtLatDeg, o.lookAtLonDeg) + ": outside the region (the camera looks away from it)");
  const Enu target = surfacePoint(region.positions, region.nx, region.ny, li, lj).position;
  {
    const auto eyeIj = georef.enuToGrid(eye);
    const double ei = eyeIj[0] - region.i0, ej = eyeIj[1] - region.j0;
    if (ei >= 0 && ej >= 0 && ei <= region.nx - 1 && ej <= region.ny - 1 &&
        surfacePoint(region.positions, region.nx, region.ny, ei, ej).position.u >= eye.u)
      return fail("--eye " + latLonText(o.eye.latDeg, o.eye.lonDeg) + "," + std::to_string(o.eye.heightM) +
                  ": the eye is under the terrain of " + terrainName);
  }
  const double dx = target.e - eye.e, dy = target.n - eye.n, dz = target.u - eye.u;
  const double lookDistance = std::sqrt(dx * dx + dy * dy + dz * dz);
  if (!(lookDistance > 1)) return fail("--eye and --look-at: the eye is at the look-at point");
  const std::array<double, 3> viewDir{dx / lookDistance, dy / lookDistance, dz / lookDistance};
  CameraView camera;
  camera.width = o.width;
  camera.height = o.height;
  camera.fovyDeg = o.fovDeg;
  camera.eye = {eye.e, eye.n, eye.u};
  camera.view = lookAt(eye, target, Enu{0, 0, 1});
  // Clip planes from the region's depth range along the view direction: everything of it is
  // drawn, and the depth buffer's precision is spent on it.
  double nearest = 1e300, farthest = -1e300;
  for (std::size_t v = 0; v < region.positions.size() / 3; ++v) {
    const double d = (region.positions[3 * v] - eye.e) * viewDir[0] + (region.positions[3 * v + 1] - eye.n) * viewDir[1] +
                     (region.positions[3 * v + 2] - eye.u) * viewDir[2];
    nearest = std::min(nearest, d);
    farthest = std::max(farthest, d);
  }
  if (!(farthest > 0)) return fail("--eye/--look-at: the camera looks away from the region (all of it is behind the eye)");
  const double farM = farthest * 1.5 + 100;
  const double aspect = double(o.width) / o.height;
  if (o.orthographic) {
    // The frame height at the look-at point is that of the perspective camera of --fov.
    const double halfH = lookDistance * std::tan(o.fovDeg * std::numbers::pi / 360);
    camera.projection = orthographic(-halfH * aspect, halfH * aspect, -halfH, halfH, std::max(1.0, nearest - 100), farM);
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
    if (seen == 0) return fail("--eye/--look-at: the camera looks away from the region (no part of it is in view)");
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
      if (!fromTiles) return fail("--features route: needs --tiles (the baked routing graph)");
      const bool byNode = o.routeFromNode != 0 && o.routeToNode != 0;
      if (!byNode && !(o.routeFrom && o.routeTo))
        return fail("--features route: give --route-from-node/--route-to-node or --route-from/--route-to");
      auto bytes = FileFetcher(o.tiles).fetch("routing_graph.bin");
      if (!bytes.ok()) return fail(o.tiles.string() + ": no routing graph (bake with --roads): " + bytes.errors.joinedErrors());
      const auto graph = parseRoutingGraph(*bytes.value);
      if (!graph.ok()) return fail(o.tiles.string() + "/routing_graph.bin: " + graph.errors.joinedErrors());
      std::int64_t from = o.routeFromNode, to = o.routeToNode;
      if (!byNode) {
        const auto a = nearestNode(*graph.value, ex.frame.toEnu(*o.routeFrom));
        const auto b = nearestNode(*graph.value, ex.frame.toEnu(*o.routeTo));
        if (!a || !b) return fail(o.tiles.string() + "/routing_graph.bin: the routing graph has no nodes");
        from = graph.value->nodes[*a].id;
        to = graph.value->nodes[*b].id;
      }
      const auto route = findRoute(*graph.value, from, to);
      if (!route.ok())
        return fail("--features route: no route from node " + std::to_string(from) + " to " + std::to_string(to) + ": " +
                    route.errors.joinedErrors());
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
        if (o.roads.empty()) return fail("--features roads: needs --roads FILE with --dem");
        const auto read = bake::tryReadRoads(o.roads);
        if (read.error) return fail(read.error->what());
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
      if (osm.empty()) return fail("--features " + kind + ": needs OSM data: give --osm FILE" + (fromTiles ? "" : " or an OSM --roads file"));
      // Both kinds come from one read of the file, so only the first of them reads it.
      if (kind == "lifts" && wantPistes) continue;
      try {
        const auto geo = readOsmFeatures(osm, wantPistes, wantLifts, o.weights);
        got = toRegionGrid(geo, georef, region);
      } catch (const std::exception& e) {
        return fail(e.what());
      }
      what = wantPistes && wantLifts ? "pistes and lifts" : kind;
    } else {
      std::error_code ec;
      if (!std::filesystem::is_regular_file(kind, ec))
        return fail("--features " + kind + ": neither route, roads, pistes, lifts nor an existing file");
      try {
        const auto geo = readVectorFeatures(kind, o.weights);
        if (geo.empty()) return fail(kind + ": holds no line or polygon features");
        // Outside the whole terrain (DEM or tileset) is a different mistake from outside the region.
        bool anyOnTerrain = false;
        for (const auto& f : geo)
          for (const auto& p : f.lonLat) {
            const auto ij = georef.geodeticToGrid(p[1], p[0]);
            anyOnTerrain |= ij[0] >= 0 && ij[1] >= 0 && ij[0] <= ex.gridVertices[0] - 1 && ij[1] <= ex.gridVertices[1] - 1;
          }
        if (!anyOnTerrain) return fail(kind + ": all its features lie outside the " + std::string(fromTiles ? "tileset's terrain" : "DEM") + " (" + terrainName + ")");
        got = toRegionGrid(geo, georef, region);
        if (got.empty()) return fail(kind + ": none of its features lies inside the region around " + latLonText(request.centreLatDeg, request.centreLonDeg));
      } catch (const std::exception& e) {
        return fail(e.what());
      }
    }
    featureCounts[what] = got.size();
    features.insert(features.end(), got.begin(), got.end());
  }
  if (features.empty()) {
    std::string kinds;
    for (const auto& k : o.features) kinds += (kinds.empty() ? "" : ",") + k;
    return fail("empty feature set: no features of the requested kinds (" + kinds + ") in the region around " +
                latLonText(request.centreLatDeg, request.centreLonDeg) + " of " + terrainName);
  }
  const std::vector<float> featureMap = rasterizeFeatures(region.nx, region.ny, features, o.falloffCells);

  const PanoramaRegion solverRegion{region.nx, region.ny, region.spacingM, region.positions, featureMap};
  {
    const ErrorList e = validate(solverRegion, camera, o.solver);
    if (e.hasErrors()) {
      const std::string text = e.joinedErrors();
      if (text.find("camera") != std::string::npos || text.find("frustum") != std::string::npos)
        return fail("--eye/--look-at: the camera does not see the region or its features: " + text);
      return fail(text);
    }
  }

  // --- 4. before: render, and which feature samples are in view.
  FrameBuffers beforeFrame;
  const Image beforeImage = renderView(camera, region, region.positions, features, beforeFrame, o.depthBiasM);
  std::vector<std::vector<std::uint8_t>> counted(features.size());
  for (std::size_t f = 0; f < features.size(); ++f) {
    const auto samples = resample(features[f], kSamplesPerCell);
    counted[f].resize(samples.size());
    for (std::size_t s = 0; s < samples.size(); ++s) {
      const ScreenPoint p = projectToScreen(camera, surfacePoint(region.positions, region.nx, region.ny, samples[s][0], samples[s][1]).position);
      counted[f][s] = p.beyondNear && p.depthNdc <= 1 && p.x >= 0 && p.y >= 0 && p.x < o.width && p.y < o.height;
    }
  }
  const KindCounts before = countVisible(camera, o.orthographic, viewDir, region, region.positions, beforeFrame, features, counted, o.depthBiasM);
  if (before.all.samples == 0)
    return fail("--eye/--look-at: none of the features in the region is in the camera's view");

  // --- 5. solve.
  auto solved = solvePanorama(solverRegion, camera, o.solver);
  if (!solved.ok()) return fail("solver: " + solved.errors.joinedErrors());
  const PanoramaResult& pr = *solved.value;
  for (const auto& w : solved.errors.warnings) summary.warnings.push_back("solver: " + w);

  // --- 6. after.
  FrameBuffers afterFrame;
  const Image afterImage = renderView(camera, region, pr.positions, features, afterFrame, o.depthBiasM);
  const KindCounts after = countVisible(camera, o.orthographic, viewDir, region, pr.positions, afterFrame, features, counted, o.depthBiasM);
  double maxDisplacement = 0, meanDisplacement = 0;
  for (std::size_t v = 0; v < region.positions.size() / 3; ++v) {
    const double ddx = pr.positions[3 * v] - region.positions[3 * v], ddy = pr.positions[3 * v + 1] - region.positions[3 * v + 1],
                 ddz = pr.positions[3 * v + 2] - region.positions[3 * v + 2];
    const double d = std::sqrt(ddx * ddx + ddy * ddy + ddz * ddz);
    maxDisplacement = std::max(maxDisplacement, d);
    meanDisplacement += d;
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
  if (ec) return fail(staging.string() + ": cannot create the output directory: " + ec.message());
  auto cleanup = [&](const std::string& message) {
    std::error_code ignored;
    std::filesystem::remove_all(staging, ignored);
    return fail(message);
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
    scene.lines.push_back({featureKindName(kind), drape(list, region, pr.positions), {linear(c[0]), linear(c[1]), linear(c[2]), 1}});
  }
  scene.camera = camera;
  const ErrorList glbErrors = writeSceneGlb(staging / "panorama.glb", scene);
  if (glbErrors.hasErrors()) return cleanup(glbErrors.joinedErrors());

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
        {"south_west_corner_lat_lon", {corner.latDeg, corner.lonDeg}}}},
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
          {"occlusion", o.solver.weights.occlusion}}},
        {"levels", o.solver.levels},
        {"control_spacing_vertices", o.solver.controlSpacingVertices}}},
      {"displacement_m", {{"max", maxDisplacement}, {"mean", meanDisplacement}}},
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
