// clearroute-bake: the one exception type of the bake, and its exit codes.
//
// Error policy (bake): every stage reports a failure by throwing BakeError with its context
// (stage, file, tile). main() catches it once, prints one line naming the file and the problem,
// and exits with the failure class's code. Because every file is written atomically and
// tileset.json last, a failed bake never leaves a half-written file behind.
#pragma once

#include <stdexcept>
#include <string>

namespace clearroute::bake {

/// Process exit codes, one per failure class. Documented in README.md.
enum class ExitCode : int {
  Ok = 0,
  Internal = 1,           ///< a bug or an unexpected library failure
  Usage = 2,              ///< bad command line or option value
  InputMissing = 3,       ///< an input file does not exist or cannot be read
  NotARaster = 4,         ///< an input is not a raster GDAL can read
  NoCrs = 5,              ///< an input raster has no coordinate reference system
  AllNodata = 6,          ///< the DEM holds no valid height in the baked area
  EmptyIntersection = 7,  ///< the requested area and the DEM do not overlap
  OutputUnwritable = 8,   ///< the output directory or a file in it cannot be written
  BadData = 9,            ///< the input is readable but unusable (for example a void too large to fill)
  // Road input (stage read_roads; a missing road file is InputMissing). See read_roads.h:
  // isRoadInputError() lets the bake downgrade these to warnings.
  RoadsUnreadable = 10,   ///< the road file is not a readable OSM or vector file (corrupt PBF/XML, unknown format)
  RoadsNoCrs = 11,        ///< a vector road layer has no coordinate reference system
  RoadsEmpty = 12,        ///< the road file is empty or holds no drivable road
};

class BakeError : public std::runtime_error {
 public:
  BakeError(ExitCode code, std::string stage, std::string file, const std::string& message,
            std::string tile = {})
      : std::runtime_error(format(file, message, stage, tile)),
        code_(code), stage_(std::move(stage)), file_(std::move(file)), tile_(std::move(tile)) {}

  [[nodiscard]] ExitCode code() const { return code_; }
  [[nodiscard]] const std::string& stage() const { return stage_; }
  [[nodiscard]] const std::string& file() const { return file_; }
  [[nodiscard]] const std::string& tile() const { return tile_; }

 private:
  static std::string format(const std::string& file, const std::string& message, const std::string& stage,
                            const std::string& tile) {
    std::string s = file.empty() ? message : file + ": " + message;
    s += " (stage " + stage;
    if (!tile.empty()) s += ", tile " + tile;
    return s + ")";
  }

  ExitCode code_;
  std::string stage_;
  std::string file_;
  std::string tile_;
};

}  // namespace clearroute::bake
