#include "write_tileset.h"

#include "paint_texture.h"

#include <nlohmann/json.hpp>

namespace clearroute::bake {
namespace {

using nlohmann::json;

json box(const std::array<double, 3>& lo, const std::array<double, 3>& hi) {
  const double c[3] = {(lo[0] + hi[0]) / 2, (lo[1] + hi[1]) / 2, (lo[2] + hi[2]) / 2};
  const double h[3] = {(hi[0] - lo[0]) / 2, (hi[1] - lo[1]) / 2, (hi[2] - lo[2]) / 2};
  return {c[0], c[1], c[2], h[0], 0.0, 0.0, 0.0, h[1], 0.0, 0.0, 0.0, h[2]};
}

}  // namespace

std::string bakeParameters(const BakeSettings& settings, const GridPlan& plan) {
  const TextureStyle style;
  json bake = {
      {"grid_spacing_m", settings.gridSpacingM},
      {"tile_cells", settings.tileCells},
      {"crs_requested", settings.crs},
      {"crs", plan.crsName},
      {"position_step_m", settings.positionStepM},
      {"normal_bits", settings.normalBits},
      {"texcoord_bits", settings.texcoordBits},
      {"draco",
       {{"connectivity", settings.dracoConnectivity == DracoConnectivity::Sequential ? "sequential" : "edgebreaker"},
        {"normal_prediction", settings.dracoNormalPrediction ? "difference" : "none"}}},
      {"void_search_cells", settings.voidSearchCells},
      {"texture",
       {{"kind", "hypsometric-tint+hillshade"},
        {"sun_azimuth_deg", style.sunAzimuthDeg},
        {"sun_elevation_deg", style.sunElevationDeg},
        {"ambient", style.ambient}}},
  };
  bake["bbox_deg"] = settings.bboxDeg ? json(*settings.bboxDeg) : json(nullptr);
  if (!settings.roadsPath.empty()) {
    const RoadLandmarkOptions& ro = settings.roadLandmarks;
    // "drape" names the rule that puts road polylines on the mesh (place_roads.h); it is part of
    // the bake's identity, so --resume does not keep tiles whose roads were draped otherwise.
    bake["roads"] = {{"highway_classes", settings.roadOptions.highwayClasses},
                     {"drape", "mesh-triangle-crossings"},
                     {"resample_step_m", ro.resampleStepM},
                     {"smoothing_sigma_m", ro.smoothingSigmaM},
                     {"min_curvature_per_m", ro.minCurvature},
                     {"extremum_prominence", ro.extremumProminence},
                     {"inflection_hysteresis_per_m", ro.inflectionHysteresis},
                     {"min_inflection_separation_m", ro.minInflectionSeparationM},
                     {"min_bend_turn_deg", ro.minBendTurnDeg},
                     {"end_margin_m", ro.endMarginM}};
  }
  const SilhouetteOptions& so = settings.silhouettes;
  bake["terrain_landmarks"] = {{"direction_count", so.directionCount},
                               {"min_elevation_deg", so.minElevationDeg},
                               {"max_elevation_deg", so.maxElevationDeg},
                               {"smoothing_sigma_m", so.smoothingSigmaM},
                               {"min_spacing_m", so.minSpacingM}};
  return bake.dump();
}

std::string makeTilesetJson(const TilesetContent& content) {
  const GridPlan& plan = *content.plan;
  const double tileSizeM = plan.tileCells * plan.spacingM;

  std::array<double, 3> lo = content.tiles.front().minEnu, hi = content.tiles.front().maxEnu;
  json children = json::array();
  for (const TileRecord& t : content.tiles) {
    for (int a = 0; a < 3; ++a) {
      lo[a] = std::min(lo[a], t.minEnu[a]);
      hi[a] = std::max(hi[a], t.maxEnu[a]);
    }
    // The tile's integrity record: the runtime and `inspect` check the file against it.
    const json integrity = {{"bake_id", content.bakeId}, {"sha256", t.sha256}, {"bytes", t.bytes}};
    children.push_back(
        {{"boundingVolume", {{"box", box(t.minEnu, t.maxEnu)}}},
         {"geometricError", 0.0},
         {"content", {{"uri", "tiles/" + tileName(t.address) + ".glb"}, {"extras", {{"clearroute", integrity}}}}},
         {"extras", {{"clearroute", {{"tile", {t.address.x, t.address.y}}}}}}});
  }

  json inputs = json::array();
  for (const InputRecord& in : content.inputs)
    inputs.push_back({{"path", in.path}, {"bytes", in.bytes}, {"sha256", in.sha256}});

  const Geodetic& o = plan.frame.origin();
  const BakeReport& r = content.report;
  json meta = {
      {"format_version", kTileFormatVersion},
      {"generator", "clearroute-bake 0.1.0"},
      {"bake_id", content.bakeId},
      {"frame",
       {{"kind", "ENU"},
        {"origin", {{"lat_deg", o.latDeg}, {"lon_deg", o.lonDeg}, {"height_m", o.heightM}}},
        {"gltf_up_axis", "Y"},
        {"description",
         "Tile positions are metres in a local east-north-up frame tangent to the WGS84 ellipsoid at "
         "origin; glTF (x, y, z) = (east, up, -north). root.transform maps ENU to ECEF."}}},
      {"crs", {{"name", plan.crsName}, {"wkt", plan.crsWkt}}},
      {"vertical_datum", content.dem->verticalDatum + "; heights are stored unchanged as heights above the ellipsoid"},
      {"grid",
       {{"spacing_m", plan.spacingM},
        {"origin_m", {plan.originE, plan.originN}},
        {"vertices", {plan.verticesX, plan.verticesY}},
        {"tile_cells", plan.tileCells},
        {"tiles", {plan.tilesX, plan.tilesY}}}},
      {"quantization",
       {{"position_step_m", plan.quantization.stepM},
        {"position_bits", plan.quantization.bits},
        {"position_origin", plan.quantization.origin},
        {"position_range_m", plan.quantization.rangeM},
        {"normal_bits", content.settings->normalBits},
        {"texcoord_bits", content.settings->texcoordBits}}},
      {"bake", json::parse(content.bakeParametersJson)},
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
  const auto transform = plan.frame.enuToEcefColumnMajor();
  json tileset = {
      {"asset", {{"version", "1.1"}, {"generator", "clearroute-bake 0.1.0"}}},
      {"geometricError", tileSizeM},
      {"root",
       {{"transform", transform},
        {"boundingVolume", {{"box", box(lo, hi)}}},
        {"geometricError", tileSizeM},
        {"refine", "ADD"},
        {"children", children}}},
      {"extras", {{"clearroute", meta}}},
  };
  return tileset.dump(1) + "\n";
}

}  // namespace clearroute::bake
