#include "keep_tiles.h"

#include "bake_error.h"
#include "encode_tile.h"
#include "write_file.h"

#include <clearroute/glb.h>
#include <clearroute/sha256.h>
#include <clearroute/tile_cache.h>
#include <clearroute/tileset.h>

#include <nlohmann/json.hpp>

#include <fcntl.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <fstream>
#include <sstream>

namespace clearroute::bake {
namespace {

constexpr const char* kStage = "keep_tiles";

// The record of a tile that decodes, is the tile we want (in its own lattice frame) and carries
// `fingerprint` as its bake_id.
std::optional<TileRecord> decodedRecord(const std::vector<std::uint8_t>& bytes, TileAddress address,
                                        const std::string& fingerprint) {
  const auto tile = decodeTile(bytes);
  if (!tile.ok() || tile.value->address != address || tile.value->bakeId != fingerprint ||
      tile.value->frame.kind != TileFrame::Kind::EcefOffset)
    return std::nullopt;
  const auto glb = parseGlb(bytes);
  if (!glb.ok()) return std::nullopt;
  TileRecord record;
  record.address = address;
  record.bytes = bytes.size();
  record.sha256 = sha256Hex(bytes);
  record.fingerprint = fingerprint;
  record.decodedBytes = tileByteSize(*tile.value);
  record.terrainLandmarks = static_cast<std::int64_t>(tile.value->terrainLandmarks.size());
  try {
    const auto meta = nlohmann::json::parse(glb.value->json)["asset"]["extras"]["clearroute"];
    record.filledVertices = meta["filled_vertices"].get<std::int64_t>();
    record.geometricErrorM = meta["geometric_error_m"].get<double>();
    record.partial = meta.value("partial", false);
  } catch (const std::exception&) {
    return std::nullopt;
  }
  // The same floats and the same frame the writer measured its bounds on.
  record.origin = tile.value->frame.ecefOrigin;
  record.bounds = tileBounds(tile.value->positions, LocalFrame(ecefToGeodetic(record.origin)));
  record.triangles = static_cast<std::int64_t>(tile.value->triangleCount());
  return record;
}

std::string journalLine(const std::string& fingerprint, TileAddress a, std::uint64_t bytes, const std::string& sha256) {
  return fingerprint + " " + std::to_string(a.level) + " " + std::to_string(a.x) + " " + std::to_string(a.y) + " " +
         std::to_string(bytes) + " " + sha256 + "\n";
}

}  // namespace

KeptTiles::KeptTiles(const Staging& staging, bool resume) : staging_(staging) {
  if (!resume) return;
  // The journal: later lines win; a torn last line (a killed bake) does not parse and is skipped.
  std::ifstream journal(staging.dir / kJournalFileName);
  for (std::string line; std::getline(journal, line);) {
    std::istringstream in(line);
    std::string id, sha;
    int level = 0, x = 0, y = 0;
    std::uint64_t bytes = 0;
    if (in >> id >> level >> x >> y >> bytes >> sha && isSha256Hex(id) && isSha256Hex(sha))
      staged_[{level, x, y}] = {id, bytes, sha};
  }
  // The previous bake, whatever its inputs and settings: the tiles it records a fingerprint and a
  // hash of (a tile of another fingerprint is not kept).
  const std::vector<std::uint8_t> text = readFileBytes(staging.outDir / "tileset.json");
  const auto tileset = parseTileset(std::string_view(reinterpret_cast<const char*>(text.data()), text.size()));
  if (!tileset.ok()) return;
  for (const auto* list : {&tileset.value->tiles, &tileset.value->coarseTiles})
    for (const TilesetTile& t : *list)
      if (isSha256Hex(t.bakeId) && !t.sha256.empty() && t.bytes > 0)
        previous_[{t.address.level, t.address.x, t.address.y}] = {t.bakeId, t.bytes, t.sha256};
}

std::optional<TileRecord> KeptTiles::verified(const std::filesystem::path& path, TileAddress address,
                                              const FileRecord& expected) {
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec) || std::filesystem::file_size(path, ec) != expected.bytes)
    return std::nullopt;
  const std::vector<std::uint8_t> bytes = readFileBytes(path);
  if (bytes.size() != expected.bytes || sha256Hex(bytes) != expected.sha256) return std::nullopt;
  return decodedRecord(bytes, address, expected.fingerprint);
}

std::optional<TileRecord> KeptTiles::keep(TileAddress address, const std::string& fingerprint) {
  const Key key{address.level, address.x, address.y};
  const std::string file = tileName(address) + ".glb";
  const std::filesystem::path stagedPath = staging_.tilesDir() / file;
  if (const auto it = staged_.find(key); it != staged_.end() && it->second.fingerprint == fingerprint)
    if (auto kept = verified(stagedPath, address, it->second)) return kept;
  if (const auto it = previous_.find(key); it != previous_.end() && it->second.fingerprint == fingerprint) {
    const std::filesystem::path previousPath = staging_.outDir / "tiles" / file;
    if (auto kept = verified(previousPath, address, it->second)) {
      // The previous bake's file stays as it is (a reader may be serving it; no one writes a
      // tile in place). The new bake gets a hard link to it: not rewritten, same mtime. Where
      // links are refused, a copy.
      record(*kept);
      std::error_code ec;
      std::filesystem::remove(stagedPath, ec);
      std::filesystem::create_hard_link(previousPath, stagedPath, ec);
      if (ec) writeFileAtomically(stagedPath, readFileBytes(previousPath));
      return kept;
    }
  }
  return std::nullopt;
}

void KeptTiles::record(const TileRecord& tile) {
  const std::string line = journalLine(tile.fingerprint, tile.address, tile.bytes, tile.sha256);
  const std::filesystem::path path = staging_.dir / kJournalFileName;
  const std::lock_guard lock(journalMutex_);
  const int fd = ::open(path.c_str(), O_WRONLY | O_CREAT | O_APPEND | O_CLOEXEC, 0644);
  const bool ok = fd >= 0 && ::write(fd, line.data(), line.size()) == static_cast<ssize_t>(line.size());
  const int error = errno;
  if (fd >= 0) ::close(fd);
  if (!ok)
    throw BakeError(ExitCode::OutputUnwritable, kStage, path.string(),
                    std::string("cannot write: ") + std::strerror(error));
}

}  // namespace clearroute::bake
