#include "drive_tool.h"

#include "drive_labels.h"
#include "drive_gl.h"
#include "drive_report.h"
#include "drive_scene.h"
#include "drive_variational.h"
#include "drive_web.h"

#include <clearroute/fetch.h>
#include <clearroute/glb_write.h>
#include <clearroute/occlusion_free_view.h>
#include <clearroute/render.h>
#include <clearroute/route.h>
#include <clearroute/route_file.h>
#include <clearroute/routing_graph.h>
#include <clearroute/statistics.h>

#include <nlohmann/json.hpp>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <deque>
#include <fstream>
#include <map>
#include <memory>
#include <numbers>
#include <set>

namespace clearroute::tools {
namespace {

using nlohmann::json;
using Clock = std::chrono::steady_clock;

double msSince(Clock::time_point t) { return std::chrono::duration<double, std::milli>(Clock::now() - t).count(); }

json matrixJson(const std::array<double, 16>& m) { return json(std::vector<double>(m.begin(), m.end())); }

json nullable(double v) { return std::isfinite(v) ? json(v) : json(nullptr); }

// What one view of one frame measured.
struct ViewFrame {
  VisibilityResult vis;
  bool terrainDrawn = false;  ///< the terrain covers at least one pixel
  double renderMs = 0, metricsMs = 0;
  double jitterPx = std::numeric_limits<double>::quiet_NaN();

  /// The route's visible fraction; empty (unknown) when no terrain was drawn (an empty sky hides
  /// nothing, which says nothing) or no route sample was on screen.
  std::optional<double> fraction() const {
    if (!terrainDrawn || vis.samples == 0) return std::nullopt;
    return vis.visibleFraction;
  }
  std::string unknownReason() const { return !terrainDrawn ? "no terrain drawn" : "no route on screen"; }
  ErrorList errors;  // the GL renderer's
};

json visibilityJson(const ViewFrame& v) {
  const std::optional<double> fraction = v.fraction();
  return {{"route_visible_fraction", fraction ? json(*fraction) : json(nullptr)},
          {"terrain_drawn", v.terrainDrawn},
          {"route_samples", v.vis.samples},
          {"hidden_stretches", v.vis.hiddenStretches},
          {"first_hidden_m", v.vis.firstHiddenDistanceM >= 0 ? nullable(v.vis.firstHiddenDistanceM) : json(nullptr)},
          {"jitter_px", nullable(v.jitterPx)}};
}

// The scene of one view: the terrain meshes and the lines, in world coordinates (deformed or not;
// for the GL renderer undeformed, with the field it applies: drive_gl.h).
struct ViewScene {
  DriveGlMeshes near, distant;                // the frame's own layer, and (to the horizon) the distant one
  const CameraView* distantCamera = nullptr;  // the distant layer's (FrameTiles::distantCamera)
  std::vector<RenderLine> lines;
  Enu car;
  const ViewDeformation* field = nullptr;  // GL: applied by the vertex shader

  // A tile's surface drawn at `positions`, and a coarse tile's skirt at `skirtPositions`, in the
  // near or the distant layer.
  void addTile(const TileMesh& tile, RenderMesh surface, std::span<const float> skirtPositions, bool inDistantLayer) {
    DriveGlMeshes& layer = inDistantLayer ? distant : near;
    layer.meshes.push_back(surface);
    layer.keys.push_back(glMeshKey(tile.address));
    if (tile.skirt.indices.empty()) return;
    layer.meshes.push_back(
        {skirtPositions, tile.skirt.normals, tile.skirt.texcoords, tile.skirt.indices, surface.texture, nullptr});
    layer.keys.push_back(glMeshKey(tile.address, true));
  }
};

// Whether the terrain covers any pixel. Scanned from the bottom row up: in a navigation view the
// terrain fills the bottom of the screen, so a frame with terrain answers at its first pixel.
bool drewTerrain(const FrameBuffers& buffers) {
  return std::any_of(buffers.depth.rbegin(), buffers.depth.rend(), [](float d) { return d < 1.0f; });
}

// Renders a view and measures the route in it (the depth buffer holds the terrain only when the
// metric runs: lines and the car do not write depth). With `ghost` (a reused list), the samples the
// metric found hidden are also drawn over the terrain as a dashed ghost of the route
// (drive_labels.h), before the car. `gl` non-null: on the GL renderer (the ghost drawn over its
// read-back frame).
ViewFrame renderView(const CameraView& view, const ViewScene& scene, const Route& route, double carDistanceM,
                     double headingRad, const VisibilityOptions& visibility, const ShadingOptions& shading,
                     FrameBuffers& buffers, std::vector<RouteSample>* ghost, DriveGl* gl) {
  ViewFrame out;
  auto t = Clock::now();
  if (gl != nullptr)  // the GL renderer draws the lines and the car too, without depth writes
    out.errors = gl->draw(view, scene.near, scene.distant, scene.distantCamera, scene.lines, scene.car, headingRad,
                          shading, scene.field, buffers);
  else if (scene.distantCamera != nullptr)
    renderTerrain(view, scene.near.meshes, DistantLayer{*scene.distantCamera, scene.distant.meshes}, buffers, shading);
  else
    renderTerrain(view, scene.near.meshes, buffers, shading);
  out.renderMs = msSince(t);
  t = Clock::now();
  out.terrainDrawn = drewTerrain(buffers);
  out.vis = ghost != nullptr ? measureRouteVisibility(view, buffers, route, carDistanceM, visibility, *ghost)
                             : measureRouteVisibility(view, buffers, route, carDistanceM, visibility);
  out.metricsMs = msSince(t);
  t = Clock::now();
  if (gl == nullptr) drawLines(view, scene.lines, buffers);
  if (ghost != nullptr) drawLines(view, hiddenRouteGhost(*ghost), buffers);
  if (gl == nullptr) drawCar(view, scene.car, headingRad, buffers);
  out.renderMs += msSince(t);
  return out;
}

// The label of one view's half of the frame.
ViewLabel labelOf(const char* name, const ViewFrame& v, bool tilesMissing) {
  ViewLabel label;
  label.name = name;
  label.visibleFraction = v.fraction();
  if (!label.visibleFraction) label.unknownReason = v.unknownReason();
  label.tilesMissing = tilesMissing;
  label.ghostLegend = v.vis.visible < v.vis.samples;
  return label;
}

// Two images side by side (same height), left then right.
Image sideBySide(const Image& left, const Image& right) {
  Image out;
  if (left.height != right.height) return left;
  out.width = left.width + right.width;
  out.height = left.height;
  out.rgb.resize(static_cast<std::size_t>(out.width) * out.height * 3);
  for (int y = 0; y < out.height; ++y) {
    auto* row = out.rgb.data() + static_cast<std::size_t>(y) * out.width * 3;
    std::copy_n(left.rgb.data() + static_cast<std::size_t>(y) * left.width * 3, left.width * 3, row);
    std::copy_n(right.rgb.data() + static_cast<std::size_t>(y) * right.width * 3, right.width * 3, row + left.width * 3);
  }
  return out;
}

// A frame's view for the jitter metric: its camera and its blended field (none: perspective).
struct PastView {
  CameraView camera;
  std::optional<ViewDeformation> field;
};

// Temporal jitter: the median over tracked terrain vertices of |x_f - 2 x_{f-1} +
// x_{f-2}|, screen pixels, each x projected with its own frame's camera (and field).
double jitterPx(std::span<const Enu> tracked, const PastView& a, const PastView& b, const PastView& c) {
  std::vector<double> d;
  d.reserve(tracked.size());
  for (const Enu& p : tracked) {
    ScreenPoint s[3];
    const PastView* views[3] = {&a, &b, &c};
    bool ok = true;
    for (int k = 0; k < 3; ++k) {
      const Enu w = views[k]->field ? deformPoint(*views[k]->field, p) : p;
      s[k] = projectToScreen(views[k]->camera, w);
      ok = ok && s[k].inFront;
    }
    if (ok) d.push_back(std::hypot(s[2].x - 2 * s[1].x + s[0].x, s[2].y - 2 * s[1].y + s[0].y));
  }
  return d.empty() ? std::numeric_limits<double>::quiet_NaN() : median(std::move(d));
}

// Per-view totals over the drive. Only measured frames (visibility known, no tile missing) enter
// the mean and the minimum.
struct ViewTotals {
  double visibleSum = 0, visibleMin = 1;
  int measured = 0, unknown = 0, withoutTerrain = 0;
  std::vector<double> jitter, deformMs, keyframeMs;
  int sideViolationsMax = 0, foldOversMax = 0, sideViolationsTotal = 0, foldOversTotal = 0;
  std::vector<double> displacementMedian;
  double displacementMax = 0;
  std::map<std::string, std::vector<double>> stageMs;

  void add(const ViewFrame& v, bool tilesComplete) {
    const std::optional<double> fraction = v.fraction();
    if (!fraction) ++unknown;
    if (!v.terrainDrawn) ++withoutTerrain;
    if (fraction && tilesComplete) {
      visibleSum += *fraction;
      visibleMin = std::min(visibleMin, *fraction);
      ++measured;
    }
    if (std::isfinite(v.jitterPx)) jitter.push_back(v.jitterPx);
  }
  ModeSummary summary() const {
    ModeSummary s;
    s.present = true;
    if (measured > 0) {
      s.visibleMean = visibleSum / measured;
      s.visibleMin = visibleMin;
    }
    s.framesMeasured = measured;
    s.framesUnknown = unknown;
    s.framesWithoutTerrain = withoutTerrain;
    s.jitterMedianPx = median(jitter);
    s.sideViolationsMax = sideViolationsMax;
    s.foldOversMax = foldOversMax;
    s.deformMsMedian = median(deformMs);
    return s;
  }
};

json optionalJson(const std::optional<double>& v) {
  return v ? json(*v) : json(nullptr);
}

json summaryJson(const ModeSummary& s, const ViewTotals& t, bool deformed) {
  json j = {{"route_visible_fraction_mean", optionalJson(s.visibleMean)},
            {"route_visible_fraction_min", optionalJson(s.visibleMin)},
            {"frames_measured", s.framesMeasured},
            {"frames_unknown", s.framesUnknown},
            {"frames_without_terrain", s.framesWithoutTerrain},
            {"jitter_px_median", s.jitterMedianPx}};
  if (deformed) {
    j["side_violations_max"] = s.sideViolationsMax;
    j["side_violations_total"] = t.sideViolationsTotal;
    j["fold_overs_max"] = s.foldOversMax;
    j["fold_overs_total"] = t.foldOversTotal;
    j["landmark_displacement_px_median"] = median(t.displacementMedian);
    j["landmark_displacement_px_max"] = t.displacementMax;
    j["deform_ms_median"] = s.deformMsMedian;
    j["keyframe_ms_median"] = median(t.keyframeMs);
    j["keyframes"] = t.keyframeMs.size();
    json stages = json::object();
    for (const auto& [name, v] : t.stageMs) stages[name] = median(v);
    j["timings_ms_median"] = stages;
  }
  return j;
}

}  // namespace

std::vector<std::string> untrustedDriveProblems(int frames, int framesWithoutTerrain, double maxNoTerrainShare,
                                                int tileErrors, const std::string& firstTileError) {
  std::vector<std::string> problems;
  char line[512];
  if (frames > 0 && framesWithoutTerrain > maxNoTerrainShare * frames) {
    std::snprintf(line, sizeof line,
                  "%d of %d frames (%.1f %%) drew no terrain, more than %.1f %%: the route's visibility is unknown "
                  "there",
                  framesWithoutTerrain, frames, 100.0 * framesWithoutTerrain / frames, 100 * maxNoTerrainShare);
    problems.push_back(line);
  }
  if (tileErrors > 0)
    problems.push_back(std::to_string(tileErrors) + " tile error" + (tileErrors == 1 ? "" : "s") +
                       " (tiles rejected, their terrain not drawn)" +
                       (firstTileError.empty() ? "" : "; the first: " + firstTileError));
  return problems;
}

std::string summaryParagraph(const DriveSummary& s) {
  char line[1024];
  std::snprintf(line, sizeof line, "Drove %d frames over a %.1f km route.", s.frames, s.routeLengthM / 1000);
  std::string text = line;
  auto view = [&](const ModeSummary& m, const char* name) {
    if (!m.present) return;
    if (!m.visibleMean) {
      text += std::string(" In the ") + name + " view no frame was measured: the route's visibility is unknown.";
      return;
    }
    std::snprintf(line, sizeof line,
                  " In the %s view %s of the route ahead (%.0f m) was visible on average and %s in the worst frame "
                  "(%d frames measured).",
                  name, percentText(m.visibleMean).c_str(), s.lookAheadM, percentText(m.visibleMin).c_str(),
                  m.framesMeasured);
    text += line;
  };
  view(s.perspective, "perspective");
  view(s.occlusionFree, "occlusion-free");
  if (s.occlusionFree.present) {
    std::snprintf(line, sizeof line,
                  " The occlusion-free view had at most %d side violations and %d fold-overs in a frame, jitter "
                  "%.3f px",
                  s.occlusionFree.sideViolationsMax, s.occlusionFree.foldOversMax, s.occlusionFree.jitterMedianPx);
    text += line;
    if (s.perspective.present) {
      std::snprintf(line, sizeof line, " (perspective %.3f px)", s.perspective.jitterMedianPx);
      text += line;
    }
    std::snprintf(line, sizeof line, " and a median deformation time of %.2f ms per frame.",
                  s.occlusionFree.deformMsMedian);
    text += line;
  }
  if (s.variational.every > 0) {
    std::snprintf(line, sizeof line,
                  " The variational solver (every %d frames, %d frames) showed %.1f %% on average, %.1f %% at worst, "
                  "in a median %.0f ms per frame%s.",
                  s.variational.every, s.variational.frames, 100 * s.variational.visibleMean,
                  100 * s.variational.visibleMin, s.variational.solveMsMedian,
                  s.variational.failed > 0 ? " (some frames failed: see metrics.json)" : "");
    text += line;
  }
  std::snprintf(line, sizeof line,
                " %d frames drew no terrain and %d had tiles missing (left out of the means and minima); %d tile "
                "errors were reported.",
                s.framesWithoutTerrain, s.framesWithMissingTiles, s.errors);
  text += line;
  const ModeSummary& main = s.occlusionFree.present ? s.occlusionFree : s.perspective;
  if (main.framesUnknown > main.framesWithoutTerrain) {
    std::snprintf(line, sizeof line, " %d frames had no route sample on screen (visibility unknown, left out).",
                  main.framesUnknown - main.framesWithoutTerrain);
    text += line;
  }
  return text;
}

Result<DriveSummary> runDrive(const DriveToolOptions& o, DriveGl* gl) {
  Result<DriveSummary> result;
  auto fail = [&](const std::string& message) {
    result.errors.addError(message);
    return result;
  };
  const bool wantPerspective = o.mode != DriveMode::NonPerspective;
  const bool wantDeformed = o.mode != DriveMode::Perspective;
  if (wantDeformed) {
    const ErrorList e = validate(o.deform);
    if (e.hasErrors()) return fail(e.joinedErrors());
  }
  // The GL renderer (--renderer gl): the caller's, or one opened here.
  std::unique_ptr<DriveGl> ownGl;
  if (o.renderer != DriveRenderer::Gl) {
    gl = nullptr;
  } else if (gl == nullptr) {
    auto opened = DriveGl::open();
    if (!opened.ok()) return fail("--renderer gl: " + opened.errors.joinedErrors());
    ownGl = std::move(*opened.value);
    gl = ownGl.get();
  }

  // Tileset, cache and routing graph through the same fetcher a head unit would use.
  auto opened = TileStream::open(makeFetcher(o.tiles), o.cache);
  if (!opened.ok()) return fail(o.tiles + ": " + opened.errors.joinedErrors());
  TileStream& stream = **opened.value;
  const TilesetInfo& tileset = stream.tileset();
  const auto graph = fetchRoutingGraph(o.tiles);
  if (!graph.ok()) return fail(graph.errors.joinedErrors());

  // The route: a route file matched to the roads, or node ids (WGS84 points snapped to the nearest
  // road node within the limit).
  Result<Route> foundRoute;
  std::vector<std::string> routeWarnings;
  std::int64_t from = o.ends.fromNode, to = o.ends.toNode;
  if (!o.ends.routeFile.empty()) {
    const auto points = readRouteFile(o.ends.routeFile);
    if (!points.ok()) return fail(points.errors.joinedErrors());
    const RouteMatcher matcher(*graph.value, tilesetExtent(tileset));
    auto matched = matcher.match(*points.value, tileset.frame, o.ends.match);
    if (!matched.ok()) return fail(o.ends.routeFile.string() + ": " + matched.errors.joinedErrors());
    for (const std::string& w : matched.errors.warnings) routeWarnings.push_back(o.ends.routeFile.string() + ": " + w);
    foundRoute.value = std::move(matched.value->route);
    from = foundRoute.value->nodeIds.empty() ? 0 : foundRoute.value->nodeIds.front();
    to = foundRoute.value->nodeIds.empty() ? 0 : foundRoute.value->nodeIds.back();
  } else {
    if (o.ends.fromPoint && o.ends.toPoint) {
      const auto a = snapToRoadNode(*graph.value, tileset.frame, *o.ends.fromPoint, o.ends.snap);
      if (!a.ok()) return fail("--from: " + a.errors.joinedErrors());
      const auto b = snapToRoadNode(*graph.value, tileset.frame, *o.ends.toPoint, o.ends.snap);
      if (!b.ok()) return fail("--to: " + b.errors.joinedErrors());
      from = a.value->nodeId;
      to = b.value->nodeId;
    }
    foundRoute = findRoute(*graph.value, from, to);
    if (!foundRoute.ok()) return fail("no route from node " + std::to_string(from) + " to " + std::to_string(to) + ": " +
                                      foundRoute.errors.joinedErrors());
  }
  const Route& route = *foundRoute.value;
  const auto drive = simulateDrive(route, o.drive);
  if (!drive.ok()) return fail(drive.errors.joinedErrors());
  const std::vector<DriveFrame>& frames = *drive.value;
  if (frames.empty()) return fail("the drive has no frames");
  const int frameCount = o.maxFrames >= 0 ? std::min<int>(o.maxFrames, static_cast<int>(frames.size()))
                                          : static_cast<int>(frames.size());

  // The occlusion-free view (Takahashi et al. 2006): one object owns the keyframes, the blend and
  // the height rasters; this loop hands it each frame's camera, car and tiles.
  std::unique_ptr<OcclusionFreeView> occlusionFree;
  if (wantDeformed) {
    OcclusionFreeViewOptions vo;
    vo.deform = o.deform;
    vo.camera = o.camera;
    vo.camera.headingSmoothingM = o.drive.headingSmoothingM;
    vo.framesPerSecond = o.drive.framesPerSecond;
    auto created = OcclusionFreeView::create(vo, route, tileset.viewDirections);
    if (!created.ok()) return fail(created.errors.joinedErrors());
    occlusionFree = std::move(*created.value);
  }

  std::map<std::string, const std::array<double, 12>*> boxes;  // tile name (every level) -> bounding box, ENU
  for (const auto* list : {&tileset.tiles, &tileset.coarseTiles})
    for (const TilesetTile& t : *list) boxes[tileName(t.address)] = &t.box;

  std::error_code ec;
  std::filesystem::create_directories(o.outDir / "frames", ec);
  if (!ec && o.exportGlbEvery > 0) std::filesystem::create_directories(o.outDir / "glb", ec);
  if (ec) return fail(o.outDir.string() + ": cannot create the output directory: " + ec.message());

  // The baked texture already carries a hillshade; the renderer's own Lambert term only adds the
  // 3D cue of the current view, so it is kept light (a full second shading doubles the contrast
  // and leaves shaded slopes nearly black).
  ShadingOptions shading;
  shading.ambient = 0.65;
  // --export-web: the page plays what this loop draws.
  std::unique_ptr<WebExport> web;
  if (!o.exportWebDir.empty()) {
    WebExportSettings ws;
    ws.dir = o.exportWebDir;
    ws.assets = defaultWebAssets();
    ws.tiles = o.tiles;
    ws.tileset = &tileset;
    ws.route = &route;
    ws.width = o.camera.width;
    ws.height = o.camera.height;
    ws.framesPerSecond = o.drive.framesPerSecond;
    ws.perspective = wantPerspective;
    ws.occlusionFree = wantDeformed;
    ws.shading = shading;
    ws.visibility = o.visibility;
    auto made = WebExport::create(ws);
    if (!made.ok()) return fail(made.errors.joinedErrors());
    web = std::move(*made.value);
  }
  // Per-frame metrics go to a side file as they are made, so memory stays flat over a long drive;
  // metrics.json is assembled from it at the end.
  const std::filesystem::path framesPath = o.outDir / "metrics.frames.partial";
  std::ofstream framesOut(framesPath);
  std::vector<FrameBrief> briefs;
  std::map<std::string, Image> textures;                 // decoded once per tile while it stays in view
  std::map<std::string, MeshClusters> clusters;          // likewise
  std::map<std::string, std::vector<float>> deformedXyz;  // per tile, reused from frame to frame
  FrameBuffers perspectiveBuffers, deformedBuffers;
  // The metric's samples per view, for the ghost of the hidden route in the written frames.
  std::vector<RouteSample> perspectiveSamples, deformedSamples;
  ViewTotals perspectiveTotals, deformedTotals;
  int framesWithMissing = 0, framesWithoutTerrain = 0, errorCount = 0, deformErrors = 0, glbWritten = 0;
  std::string firstError;
  std::deque<PastView> pastPerspective, pastDeformed;  // the two frames before the current one
  std::vector<double> variationalVisible, variationalSolveMs;
  int variationalFailed = 0;

  for (int fi = 0; fi < frameCount; ++fi) {
    const DriveFrame& frame = frames[static_cast<std::size_t>(fi)];
    const auto camera = navigationCamera(o.camera, frame.car, frame.headingRad);
    if (!camera.ok()) return fail(camera.errors.joinedErrors());
    const CameraView& view = *camera.value;

    // cull: the tiles near the car in view, and for the deformation those within its radius;
    // prefetch those along the next stretch of the route.
    auto t = Clock::now();
    const FrameTiles wanted = frameTiles(tileset, view, frame.car, o.viewRadiusM,
                                         wantDeformed ? occlusionFree->wantedRadiusM() : 0, o.horizon);
    // Drawn, in the distant layer, and what the deformation works on: the near layer and the
    // deformation's area, as without the pyramid.
    std::set<std::string> drawn, distantLayer, forView;
    for (std::size_t k = 0; k < wanted.tiles.size(); ++k) {
      const std::string name = tileName(wanted.tiles[k]);
      if (k < wanted.drawn) drawn.insert(name);
      (k >= wanted.nearDrawn && k < wanted.drawn ? distantLayer : forView).insert(name);
    }
    if (wantDeformed && wanted.nearDrawn < wanted.drawn)
      for (const TileAddress& a : tilesAround(tileset, frame.car, occlusionFree->wantedRadiusM())) forView.insert(tileName(a));
    const CameraView* distantCamera = wanted.distantCamera ? &*wanted.distantCamera : nullptr;
    const auto ahead = routeSlice(route, frame.distanceM, frame.distanceM + o.prefetchAheadM);
    if (!ahead.empty()) stream.prefetch(tilesAlong(tileset, ahead, o.prefetchRadiusM));
    const double cullMs = msSince(t);

    t = Clock::now();
    const TileRequestResult got = stream.acquire(wanted.tiles);
    const double waitMs = msSince(t);
    errorCount += static_cast<int>(got.errors.errors.size());
    if (firstError.empty() && got.errors.hasErrors()) firstError = got.errors.errors.front();
    const bool tilesComplete = got.missing.empty();
    framesWithMissing += tilesComplete ? 0 : 1;
    // The drawn tiles (level 0 and, to the horizon, coarse ones), the tiles the deformation works
    // on, and the drawn level-0 tiles whose roads are drawn (coarse tiles carry no landmarks or roads).
    std::vector<std::shared_ptr<const TileMesh>> visible, viewTiles;
    std::size_t coarseDrawn = 0, trianglesDrawn = 0, skirtTriangles = 0, distantInField = 0;
    for (const auto& tile : got.tiles) {
      if (forView.contains(tileName(tile->address))) viewTiles.push_back(tile);
      if (drawn.count(tileName(tile->address)) == 0) continue;
      visible.push_back(tile);
      coarseDrawn += tile->address.level > 0 ? 1 : 0;
      trianglesDrawn += tile->triangleCount();
      skirtTriangles += tile->skirt.indices.size() / 6;  // both windings kept: one wall triangle each
    }
    std::vector<std::shared_ptr<const TileMesh>> visibleLevelZero;
    for (const auto& tile : visible)
      if (tile->address.level == 0) visibleLevelZero.push_back(tile);

    // Textures and triangle clusters (render.h) of the drawn tiles, made once while they stay in
    // view, and kept in place meanwhile (the GL renderer's cache knows a mesh's texture by its
    // address). Clusters depend on the indices only, so they serve the deformed positions too; the
    // GL renderer makes its own.
    std::set<std::string> inView;
    for (const auto& tile : visible) {
      const std::string key = tileName(tile->address);
      inView.insert(key);
      if (!textures.contains(key)) {
        auto image = decodePng(tile->texturePng);
        textures.emplace(key, image.ok() ? std::move(*image.value) : Image{});
      }
      if (gl == nullptr && !clusters.contains(key)) clusters.emplace(key, buildMeshClusters(tile->indices));
    }
    std::erase_if(textures, [&](const auto& entry) { return !inView.contains(entry.first); });
    std::erase_if(clusters, [&](const auto& entry) { return !inView.contains(entry.first); });
    auto meshOf = [&](const TileMesh& tile, std::span<const float> positions) {
      const std::string key = tileName(tile.address);
      const Image& texture = textures.at(key);
      const auto c = clusters.find(key);
      const MeshClusters* meshClusters = c != clusters.end() ? &c->second : nullptr;  // none on the GL path
      return RenderMesh{positions,   tile.normals, tile.texcoords, tile.indices, texture.width > 0 ? &texture : nullptr,
                        meshClusters};
    };
    auto inDistantLayer = [&](const TileMesh& tile) { return distantLayer.contains(tileName(tile.address)); };
    auto addUndeformed = [&](ViewScene& scene, const TileMesh& tile) {
      scene.addTile(tile, meshOf(tile, tile.positions), tile.skirt.positions, inDistantLayer(tile));
    };

    // Degener & Klein's variational solver on this frame, to compare (DriveSolver::Variational).
    json variationalJson;
    if (o.solver == DriveSolver::Variational && o.variationalEvery > 0 && fi % o.variationalEvery == 0) {
      VariationalFrameInput vin;
      vin.view = view;
      vin.car = frame.car;
      vin.headingRad = frame.headingRad;
      vin.route = &route;
      vin.carDistanceM = frame.distanceM;
      vin.tiles = visibleLevelZero;
      vin.textures = &textures;
      vin.tileset = &tileset;
      vin.visibility = o.visibility;
      vin.shading = shading;
      const auto vf = solveVariationalFrame(vin);
      if (vf.ok()) {
        const VariationalFrame& v = *vf.value;
        const double fraction = v.visibility.samples > 0 ? v.visibility.visibleFraction : 1.0;
        auto fractionOf = [](const VisibilityResult& r) { return r.samples > 0 ? r.visibleFraction : 1.0; };
        auto energies = [](const PanoramaEnergies& e) {
          return json{{"curvature", e.curvature}, {"tangential", e.tangential}, {"screen", e.screen},
                      {"back_face", e.backFace},  {"occlusion", e.occlusion},   {"total", e.total}};
        };
        variationalJson = {{"route_visible_fraction", fraction},
                           {"route_visible_fraction_before", fractionOf(v.visibilityBefore)},
                           {"route_visible_fraction_ordinary", fractionOf(v.visibilityOrdinary)},
                           {"route_samples", v.visibility.samples},
                           {"hidden_stretches", v.visibility.hiddenStretches},
                           {"solve_ms", v.solveMs},
                           {"total_ms", v.totalMs},
                           {"iterations", v.iterations},
                           {"iterations_per_level", v.iterationsPerLevel},
                           {"energies_before", energies(v.energiesBefore)},
                           {"energies_after", energies(v.energiesAfter)},
                           {"region", {{"i0", v.window.i0}, {"j0", v.window.j0}, {"nx", v.window.nx}, {"ny", v.window.ny}}},
                           {"warnings", v.warnings}};
        variationalVisible.push_back(fraction);
        variationalSolveMs.push_back(v.solveMs);
        if (o.writeFrames)
          writePng((o.outDir / "frames" / ("variational_" + frameName(fi))).string(), v.image);
      } else {
        ++variationalFailed;
        variationalJson = {{"error", vf.errors.joinedErrors()}};
      }
    }

    // Terrain vertices tracked for the jitter metric: on screen, within the deformation radius.
    std::vector<Enu> tracked;
    for (const auto& tile : visibleLevelZero)
      for (std::size_t v = 0; v < tile->vertexCount(); v += static_cast<std::size_t>(std::max(1, o.jitterStride))) {
        const Enu p{tile->positions[3 * v], tile->positions[3 * v + 1], tile->positions[3 * v + 2]};
        if (std::hypot(p.e - frame.car.e, p.n - frame.car.n) > o.deform.selection.region.radiusM) continue;
        const ScreenPoint s = projectToScreen(view, p);
        if (s.inFront && s.x >= 0 && s.y >= 0 && s.x < view.width && s.y < view.height) tracked.push_back(p);
      }

    // The ordinary perspective view.
    ViewFrame perspective;
    if (wantPerspective) {
      ViewScene scene;
      for (const auto& tile : visible) addUndeformed(scene, *tile);
      scene.distantCamera = distantCamera;
      scene.lines = driveLines(visibleLevelZero, route, frame.distanceM, o.visibility);
      scene.car = frame.car;
      perspective = renderView(view, scene, route, frame.distanceM, frame.headingRad, o.visibility, shading,
                               perspectiveBuffers, o.writeFrames && o.annotateFrames ? &perspectiveSamples : nullptr, gl);
      if (perspective.errors.hasErrors())
        return fail("frame " + std::to_string(fi) + ": " + perspective.errors.joinedErrors());
      if (pastPerspective.size() == 2)
        perspective.jitterPx = jitterPx(tracked, pastPerspective[0], pastPerspective[1], {view, std::nullopt});
      pastPerspective.push_back({view, std::nullopt});
      if (pastPerspective.size() > 2) pastPerspective.pop_front();
      perspectiveTotals.add(perspective, tilesComplete);
    }

    // The occlusion-free view (Takahashi et al. 2006): deform the keyframes up to M + 1 ahead,
    // blend the fields around this frame, and move the terrain and everything drawn on it.
    ViewFrame deformed;
    json deformJson;
    std::optional<ViewDeformation> field;
    Route deformedRoute;
    if (wantDeformed) {
      ViewFrameInput input;
      input.timeS = frame.timeS;
      input.carDistanceM = frame.distanceM;
      input.speedMps = o.drive.speedKmh / 3.6;
      input.camera = view;
      input.car = frame.car;
      input.tiles = viewTiles;
      input.tilesComplete = got.missing.empty();
      const ViewUpdate update = occlusionFree->update(input);
      deformErrors += static_cast<int>(update.errors.errors.size());
      if (update.deformation != nullptr) field = *update.deformation;
      const ViewTimings& vt = update.timings;
      std::map<std::string, double> stage = {{"select", vt.select}, {"cdt", vt.cdt},     {"springs", vt.springs},
                                             {"mba_fit", vt.mbaFit}, {"floor", vt.floor}, {"blend", vt.blend},
                                             {"repair", vt.repair}};
      const bool haveLatest = update.keyframesMade > 0;
      const KeyframeMeasures& latest = update.newest;
      const int every = std::max(1, static_cast<int>(std::lround(o.drive.framesPerSecond / o.deform.keyframeRateHz)));
      const int latestKey = update.newestKeyframe * every;

      // Apply: the drawn tiles' vertices, the route, the roads and the car. On the GL path the
      // vertex shader moves the vertices, the roads and the car; the host drapes the route (and
      // deforms the vertices only for a GLB snapshot).
      t = Clock::now();
      ViewScene scene;
      const bool glbDue = o.exportGlbEvery > 0 && fi % o.exportGlbEvery == 0;
      std::map<std::string, std::vector<float>> keepXyz;
      // Every tile of the near layer the field reaches is deformed. The distant layer lies beyond
      // the level-0 area, which covers the field: drawn as it is (and counted if it is not).
      auto deformInto = [&](const std::string& key, std::span<const float> positions) -> std::span<const float> {
        std::vector<float> xyz = std::move(deformedXyz[key]);
        xyz.resize(positions.size());
        deformPositions(*field, positions, xyz);
        return keepXyz[key] = std::move(xyz);
      };
      for (const auto& tile : visible) {
        const std::string key = tileName(tile->address);
        const auto box = boxes.find(key);
        const bool touches = field && box != boxes.end() && boxTouchesField(*box->second, field->flattening);
        if (inDistantLayer(*tile)) distantInField += touches ? 1 : 0;
        if (!touches || inDistantLayer(*tile) || (gl != nullptr && !glbDue)) {
          addUndeformed(scene, *tile);
          continue;
        }
        scene.addTile(*tile, meshOf(*tile, deformInto(key, tile->positions)),
                      deformInto(key + " skirt", tile->skirt.positions), false);
      }
      deformedXyz = std::move(keepXyz);
      if (gl != nullptr) {  // the original meshes, the field for the shader
        scene.near = {};
        scene.distant = {};
        for (const auto& tile : visible) addUndeformed(scene, *tile);
        scene.field = field ? &*field : nullptr;
      }
      scene.distantCamera = distantCamera;
      deformedRoute = route;
      if (field)
        for (Enu& p : deformedRoute.points) p = occlusionFree->deformDraped(p);
      PointMap map;
      if (field && gl == nullptr) map = [&](const Enu& p, bool) { return deformPoint(*field, p); };
      scene.lines = driveLines(visibleLevelZero, deformedRoute, frame.distanceM, o.visibility, map);
      scene.car = field && gl == nullptr ? deformPoint(*field, frame.car) : frame.car;
      stage["mba_eval"] = msSince(t);

      deformed = renderView(view, scene, deformedRoute, frame.distanceM, frame.headingRad, o.visibility, shading,
                            deformedBuffers, o.writeFrames && o.annotateFrames ? &deformedSamples : nullptr, gl);
      if (deformed.errors.hasErrors())
        return fail("frame " + std::to_string(fi) + ": " + deformed.errors.joinedErrors());
      if (pastDeformed.size() == 2) deformed.jitterPx = jitterPx(tracked, pastDeformed[0], pastDeformed[1], {view, field});
      pastDeformed.push_back({view, field});
      if (pastDeformed.size() > 2) pastDeformed.pop_front();
      deformedTotals.add(deformed, tilesComplete);

      double total = 0;
      for (const auto& [name, ms] : stage) {
        total += ms;
        deformedTotals.stageMs[name].push_back(ms);
      }
      deformedTotals.deformMs.push_back(total);
      deformJson = {{"timings_ms", stage}, {"deform_ms", total}, {"repaired_samples", update.repairedSamples},
                    {"repair_max", update.repairMax}};
      if (haveLatest) {
        deformedTotals.keyframeMs.push_back(stage["select"] + stage["cdt"] + stage["springs"] + stage["mba_fit"] +
                                            stage["floor"]);
        // The arrangement measured for the newest deformed frame (fi + M, whose field this frame
        // computed): landmarks, their displacement on screen, and the two guarantees.
        deformedTotals.sideViolationsMax = std::max(deformedTotals.sideViolationsMax, latest.sideViolations);
        deformedTotals.foldOversMax = std::max(deformedTotals.foldOversMax, latest.foldOvers);
        deformedTotals.sideViolationsTotal += latest.sideViolations;
        deformedTotals.foldOversTotal += latest.foldOvers;
        deformedTotals.displacementMedian.push_back(latest.displacementPxMedian);
        deformedTotals.displacementMax = std::max(deformedTotals.displacementMax, latest.displacementPxMax);
        deformJson["arranged_frame"] = latestKey;
        deformJson["landmarks"] = {{"terrain", latest.terrainLandmarks}, {"road", latest.roadLandmarks},
                                   {"edges", latest.edges}};
        deformJson["landmark_displacement_px"] = {{"median", latest.displacementPxMedian},
                                                  {"max", latest.displacementPxMax}};
        deformJson["side_violations"] = latest.sideViolations;
        deformJson["fold_overs"] = latest.foldOvers;
        deformJson["fallbacks"] = latest.fallbacks;
        deformJson["fit_max_residual"] = latest.fitMaxResidual;
        deformJson["floor_samples"] = latest.floorSamples;
        deformJson["floor_max"] = latest.floorMax;
      }
    }

    if ((wantPerspective && !perspective.terrainDrawn) || (wantDeformed && !deformed.terrainDrawn))
      ++framesWithoutTerrain;


    if (web != nullptr) {
      const WebFrame wf{.index = fi,
                        .timeS = frame.timeS,
                        .distanceM = frame.distanceM,
                        .car = frame.car,
                        .headingRad = frame.headingRad,
                        .camera = view,
                        .tiles = visibleLevelZero,
                        .field = field ? &*field : nullptr,
                        .placedRoute = wantDeformed ? &deformedRoute : nullptr};
      if (const ErrorList e = web->addFrame(wf); e.hasErrors()) return fail(e.joinedErrors());
    }

    // The frame image: one view, or both side by side (perspective left), each labelled with its
    // name and visible fraction (drive_labels.h), the frame and its km in the bottom-right corner.
    t = Clock::now();
    if (o.writeFrames) {
      const std::string path = (o.outDir / "frames" / frameName(fi)).string();
      const int scale = labelScale(view.height);
      if (wantPerspective && o.annotateFrames)
        drawViewLabel(perspectiveBuffers.color, labelOf("perspective", perspective, !tilesComplete), scale);
      if (wantDeformed && o.annotateFrames)
        drawViewLabel(deformedBuffers.color, labelOf("occlusion-free", deformed, !tilesComplete), scale);
      Image image =
          wantPerspective && wantDeformed ? sideBySide(perspectiveBuffers.color, deformedBuffers.color) : Image{};
      Image& shown = wantPerspective && wantDeformed ? image
                     : wantDeformed                  ? deformedBuffers.color
                                                     : perspectiveBuffers.color;
      if (o.annotateFrames) drawFramePosition(shown, fi, frame.distanceM, scale);
      writePng(path, shown);
    }
    const double writeMs = msSince(t);

    // A snapshot of the drawn terrain, the route ahead and the camera, for glTF viewers.
    if (o.exportGlbEvery > 0 && fi % o.exportGlbEvery == 0) {
      GlbScene scene;
      static const std::map<std::string, std::vector<float>> kUndeformed;
      const auto& meshesFrom = wantDeformed ? deformedXyz : kUndeformed;
      for (const auto& tile : visible) {
        const auto it = meshesFrom.find(tileName(tile->address));
        const std::span<const float> xyz = it != meshesFrom.end() ? std::span<const float>(it->second)
                                                                  : std::span<const float>(tile->positions);
        scene.meshes.push_back({"terrain_" + tileName(tile->address), xyz, tile->normals, tile->texcoords,
                                tile->indices, tile->texturePng, {0.8f, 0.8f, 0.75f, 1.0f}, true});
      }
      const Route& shown = wantDeformed ? deformedRoute : route;
      scene.lines.push_back({"route", {routeSlice(shown, frame.distanceM, frame.distanceM + o.visibility.lookAheadM)}});
      scene.camera = view;
      char name[32];
      std::snprintf(name, sizeof name, "%05d.glb", fi);
      const ErrorList e = writeSceneGlb(o.outDir / "glb" / name, scene);
      if (e.hasErrors()) return fail(e.joinedErrors());
      ++glbWritten;
    }

    json missing = json::array();
    for (const auto& a : got.missing) missing.push_back(tileName(a));
    const ViewFrame& main = wantDeformed ? deformed : perspective;
    FrameBrief brief;
    brief.index = fi;
    brief.distanceM = frame.distanceM;
    brief.timeS = frame.timeS;
    if (wantPerspective) brief.perspective = perspective.fraction();
    if (wantDeformed) brief.occlusionFree = deformed.fraction();
    brief.tilesComplete = tilesComplete;
    briefs.push_back(brief);
    json frameJson = visibilityJson(main);
    frameJson.update(json{
        {"index", fi},
        {"time_s", frame.timeS},
        {"distance_m", frame.distanceM},
        {"tiles_complete", tilesComplete},
        {"timings_ms",
         {{"cull", cullMs},
          {"decode_wait", waitMs},
          {"render", perspective.renderMs + deformed.renderMs},
          {"metrics", perspective.metricsMs + deformed.metricsMs},
          {"write_png", writeMs}}},
        {"camera",
         {{"frame",
           "tileset ENU (metres, z up); view and projection column-major, OpenGL clip "
           "space; screen pixels x right, y down"},
          {"eye", {view.eye[0], view.eye[1], view.eye[2]}},
          {"view", matrixJson(view.view)},
          {"projection", matrixJson(view.projection)},
          {"viewport", {0, 0, view.width, view.height}}}},
        {"tiles_drawn", visible.size()},
        {"coarse_tiles_drawn", coarseDrawn},
        {"triangles_drawn", trianglesDrawn},
        {"skirt_triangles_drawn", skirtTriangles},
        {"distant_tiles_drawn", distantLayer.size()},
        {"distant_tiles_in_field", distantInField},
        {"selection", wanted.selection ? json{{"triangles", wanted.selection->triangles},
                                              {"level_zero_area_triangles", wanted.selection->levelZeroAreaTriangles},
                                              {"largest_pixel_error", wanted.selection->largestPixelError},
                                              {"culled", wanted.selection->culled}}
                                       : json(nullptr)},
        {"tile_names",
         [&] {
           json names = json::array();
           for (const auto& tile : visible) names.push_back(tileName(tile->address));
           return names;
         }()},
        {"missing_tiles", missing},
        {"errors", got.errors.errors}});
    if (wantPerspective) {
      frameJson["perspective"] = visibilityJson(perspective);
      frameJson["perspective"]["timings_ms"] = {{"render", perspective.renderMs}, {"metrics", perspective.metricsMs}};
    }
    if (wantDeformed) {
      json d = visibilityJson(deformed);
      d.update(deformJson);
      d["timings_ms"]["render"] = deformed.renderMs;
      d["timings_ms"]["metrics"] = deformed.metricsMs;
      frameJson["occlusion_free"] = d;
    }
    if (!variationalJson.is_null()) frameJson["variational"] = variationalJson;
    framesOut << frameJson.dump() << "\n";
  }
  framesOut.close();

  const CacheStats cache = stream.stats();
  DriveSummary& s = result.value.emplace();
  s.frames = frameCount;
  s.routeLengthM = route.lengthM;
  s.lookAheadM = o.visibility.lookAheadM;
  if (wantPerspective) s.perspective = perspectiveTotals.summary();
  if (wantDeformed) s.occlusionFree = deformedTotals.summary();
  const ModeSummary& mainSummary = wantDeformed ? s.occlusionFree : s.perspective;
  s.visibleMean = mainSummary.visibleMean;
  s.visibleMin = mainSummary.visibleMin;
  s.framesWithMissingTiles = framesWithMissing;
  s.framesWithoutTerrain = framesWithoutTerrain;
  s.errors = errorCount;
  s.firstError = firstError;
  s.warnings = routeWarnings;
  s.problems = untrustedDriveProblems(frameCount, framesWithoutTerrain, o.maxNoTerrainShare, errorCount, firstError);
  json summary = {{"frames", s.frames},
                  {"route_length_m", s.routeLengthM},
                  {"route_from_node", from},
                  {"route_to_node", to},
                  {"route_file", o.ends.routeFile.string()},
                  {"warnings", routeWarnings},
                  {"mode", wantPerspective && wantDeformed ? "both"
                           : wantDeformed                  ? "occlusion-free"
                                                           : "perspective"},
                  {"look_ahead_m", s.lookAheadM},
                  {"route_visible_fraction_mean", optionalJson(s.visibleMean)},
                  {"route_visible_fraction_min", optionalJson(s.visibleMin)},
                  {"frames_measured", mainSummary.framesMeasured},
                  {"frames_with_missing_tiles", framesWithMissing},
                  {"frames_without_terrain", framesWithoutTerrain},
                  {"max_no_terrain_share", o.maxNoTerrainShare},
                  {"tile_errors", errorCount},
                  {"deform_errors", deformErrors},
                  {"glb_written", glbWritten},
                  {"problems", s.problems}};
  summary["renderer"] = gl != nullptr ? "gl" : "cpu";
  if (gl != nullptr) summary["gl_device"] = s.glDevice = gl->deviceLine();
  if (wantPerspective) summary["perspective"] = summaryJson(s.perspective, perspectiveTotals, false);
  if (wantDeformed) summary["occlusion_free"] = summaryJson(s.occlusionFree, deformedTotals, true);
  if (o.solver == DriveSolver::Variational) {
    VariationalSummary& v = s.variational;
    v.every = o.variationalEvery;
    v.frames = static_cast<int>(variationalVisible.size());
    v.failed = variationalFailed;
    for (double f : variationalVisible) {
      v.visibleMean += f / std::max(1, v.frames);
      v.visibleMin = std::min(v.visibleMin, f);
    }
    v.solveMsMedian = median(variationalSolveMs);
    summary["variational"] = {{"frames", v.frames},
                              {"failed", v.failed},
                              {"every", o.variationalEvery},
                              {"route_visible_fraction_mean", v.visibleMean},
                              {"route_visible_fraction_min", v.visibleMin},
                              {"solve_ms_median", v.solveMsMedian}};
  }
  json metrics = {{"summary", summary},
                  {"cache",
                   {{"hits", cache.hits},
                    {"misses", cache.misses},
                    {"evictions", cache.evictions},
                    {"failed", cache.failed},
                    {"peak_bytes", cache.peakBytes},
                    {"budget_bytes", o.cache.budgetBytes}}}};
  s.metrics = o.outDir / "metrics.json";
  {
    std::ofstream out(s.metrics);
    std::string head = metrics.dump(1);
    head.pop_back();  // the closing brace: the frames array follows
    while (!head.empty() && (head.back() == '\n' || head.back() == ' ')) head.pop_back();
    out << head << ",\n \"frames\": [\n";
    std::ifstream in(framesPath);
    std::string line;
    bool first = true;
    while (std::getline(in, line)) {
      out << (first ? "  " : ",\n  ") << line;
      first = false;
    }
    out << "\n ]\n}\n";
  }
  std::filesystem::remove(framesPath, ec);
  if (web != nullptr) {
    if (const ErrorList e = web->finish(s.metrics); e.hasErrors()) {
      result.value.reset();  // no summary: the drive failed
      return fail(e.joinedErrors());
    }
    s.web = o.exportWebDir;
  }

  // The report: the chart, the frames below the perspective view, the worst frames with stills.
  ReportInput report;
  report.summary = summaryParagraph(s);
  report.problems = s.problems;
  report.frames = std::move(briefs);
  report.perspective = wantPerspective;
  report.occlusionFree = wantDeformed;
  if (o.writeFrames) report.framesDir = o.outDir / "frames";
  ReportOptions reportOptions = o.report;
  reportOptions.lookAheadM = o.visibility.lookAheadM;
  s.report = o.outDir / "report.html";
  std::ofstream(s.report) << reportHtml(report, reportOptions);

  if (o.writeFrames && o.writeVideo && std::system("command -v ffmpeg >/dev/null 2>&1") == 0) {
    const std::string command = "ffmpeg -loglevel error -y -framerate " + std::to_string(o.drive.framesPerSecond) +
                                " -i '" + (o.outDir / "frames" / "%05d.png").string() +
                                "' -c:v libx264 -pix_fmt yuv420p -movflags +faststart '" +
                                (o.outDir / "drive.mp4").string() + "'";
    if (std::system(command.c_str()) == 0) s.video = o.outDir / "drive.mp4";
  }
  return result;
}

}  // namespace clearroute::tools
