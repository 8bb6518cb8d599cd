#include "write_tileset.h"

#include "paint_texture.h"

#include "bake_error.h"

#include <nlohmann/json.hpp>

#include <algorithm>
#include <map>

namespace clearroute::bake {
namespace {

using nlohmann::json;
using Matrix = ColumnMajor4;

json box(const std::array<double, 3>& lo, const std::array<double, 3>& hi) {
  const double c[3] = {(lo[0] + hi[0]) / 2, (lo[1] + hi[1]) / 2, (lo[2] + hi[2]) / 2};
  const double h[3] = {(hi[0] - lo[0]) / 2, (hi[1] - lo[1]) / 2, (hi[2] - lo[2]) / 2};
  return {c[0], c[1], c[2], h[0], 0.0, 0.0, 0.0, h[1], 0.0, 0.0, 0.0, h[2]};
}

// A tile's frame to ECEF: its ENU axes, and the exact lattice origin as the translation.
Matrix tileTransform(const TileRecord& t) {
  Matrix m = LocalFrame(ecefToGeodetic(t.origin)).enuToEcefColumnMajor();
  m[12] = t.origin.x;
  m[13] = t.origin.y;
  m[14] = t.origin.z;
  return m;
}

// inverse(a) * b for rigid transforms (a's 3x3 part a rotation).
Matrix relative(const Matrix& a, const Matrix& b) { return multiply(rigidInverse(a), b); }


// The tree of the pyramid: each tile with its children (the tiles of the level below inside it).
struct Node {
  const TileRecord* record = nullptr;  // null: the content-less root
  Matrix transform{};                  // to ECEF
  std::vector<Node> children;
  std::array<double, 3> lo{}, hi{};    // bounds in this node's frame, children's boxes included
  // The record's measured error, raised to its children's where one of them measured more: 3D
  // Tiles needs errors that never grow towards the leaves (a refinement must not get worse).
  double geometricErrorM = 0;
};

void growBox(Node& parent, const Node& child) {
  // The child's box corners in the parent's frame: a parent's box must hold its children's.
  for (int corner = 0; corner < 8; ++corner) {
    const std::array<double, 3> p = {(corner & 1) ? child.hi[0] : child.lo[0], (corner & 2) ? child.hi[1] : child.lo[1],
                                     (corner & 4) ? child.hi[2] : child.lo[2]};
    const auto q = transformPoint(relative(parent.transform, child.transform), p);
    for (int a = 0; a < 3; ++a) {
      parent.lo[a] = std::min(parent.lo[a], q[a]);
      parent.hi[a] = std::max(parent.hi[a], q[a]);
    }
  }
}

json nodeJson(const Node& node, const Matrix& parentTransform, double rootError) {
  json j;
  j["transform"] = relative(parentTransform, node.transform);
  j["boundingVolume"] = {{"box", box(node.lo, node.hi)}};
  if (node.record) {
    const TileRecord& t = *node.record;
    j["geometricError"] = node.geometricErrorM;
    // The tile's integrity record: the runtime and `inspect` check the file against it. Its
    // bake_id is the tile's fingerprint (fingerprint_tile.h), which the GLB carries too.
    const json integrity = {{"bake_id", t.fingerprint}, {"sha256", t.sha256}, {"bytes", t.bytes}};
    j["content"] = {{"uri", "tiles/" + tileName(t.address) + ".glb"}, {"extras", {{"clearroute", integrity}}}};
    json meta = {{"tile", {t.address.x, t.address.y}}, {"level", t.address.level}, {"triangles", t.triangles}};
    if (t.partial) meta["partial"] = true;
    j["extras"] = {{"clearroute", meta}};
  } else {
    j["geometricError"] = rootError;
  }
  if (!node.children.empty()) {
    j["children"] = json::array();
    for (const Node& c : node.children) j["children"].push_back(nodeJson(c, node.transform, rootError));
  }
  return j;
}

}  // namespace

std::string bakeParameters(const BakeSettings& settings, const GridPlan& plan) {
  const TextureStyle style;
  json bake = {
      {"grid_spacing_m", settings.gridSpacingM},
      {"tile_cells", settings.tileCells},
      {"crs", plan.crsName},
      {"position_step_m", settings.positionStepM},
      {"normal_bits", settings.normalBits},
      {"texcoord_bits", settings.texcoordBits},
      {"void_search_cells", settings.voidSearchCells},
      {"texture",
       {{"kind", "hypsometric-tint+hillshade"},
        {"sun_azimuth_deg", style.sunAzimuthDeg},
        {"sun_elevation_deg", style.sunElevationDeg},
        {"ambient", style.ambient}}},
  };
  // Draco bakes keep the parameters (and so the bake ids) they had before the codec was a choice.
  if (settings.codec == TileCodec::Draco) {
    bake["draco"] = {
        {"connectivity", settings.dracoConnectivity == DracoConnectivity::Sequential ? "sequential" : "edgebreaker"},
        {"normal_prediction", settings.dracoNormalPrediction ? "difference" : "none"}};
  } else {
    bake["codec"] = "meshopt";
  }
  if (!settings.roadsPath.empty()) {
    const RoadLandmarkOptions& ro = settings.roadLandmarks;
    // "drape" names the rule that puts road polylines on the mesh (place_roads.h); it is part of
    // the bake's identity, so --resume does not keep tiles whose roads were draped otherwise.
    bake["roads"] = json::parse(roadLandmarkParametersJson(ro));
    bake["roads"]["highway_classes"] = settings.roadOptions.highwayClasses;
    bake["roads"]["drape"] = "mesh-triangle-crossings";
  }
  bake["pyramid"] = {{"levels", settings.levels},
                     {"simplify", settings.simplify == SimplifyMethod::Meshopt    ? "meshoptimizer"
                                  : settings.simplify == SimplifyMethod::OpenMesh ? "openmesh"
                                                                                   : "grid"},
                     {"max_error_cells", settings.lodMaxErrorCells},
                     {"skirt_cells", settings.skirtCells}};
  bake["terrain_landmarks"] = json::parse(terrainLandmarkParametersJson(settings.silhouettes));
  return bake.dump();
}

std::string roadLandmarkParametersJson(const RoadLandmarkOptions& ro) {
  return json{{"resample_step_m", ro.resampleStepM},
              {"smoothing_sigma_m", ro.smoothingSigmaM},
              {"min_curvature_per_m", ro.minCurvature},
              {"extremum_prominence", ro.extremumProminence},
              {"inflection_hysteresis_per_m", ro.inflectionHysteresis},
              {"min_inflection_separation_m", ro.minInflectionSeparationM},
              {"min_bend_turn_deg", ro.minBendTurnDeg},
              {"end_margin_m", ro.endMarginM}}
      .dump();
}

std::string terrainLandmarkParametersJson(const SilhouetteOptions& so) {
  return json{{"direction_count", so.directionCount},
              {"min_elevation_deg", so.minElevationDeg},
              {"max_elevation_deg", so.maxElevationDeg},
              {"smoothing_sigma_m", so.smoothingSigmaM},
              {"min_spacing_m", so.minSpacingM}}
      .dump();
}

namespace {

// The extras' "bake" object: the identity's parameters plus what selected the tiles.
json bakeExtras(const TilesetContent& content) {
  json bake = json::parse(content.bakeParametersJson);
  const BakeSettings& s = *content.settings;
  bake["crs_requested"] = s.crs.empty() ? "auto" : s.crs;
  bake["bbox_deg"] = s.bboxDeg ? json(*s.bboxDeg) : json(nullptr);
  return bake;
}

}  // namespace

std::string makeTilesetJson(const TilesetContent& content) {
  const GridPlan& plan = *content.plan;
  const double tileSizeM = plan.tileCells * plan.spacingM;

  // The pyramid, bottom-up: every tile under its parent (the tile of the level above holding it).
  std::map<std::uint64_t, Node> byAddress;
  int top = 0;
  for (const TileRecord& t : content.tiles) top = std::max(top, t.address.level);
  std::vector<std::vector<const TileRecord*>> levels(static_cast<std::size_t>(top) + 1);
  for (const TileRecord& t : content.tiles) levels[static_cast<std::size_t>(t.address.level)].push_back(&t);
  std::vector<Node> pending;  // the finished nodes of the level below
  for (int level = 0; level <= top; ++level) {
    std::map<std::uint64_t, Node> nodes;
    std::vector<std::uint64_t> order;
    for (const TileRecord* t : levels[static_cast<std::size_t>(level)]) {
      Node n;
      n.record = t;
      n.transform = tileTransform(*t);
      n.lo = t->bounds.min;
      n.hi = t->bounds.max;
      n.geometricErrorM = t->geometricErrorM;
      nodes.emplace(tileKey(t->address), std::move(n));
      order.push_back(tileKey(t->address));
    }
    // A tile goes under its ancestor of this level. Where the level has no tile there (its range
    // is one row or column of the level's vertices: no cell, no tile), it waits for the next.
    std::vector<Node> waiting;
    for (Node& child : pending) {
      const TileAddress a = child.record->address;
      const int up = level - a.level;
      const auto it = nodes.find(tileKey({a.x >> up, a.y >> up, level}));
      if (it == nodes.end()) {
        waiting.push_back(std::move(child));
        continue;
      }
      growBox(it->second, child);
      it->second.geometricErrorM = std::max(it->second.geometricErrorM, child.geometricErrorM);
      it->second.children.push_back(std::move(child));
    }
    pending = std::move(waiting);
    for (const std::uint64_t k : order) pending.push_back(std::move(nodes.at(k)));
  }
  // One tile on top: the root. Otherwise (no pyramid, or tiles left beside the top one) a
  // content-less root in the tileset's frame, its error at least its children's.
  Node root;
  if (pending.size() == 1) {
    root = std::move(pending.front());
  } else {
    root.transform = plan.frame.enuToEcefColumnMajor();
    root.lo = {1e300, 1e300, 1e300};
    root.hi = {-1e300, -1e300, -1e300};
    root.geometricErrorM = tileSizeM;
    for (Node& n : pending) {
      growBox(root, n);
      root.geometricErrorM = std::max(root.geometricErrorM, n.geometricErrorM);
      root.children.push_back(std::move(n));
    }
  }
  constexpr Matrix kIdentity = {1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1};
  const double rootError = root.geometricErrorM;
  json rootJson = nodeJson(root, kIdentity, rootError);
  rootJson["refine"] = "REPLACE";

  json inputs = json::array();
  for (const InputRecord& in : content.inputs)
    inputs.push_back({{"path", in.path}, {"bytes", in.bytes}, {"sha256", in.sha256}});

  const Geodetic& o = plan.frame.origin();
  const BakeReport& r = content.report;
  json meta = {
      {"format_version", tileFormatVersion(content.settings->codec)},
      {"generator", "clearroute-bake 0.1.0"},
      {"bake_id", content.bakeId},
      {"frame",
       {{"kind", "ENU"},
        {"origin", {{"lat_deg", o.latDeg}, {"lon_deg", o.lonDeg}, {"height_m", o.heightM}}},
        {"gltf_up_axis", "Y"},
        {"description",
         "The tileset's own east-north-up frame, tangent to the WGS84 ellipsoid at origin: the frame of "
         "routing_graph.bin and the runtime's default. Tiles carry their own frames (schemas/tile-format.md)."}}},
      {"crs", {{"name", plan.crsName}, {"wkt", plan.crsWkt}}},
      {"vertical_datum", content.dem->verticalDatum + "; heights are stored unchanged as heights above the ellipsoid"},
      {"grid",
       {{"spacing_m", plan.spacingM},
        {"origin_m", {0.0, 0.0}},
        {"tile_cells", plan.tileCells},
        {"vertex_range", {plan.data.i0, plan.data.j0, plan.data.i1, plan.data.j1}},
        {"levels", top + 1}}},
      {"quantization",
       {{"position_step_m", plan.positionStepM},
        {"normal_bits", content.settings->normalBits},
        {"texcoord_bits", content.settings->texcoordBits}}},
      {"bake", bakeExtras(content)},
      // Bit k of a terrain landmark's view mask is direction k: unit ENU vectors along which
      // the camera looks (downwards), Takahashi et al. 2006, Sec. 4.2.
      {"view_directions", content.settings->silhouettes.directionCount > 0
                              ? json(sampleViewDirections(content.settings->silhouettes))
                              : json::array()},
      {"inputs", inputs},
      {"statistics",
       {{"source_posts", r.sourcePosts},
        {"source_void_posts", r.sourceVoidPosts},
        {"grid_vertices", r.gridVertices},
        {"filled_vertices", r.filledVertices},
        {"terrain_landmarks", r.terrainLandmarks},
        {"height_min_m", r.heightMinM},
        {"height_max_m", r.heightMaxM}}},
  };

  if (content.routingGraph) {
    const auto& k = r.roadLandmarksByKind;
    meta["roads"] = {{"ways", r.roadWays},
                     {"ways_clipped", r.roadWaysClipped},
                     {"length_km", r.roadKm},
                     {"length_clipped_km", r.roadKmClipped},
                     {"junctions", r.junctions},
                     {"dead_ends", r.deadEnds},
                     {"tunnel_edges", r.tunnelEdges},
                     {"road_landmarks",
                      {{"curvature_extremum", k[1]}, {"inflection", k[2]}, {"dead_end", k[3]}, {"junction", k[4]}}},
                     {"routing_graph",
                      {{"uri", content.routingGraph->path},
                       {"bytes", content.routingGraph->bytes},
                       {"sha256", content.routingGraph->sha256},
                       {"directed_edges", content.routingGraphEdges},
                       {"format", "schemas/routing-graph.md"}}}};
  }
  json tileset = {
      {"asset", {{"version", "1.1"}, {"generator", "clearroute-bake 0.1.0"}}},
      {"geometricError", rootError},
      {"root", rootJson},
      {"extras", {{"clearroute", meta}}},
  };
  return tileset.dump(1) + "\n";
}

}  // namespace clearroute::bake
