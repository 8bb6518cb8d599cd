// The C API (clearroute.h): a thin facade over TileStream, RouteMatcher and OcclusionFreeView.
// Each function checks its pointers, marshals to the C++ objects and back, and catches every
// exception (none may cross into C); failures leave their message in the thread's last error.
#include <clearroute/clearroute.h>

#include <clearroute/camera.h>
#include <clearroute/drive.h>
#include <clearroute/fetch.h>
#include <clearroute/occlusion_free_view.h>
#include <clearroute/route.h>
#include <clearroute/route_match.h>
#include <clearroute/routing_graph.h>
#include <clearroute/tile_cache.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <exception>
#include <limits>
#include <memory>
#include <new>
#include <string>
#include <vector>

using namespace clearroute;

struct cr_tileset {
  std::string location;
  std::unique_ptr<TileStream> stream;
  RoutingGraph graph;
  std::unique_ptr<RouteMatcher> matcher;  // over `graph`
};

struct cr_view {
  cr_tileset* tileset = nullptr;
  OcclusionFreeViewOptions options;
  double drawRadiusM = 0, prefetchAheadM = 0, prefetchRadiusM = 0;
  std::unique_ptr<OcclusionFreeView> view;  // made by the first route
  double unmatchedM = 0;
  // The last frame's: its tiles (the drawn ones first) and its deformation (owned by `view`).
  std::vector<std::shared_ptr<const TileMesh>> tiles;
  std::size_t drawn = 0;
  const ViewDeformation* deformation = nullptr;
};

namespace {

thread_local std::string lastError;

cr_status fail(cr_status status, std::string message) {
  lastError = std::move(message);
  return status;
}

// Runs `body` (which returns a cr_status), turning any exception into CR_ERROR_INTERNAL.
template <typename Body>
cr_status guarded(const char* function, Body&& body) {
  try {
    return body();
  } catch (const std::bad_alloc&) {
    return fail(CR_ERROR_INTERNAL, std::string(function) + ": out of memory");
  } catch (const std::exception& e) {
    return fail(CR_ERROR_INTERNAL, std::string(function) + ": internal error: " + e.what());
  } catch (...) {
    return fail(CR_ERROR_INTERNAL, std::string(function) + ": internal error");
  }
}

CameraView toCamera(const cr_camera& c) {
  CameraView v;
  std::copy_n(c.view, 16, v.view.begin());
  std::copy_n(c.projection, 16, v.projection.begin());
  std::copy_n(c.eye, 3, v.eye.begin());
  v.width = c.width;
  v.height = c.height;
  v.fovyDeg = c.fovy_deg;
  return v;
}

cr_camera fromCamera(const CameraView& v) {
  cr_camera c{};
  std::copy(v.view.begin(), v.view.end(), c.view);
  std::copy(v.projection.begin(), v.projection.end(), c.projection);
  std::copy(v.eye.begin(), v.eye.end(), c.eye);
  c.width = v.width;
  c.height = v.height;
  c.fovy_deg = v.fovyDeg;
  return c;
}

bool finiteCamera(const cr_camera& c) {
  const auto finite = [](const double* v, int n) { return std::all_of(v, v + n, [](double x) { return std::isfinite(x); }); };
  return finite(c.view, 16) && finite(c.projection, 16) && finite(c.eye, 3) && std::isfinite(c.fovy_deg);
}

cr_status setRoute(cr_view* v, Result<MatchedRoute> matched) {
  if (!matched.ok()) return fail(CR_ERROR_ROUTE, "route: " + matched.errors.joinedErrors());
  double unmatched = 0;
  for (const UnmatchedStretch& s : matched.value->unmatched) unmatched += s.lengthM;
  Route& route = matched.value->route;
  if (!v->view) {
    auto created = OcclusionFreeView::create(v->options, std::move(route), v->tileset->stream->tileset().viewDirections);
    if (!created.ok()) return fail(CR_ERROR_ROUTE, created.errors.joinedErrors());
    v->view = std::move(*created.value);
  } else {
    const ErrorList e = v->view->setRoute(std::move(route));
    if (e.hasErrors()) return fail(CR_ERROR_ROUTE, e.joinedErrors());
  }
  v->unmatchedM = unmatched;
  v->tiles.clear();
  v->drawn = 0;
  v->deformation = nullptr;
  return CR_OK;
}

}  // namespace

extern "C" {

const char* cr_last_error(void) { return lastError.c_str(); }

const char* cr_version(void) { return CLEARROUTE_VERSION_STRING; }

void cr_tileset_options_init(cr_tileset_options* options) {
  if (options == nullptr) return;
  const TileCacheOptions d;
  options->cache_budget_bytes = d.budgetBytes;
  options->loader_threads = d.prefetchThreads;
  options->wait_budget_ms = d.waitBudgetMs;
  options->synchronous = d.synchronous ? 1 : 0;
}

cr_status cr_tileset_open(const char* location, const cr_tileset_options* options, cr_tileset** out) {
  return guarded("cr_tileset_open", [&] {
    if (out != nullptr) *out = nullptr;
    if (out == nullptr || location == nullptr) return fail(CR_ERROR_ARGUMENT, "cr_tileset_open: null argument");
    cr_tileset_options o;
    cr_tileset_options_init(&o);
    if (options != nullptr) o = *options;
    if (!(o.wait_budget_ms >= 0) || !std::isfinite(o.wait_budget_ms))
      return fail(CR_ERROR_ARGUMENT, "cr_tileset_open: wait_budget_ms must be finite and >= 0");
    TileCacheOptions cache;
    cache.budgetBytes = o.cache_budget_bytes;
    cache.prefetchThreads = o.loader_threads;
    cache.waitBudgetMs = o.wait_budget_ms;
    cache.synchronous = o.synchronous != 0;
    auto t = std::make_unique<cr_tileset>();
    t->location = location;
    auto opened = TileStream::open(makeFetcher(t->location), cache);
    if (!opened.ok()) {
      const bool badOptions = cache.budgetBytes == 0 || (!cache.synchronous && cache.prefetchThreads < 1);
      return fail(badOptions ? CR_ERROR_ARGUMENT : CR_ERROR_TILESET, t->location + ": " + opened.errors.joinedErrors());
    }
    t->stream = std::move(*opened.value);
    auto graph = fetchRoutingGraph(t->location);
    if (!graph.ok()) return fail(CR_ERROR_TILESET, graph.errors.joinedErrors());
    t->graph = std::move(*graph.value);
    t->matcher = std::make_unique<RouteMatcher>(t->graph, tilesetExtent(t->stream->tileset()));
    *out = t.release();
    return CR_OK;
  });
}

void cr_tileset_close(cr_tileset* tileset) {
  try {
    delete tileset;
  } catch (...) {
    // Destructors do not throw; nothing may cross into C either way.
  }
}

cr_status cr_tileset_to_enu(const cr_tileset* tileset, double lon_deg, double lat_deg, double height_m,
                            double out_enu[3]) {
  return guarded("cr_tileset_to_enu", [&] {
    if (tileset == nullptr || out_enu == nullptr) return fail(CR_ERROR_ARGUMENT, "cr_tileset_to_enu: null argument");
    if (!std::isfinite(lon_deg) || !std::isfinite(lat_deg) || !std::isfinite(height_m) || std::abs(lat_deg) > 90)
      return fail(CR_ERROR_ARGUMENT, "cr_tileset_to_enu: coordinates not finite or latitude outside [-90, 90]");
    const Enu p = tileset->stream->tileset().frame.toEnu({lat_deg, lon_deg, height_m});
    out_enu[0] = p.e, out_enu[1] = p.n, out_enu[2] = p.u;
    return CR_OK;
  });
}

void cr_view_options_init(cr_view_options* options) {
  if (options == nullptr) return;
  const OcclusionFreeViewOptions d;
  options->frames_per_second = d.framesPerSecond;
  options->tilt_deg = d.camera.tiltDeg;
  options->distance_m = d.camera.distanceM;
  options->fovy_deg = d.camera.fovyDeg;
  options->width = d.camera.width;
  options->height = d.camera.height;
  options->car_screen_fraction = d.camera.carScreenFraction;
  options->heading_smoothing_m = d.camera.headingSmoothingM;
  options->near_m = d.camera.nearM;
  options->far_m = d.camera.farM;
  options->draw_radius_m = 8000;
  options->deform_radius_m = d.deform.selection.region.radiusM;
  options->prefetch_ahead_m = 3000;
  options->prefetch_radius_m = 2000;
}

cr_status cr_view_create(cr_tileset* tileset, const cr_view_options* options, cr_view** out) {
  return guarded("cr_view_create", [&] {
    if (out != nullptr) *out = nullptr;
    if (tileset == nullptr || out == nullptr) return fail(CR_ERROR_ARGUMENT, "cr_view_create: null argument");
    cr_view_options o;
    cr_view_options_init(&o);
    if (options != nullptr) o = *options;
    auto v = std::make_unique<cr_view>();
    v->tileset = tileset;
    OcclusionFreeViewOptions& vo = v->options;
    vo.framesPerSecond = o.frames_per_second;
    vo.camera.tiltDeg = o.tilt_deg;
    vo.camera.distanceM = o.distance_m;
    vo.camera.fovyDeg = o.fovy_deg;
    vo.camera.width = o.width;
    vo.camera.height = o.height;
    vo.camera.carScreenFraction = o.car_screen_fraction;
    vo.camera.headingSmoothingM = o.heading_smoothing_m;
    vo.camera.nearM = o.near_m;
    vo.camera.farM = o.far_m;
    vo.deform.selection.region.radiusM = o.deform_radius_m;
    ErrorList e = validate(vo.deform);
    e.merge(validate(vo.camera));
    if (!(o.frames_per_second > 0) || !std::isfinite(o.frames_per_second))
      e.addError("view: frames_per_second must be finite and > 0");
    const auto nonNegative = [](double x) { return x >= 0 && std::isfinite(x); };
    if (!nonNegative(o.draw_radius_m) || !nonNegative(o.prefetch_ahead_m) || !nonNegative(o.prefetch_radius_m))
      e.addError("view: draw_radius_m, prefetch_ahead_m and prefetch_radius_m must be finite and >= 0");
    if (e.hasErrors()) return fail(CR_ERROR_ARGUMENT, "cr_view_create: " + e.joinedErrors());
    v->drawRadiusM = o.draw_radius_m;
    v->prefetchAheadM = o.prefetch_ahead_m;
    v->prefetchRadiusM = o.prefetch_radius_m;
    *out = v.release();
    return CR_OK;
  });
}

void cr_view_destroy(cr_view* view) {
  try {
    delete view;
  } catch (...) {
    // As cr_tileset_close.
  }
}

cr_status cr_view_set_route_wgs84(cr_view* view, const double* points, size_t point_count, int values_per_point) {
  return guarded("cr_view_set_route_wgs84", [&] {
    if (view == nullptr || (points == nullptr && point_count > 0))
      return fail(CR_ERROR_ARGUMENT, "cr_view_set_route_wgs84: null argument");
    if (values_per_point != 2 && values_per_point != 3)
      return fail(CR_ERROR_ARGUMENT, "cr_view_set_route_wgs84: values_per_point must be 2 or 3");
    if (point_count > kMaxRoutePoints)
      return fail(CR_ERROR_ROUTE, "route: more than " + std::to_string(kMaxRoutePoints) + " points");
    std::vector<Geodetic> line(point_count);
    const std::size_t k = static_cast<std::size_t>(values_per_point);
    for (std::size_t i = 0; i < point_count; ++i)
      line[i] = {points[i * k + 1], points[i * k], k == 3 ? points[i * k + 2] : std::numeric_limits<double>::quiet_NaN()};
    const cr_tileset& t = *view->tileset;
    return setRoute(view, t.matcher->match(line, t.stream->tileset().frame));
  });
}

cr_status cr_view_set_route_enu(cr_view* view, const double* points_enu, size_t point_count) {
  return guarded("cr_view_set_route_enu", [&] {
    if (view == nullptr || (points_enu == nullptr && point_count > 0))
      return fail(CR_ERROR_ARGUMENT, "cr_view_set_route_enu: null argument");
    if (point_count > kMaxRoutePoints)
      return fail(CR_ERROR_ROUTE, "route: more than " + std::to_string(kMaxRoutePoints) + " points");
    std::vector<Enu> line(point_count);
    for (std::size_t i = 0; i < point_count; ++i) line[i] = {points_enu[3 * i], points_enu[3 * i + 1], points_enu[3 * i + 2]};
    return setRoute(view, view->tileset->matcher->match(line));
  });
}

cr_status cr_view_route_length(const cr_view* view, double* length_m) {
  return guarded("cr_view_route_length", [&] {
    if (view == nullptr || length_m == nullptr) return fail(CR_ERROR_ARGUMENT, "cr_view_route_length: null argument");
    if (!view->view) return fail(CR_ERROR_STATE, "cr_view_route_length: no route set");
    *length_m = view->view->route().lengthM;
    return CR_OK;
  });
}

cr_status cr_view_route_unmatched_m(const cr_view* view, double* unmatched_m) {
  return guarded("cr_view_route_unmatched_m", [&] {
    if (view == nullptr || unmatched_m == nullptr)
      return fail(CR_ERROR_ARGUMENT, "cr_view_route_unmatched_m: null argument");
    if (!view->view) return fail(CR_ERROR_STATE, "cr_view_route_unmatched_m: no route set");
    *unmatched_m = view->unmatchedM;
    return CR_OK;
  });
}

cr_status cr_view_route_point(const cr_view* view, double distance_m, double out_enu[3]) {
  return guarded("cr_view_route_point", [&] {
    if (view == nullptr || out_enu == nullptr) return fail(CR_ERROR_ARGUMENT, "cr_view_route_point: null argument");
    if (!std::isfinite(distance_m)) return fail(CR_ERROR_ARGUMENT, "cr_view_route_point: distance not finite");
    if (!view->view) return fail(CR_ERROR_STATE, "cr_view_route_point: no route set");
    const Enu p = pointAtDistance(view->view->route(), distance_m);
    out_enu[0] = p.e, out_enu[1] = p.n, out_enu[2] = p.u;
    return CR_OK;
  });
}

cr_status cr_view_navigation_camera(const cr_view* view, double distance_m, cr_camera* out) {
  return guarded("cr_view_navigation_camera", [&] {
    if (view == nullptr || out == nullptr) return fail(CR_ERROR_ARGUMENT, "cr_view_navigation_camera: null argument");
    if (!view->view) return fail(CR_ERROR_STATE, "cr_view_navigation_camera: no route set");
    const auto camera = navigationCameraOnRoute(view->options.camera, view->view->route(), distance_m);
    if (!camera.ok()) return fail(CR_ERROR_ARGUMENT, "cr_view_navigation_camera: " + camera.errors.joinedErrors());
    *out = fromCamera(*camera.value);
    return CR_OK;
  });
}

cr_status cr_view_update(cr_view* view, const cr_frame* frame, cr_frame_result* result) {
  return guarded("cr_view_update", [&] {
    if (view == nullptr || frame == nullptr) return fail(CR_ERROR_ARGUMENT, "cr_view_update: null argument");
    if (!view->view) return fail(CR_ERROR_STATE, "cr_view_update: no route set");
    const cr_camera& c = frame->camera;
    if (!finiteCamera(c) || !std::isfinite(frame->time_s) || !std::isfinite(frame->car_distance_m) ||
        !(frame->speed_mps >= 0) || !std::isfinite(frame->speed_mps) ||
        !std::all_of(frame->car_enu, frame->car_enu + 3, [](double x) { return std::isfinite(x); }))
      return fail(CR_ERROR_ARGUMENT, "cr_view_update: a number of the frame is not finite (or the speed is negative)");
    if (c.width < 1 || c.height < 1 || c.width > 8192 || c.height > 8192)
      return fail(CR_ERROR_ARGUMENT, "cr_view_update: viewport outside 1 .. 8192 pixels");
    TileStream& stream = *view->tileset->stream;
    const TilesetInfo& tileset = stream.tileset();
    const CameraView camera = toCamera(c);
    const Enu car{frame->car_enu[0], frame->car_enu[1], frame->car_enu[2]};
    const Route& route = view->view->route();

    const FrameTiles wanted = frameTiles(tileset, camera, car, view->drawRadiusM, view->view->wantedRadiusM());
    if (view->prefetchAheadM > 0) {
      const auto ahead = routeSlice(route, frame->car_distance_m, frame->car_distance_m + view->prefetchAheadM);
      if (!ahead.empty()) stream.prefetch(tilesAlong(tileset, ahead, view->prefetchRadiusM));
    }
    TileRequestResult got = stream.acquire(wanted.tiles);
    // The drawn tiles first (acquire keeps the order asked, so they already are).
    view->tiles = std::move(got.tiles);
    view->drawn = 0;
    for (const auto& tile : view->tiles)
      for (std::size_t k = 0; k < wanted.drawn; ++k)
        if (wanted.tiles[k] == tile->address) ++view->drawn;

    ViewFrameInput input;
    input.timeS = frame->time_s;
    input.carDistanceM = frame->car_distance_m;
    input.speedMps = frame->speed_mps;
    input.camera = camera;
    input.car = car;
    input.tiles = view->tiles;
    input.tilesComplete = got.missing.empty();
    const auto t0 = std::chrono::steady_clock::now();
    ViewUpdate update = view->view->update(input);
    const double ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
    view->deformation = update.deformation;

    if (result != nullptr) {
      result->has_field = update.deformation != nullptr ? 1 : 0;
      result->keyframes_made = update.keyframesMade;
      result->side_violations = update.keyframesMade > 0 ? update.newest.sideViolations : 0;
      result->fold_overs = update.keyframesMade > 0 ? update.newest.foldOvers : 0;
      result->tiles = view->tiles.size();
      result->tiles_drawn = view->drawn;
      result->tiles_missing = got.missing.size();
      result->update_ms = ms;
    }
    got.errors.merge(update.errors);
    if (got.errors.hasErrors()) return fail(CR_ERROR_DATA, "cr_view_update: " + got.errors.joinedErrors());
    return CR_OK;
  });
}

cr_status cr_view_field(const cr_view* view, cr_field* out) {
  return guarded("cr_view_field", [&] {
    if (view == nullptr || out == nullptr) return fail(CR_ERROR_ARGUMENT, "cr_view_field: null argument");
    *out = cr_field{};
    const ViewDeformation* d = view->deformation;
    if (d == nullptr) return CR_OK;
    out->nx = d->flattening.nx;
    out->ny = d->flattening.ny;
    out->x0 = d->flattening.x0;
    out->y0 = d->flattening.y0;
    out->step = d->flattening.step;
    out->plane_height_m = d->planeHeightM;
    out->values = d->flattening.v.data();
    out->camera = fromCamera(d->camera);
    return CR_OK;
  });
}

cr_status cr_view_deform_positions(const cr_view* view, const float* in_xyz, float* out_xyz, size_t vertex_count) {
  return guarded("cr_view_deform_positions", [&] {
    if (view == nullptr || (vertex_count > 0 && (in_xyz == nullptr || out_xyz == nullptr)))
      return fail(CR_ERROR_ARGUMENT, "cr_view_deform_positions: null argument");
    if (vertex_count > std::numeric_limits<std::size_t>::max() / 3)
      return fail(CR_ERROR_ARGUMENT, "cr_view_deform_positions: vertex_count too large");
    const std::size_t n = vertex_count * 3;
    if (view->deformation == nullptr) {
      if (out_xyz != in_xyz) std::copy_n(in_xyz, n, out_xyz);
      return CR_OK;
    }
    deformPositions(*view->deformation, std::span<const float>(in_xyz, n), std::span<float>(out_xyz, n));
    return CR_OK;
  });
}

cr_status cr_view_deform_draped(const cr_view* view, const double* in_enu, double* out_enu, size_t point_count) {
  return guarded("cr_view_deform_draped", [&] {
    if (view == nullptr || (point_count > 0 && (in_enu == nullptr || out_enu == nullptr)))
      return fail(CR_ERROR_ARGUMENT, "cr_view_deform_draped: null argument");
    if (point_count > std::numeric_limits<std::size_t>::max() / 3)
      return fail(CR_ERROR_ARGUMENT, "cr_view_deform_draped: point_count too large");
    for (std::size_t i = 0; i < point_count; ++i) {
      const Enu p{in_enu[3 * i], in_enu[3 * i + 1], in_enu[3 * i + 2]};
      const Enu q = view->view ? view->view->deformDraped(p) : p;
      out_enu[3 * i] = q.e, out_enu[3 * i + 1] = q.n, out_enu[3 * i + 2] = q.u;
    }
    return CR_OK;
  });
}

cr_status cr_view_tile_count(const cr_view* view, size_t* count) {
  return guarded("cr_view_tile_count", [&] {
    if (view == nullptr || count == nullptr) return fail(CR_ERROR_ARGUMENT, "cr_view_tile_count: null argument");
    *count = view->tiles.size();
    return CR_OK;
  });
}

cr_status cr_view_tile(const cr_view* view, size_t index, cr_tile* out) {
  return guarded("cr_view_tile", [&] {
    if (view == nullptr || out == nullptr) return fail(CR_ERROR_ARGUMENT, "cr_view_tile: null argument");
    if (index >= view->tiles.size())
      return fail(CR_ERROR_ARGUMENT, "cr_view_tile: index " + std::to_string(index) + " outside the frame's " +
                                         std::to_string(view->tiles.size()) + " tiles");
    const TileMesh& m = *view->tiles[index];
    *out = cr_tile{};
    out->x = m.address.x;
    out->y = m.address.y;
    out->drawn = index < view->drawn ? 1 : 0;
    out->vertex_count = m.vertexCount();
    out->positions = m.positions.data();
    out->normals = m.normals.data();
    out->texcoords = m.texcoords.data();
    out->index_count = m.indices.size();
    out->indices = m.indices.data();
    out->texture_png_bytes = m.texturePng.size();
    out->texture_png = m.texturePng.data();
    return CR_OK;
  });
}

}  // extern "C"
