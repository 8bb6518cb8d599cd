#include "library_versions.h"

#include <GeographicLib/Config.h>
#include <OpenImageIO/oiioversion.h>
#include <gdal.h>
#include <ogr_srs_api.h>
#include <openssl/crypto.h>
#include <tbb/version.h>
#include <osmium/version.hpp>

#include <string>

namespace clearroute::bake {

cli::LibraryVersions bakeLibraryVersions() {
  int projMajor = 0, projMinor = 0, projPatch = 0;
  OSRGetPROJVersion(&projMajor, &projMinor, &projPatch);
  std::string openssl = OpenSSL_version(OPENSSL_VERSION);  // "OpenSSL 3.0.x 1 Feb 2024"
  if (openssl.rfind("OpenSSL ", 0) == 0) openssl = openssl.substr(8);
  return {{"GDAL", GDALVersionInfo("RELEASE_NAME")},
          {"PROJ", std::to_string(projMajor) + "." + std::to_string(projMinor) + "." + std::to_string(projPatch)},
          {"libosmium", LIBOSMIUM_VERSION_STRING},
          {"GeographicLib", GEOGRAPHICLIB_VERSION_STRING},
          {"oneTBB", TBB_runtime_version()},
          {"OpenImageIO", OIIO_VERSION_STRING},
          {"OpenSSL", openssl}};
}

}  // namespace clearroute::bake
