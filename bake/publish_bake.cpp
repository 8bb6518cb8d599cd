#include "publish_bake.h"

#include "bake_error.h"
#include "keep_tiles.h"
#include "lock_output.h"
#include "write_file.h"
#include "write_routing_graph.h"

#include <fcntl.h>

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <string>
#include <system_error>

namespace clearroute::bake {
namespace {

constexpr const char* kStage = "publish_bake";

[[noreturn]] void fail(const std::filesystem::path& path, const std::string& what) {
  throw BakeError(ExitCode::OutputUnwritable, kStage, path.string(), what);
}

bool isTemporary(const std::string& name) {
  return name.ends_with(kTempSuffix);
}

// The first entry of `outDir` that is not part of a bake, or empty when there is none.
std::string foreignEntry(const std::filesystem::path& outDir) {
  for (const auto& entry : std::filesystem::directory_iterator(outDir)) {
    const std::string name = entry.path().filename().string();
    if (isTemporary(name) || name == kJournalFileName) continue;
    if ((name == "tileset.json" || name == kRoutingGraphFileName) && entry.is_regular_file()) continue;
    // tiles/{level}/{x}_{y}.glb (format 4), tiles/{x}_{y}.glb (formats 1 to 3), and the CesiumJS
    // terrain layout's tiles/{root}/{level}/{x}/{y}.glb and subtrees/.../{y}.subtree.
    if ((name == "tiles" || name == "subtrees") && entry.is_directory()) {
      for (const auto& item : std::filesystem::recursive_directory_iterator(entry.path())) {
        const std::string t = item.path().filename().string();
        const bool number = !t.empty() && t.find_first_not_of("0123456789") == std::string::npos;
        const bool file = item.is_regular_file() && (t.ends_with(".glb") || t.ends_with(".subtree") || isTemporary(t));
        if (!(item.is_directory() ? number : file))
          return std::filesystem::relative(item.path(), outDir).string();
      }
      continue;
    }
    return name;
  }
  return {};
}

void removeAll(const std::filesystem::path& dir) {
  std::error_code ec;
  std::filesystem::remove_all(dir, ec);
  if (ec) fail(dir, "cannot remove: " + ec.message());
}

}  // namespace

Staging prepareStaging(const std::filesystem::path& outDir, bool keepStaged) {
  Staging staging;
  staging.outDir = resolvedOutputDirectory(outDir);
  staging.dir = besideOutput(staging.outDir, ".staging");
  std::error_code ec;
  // A fallback publish (two renames) interrupted between its renames left the previous bake aside.
  const std::filesystem::path aside = besideOutput(staging.outDir, ".previous");
  if (std::filesystem::exists(aside, ec)) {
    if (!std::filesystem::exists(staging.outDir, ec)) {
      std::filesystem::rename(aside, staging.outDir, ec);
      if (ec) fail(aside, "cannot restore the previous bake: " + ec.message());
    } else {
      removeAll(aside);
    }
  }
  if (std::filesystem::exists(staging.outDir, ec)) {
    if (!std::filesystem::is_directory(staging.outDir, ec)) fail(outDir, "exists and is not a directory");
    const std::string foreign = foreignEntry(staging.outDir);
    if (!foreign.empty())
      fail(outDir, "holds '" + foreign +
                       "', which is not part of a clearroute bake; a bake replaces the whole directory, so give "
                       "an empty or new one");
  }
  if (!keepStaged) removeAll(staging.dir);
  ensureWritableDirectory(staging.tilesDir());
  removeTemporaryFiles(staging.dir);
  return staging;
}

void publishBake(const Staging& staging) {
  std::error_code ec;
  std::filesystem::remove(staging.dir / kJournalFileName, ec);
  for (const char* top : {"tiles", "subtrees"})  // their subdirectories: tiles/{level}/, terrain's deeper ones
    for (auto it = std::filesystem::recursive_directory_iterator(staging.dir / top, ec);
         !ec && it != std::filesystem::recursive_directory_iterator(); it.increment(ec))
      if (it->is_directory(ec)) syncDirectory(it->path());
  syncDirectory(staging.tilesDir());
  syncDirectory(staging.dir);
  std::filesystem::path previous;  // where the previous bake is once the new one is in place
  if (std::filesystem::exists(staging.outDir, ec)) {
    if (::renameat2(AT_FDCWD, staging.dir.c_str(), AT_FDCWD, staging.outDir.c_str(), RENAME_EXCHANGE) == 0) {
      previous = staging.dir;
    } else if (errno == EINVAL || errno == ENOSYS || errno == ENOTSUP) {
      previous = besideOutput(staging.outDir, ".previous");
      if (::rename(staging.outDir.c_str(), previous.c_str()) != 0)
        fail(staging.outDir, std::string("cannot move the previous bake aside: ") + std::strerror(errno));
      if (::rename(staging.dir.c_str(), staging.outDir.c_str()) != 0) {
        const int error = errno;
        ::rename(previous.c_str(), staging.outDir.c_str());
        fail(staging.outDir, std::string("cannot move the new bake into place: ") + std::strerror(error));
      }
    } else {
      fail(staging.outDir, std::string("cannot swap the new bake in: ") + std::strerror(errno));
    }
  } else if (::rename(staging.dir.c_str(), staging.outDir.c_str()) != 0) {
    fail(staging.outDir, std::string("cannot move the new bake into place: ") + std::strerror(errno));
  }
  syncDirectory(staging.outDir.parent_path());
  if (!previous.empty()) removeAll(previous);
}

}  // namespace clearroute::bake
