# Every third-party dependency, found once. Debian 12 packaging traps are handled here;
# see ../shared/docs/dependencies.md (GeographicLib has no config file, OpenImageIO's config
# names a missing opencv4 include dir, draco exports its own tinygltf symbols).
find_package(Threads REQUIRED)
find_package(GDAL CONFIG REQUIRED)
find_package(Eigen3 3.4 CONFIG REQUIRED)
find_package(nlohmann_json 3.11 CONFIG REQUIRED)
find_package(draco CONFIG REQUIRED)
find_package(TBB CONFIG REQUIRED)
find_package(OpenSSL REQUIRED)
# meshoptimizer (libmeshoptimizer-dev): the pyramid's simplifier and the meshopt tile codec.
find_package(meshoptimizer CONFIG REQUIRED)
# OpenMesh (libopenmesh-dev; no version file, so no version asked): its decimater is measured
# against meshoptimizer's simplifier (docs/design/lod.md). Targets OpenMeshCore, OpenMeshTools.
find_package(OpenMesh CONFIG REQUIRED)

list(APPEND CMAKE_MODULE_PATH /usr/share/cmake/geographiclib)
find_package(GeographicLib REQUIRED)
if(NOT TARGET GeographicLib::GeographicLib)
  add_library(GeographicLib::GeographicLib INTERFACE IMPORTED)
  target_link_libraries(GeographicLib::GeographicLib INTERFACE ${GeographicLib_LIBRARIES})
  target_include_directories(GeographicLib::GeographicLib INTERFACE ${GeographicLib_INCLUDE_DIRS})
endif()

find_package(OpenImageIO CONFIG REQUIRED)
get_target_property(_oiio_inc OpenImageIO::OpenImageIO INTERFACE_INCLUDE_DIRECTORIES)
list(FILTER _oiio_inc EXCLUDE REGEX "opencv4")
set_target_properties(OpenImageIO::OpenImageIO PROPERTIES INTERFACE_INCLUDE_DIRECTORIES "${_oiio_inc}")

find_package(CLI11 CONFIG REQUIRED)  # the tools' command lines

# CGAL (header-only; exact predicates for the landmark triangulation, whose road constraints can
# cross). Its headers are slow to parse: only runtime/src/deform/cdt.cpp includes them.
find_package(CGAL CONFIG REQUIRED)

# LBFGS++ (header-only, no CMake config in Debian) for the variational panorama solver.
find_path(LBFGSPP_INCLUDE_DIR LBFGS.h REQUIRED)
if(NOT TARGET LBFGSpp)
  add_library(LBFGSpp INTERFACE)
  target_include_directories(LBFGSpp INTERFACE ${LBFGSPP_INCLUDE_DIR})
  target_link_libraries(LBFGSpp INTERFACE Eigen3::Eigen)
endif()
if(CLEARROUTE_BUILD_TESTS)
  find_package(GTest CONFIG REQUIRED)
  find_package(benchmark CONFIG REQUIRED)
endif()
