// Shared helpers for clearroute's tests: locating ../shared data, temporary directories, and
// small analytic rasters written with GDAL.
#pragma once

#include <gtest/gtest.h>

#include <array>
#include <cstdint>
#include <cstdlib>
#include <filesystem>
#include <functional>
#include <optional>
#include <string>
#include <vector>

namespace clearroute::test {

/// ../shared beside the checkout (set by CMake).
std::filesystem::path sharedDir();

/// True when running under CI (CI=true): real-data tests must then fail, not skip, without data.
bool inCi();

/// A fresh empty directory under the build tree's test scratch space, removed and recreated.
std::filesystem::path scratchDir(const std::string& name);

/// scratchDir(name + "_" + the running gtest's name): for fixtures that several tests of one
/// binary set up, since ctest runs those tests as parallel processes.
std::filesystem::path scratchDirForThisTest(const std::string& name);

std::vector<std::uint8_t> readBytes(const std::filesystem::path& path);

/// True when triangles a and b (three indices each) are the same with the same winding: equal up
/// to a rotation of their indices (the meshopt triangle codec may rotate them).
bool sameTriangle(const std::uint32_t* a, const std::uint32_t* b);
std::string readText(const std::filesystem::path& path);

/// Writes a single-band Float64 GeoTIFF. `heightAt(col, row)` gives each pixel (row 0 north);
/// `epsg` 0 writes no CRS. geoTransform as GDAL's.
void writeRaster(const std::filesystem::path& path, int width, int height, const std::array<double, 6>& geoTransform,
                 int epsg, const std::function<double(int, int)>& heightAt, std::optional<double> nodata = {},
                 const char* driver = "GTiff");

}  // namespace clearroute::test

/// Skips the test (locally) or fails it (CI=true) when a real-data file is missing.
#define CLEARROUTE_REQUIRE_DATA(path)                                                             \
  do {                                                                                           \
    if (!std::filesystem::exists(path)) {                                                        \
      if (::clearroute::test::inCi()) FAIL() << "missing real data (CI=true): " << (path);       \
      GTEST_SKIP() << "real data not found, skipping: " << (path);                               \
    }                                                                                            \
  } while (0)
