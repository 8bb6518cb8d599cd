// Stage "plan_shards" (plan_shards.h): blocks balanced by land, and the plan file.
#include "plan_shards.h"

#include "bake_error.h"
#include "build_pyramid.h"
#include "check_settings.h"
#include "checksum.h"
#include "coordinate_transform.h"
#include "input_file.h"
#include "write_file.h"

#include <nlohmann/json.hpp>

#include <algorithm>
#include <fstream>
#include <map>
#include <set>
#include <sstream>

namespace clearroute::bake {
namespace {

using json = nlohmann::json;
constexpr const char* kStage = "plan_shards";
constexpr const char* kPlanFormat = "clearroute-bake-plan";
constexpr int kPlanVersion = 1;

// The DEM posts with data under each block: every land bin of the scan (open_dem.h) goes to the
// block of the tile that owns its centre.
std::map<std::pair<int, int>, std::int64_t> landByBlock(const PreparedBake& bake, int blockLevel) {
  std::map<std::pair<int, int>, std::int64_t> land;
  const DemStats& s = bake.stats;
  OGRSpatialReference source, target;
  source.importFromWkt(bake.dem.srsWkt.c_str());
  target.importFromWkt(bake.plan.crsWkt.c_str());
  source.SetAxisMappingStrategy(OAMS_TRADITIONAL_GIS_ORDER);
  target.SetAxisMappingStrategy(OAMS_TRADITIONAL_GIS_ORDER);
  TransformPtr toGrid;
  if (!source.IsSame(&target)) {
    toGrid.reset(OGRCreateCoordinateTransformation(&source, &target));
    if (!toGrid)
      throw BakeError(ExitCode::Internal, kStage, bake.dem.displayName, "cannot transform the DEM's CRS to the grid's");
  }
  std::vector<double> xs, ys;
  std::vector<std::int64_t> counts;
  const auto& gt = bake.dem.geoTransform;
  for (int by = 0; by < s.landBinsY; ++by)
    for (int bx = 0; bx < s.landBinsX; ++bx) {
      const std::int64_t n = s.landPostsByBin[static_cast<std::size_t>(by) * static_cast<std::size_t>(s.landBinsX) +
                                              static_cast<std::size_t>(bx)];
      if (n == 0) continue;
      // The bin's centre in the raster's continuous pixel coordinates.
      const double px =
          s.window.x0 + bx * kLandBinPosts + 0.5 * std::min(kLandBinPosts, s.window.width - bx * kLandBinPosts);
      const double py =
          s.window.y0 + by * kLandBinPosts + 0.5 * std::min(kLandBinPosts, s.window.height - by * kLandBinPosts);
      xs.push_back(gt[0] + px * gt[1] + py * gt[2]);
      ys.push_back(gt[3] + px * gt[4] + py * gt[5]);
      counts.push_back(n);
    }
  std::vector<int> ok(xs.size(), 1);
  if (toGrid && !xs.empty()) toGrid->Transform(static_cast<int>(xs.size()), xs.data(), ys.data(), nullptr, ok.data());
  for (std::size_t k = 0; k < xs.size(); ++k) {
    if (!ok[k]) continue;
    const TileAddress b = ancestor(owningTile(bake.plan, xs[k], ys[k]), blockLevel);
    land[{b.y, b.x}] += counts[k];
  }
  return land;
}

json settingsJson(const BakeSettings& s) {
  json dems = json::array();
  for (const auto& p : s.demPaths) dems.push_back(p.string());
  return {
      {"layout", s.layout == BakeLayout::Tileset ? "tileset" : "cesium-terrain"},
      {"bake_dir", s.outDir.string()},
      {"dem", dems},
      {"roads", s.roadsPath.string()},
      {"road_classes", s.roadOptions.highwayClasses},
      {"grid_spacing_m", s.gridSpacingM},
      {"crs", s.crs},
      {"tile_cells", s.tileCells},
      {"bbox_deg", s.bboxDeg ? json(*s.bboxDeg) : json(nullptr)},
      {"position_step_m", s.positionStepM},
      {"codec", s.codec == TileCodec::Draco ? "draco" : "meshopt"},
      {"normal_bits", s.normalBits},
      {"texcoord_bits", s.texcoordBits},
      {"draco_connectivity", s.dracoConnectivity == DracoConnectivity::Sequential ? "sequential" : "edgebreaker"},
      {"draco_normal_prediction", s.dracoNormalPrediction},
      {"void_search_cells", s.voidSearchCells},
      {"road_landmarks", json::parse(roadLandmarkParametersJson(s.roadLandmarks))},
      {"silhouettes", json::parse(terrainLandmarkParametersJson(s.silhouettes))},
      {"tile_budget_mb", s.tileBudgetMb},
      {"levels", s.levels},
      {"simplify", s.simplify == SimplifyMethod::Meshopt    ? "meshopt"
                   : s.simplify == SimplifyMethod::OpenMesh ? "openmesh"
                                                            : "grid"},
      {"lod_max_error_cells", s.lodMaxErrorCells},
      {"skirt_cells", s.skirtCells},
      {"plausible_heights",
       {{"min_m", s.heights.minPlausibleM},
        {"max_m", s.heights.maxPlausibleM},
        {"max_share", s.heights.maxImplausibleShare}}},
      {"max_grid_cells", s.maxGridCells},
  };
}

// One of `names` (the enum's spellings, in order), or a BadData error.
int choice(const json& j, const char* key, std::initializer_list<const char*> names) {
  const std::string v = j.at(key).get<std::string>();
  int k = 0;
  for (const char* n : names) {
    if (v == n) return k;
    ++k;
  }
  throw std::invalid_argument(std::string(key) + ": unknown value '" + v + "'");
}

BakeSettings settingsFrom(const json& j) {
  BakeSettings s;
  s.layout = choice(j, "layout", {"tileset", "cesium-terrain"}) == 0 ? BakeLayout::Tileset : BakeLayout::CesiumTerrain;
  s.outDir = j.at("bake_dir").get<std::string>();
  for (const auto& d : j.at("dem")) s.demPaths.emplace_back(d.get<std::string>());
  s.roadsPath = j.at("roads").get<std::string>();
  s.roadOptions.highwayClasses = j.at("road_classes").get<std::vector<std::string>>();
  s.gridSpacingM = j.at("grid_spacing_m").get<double>();
  s.crs = j.at("crs").get<std::string>();
  s.tileCells = j.at("tile_cells").get<int>();
  if (!j.at("bbox_deg").is_null()) s.bboxDeg = j.at("bbox_deg").get<std::array<double, 4>>();
  s.positionStepM = j.at("position_step_m").get<double>();
  s.codec = choice(j, "codec", {"draco", "meshopt"}) == 0 ? TileCodec::Draco : TileCodec::Meshopt;
  s.normalBits = j.at("normal_bits").get<int>();
  s.texcoordBits = j.at("texcoord_bits").get<int>();
  s.dracoConnectivity = choice(j, "draco_connectivity", {"sequential", "edgebreaker"}) == 0
                            ? DracoConnectivity::Sequential
                            : DracoConnectivity::Edgebreaker;
  s.dracoNormalPrediction = j.at("draco_normal_prediction").get<bool>();
  s.voidSearchCells = j.at("void_search_cells").get<int>();
  const json& r = j.at("road_landmarks");
  s.roadLandmarks.resampleStepM = r.at("resample_step_m").get<double>();
  s.roadLandmarks.smoothingSigmaM = r.at("smoothing_sigma_m").get<double>();
  s.roadLandmarks.minCurvature = r.at("min_curvature_per_m").get<double>();
  s.roadLandmarks.extremumProminence = r.at("extremum_prominence").get<double>();
  s.roadLandmarks.inflectionHysteresis = r.at("inflection_hysteresis_per_m").get<double>();
  s.roadLandmarks.minInflectionSeparationM = r.at("min_inflection_separation_m").get<double>();
  s.roadLandmarks.minBendTurnDeg = r.at("min_bend_turn_deg").get<double>();
  s.roadLandmarks.endMarginM = r.at("end_margin_m").get<double>();
  const json& t = j.at("silhouettes");
  s.silhouettes.directionCount = t.at("direction_count").get<int>();
  s.silhouettes.minElevationDeg = t.at("min_elevation_deg").get<double>();
  s.silhouettes.maxElevationDeg = t.at("max_elevation_deg").get<double>();
  s.silhouettes.smoothingSigmaM = t.at("smoothing_sigma_m").get<double>();
  s.silhouettes.minSpacingM = t.at("min_spacing_m").get<double>();
  s.tileBudgetMb = j.at("tile_budget_mb").get<double>();
  s.levels = j.at("levels").get<int>();
  const int simplify = choice(j, "simplify", {"meshopt", "openmesh", "grid"});
  s.simplify = simplify == 0   ? SimplifyMethod::Meshopt
               : simplify == 1 ? SimplifyMethod::OpenMesh
                               : SimplifyMethod::Grid;
  s.lodMaxErrorCells = j.at("lod_max_error_cells").get<double>();
  s.skirtCells = j.at("skirt_cells").get<double>();
  const json& h = j.at("plausible_heights");
  s.heights.minPlausibleM = h.at("min_m").get<double>();
  s.heights.maxPlausibleM = h.at("max_m").get<double>();
  s.heights.maxImplausibleShare = h.at("max_share").get<double>();
  s.maxGridCells = j.at("max_grid_cells").get<std::int64_t>();
  return s;
}

std::string gridJsonOf(const PreparedBake& bake) {
  const GridPlan& p = bake.plan;
  const Geodetic& o = p.frame.origin();
  return json{{"crs_name", p.crsName},
              {"crs_wkt", p.crsWkt},
              {"spacing_m", p.spacingM},
              {"tile_cells", p.tileCells},
              {"vertex_range", {p.data.i0, p.data.j0, p.data.i1, p.data.j1}},
              {"tile_range", {p.tileRange.x0, p.tileRange.y0, p.tileRange.x1, p.tileRange.y1}},
              {"level0_tiles", p.tiles.size()},
              {"frame_origin", {o.latDeg, o.lonDeg, o.heightM}},
              {"position_step_m", p.positionStepM}}
      .dump();
}

json inputsJson(const std::vector<InputRecord>& inputs) {
  json a = json::array();
  for (const InputRecord& in : inputs) a.push_back({{"path", in.path}, {"bytes", in.bytes}, {"sha256", in.sha256}});
  return a;
}

// The plan's content without its hash: what the hash covers.
json planContent(const ShardPlan& plan) {
  json shards = json::array();
  for (std::size_t k = 0; k < plan.shards.size(); ++k) {
    json blocks = json::array(), tiles = json::array();
    for (const TileBlock& b : plan.shards[k]) {
      blocks.push_back({{"x", b.address.x}, {"y", b.address.y}, {"level", b.address.level}});
      for (const TileAddress& t : b.tiles) tiles.push_back({{"x", t.x}, {"y", t.y}});
    }
    shards.push_back({{"index", k}, {"land_posts", plan.landPosts[k]}, {"blocks", blocks}, {"tiles", tiles}});
  }
  return {{"format", kPlanFormat},
          {"version", kPlanVersion},
          {"settings", settingsJson(plan.settings)},
          {"bake_parameters", json::parse(plan.bakeParametersJson)},
          {"grid", json::parse(plan.gridJson)},
          {"top_level", plan.topLevel},
          {"block_level", plan.blockLevel},
          {"shard_count", plan.shardCount},
          {"bake_id", plan.bakeId},
          {"inputs", inputsJson(plan.inputs)},
          {"shards", shards}};
}

}  // namespace

ShardPlan planShards(const PreparedBake& bake, int shards) {
  ShardPlan plan;
  plan.settings = bake.settings;
  plan.shardCount = shards;
  plan.topLevel = bake.topLevel;
  plan.bakeId = bake.bakeId;
  plan.inputs = bake.inputs;
  plan.bakeParametersJson = bake.bakeParametersJson;
  plan.gridJson = gridJsonOf(bake);
  const int highest = std::min(bake.topLevel, kMaxBlockLevel);
  plan.blockLevel = highest;
  if (shards > 1) {
    plan.blockLevel = 0;
    for (int s = highest; s > 0; --s)
      if (blocksOf(bake.plan.tiles, s).size() >=
          static_cast<std::size_t>(kBlocksPerShard) * static_cast<std::size_t>(shards)) {
        plan.blockLevel = s;
        break;
      }
  }
  std::vector<TileBlock> blocks = blocksOf(bake.plan.tiles, plan.blockLevel);
  const auto land = landByBlock(bake, plan.blockLevel);
  auto landOf = [&](const TileBlock& b) {
    const auto it = land.find({b.address.y, b.address.x});
    return it == land.end() ? std::int64_t{0} : it->second;
  };
  // Largest first (ties by address), each onto the least-loaded shard (ties: the lowest index).
  std::vector<std::size_t> order(blocks.size());
  for (std::size_t k = 0; k < order.size(); ++k) order[k] = k;
  std::stable_sort(order.begin(), order.end(),
                   [&](std::size_t a, std::size_t b) { return landOf(blocks[a]) > landOf(blocks[b]); });
  plan.shards.assign(static_cast<std::size_t>(shards), {});
  plan.landPosts.assign(static_cast<std::size_t>(shards), 0);
  std::vector<std::vector<std::size_t>> chosen(static_cast<std::size_t>(shards));
  for (const std::size_t k : order) {
    const std::size_t s = static_cast<std::size_t>(std::min_element(plan.landPosts.begin(), plan.landPosts.end()) -
                                                   plan.landPosts.begin());
    plan.landPosts[s] += landOf(blocks[k]);
    chosen[s].push_back(k);
  }
  for (std::size_t s = 0; s < chosen.size(); ++s) {
    std::sort(chosen[s].begin(), chosen[s].end());  // blocks by address
    for (const std::size_t k : chosen[s]) plan.shards[s].push_back(blocks[k]);
  }
  return plan;
}

ShardPlan writeShardPlan(BakeSettings settings, int shards, const std::filesystem::path& planPath) {
  if (settings.resume)
    throw BakeError(ExitCode::Usage, kStage, "", "--resume is for single-process bakes; a sharded bake starts whole");
  if (settings.layout != BakeLayout::Tileset)
    throw BakeError(ExitCode::Usage, kStage, "",
                    "--layout cesium-terrain is for single-process bakes; shards bake the tileset layout");
  if (shards < 1 || shards > kMaxShards)
    throw BakeError(ExitCode::Usage, kStage, "",
                    "--shards " + std::to_string(shards) + ": must be 1 .. " + std::to_string(kMaxShards));
  if (settings.outDir.empty()) throw BakeError(ExitCode::Usage, kStage, "", "no --bake-dir given");
  settings.outDir = std::filesystem::absolute(settings.outDir).lexically_normal();
  if (!settings.outDir.has_filename()) settings.outDir = settings.outDir.parent_path();  // no trailing separator
  setUpGdal();
  checkSettings(settings);
  const PreparedBake bake = prepareBake(settings, openDem(settings.demPaths), false);
  ShardPlan plan = planShards(bake, shards);
  const std::string text = planJsonText(plan);
  if (planPath.has_parent_path()) ensureWritableDirectory(planPath.parent_path());
  writeFileAtomically(planPath, text);
  return plan;
}

std::string planJsonText(ShardPlan& plan) {
  json j = planContent(plan);
  plan.sha256 = sha256Text(j.dump());
  j["plan_sha256"] = plan.sha256;
  return j.dump(1) + "\n";
}

ShardPlan readPlan(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw BakeError(ExitCode::InputMissing, kStage, path.string(), "cannot read the plan (no such file?)");
  std::stringstream text;
  text << in.rdbuf();
  ShardPlan plan;
  try {
    json j = json::parse(text.str());
    if (!j.is_object() || j.value("format", "") != kPlanFormat)
      throw BakeError(ExitCode::BadData, kStage, path.string(),
                      "not a clearroute-bake plan (no \"format\": \"clearroute-bake-plan\")");
    if (j.at("version").get<int>() != kPlanVersion)
      throw BakeError(ExitCode::BadData, kStage, path.string(),
                      "plan version " + j.at("version").dump() + ", this clearroute-bake reads version " +
                          std::to_string(kPlanVersion));
    const std::string recorded = j.at("plan_sha256").get<std::string>();
    j.erase("plan_sha256");
    if (sha256Text(j.dump()) != recorded)
      throw BakeError(ExitCode::BadData, kStage, path.string(),
                      "the plan's content does not match its plan_sha256 (edited by hand?); make a new plan with "
                      "clearroute-bake plan");
    plan.sha256 = recorded;
    plan.settings = settingsFrom(j.at("settings"));
    plan.bakeParametersJson = j.at("bake_parameters").dump();
    plan.gridJson = j.at("grid").dump();
    plan.topLevel = j.at("top_level").get<int>();
    plan.blockLevel = j.at("block_level").get<int>();
    plan.shardCount = j.at("shard_count").get<int>();
    plan.bakeId = j.at("bake_id").get<std::string>();
    for (const json& i : j.at("inputs"))
      plan.inputs.push_back(
          {i.at("path").get<std::string>(), i.at("bytes").get<std::uint64_t>(), i.at("sha256").get<std::string>()});
    const json& shards = j.at("shards");
    if (plan.shardCount < 1 || shards.size() != static_cast<std::size_t>(plan.shardCount))
      throw BakeError(ExitCode::BadData, kStage, path.string(), "shard_count does not match the shards listed");
    for (const json& s : shards) {
      std::vector<TileBlock> blocks;
      for (const json& b : s.at("blocks"))
        blocks.push_back({{b.at("x").get<int>(), b.at("y").get<int>(), b.at("level").get<int>()}, {}});
      for (const json& t : s.at("tiles")) {
        const TileAddress a{t.at("x").get<int>(), t.at("y").get<int>(), 0};
        const auto it = std::find_if(blocks.begin(), blocks.end(),
                                     [&](const TileBlock& b) { return ancestor(a, plan.blockLevel) == b.address; });
        if (it == blocks.end())
          throw BakeError(ExitCode::BadData, kStage, path.string(),
                          "tile " + tileName(a) + " lies in none of its shard's blocks");
        it->tiles.push_back(a);
      }
      plan.landPosts.push_back(s.at("land_posts").get<std::int64_t>());
      plan.shards.push_back(std::move(blocks));
    }
  } catch (const json::exception& e) {
    throw BakeError(ExitCode::BadData, kStage, path.string(),
                    std::string("not a valid clearroute-bake plan: ") + e.what());
  } catch (const std::invalid_argument& e) {
    throw BakeError(ExitCode::BadData, kStage, path.string(),
                    std::string("not a valid clearroute-bake plan: ") + e.what());
  }
  return plan;
}

void checkInputsAgainstPlan(const ShardPlan& plan, const std::filesystem::path& planPath) {
  for (const InputRecord& in : plan.inputs) {
    const InputDigest d = digestInput(in.path);
    if (d.bytes != in.bytes || d.sha256 != in.sha256)
      throw BakeError(ExitCode::BadData, kStage, in.path,
                      "this input is not the one the plan " + planPath.string() + " was made from (" +
                          std::to_string(d.bytes) + " bytes, SHA-256 " + d.sha256.substr(0, 12) + "..., the plan's: " +
                          std::to_string(in.bytes) + " bytes, " + in.sha256.substr(0, 12) + "...)");
  }
}

void checkPreparedAgainstPlan(const ShardPlan& plan, const PreparedBake& bake, const std::filesystem::path& planPath) {
  auto differs = [&](const std::string& what) {
    throw BakeError(ExitCode::BadData, kStage, planPath.string(),
                    what +
                        " made here differs from the plan's (another clearroute-bake, GDAL or PROJ version, or other "
                        "inputs?); every shard must run the same build on the same inputs");
  };
  if (inputsJson(bake.inputs) != inputsJson(plan.inputs)) differs("the list of inputs");
  if (gridJsonOf(bake) != plan.gridJson) differs("the CRS or grid");
  if (bake.topLevel != plan.topLevel) differs("the top level");
  if (json::parse(bake.bakeParametersJson) != json::parse(plan.bakeParametersJson)) differs("the bake parameters");
  if (bake.bakeId != plan.bakeId) differs("the bake id");
  // Every level-0 tile of the bake in exactly one shard, in a block of the block level.
  if (plan.blockLevel < 0 || plan.blockLevel > std::min(bake.topLevel, kMaxBlockLevel))
    throw BakeError(ExitCode::BadData, kStage, planPath.string(),
                    "block_level " + std::to_string(plan.blockLevel) + " is out of range");
  std::set<std::pair<int, int>> wanted, listed;
  for (const TileAddress& t : bake.plan.tiles) wanted.insert({t.x, t.y});
  std::size_t count = 0;
  for (const std::vector<TileBlock>& shard : plan.shards)
    for (const TileBlock& b : shard)
      for (const TileAddress& t : b.tiles) {
        listed.insert({t.x, t.y});
        ++count;
      }
  if (listed != wanted || count != wanted.size())
    throw BakeError(ExitCode::BadData, kStage, planPath.string(),
                    "the shards' tiles are not the bake's level-0 tiles, each in one shard");
}

std::filesystem::path shardDirectory(const std::filesystem::path& bakeDir, int index) {
  std::filesystem::path dir = bakeDir;
  dir += ".shards";
  return dir / std::to_string(index);
}

}  // namespace clearroute::bake
