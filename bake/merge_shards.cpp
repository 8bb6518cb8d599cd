// Stage "merge_shards" (merge_shards.h).
#include "merge_shards.h"

#include "bake_blocks.h"
#include "bake_error.h"
#include "check_settings.h"
#include "checksum.h"
#include "finish_bake.h"
#include "keep_tiles.h"
#include "lock_output.h"
#include "plan_shards.h"
#include "prepare_bake.h"
#include "progress.h"
#include "publish_bake.h"
#include "shard_files.h"

#include <clearroute/sha256.h>

#include <chrono>
#include <fstream>
#include <set>
#include <sstream>
#include <system_error>
#include <tuple>

namespace clearroute::bake {
namespace {

constexpr const char* kStage = "merge_shards";

std::string readText(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream text;
  text << in.rdbuf();
  return text.str();
}

// A shard that passed every check: its manifest and its directory.
struct CheckedShard {
  std::filesystem::path dir;
  ShardManifest manifest;
};

CheckedShard checkShard(const ShardPlan& plan, int index) {
  const std::filesystem::path dir = shardDirectory(plan.settings.outDir, index);
  const std::string shard = "shard " + std::to_string(index) + " of " + std::to_string(plan.shardCount);
  auto fail = [&](ExitCode code, const std::string& what) {
    throw BakeError(code, kStage, dir.string(), shard + ": " + what);
  };
  if (!std::filesystem::is_directory(dir))
    fail(ExitCode::InputMissing,
         "missing (not baked yet, or it failed): run clearroute-bake tiles --shard " + std::to_string(index));
  const std::filesystem::path manifestPath = dir / kShardManifestName;
  if (!std::filesystem::is_regular_file(manifestPath))
    fail(ExitCode::InputMissing,
         "incomplete: no " + std::string(kShardManifestName) + " (still running, or killed); bake it again");
  CheckedShard checked{dir, parseShardManifest(readText(manifestPath), manifestPath)};
  const ShardManifest& m = checked.manifest;
  if (m.planSha256 != plan.sha256)
    fail(ExitCode::BadData, "baked from another plan (plan_sha256 " + m.planSha256.substr(0, 12) + "..., this plan's " +
                                plan.sha256.substr(0, 12) + "...)");
  if (m.shard != index) fail(ExitCode::BadData, "its manifest says it is shard " + std::to_string(m.shard));
  if (m.inputs.size() != plan.inputs.size()) fail(ExitCode::BadData, "baked from other inputs (another list of files)");
  for (std::size_t k = 0; k < m.inputs.size(); ++k)
    if (m.inputs[k].path != plan.inputs[k].path || m.inputs[k].bytes != plan.inputs[k].bytes ||
        m.inputs[k].sha256 != plan.inputs[k].sha256)
      fail(ExitCode::BadData,
           "baked from other inputs: " + m.inputs[k].path + " (" + std::to_string(m.inputs[k].bytes) +
               " bytes, SHA-256 " + m.inputs[k].sha256.substr(0, 12) + "...) is not the plan's " + plan.inputs[k].path +
               " (" + std::to_string(plan.inputs[k].bytes) + " bytes, " + plan.inputs[k].sha256.substr(0, 12) + "...)");
  if (m.bakeId != plan.bakeId) fail(ExitCode::BadData, "baked with another bake id");
  // Its level-0 tiles are the plan's, and every file is the one its record describes.
  std::set<std::pair<int, int>> expected, found;
  for (const TileBlock& b : plan.shards[static_cast<std::size_t>(index)])
    for (const TileAddress& t : b.tiles) expected.insert({t.x, t.y});
  for (const TileRecord& r : m.tiles) {
    if (r.address.level < 0 || r.address.level > plan.blockLevel)
      fail(ExitCode::BadData,
           "tile " + tileName(r.address) + " is not of levels 0 .. " + std::to_string(plan.blockLevel));
    if (r.address.level == 0) found.insert({r.address.x, r.address.y});
    const std::filesystem::path file = dir / "tiles" / (tileName(r.address) + ".glb");
    std::error_code ec;
    const auto bytes = std::filesystem::file_size(file, ec);
    if (ec) fail(ExitCode::BadData, "tile " + tileName(r.address) + ".glb is missing");
    if (bytes != r.bytes || sha256File(file) != r.sha256)
      fail(ExitCode::BadData, "tile " + tileName(r.address) + ".glb differs from its record (" + std::to_string(bytes) +
                                  " bytes, recorded " + std::to_string(r.bytes) + "; size or SHA-256)");
  }
  if (found != expected) fail(ExitCode::BadData, "its level-0 tiles are not the ones the plan gives it");
  const std::filesystem::path shares = dir / kShardSharesName;
  std::error_code ec;
  const auto bytes = std::filesystem::file_size(shares, ec);
  if (ec || bytes != m.sharesBytes || sha256File(shares) != m.sharesSha256)
    fail(ExitCode::BadData, std::string(kShardSharesName) + " is missing or differs from its record");
  return checked;
}

// `to` as a hard link to `from` (the same bytes, no copy), or a copy where links cannot be made.
void linkOrCopy(const std::filesystem::path& from, const std::filesystem::path& to) {
  std::error_code ec;
  std::filesystem::create_hard_link(from, to, ec);
  if (!ec) return;
  std::filesystem::copy_file(from, to, std::filesystem::copy_options::overwrite_existing, ec);
  if (ec)
    throw BakeError(ExitCode::OutputUnwritable, kStage, to.string(),
                    "cannot link or copy " + from.string() + ": " + ec.message());
}

}  // namespace

BakeReport mergeShards(const std::filesystem::path& planPath, int threads, bool progressBar, bool quiet) {
  const auto start = std::chrono::steady_clock::now();
  setUpGdal();

  // 1. The plan, the inputs and every shard, before anything is written.
  const ShardPlan plan = readPlan(planPath);
  checkSettings(plan.settings);
  checkInputsAgainstPlan(plan, planPath);
  std::vector<CheckedShard> shards;
  for (int k = 0; k < plan.shardCount; ++k) shards.push_back(checkShard(plan, k));
  DemSource dem = openDem(plan.settings.demPaths);
  const OutputLock lock = lockOutput(plan.settings.outDir);

  // 2. The bake as the shards prepared it (the routing graph needs the draped network).
  const PreparedBake bake = prepareBake(plan.settings, std::move(dem), true);
  checkPreparedAgainstPlan(plan, bake, planPath);

  // 3. The shards' tiles into the staging directory, their shares into memory.
  const Staging staging = prepareStaging(plan.settings.outDir, false);
  makeLevelDirectories(staging.tilesDir(), bake.topLevel);
  BakedTiles baked;
  for (const CheckedShard& s : shards) {
    for (const TileRecord& r : s.manifest.tiles) {
      const std::string file = tileName(r.address) + ".glb";
      linkOrCopy(s.dir / "tiles" / file, staging.tilesDir() / file);
      baked.records.push_back(r);
      baked.kept.push_back(0);
    }
    const std::filesystem::path sharesPath = s.dir / kShardSharesName;
    const std::string bytes = readText(sharesPath);
    for (LevelGrid& g :
         parseLevelGrids({reinterpret_cast<const std::uint8_t*>(bytes.data()), bytes.size()}, sharesPath))
      baked.shares[{g.address.y, g.address.x}].push_back(std::move(g));
  }

  // 4. The levels above S, the routing graph and tileset.json; then publish.
  KeptTiles journal(staging, false);
  Progress progress(
      plan.blockLevel >= bake.topLevel ? 0 : tilesAtLevels(bake.plan.tiles, plan.blockLevel + 1, bake.topLevel),
      progressBar, quiet);
  TileBaker baker(bake, staging.tilesDir(), journal, progress, workerThreads(threads));
  BakeReport report = finishBake(bake, plan.blockLevel, std::move(baked), baker, progress, staging);
  report.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return report;
}

}  // namespace clearroute::bake
