#include "open_dem.h"

#include "bake_error.h"
#include "coordinate_transform.h"
#include "input_file.h"

#include <cpl_vsi.h>
#include <gdal_priv.h>
#include <gdal_utils.h>
#include <ogr_spatialref.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdio>
#include <limits>
#include <memory>
#include <system_error>

namespace clearroute::bake {
namespace {

constexpr const char* kStage = "open_dem";

struct DatasetCloser {
  void operator()(GDALDataset* ds) const { GDALClose(ds); }
};
using DatasetPtr = std::unique_ptr<GDALDataset, DatasetCloser>;

std::string lastGdalError() {
  std::string msg = CPLGetLastErrorMsg();
  return msg.empty() ? std::string("GDAL cannot read it") : msg;
}

DatasetPtr openChecked(const std::filesystem::path& path) {
  switch (inputKind(path)) {
    case InputKind::Missing:
      throw BakeError(ExitCode::InputMissing, kStage, path.string(), "no such file");
    case InputKind::Directory:
      throw BakeError(ExitCode::NotARaster, kStage, path.string(), "is a directory, not a raster");
    case InputKind::Special:
      throw BakeError(ExitCode::NotARaster, kStage, path.string(),
                      "is not a regular file (a FIFO, device or socket); give a file or a GDAL /vsi path");
    case InputKind::RegularFile:
    case InputKind::GdalVirtual:
      break;
  }
  CPLErrorReset();
  DatasetPtr ds(GDALDataset::Open(path.c_str(), GDAL_OF_RASTER | GDAL_OF_READONLY));
  if (!ds) {
    if (VSILFILE* f = VSIFOpenL(path.c_str(), "rb")) {
      VSIFCloseL(f);
      throw BakeError(ExitCode::NotARaster, kStage, path.string(), "not a raster GDAL can read");
    }
    throw BakeError(ExitCode::InputMissing, kStage, path.string(), "cannot be opened: " + lastGdalError());
  }
  if (ds->GetRasterCount() < 1)
    throw BakeError(ExitCode::NotARaster, kStage, path.string(), "has no raster band");
  const OGRSpatialReference* srs = ds->GetSpatialRef();
  if (srs == nullptr || srs->IsEmpty())
    throw BakeError(ExitCode::NoCrs, kStage, path.string(), "has no coordinate reference system");
  double gt[6];
  if (ds->GetGeoTransform(gt) != CE_None)
    throw BakeError(ExitCode::NoCrs, kStage, path.string(), "has no geotransform (not georeferenced)");
  if (gt[2] != 0.0 || gt[4] != 0.0)
    throw BakeError(ExitCode::NotARaster, kStage, path.string(), "rotated geotransforms are not supported");
  return ds;
}

double linearUnitToMetre(const std::string& unit) {
  std::string u = unit;
  std::transform(u.begin(), u.end(), u.begin(), [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  if (u == "ft" || u == "foot" || u == "feet" || u == "international foot") return 0.3048;
  if (u == "us survey foot" || u == "us-ft") return 1200.0 / 3937.0;
  return 1.0;  // "m", "metre", "meter" or unknown: heights are taken as metres
}

}  // namespace

DemSource openDem(const std::vector<std::filesystem::path>& paths) {
  if (paths.empty()) throw BakeError(ExitCode::Usage, kStage, "", "no --dem given");
  std::vector<DatasetPtr> inputs;
  for (const auto& p : paths) inputs.push_back(openChecked(p));

  DemSource dem;
  dem.driver = inputs[0]->GetDriver() ? inputs[0]->GetDriver()->GetDescription() : "";
  if (paths.size() == 1) {
    dem.openName = paths[0].string();
    dem.displayName = paths[0].string();
  } else {
    // A mosaic: one in-memory VRT over all inputs, which every worker can reopen by name.
    const OGRSpatialReference* first = inputs[0]->GetSpatialRef();
    for (std::size_t i = 1; i < inputs.size(); ++i)
      if (!first->IsSame(inputs[i]->GetSpatialRef()))
        throw BakeError(ExitCode::NotARaster, kStage, paths[i].string(),
                        "has a different CRS from " + paths[0].string() + "; a mosaic needs one CRS");
    static std::atomic<int> counter{0};
    dem.openName = "/vsimem/clearroute_mosaic_" + std::to_string(counter++) + ".vrt";
    dem.displayName = "mosaic of " + std::to_string(paths.size()) + " files";
    std::vector<GDALDatasetH> handles;
    for (auto& d : inputs) handles.push_back(GDALDataset::ToHandle(d.get()));
    int usageError = 0;
    GDALDatasetH vrt = GDALBuildVRT(dem.openName.c_str(), static_cast<int>(handles.size()), handles.data(),
                                    nullptr, nullptr, &usageError);
    if (vrt == nullptr)
      throw BakeError(ExitCode::NotARaster, kStage, paths[0].string(), "cannot build a mosaic: " + lastGdalError());
    GDALClose(vrt);
  }

  DatasetPtr ds(GDALDataset::Open(dem.openName.c_str(), GDAL_OF_RASTER | GDAL_OF_READONLY));
  if (!ds) throw BakeError(ExitCode::NotARaster, kStage, dem.displayName, lastGdalError());
  char* wkt = nullptr;
  const char* options[] = {"FORMAT=WKT2_2019", nullptr};
  ds->GetSpatialRef()->exportToWkt(&wkt, options);
  dem.srsWkt = wkt ? wkt : "";
  CPLFree(wkt);
  ds->GetGeoTransform(dem.geoTransform.data());
  dem.width = ds->GetRasterXSize();
  dem.height = ds->GetRasterYSize();
  GDALRasterBand* band = ds->GetRasterBand(1);
  int has = 0;
  dem.nodata = band->GetNoDataValue(&has);
  dem.hasNodata = has != 0;
  dem.scale = band->GetScale(&has);
  if (!has) dem.scale = 1.0;
  dem.offset = band->GetOffset(&has);
  if (!has) dem.offset = 0.0;
  dem.unitToMetre = linearUnitToMetre(band->GetUnitType());

  const OGRSpatialReference* srs = ds->GetSpatialRef();
  if (srs->IsCompound() || srs->IsVertical()) {
    const char* v = srs->GetAttrValue("VERT_CRS");
    if (v == nullptr) v = srs->GetAttrValue("VERT_CS");
    dem.verticalDatum = v ? v : "vertical CRS in source";
  } else if (dem.driver == "SRTMHGT") {
    dem.verticalDatum = "EGM96 geoid (SRTM convention)";
  } else {
    dem.verticalDatum = "unknown (source CRS has no vertical component)";
  }
  return dem;
}

PostWindow postsUnderGrid(const DemSource& dem, const std::string& crsWkt, double originE, double originN,
                          double spacingM, int verticesX, int verticesY) {
  OGRSpatialReference source, target;
  source.importFromWkt(dem.srsWkt.c_str());
  target.importFromWkt(crsWkt.c_str());
  source.SetAxisMappingStrategy(OAMS_TRADITIONAL_GIS_ORDER);
  target.SetAxisMappingStrategy(OAMS_TRADITIONAL_GIS_ORDER);
  TransformPtr toSource;
  if (!source.IsSame(&target)) {
    toSource.reset(OGRCreateCoordinateTransformation(&target, &source));
    if (!toSource) throw BakeError(ExitCode::Internal, kStage, dem.displayName, "cannot transform the grid's CRS to the DEM's");
  }
  // The grid maps smoothly and one to one into the raster, so its image's extremes lie on the
  // image of its boundary: every boundary vertex is enough.
  std::vector<double> xs, ys;
  for (int i = 0; i < verticesX; ++i)
    for (int j : {0, verticesY - 1}) {
      xs.push_back(originE + i * spacingM);
      ys.push_back(originN + j * spacingM);
    }
  for (int j = 0; j < verticesY; ++j)
    for (int i : {0, verticesX - 1}) {
      xs.push_back(originE + i * spacingM);
      ys.push_back(originN + j * spacingM);
    }
  std::vector<int> ok(xs.size(), 1);
  if (toSource) toSource->Transform(static_cast<int>(xs.size()), xs.data(), ys.data(), nullptr, ok.data());
  const auto& gt = dem.geoTransform;
  double fx0 = 1e300, fx1 = -1e300, fy0 = 1e300, fy1 = -1e300;
  for (std::size_t k = 0; k < xs.size(); ++k) {
    if (!ok[k]) continue;
    const double fx = (xs[k] - gt[0]) / gt[1] - 0.5, fy = (ys[k] - gt[3]) / gt[5] - 0.5;  // post coordinates
    fx0 = std::min(fx0, fx);
    fx1 = std::max(fx1, fx);
    fy0 = std::min(fy0, fy);
    fy1 = std::max(fy1, fy);
  }
  if (!(fx0 <= fx1 && fy0 <= fy1)) return {0, 0, dem.width, dem.height};  // nothing projected: the whole raster
  constexpr double kMarginPosts = 2;
  const int c0 = static_cast<int>(std::clamp(std::floor(fx0) - kMarginPosts, 0.0, dem.width - 1.0));
  const int c1 = static_cast<int>(std::clamp(std::ceil(fx1) + kMarginPosts, 0.0, dem.width - 1.0));
  const int r0 = static_cast<int>(std::clamp(std::floor(fy0) - kMarginPosts, 0.0, dem.height - 1.0));
  const int r1 = static_cast<int>(std::clamp(std::ceil(fy1) + kMarginPosts, 0.0, dem.height - 1.0));
  return {c0, r0, c1 - c0 + 1, r1 - r0 + 1};
}

DemStats scanDem(const DemSource& dem) { return scanDem(dem, PostWindow{0, 0, dem.width, dem.height}, HeightChecks{}); }

DemStats scanDem(const DemSource& dem, const PostWindow& window, const HeightChecks& checks) {
  DatasetPtr ds(GDALDataset::Open(dem.openName.c_str(), GDAL_OF_RASTER | GDAL_OF_READONLY));
  if (!ds) throw BakeError(ExitCode::NotARaster, kStage, dem.displayName, lastGdalError());
  GDALRasterBand* band = ds->GetRasterBand(1);
  DemStats stats;
  stats.window = window;
  stats.minM = std::numeric_limits<double>::infinity();
  stats.maxM = -std::numeric_limits<double>::infinity();
  stats.landBinsX = (window.width + kLandBinPosts - 1) / kLandBinPosts;
  stats.landBinsY = (window.height + kLandBinPosts - 1) / kLandBinPosts;
  stats.landPostsByBin.assign(static_cast<std::size_t>(stats.landBinsX) * static_cast<std::size_t>(stats.landBinsY), 0);
  // Strips of about 4 M values keep memory flat whatever the raster size.
  const int w = window.width;
  const int rows = std::max(1, std::min(window.height, (1 << 22) / std::max(1, w)));
  std::vector<double> strip(static_cast<std::size_t>(rows) * static_cast<std::size_t>(w));
  for (int y = 0; y < window.height; y += rows) {
    const int n = std::min(rows, window.height - y);
    if (band->RasterIO(GF_Read, window.x0, window.y0 + y, w, n, strip.data(), w, n, GDT_Float64, 0, 0) != CE_None)
      throw BakeError(ExitCode::NotARaster, kStage, dem.displayName, "read failed: " + lastGdalError());
    const std::size_t count = static_cast<std::size_t>(n) * static_cast<std::size_t>(w);
    for (std::size_t i = 0; i < count; ++i) {
      const double raw = strip[i];
      if (isVoid(dem, raw)) {
        ++stats.voidPosts;
        continue;
      }
      const double h = (raw * dem.scale + dem.offset) * dem.unitToMetre;
      const int px = window.x0 + static_cast<int>(i % static_cast<std::size_t>(w));
      const int py = window.y0 + y + static_cast<int>(i / static_cast<std::size_t>(w));
      if (!std::isfinite(h)) {
        char text[160];
        std::snprintf(text, sizeof text, "non-finite height at (%d, %d): %g (column, row of the raster)", px, py, h);
        throw BakeError(ExitCode::BadData, kStage, dem.displayName, text);
      }
      if (h < checks.minPlausibleM || h > checks.maxPlausibleM) {
        if (stats.implausiblePosts++ == 0) {
          stats.firstImplausibleX = px;
          stats.firstImplausibleY = py;
          stats.firstImplausibleM = h;
        }
      }
      stats.minM = std::min(stats.minM, h);
      stats.maxM = std::max(stats.maxM, h);
      ++stats.landPostsByBin[static_cast<std::size_t>((py - window.y0) / kLandBinPosts) *
                                 static_cast<std::size_t>(stats.landBinsX) +
                             static_cast<std::size_t>((px - window.x0) / kLandBinPosts)];
    }
    stats.posts += static_cast<std::int64_t>(count);
  }
  const bool whole = window.x0 == 0 && window.y0 == 0 && window.width == dem.width && window.height == dem.height;
  if (stats.voidPosts == stats.posts)
    throw BakeError(ExitCode::AllNodata, kStage, dem.displayName,
                    whole ? "every post is nodata" : "every post under the baked area is nodata");
  const std::int64_t valid = stats.posts - stats.voidPosts;
  if (static_cast<double>(stats.implausiblePosts) > checks.maxImplausibleShare * static_cast<double>(valid)) {
    char text[400];
    std::snprintf(text, sizeof text,
                  "%lld of %lld heights (%.0f %%) are outside the plausible %g .. %g m, the first %g m at (%d, %d); "
                  "not a DEM in metres? (--plausible-heights MIN,MAX)",
                  static_cast<long long>(stats.implausiblePosts), static_cast<long long>(valid),
                  100.0 * static_cast<double>(stats.implausiblePosts) / static_cast<double>(valid), checks.minPlausibleM,
                  checks.maxPlausibleM, stats.firstImplausibleM, stats.firstImplausibleX, stats.firstImplausibleY);
    throw BakeError(ExitCode::BadData, kStage, dem.displayName, text);
  }
  return stats;
}

}  // namespace clearroute::bake
