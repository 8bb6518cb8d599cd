// clearroute-bake: the one exception type of the bake, carrying its exit code.
//
// Error policy (bake): every stage reports a failure by throwing BakeError with its context
// (stage, file, tile). main() catches it once, prints one line naming the file and the problem,
// and exits with the failure class's code. Because a bake is built in a staging directory and
// published in one step at the end (publish_bake.h), a failed bake leaves the output directory
// as it was: no half-written file, no mixture of two bakes.
#pragma once

#include "exit_codes.h"

#include <stdexcept>
#include <string>

namespace clearroute::bake {

/// The exit codes are the one table of every tool (exit_codes.h, README "Exit codes"). The road
/// classes (RoadsUnreadable, RoadsNoCrs, RoadsEmpty; a missing road file is InputMissing) are
/// raised by the stage read_roads: isRoadInputError() (read_roads.h) lets the bake downgrade them
/// to warnings, so the terrain is not lost.
using ExitCode = cli::ExitCode;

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
