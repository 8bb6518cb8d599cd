#include "drive_tool.h"

#include <clearroute/fetch.h>
#include <clearroute/render.h>
#include <clearroute/route.h>
#include <clearroute/routing_graph.h>

#include <nlohmann/json.hpp>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <map>
#include <numbers>

namespace clearroute::tools {
namespace {

using nlohmann::json;
using Clock = std::chrono::steady_clock;

double msSince(Clock::time_point t) { return std::chrono::duration<double, std::milli>(Clock::now() - t).count(); }

// Route points from `from` to `to` metres along the route, for drawing.
std::vector<Enu> routeSlice(const Route& route, double from, double to) {
  std::vector<Enu> out;
  for (std::size_t k = 0; k < route.points.size(); ++k) {
    const double d = route.distanceM[k];
    if (d >= from && d <= to) out.push_back(route.points[k]);
  }
  if (out.size() < 2) out.clear();
  return out;
}

std::string frameName(int index) {
  char name[32];
  std::snprintf(name, sizeof name, "%05d.png", index);
  return name;
}

// Tile-level frustum culling: a tile is skipped when all 8 corners of its box lie outside the
// same clip plane (left, right, bottom, top, near or far). The renderer culls per triangle too;
// this saves it the tiles behind and beside the camera.
bool boxInView(const CameraView& view, const std::array<double, 12>& box) {
  const Mat4 m = multiply(view.projection, view.view);
  int outside[6] = {0, 0, 0, 0, 0, 0};
  for (int corner = 0; corner < 8; ++corner) {
    double p[3];
    for (int a = 0; a < 3; ++a)
      p[a] = box[a] + ((corner & 1) ? 1 : -1) * box[3 + a] + ((corner & 2) ? 1 : -1) * box[6 + a] +
             ((corner & 4) ? 1 : -1) * box[9 + a];
    double c[4];
    for (int r = 0; r < 4; ++r) c[r] = m[r] * p[0] + m[4 + r] * p[1] + m[8 + r] * p[2] + m[12 + r];
    outside[0] += c[0] < -c[3];
    outside[1] += c[0] > c[3];
    outside[2] += c[1] < -c[3];
    outside[3] += c[1] > c[3];
    outside[4] += c[2] < -c[3];
    outside[5] += c[2] > c[3];
  }
  for (int plane : outside)
    if (plane == 8) return false;
  return true;
}

json matrixJson(const std::array<double, 16>& m) { return json(std::vector<double>(m.begin(), m.end())); }

// What the report needs of each frame (the full per-frame metrics go straight to the file).
struct FrameBrief {
  double distanceM = 0, visibleFraction = 1;
  int hiddenStretches = 0;
};

// The offline report: an SVG chart of the visible fraction per frame and the worst frames.
std::string reportHtml(const json& summary, const std::vector<FrameBrief>& frames, const std::vector<int>& worst,
                       bool haveFrames) {
  const double w = 900, h = 240;
  std::string points;
  const std::size_t n = frames.size();
  for (std::size_t i = 0; i < n; ++i) {
    const double x = n > 1 ? w * static_cast<double>(i) / static_cast<double>(n - 1) : 0;
    points += std::to_string(x) + "," + std::to_string(h - frames[i].visibleFraction * h) + " ";
  }
  const auto& s = summary;
  std::string html =
      "<!doctype html><html><head><meta charset=\"utf-8\"><title>clearroute drive report</title>"
      "<style>body{font-family:sans-serif;margin:2em}svg{background:#f7f7f7}figure{display:inline-block;margin:.5em}"
      "figcaption{font-size:.85em}</style></head><body><h1>clearroute drive report</h1><p>";
  char line[512];
  std::snprintf(line, sizeof line,
                "%d frames over %.0f m of route. Route visible fraction (3 km ahead): mean %.3f, min %.3f.",
                s["frames"].get<int>(), s["route_length_m"].get<double>(), s["route_visible_fraction_mean"].get<double>(),
                s["route_visible_fraction_min"].get<double>());
  html += line;
  html += "</p><h2>Visible fraction of the route ahead, per frame</h2>";
  html += "<svg width=\"" + std::to_string(int(w)) + "\" height=\"" + std::to_string(int(h) + 20) +
          "\" viewBox=\"0 -10 " + std::to_string(int(w)) + " " + std::to_string(int(h) + 20) + "\">";
  for (double g : {0.0, 0.25, 0.5, 0.75, 1.0})
    html += "<line x1=\"0\" x2=\"" + std::to_string(w) + "\" y1=\"" + std::to_string(h - g * h) + "\" y2=\"" +
            std::to_string(h - g * h) + "\" stroke=\"#ccc\"/><text x=\"2\" y=\"" + std::to_string(h - g * h - 2) +
            "\" font-size=\"10\">" + std::to_string(int(g * 100)) + "%</text>";
  html += "<polyline fill=\"none\" stroke=\"#c00\" stroke-width=\"1.5\" points=\"" + points + "\"/></svg>";
  html += "<h2>Worst frames</h2>";
  for (int i : worst) {
    const FrameBrief& f = frames[static_cast<std::size_t>(i)];
    std::snprintf(line, sizeof line, "frame %d: %.0f m, visible %.2f, %d hidden stretches", i, f.distanceM,
                  f.visibleFraction, f.hiddenStretches);
    html += "<figure>";
    if (haveFrames) html += "<img width=\"320\" src=\"frames/" + frameName(i) + "\">";
    html += std::string("<figcaption>") + line + "</figcaption></figure>";
  }
  html += "</body></html>\n";
  return html;
}

}  // namespace

Result<DriveSummary> runDrive(const DriveToolOptions& o) {
  Result<DriveSummary> result;
  auto fail = [&](const std::string& message) {
    result.errors.addError(message);
    return result;
  };

  // Tileset, cache and routing graph through the same fetcher a head unit would use.
  auto opened = TileStream::open(makeFetcher(o.tiles), o.cache);
  if (!opened.ok()) return fail(o.tiles + ": " + opened.errors.joinedErrors());
  TileStream& stream = **opened.value;
  const TilesetInfo& tileset = stream.tileset();
  auto graphBytes = makeFetcher(o.tiles)->fetch("routing_graph.bin");
  if (!graphBytes.ok()) return fail(o.tiles + ": no routing graph (bake with --roads): " + graphBytes.errors.joinedErrors());
  const auto graph = parseRoutingGraph(*graphBytes.value);
  if (!graph.ok()) return fail(o.tiles + "/routing_graph.bin: " + graph.errors.joinedErrors());

  // The route: node ids, or WGS84 points snapped to the nearest node.
  std::int64_t from = o.ends.fromNode, to = o.ends.toNode;
  if (o.ends.fromPoint && o.ends.toPoint) {
    const auto a = nearestNode(*graph.value, tileset.frame.toEnu(*o.ends.fromPoint));
    const auto b = nearestNode(*graph.value, tileset.frame.toEnu(*o.ends.toPoint));
    if (!a || !b) return fail("the routing graph has no nodes");
    from = graph.value->nodes[*a].id;
    to = graph.value->nodes[*b].id;
  }
  const auto route = findRoute(*graph.value, from, to);
  if (!route.ok()) return fail("no route from node " + std::to_string(from) + " to " + std::to_string(to) + ": " +
                               route.errors.joinedErrors());
  const auto drive = simulateDrive(*route.value, o.drive);
  if (!drive.ok()) return fail(drive.errors.joinedErrors());
  const std::vector<DriveFrame>& frames = *drive.value;
  if (frames.empty()) return fail("the drive has no frames");

  std::map<std::pair<int, int>, const std::array<double, 12>*> boxes;  // tile address -> bounding box, ENU
  for (const TilesetTile& t : tileset.tiles) boxes[{t.address.x, t.address.y}] = &t.box;

  std::error_code ec;
  std::filesystem::create_directories(o.outDir / "frames", ec);
  if (ec) return fail(o.outDir.string() + ": cannot create the output directory: " + ec.message());

  // The baked texture already carries a hillshade; the renderer's own Lambert term only adds the
  // 3D cue of the current view, so it is kept light (a full second shading doubles the contrast
  // and leaves shaded slopes nearly black).
  ShadingOptions shading;
  shading.ambient = 0.65;
  // Per-frame metrics go to a side file as they are made, so memory stays flat over a long drive;
  // metrics.json is assembled from it at the end.
  const std::filesystem::path framesPath = o.outDir / "metrics.frames.partial";
  std::ofstream framesOut(framesPath);
  std::vector<FrameBrief> briefs;
  std::map<std::string, Image> textures;  // decoded once per tile while it stays in view
  FrameBuffers buffers;
  double visibleSum = 0, visibleMin = 1;
  int framesWithMissing = 0, errorCount = 0;
  const int frameCount = o.maxFrames >= 0 ? std::min<int>(o.maxFrames, static_cast<int>(frames.size()))
                                          : static_cast<int>(frames.size());
  for (int fi = 0; fi < frameCount; ++fi) {
    const DriveFrame& frame = frames[static_cast<std::size_t>(fi)];
    auto camera = navigationCamera(o.camera, frame.car, frame.headingRad);
    if (!camera.ok()) return fail(camera.errors.joinedErrors());
    const CameraView& view = *camera.value;

    // cull: the tiles near the car; prefetch those along the next stretch of the route.
    auto t = Clock::now();
    std::vector<TileAddress> wanted;
    for (const TileAddress& a : tilesAround(tileset, frame.car, o.viewRadiusM)) {
      const auto it = boxes.find({a.x, a.y});
      if (it != boxes.end() && boxInView(view, *it->second)) wanted.push_back(a);
    }
    const auto ahead = routeSlice(*route.value, frame.distanceM, frame.distanceM + o.prefetchAheadM);
    if (!ahead.empty()) stream.prefetch(tilesAlong(tileset, ahead, o.prefetchRadiusM));
    const double cullMs = msSince(t);

    t = Clock::now();
    const TileRequestResult got = stream.acquire(wanted);
    const double waitMs = msSince(t);
    errorCount += static_cast<int>(got.errors.errors.size());
    framesWithMissing += got.missing.empty() ? 0 : 1;

    t = Clock::now();
    std::vector<RenderMesh> meshes;
    std::map<std::string, Image> keep;
    for (const auto& tile : got.tiles) {
      const std::string key = tileName(tile->address);
      auto it = textures.find(key);
      if (it == textures.end()) {
        auto image = decodePng(tile->texturePng);
        it = textures.emplace(key, image.ok() ? std::move(*image.value) : Image{}).first;
      }
      keep.emplace(key, std::move(it->second));
    }
    textures = std::move(keep);
    for (const auto& tile : got.tiles) {
      const Image& texture = textures.at(tileName(tile->address));
      meshes.push_back({tile->positions, tile->normals, tile->texcoords, tile->indices,
                        texture.width > 0 ? &texture : nullptr});
    }
    renderTerrain(view, meshes, buffers, shading);
    const double renderTerrainMs = msSince(t);

    t = Clock::now();
    const VisibilityResult vis = measureRouteVisibility(view, buffers, *route.value, frame.distanceM, o.visibility);
    const double metricsMs = msSince(t);

    t = Clock::now();
    std::vector<RenderLine> lines;
    for (const auto& tile : got.tiles)
      for (const auto& road : tile->roads) {
        std::vector<Enu> pts;
        for (const auto& p : road.points) pts.push_back({p[0], p[1], p[2]});
        lines.push_back({std::move(pts), {150, 150, 150}, 1.5, true, o.visibility.depthBiasM});
      }
    lines.push_back({routeSlice(*route.value, 0, frame.distanceM), {150, 200, 255}, 4.0, true, o.visibility.depthBiasM});
    lines.push_back({routeSlice(*route.value, frame.distanceM, route.value->lengthM), {220, 0, 0}, 6.0, true,
                     o.visibility.depthBiasM});
    drawLines(view, lines, buffers);
    drawCar(view, frame.car, frame.headingRad, buffers);
    const double renderMs = renderTerrainMs + msSince(t);
    t = Clock::now();
    if (o.writeFrames) writePng((o.outDir / "frames" / frameName(fi)).string(), buffers.color);
    const double writeMs = msSince(t);

    const double fraction = vis.samples > 0 ? vis.visibleFraction : 1.0;
    visibleSum += fraction;
    visibleMin = std::min(visibleMin, fraction);
    json missing = json::array();
    for (const auto& a : got.missing) missing.push_back(tileName(a));
    briefs.push_back({frame.distanceM, fraction, vis.hiddenStretches});
    const json frameJson =
        {{"index", fi},
         {"time_s", frame.timeS},
         {"distance_m", frame.distanceM},
         {"route_visible_fraction", fraction},
         {"route_samples", vis.samples},
         {"hidden_stretches", vis.hiddenStretches},
         {"first_hidden_m", std::isfinite(vis.firstHiddenDistanceM) && vis.firstHiddenDistanceM >= 0
                                ? json(vis.firstHiddenDistanceM)
                                : json(nullptr)},
         {"timings_ms",
          {{"cull", cullMs}, {"decode_wait", waitMs}, {"render", renderMs}, {"metrics", metricsMs}, {"write_png", writeMs}}},
         {"camera",
          {{"frame", "tileset ENU (metres, z up); view and projection column-major, OpenGL clip space; "
                     "screen pixels x right, y down"},
           {"eye", {view.eye[0], view.eye[1], view.eye[2]}},
           {"view", matrixJson(view.view)},
           {"projection", matrixJson(view.projection)},
           {"viewport", {0, 0, view.width, view.height}}}},
         {"tiles_drawn", got.tiles.size()},
         {"tile_names", [&] {
            json names = json::array();
            for (const auto& tile : got.tiles) names.push_back(tileName(tile->address));
            return names;
          }()},
         {"missing_tiles", missing},
         {"errors", got.errors.errors}};
    framesOut << frameJson.dump() << "\n";
  }
  framesOut.close();

  const CacheStats cache = stream.stats();
  DriveSummary& s = result.value.emplace();
  s.frames = frameCount;
  s.routeLengthM = route.value->lengthM;
  s.visibleMean = visibleSum / frameCount;
  s.visibleMin = visibleMin;
  s.framesWithMissingTiles = framesWithMissing;
  s.errors = errorCount;
  json metrics = {{"summary",
                   {{"frames", s.frames},
                    {"route_length_m", s.routeLengthM},
                    {"route_from_node", from},
                    {"route_to_node", to},
                    {"route_visible_fraction_mean", s.visibleMean},
                    {"route_visible_fraction_min", s.visibleMin},
                    {"frames_with_missing_tiles", framesWithMissing},
                    {"tile_errors", errorCount}}},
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

  std::vector<int> order(static_cast<std::size_t>(frameCount));
  for (int i = 0; i < frameCount; ++i) order[static_cast<std::size_t>(i)] = i;
  std::stable_sort(order.begin(), order.end(), [&](int a, int b) {
    return briefs[static_cast<std::size_t>(a)].visibleFraction < briefs[static_cast<std::size_t>(b)].visibleFraction;
  });
  order.resize(std::min<std::size_t>(order.size(), 6));
  s.report = o.outDir / "report.html";
  std::ofstream(s.report) << reportHtml(metrics["summary"], briefs, order, o.writeFrames);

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
