// Stage "open_dem": open the input rasters (one file or a mosaic), check them, and scan them
// once for height range and voids. Streaming: the scan reads strips, never the whole raster.
#pragma once

#include <array>
#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

namespace clearroute::bake {

/// An opened and checked DEM. Holds no GDAL handle: each worker opens `openName` itself,
/// because a GDAL dataset must not be shared between threads.
struct DemSource {
  std::string openName;         ///< what to pass to GDALOpen (the file, or an in-memory VRT mosaic)
  std::string displayName;      ///< for messages: the file, or "mosaic of N files"
  std::string srsWkt;           ///< the source CRS (WKT2)
  std::string driver;           ///< GDAL driver short name of the first input
  std::array<double, 6> geoTransform{};  ///< GDAL geotransform, pixel-is-area convention
  int width = 0, height = 0;    ///< pixels
  bool hasNodata = false;
  double nodata = 0;
  double scale = 1, offset = 0; ///< raw value * scale + offset = height in source units
  double unitToMetre = 1;       ///< source height unit in metres (0.3048 for feet)
  std::string verticalDatum;    ///< as far as known
};

/// Streaming statistics over all valid posts.
struct DemStats {
  std::int64_t posts = 0;
  std::int64_t voidPosts = 0;
  double minM = 0, maxM = 0;  ///< valid heights, metres
};

/// Opens and checks the inputs. Throws BakeError (InputMissing, NotARaster, NoCrs).
DemSource openDem(const std::vector<std::filesystem::path>& paths);

/// Reads the DEM once in strips. Throws BakeError(AllNodata) when nothing is valid.
DemStats scanDem(const DemSource& dem);

/// True when `raw` (a value read from the band) is a void.
inline bool isVoid(const DemSource& dem, double raw) {
  return raw != raw || (dem.hasNodata && raw == dem.nodata);  // NaN is always a void
}

}  // namespace clearroute::bake
