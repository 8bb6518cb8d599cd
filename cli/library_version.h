// One library as a tool's --version lists it (command_line.h). Header-only, so the bake's library
// can report the libraries it links without depending on CLI11.
#pragma once

#include <string>
#include <vector>

namespace clearroute::cli {

struct LibraryVersion {
  std::string name;     ///< e.g. "GDAL"
  std::string version;  ///< e.g. "3.6.2"
};
using LibraryVersions = std::vector<LibraryVersion>;

}  // namespace clearroute::cli
