// Stage "open_dem": open the input rasters (one file or a mosaic), check them, and scan the posts
// under the bake grid once for the height range, voids and implausible heights. Streaming: the
// scan reads strips, never the whole raster.
//
// Inputs are files or GDAL virtual file system paths (/vsigzip/, /vsizip/, /vsicurl/, ...;
// input_file.h); anything else that is not a regular file (a FIFO, a device) is refused unopened.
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

/// Which heights are plausible, metres. Valid posts outside [minPlausibleM, maxPlausibleM] are
/// counted and warned about (and kept); when they are more than maxImplausibleShare of the valid
/// posts, the raster is not a DEM in metres (random bytes, another unit or scale) and the scan
/// fails.
struct HeightChecks {
  double minPlausibleM = -500;       ///< below the Dead Sea shore (-430 m), room for datum offsets
  double maxPlausibleM = 9000;       ///< above Everest (8849 m)
  double maxImplausibleShare = 0.5;  ///< "most of the DEM"
};

/// Source posts (pixels): columns x0 .. x0 + width - 1, rows y0 .. y0 + height - 1.
struct PostWindow {
  int x0 = 0, y0 = 0, width = 0, height = 0;
};

/// Streaming statistics over the posts of a window.
struct DemStats {
  PostWindow window;                  ///< the posts scanned
  std::int64_t posts = 0;             ///< window.width * window.height
  std::int64_t voidPosts = 0;         ///< of which nodata
  double minM = 0, maxM = 0;          ///< valid heights, metres
  std::int64_t implausiblePosts = 0;  ///< valid posts outside the HeightChecks range
  int firstImplausibleX = -1, firstImplausibleY = -1;  ///< the first of them (column, row of the raster)
  double firstImplausibleM = 0;
  /// Valid posts per square bin of kLandBinPosts x kLandBinPosts posts of the window, row-major
  /// from its first row (landBinsX bins a row): where the land is, for balancing shards
  /// (plan_shards.h).
  std::vector<std::int64_t> landPostsByBin;
  int landBinsX = 0, landBinsY = 0;
};

/// Side of DemStats' land bins, in posts.
inline constexpr int kLandBinPosts = 16;

/// Opens and checks the inputs. Throws BakeError: InputMissing (no such file, or unreadable),
/// NotARaster (not a raster, a directory, a FIFO or device, rotated), NoCrs.
DemSource openDem(const std::vector<std::filesystem::path>& paths);

/// The posts the bake reads for a grid (the grid of plan_grid.h: vertex (i, j) at CRS metres
/// originE + i * spacingM, originN + j * spacingM of the CRS crsWkt): every post bilinear
/// sampling of any grid vertex touches, with a margin of two posts, clipped to the raster.
/// Throws BakeError(Internal) when the CRS cannot be transformed to the DEM's.
PostWindow postsUnderGrid(const DemSource& dem, const std::string& crsWkt, double originE, double originN,
                          double spacingM, int verticesX, int verticesY);

/// Reads the posts of `window` once in strips. Throws BakeError: AllNodata when none is valid,
/// BadData at the first non-finite height ("non-finite height at (x, y)") and when more than
/// checks.maxImplausibleShare of the valid posts are implausible.
DemStats scanDem(const DemSource& dem, const PostWindow& window, const HeightChecks& checks);

/// The whole raster, with the default HeightChecks.
DemStats scanDem(const DemSource& dem);

/// True when `raw` (a value read from the band) is a void.
inline bool isVoid(const DemSource& dem, double raw) {
  return raw != raw || (dem.hasNodata && raw == dem.nodata);  // NaN is always a void
}

}  // namespace clearroute::bake
