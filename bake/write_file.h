// Stage helper "write_file": every output file is written under a unique temporary name in its
// final directory, flushed to disk (fsync) and renamed into place, so a reader (or a killed bake,
// or a power loss once the directory is synced too) never sees a partial file.
#pragma once

#include <cstdint>
#include <filesystem>
#include <span>
#include <string_view>
#include <vector>

namespace clearroute::bake {

/// The whole file, or empty when it cannot be read (callers then report what they expected).
std::vector<std::uint8_t> readFileBytes(const std::filesystem::path& path);

/// Suffix of temporary files; a new bake removes leftovers with it.
inline constexpr std::string_view kTempSuffix = ".partial";

/// A temporary name beside `path` that no other thread or process uses: `path.PID-N.partial`.
std::filesystem::path temporaryPath(const std::filesystem::path& path);

/// Writes `bytes` to `path` atomically: a temporaryPath(), written, fsync'ed, renamed over
/// `path`. The rename is durable only once the directory is synced too (syncDirectory).
/// Thread-safe for distinct paths. Throws BakeError(OutputUnwritable).
void writeFileAtomically(const std::filesystem::path& path, std::span<const std::uint8_t> bytes);
void writeFileAtomically(const std::filesystem::path& path, std::string_view text);

/// fsync of a directory: the renames and links made in it survive a power loss. Throws
/// BakeError(OutputUnwritable).
void syncDirectory(const std::filesystem::path& dir);

/// Creates `dir` (and parents) and proves it writable. Throws BakeError(OutputUnwritable).
void ensureWritableDirectory(const std::filesystem::path& dir);

/// Removes leftover temporary files of an interrupted bake under `dir`.
void removeTemporaryFiles(const std::filesystem::path& dir);

}  // namespace clearroute::bake
