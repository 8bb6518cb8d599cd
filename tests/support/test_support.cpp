#include "test_support.h"

#include <gdal_priv.h>
#include <ogr_spatialref.h>

#include <fstream>
#include <iterator>
#include <stdexcept>

namespace clearroute::test {

std::filesystem::path sharedDir() { return CLEARROUTE_SHARED_DIR; }

bool inCi() {
  const char* ci = std::getenv("CI");
  return ci != nullptr && std::string(ci) == "true";
}

std::filesystem::path scratchDir(const std::string& name) {
  const std::filesystem::path dir = std::filesystem::path(CLEARROUTE_TEST_SCRATCH) / name;
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  return dir;
}

std::filesystem::path scratchDirForThisTest(const std::string& name) {
  const ::testing::TestInfo* info = ::testing::UnitTest::GetInstance()->current_test_info();
  return scratchDir(info != nullptr ? name + "_" + info->name() : name);
}

std::vector<std::uint8_t> readBytes(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

std::string readText(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

void writeRaster(const std::filesystem::path& path, int width, int height, const std::array<double, 6>& geoTransform,
                 int epsg, const std::function<double(int, int)>& heightAt, std::optional<double> nodata,
                 const char* driver) {
  GDALAllRegister();
  // ASCII grids and other CreateCopy-only formats go through an in-memory dataset.
  GDALDriver* mem = GetGDALDriverManager()->GetDriverByName("MEM");
  GDALDataset* ds = mem->Create("", width, height, 1, GDT_Float64, nullptr);
  ds->SetGeoTransform(const_cast<double*>(geoTransform.data()));
  if (epsg != 0) {
    OGRSpatialReference srs;
    srs.importFromEPSG(epsg);
    ds->SetSpatialRef(&srs);
  }
  std::vector<double> values(static_cast<std::size_t>(width) * height);
  for (int r = 0; r < height; ++r)
    for (int c = 0; c < width; ++c) values[static_cast<std::size_t>(r) * width + c] = heightAt(c, r);
  GDALRasterBand* band = ds->GetRasterBand(1);
  if (nodata) band->SetNoDataValue(*nodata);
  if (band->RasterIO(GF_Write, 0, 0, width, height, values.data(), width, height, GDT_Float64, 0, 0) != CE_None)
    throw std::runtime_error("writeRaster: RasterIO failed");
  GDALDriver* out = GetGDALDriverManager()->GetDriverByName(driver);
  GDALDataset* copy = out->CreateCopy(path.c_str(), ds, FALSE, nullptr, nullptr, nullptr);
  if (copy == nullptr) throw std::runtime_error("writeRaster: cannot write " + path.string());
  GDALClose(copy);
  GDALClose(ds);
}

bool sameTriangle(const std::uint32_t* a, const std::uint32_t* b) {
  for (int r = 0; r < 3; ++r)
    if (a[0] == b[r] && a[1] == b[(r + 1) % 3] && a[2] == b[(r + 2) % 3]) return true;
  return false;
}

}  // namespace clearroute::test
