#include "open_dem.h"

#include "bake_error.h"

#include <gdal_priv.h>
#include <gdal_utils.h>
#include <ogr_spatialref.h>

#include <algorithm>
#include <atomic>
#include <cmath>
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
  std::error_code ec;
  if (!std::filesystem::exists(path, ec))
    throw BakeError(ExitCode::InputMissing, kStage, path.string(), "no such file");
  if (std::filesystem::is_directory(path, ec))
    throw BakeError(ExitCode::NotARaster, kStage, path.string(), "is a directory, not a raster");
  CPLErrorReset();
  DatasetPtr ds(GDALDataset::Open(path.c_str(), GDAL_OF_RASTER | GDAL_OF_READONLY));
  if (!ds) {
    if (std::FILE* f = std::fopen(path.c_str(), "rb")) {
      std::fclose(f);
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

DemStats scanDem(const DemSource& dem) {
  DatasetPtr ds(GDALDataset::Open(dem.openName.c_str(), GDAL_OF_RASTER | GDAL_OF_READONLY));
  if (!ds) throw BakeError(ExitCode::NotARaster, kStage, dem.displayName, lastGdalError());
  GDALRasterBand* band = ds->GetRasterBand(1);
  DemStats stats;
  stats.minM = std::numeric_limits<double>::infinity();
  stats.maxM = -std::numeric_limits<double>::infinity();
  // Strips of about 4 M values keep memory flat whatever the raster size.
  const int rows = std::max(1, std::min(dem.height, (1 << 22) / std::max(1, dem.width)));
  std::vector<double> strip(static_cast<std::size_t>(rows) * static_cast<std::size_t>(dem.width));
  for (int y = 0; y < dem.height; y += rows) {
    const int n = std::min(rows, dem.height - y);
    if (band->RasterIO(GF_Read, 0, y, dem.width, n, strip.data(), dem.width, n, GDT_Float64, 0, 0) != CE_None)
      throw BakeError(ExitCode::NotARaster, kStage, dem.displayName, "read failed: " + lastGdalError());
    const std::size_t count = static_cast<std::size_t>(n) * static_cast<std::size_t>(dem.width);
    for (std::size_t i = 0; i < count; ++i) {
      const double raw = strip[i];
      if (isVoid(dem, raw)) {
        ++stats.voidPosts;
        continue;
      }
      const double h = (raw * dem.scale + dem.offset) * dem.unitToMetre;
      stats.minM = std::min(stats.minM, h);
      stats.maxM = std::max(stats.maxM, h);
    }
    stats.posts += static_cast<std::int64_t>(count);
  }
  if (stats.voidPosts == stats.posts)
    throw BakeError(ExitCode::AllNodata, kStage, dem.displayName, "every post is nodata");
  return stats;
}

}  // namespace clearroute::bake
