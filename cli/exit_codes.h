// The process exit codes of every clearroute tool (clearroute-bake, -synth, -panorama, -drive):
// one table, one failure class per code, documented once in README.md ("Exit codes"). A tool
// prints one line on stderr naming the file or option and the problem, and exits with the code
// of its class. Header-only; the runtime library never exits, so it does not use this table.
#pragma once

namespace clearroute::cli {

enum class ExitCode : int {
  Ok = 0,
  Internal = 1,           ///< a bug or an unexpected library failure
  Usage = 2,              ///< bad command line or option value (also --help/--version misuse)
  InputMissing = 3,       ///< an input file, directory or URL does not exist or cannot be read
  NotARaster = 4,         ///< an input is not a raster GDAL can read (or not a regular file)
  NoCrs = 5,              ///< an input raster has no coordinate reference system or georeference
  AllNodata = 6,          ///< the DEM holds no valid height in the baked area
  EmptyIntersection = 7,  ///< the data and the requested area or view do not overlap
  OutputUnwritable = 8,   ///< the output directory or a file in it cannot be written
  BadData = 9,            ///< an input is readable but unusable (a void too large, a non-finite height,
                          ///< a corrupt tile, no route between the given points)
  RoadsUnreadable = 10,   ///< the road file is not a readable or usable OSM or vector file
  RoadsNoCrs = 11,        ///< a vector road layer has no coordinate reference system
  RoadsEmpty = 12,        ///< the road file is empty or holds no drivable road
  UntrustedDrive = 13,    ///< the drive wrote its outputs, but its measurements cannot be trusted
                          ///< (too many frames without terrain, tiles rejected)
  NoGlDisplay = 14,       ///< --renderer gl: no EGL display or OpenGL ES 3.0 context can be had
};

/// The code as the int main() returns.
constexpr int exitStatus(ExitCode code) {
  return static_cast<int>(code);
}

}  // namespace clearroute::cli
