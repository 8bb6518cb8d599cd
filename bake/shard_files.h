// The files of a shard's work directory (README "Sharded bakes"): DIR.shards/I/ holds the
// shard's tiles (tiles/L/X_Y.glb, levels 0 .. S), shares.bin (the level-S tiles' shares of level
// S + 1, build_pyramid.h's LevelGrids, every byte kept) and manifest.json, written last and
// atomically: a shard without its manifest is incomplete. The manifest records the plan's hash,
// the inputs the shard saw, every tile (as tileset.json will) and the shares file's size and
// SHA-256.
#pragma once

#include "build_pyramid.h"
#include "write_tileset.h"

#include <cstdint>
#include <filesystem>
#include <span>
#include <string>
#include <vector>

namespace clearroute::bake {

inline constexpr const char* kShardManifestName = "manifest.json";
inline constexpr const char* kShardSharesName = "shares.bin";

struct ShardManifest {
  int shard = 0;
  std::string planSha256;
  std::string bakeId;
  std::vector<InputRecord> inputs;
  std::vector<TileRecord> tiles;  ///< every tile the shard wrote (levels 0 .. S)
  std::uint64_t sharesBytes = 0;
  std::string sharesSha256;
};

/// The manifest's JSON text. Pure.
std::string shardManifestText(const ShardManifest& manifest);

/// Parses a manifest. Throws BakeError(BadData) naming `path` when it is not one.
ShardManifest parseShardManifest(const std::string& text, const std::filesystem::path& path);

/// shares.bin: "CRSHARES", format version (u32), count (u32), then each grid: address, range,
/// origin, errors, partial and its arrays, each with its length; little-endian. Pure.
std::vector<std::uint8_t> serializeLevelGrids(std::span<const LevelGrid> grids);

/// The grids of a shares file. Throws BakeError(BadData) naming `path` when the bytes are not a
/// shares file (wrong magic or version, truncated, lengths that disagree with the ranges).
std::vector<LevelGrid> parseLevelGrids(std::span<const std::uint8_t> bytes, const std::filesystem::path& path);

}  // namespace clearroute::bake
