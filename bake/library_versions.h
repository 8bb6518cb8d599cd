// The versions of the libraries the bake's library links, for the tools' --version
// (clearroute-bake, clearroute-panorama): the run-time version where the library reports one,
// else the one compiled against.
#pragma once

#include "library_version.h"

namespace clearroute::bake {

/// GDAL, PROJ, libosmium, GeographicLib, oneTBB, OpenImageIO, OpenSSL. Thread-safe.
cli::LibraryVersions bakeLibraryVersions();

}  // namespace clearroute::bake
