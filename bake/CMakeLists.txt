# clearroute-bake: the offline tool. bake_core holds the stages so tests can call them directly.
# The bake's own dependencies, found here only (a runtime-only build needs none of them): GDAL
# (rasters, vector roads), OpenImageIO (texture PNGs), TBB (tiles in parallel), OpenSSL (the bake
# id's SHA-256); libosmium (OSM PBF/XML input) is header-only and needs zlib, bzip2 and expat.
find_package(Threads REQUIRED)
find_package(GDAL CONFIG REQUIRED)
find_package(TBB CONFIG REQUIRED)
find_package(OpenSSL REQUIRED)
find_package(ZLIB REQUIRED)
find_package(BZip2 REQUIRED)
find_package(EXPAT REQUIRED)
find_package(Eigen3 3.4 CONFIG REQUIRED)
find_package(nlohmann_json 3.11 CONFIG REQUIRED)
find_package(draco CONFIG REQUIRED)
find_package(CLI11 CONFIG REQUIRED)
# meshoptimizer (libmeshoptimizer-dev): the pyramid's simplifier.
find_package(meshoptimizer CONFIG REQUIRED)
# OpenMesh (libopenmesh-dev; no version file, so no version asked): its decimater is measured
# against meshoptimizer's simplifier (docs/design/lod.md). Targets OpenMeshCore, OpenMeshTools.
find_package(OpenMesh CONFIG REQUIRED)
include(GeographicLibTarget)
# Debian's OpenImageIOConfig.cmake lists /usr/include/opencv4, which exists only with OpenCV's
# headers installed: the include path is dropped (we use no OpenCV).
find_package(OpenImageIO CONFIG REQUIRED)
get_target_property(_oiio_inc OpenImageIO::OpenImageIO INTERFACE_INCLUDE_DIRECTORIES)
list(FILTER _oiio_inc EXCLUDE REGEX "opencv4")
set_target_properties(OpenImageIO::OpenImageIO PROPERTIES INTERFACE_INCLUDE_DIRECTORIES "${_oiio_inc}")

add_library(clearroute_bake_core STATIC
  check_settings.cpp
  input_file.cpp
  open_dem.cpp
  plan_grid.cpp
  sample_dem.cpp
  fill_voids.cpp
  build_mesh.cpp
  paint_texture.cpp
  extract_terrain_landmarks.cpp
  read_roads.cpp
  build_road_network.cpp
  extract_road_landmarks.cpp
  place_roads.cpp
  encode_tile.cpp
  encode_meshopt.cpp
  gltf_appender.cpp
  simplify_mesh.cpp
  build_pyramid.cpp
  write_routing_graph.cpp
  write_tileset.cpp
  geographic_quadtree.cpp
  cut_terrain.cpp
  build_terrain_levels.cpp
  encode_quantized_mesh.cpp
  write_cesium_terrain.cpp
  write_file.cpp
  lock_output.cpp
  publish_bake.cpp
  fingerprint_tile.cpp
  keep_tiles.cpp
  checksum.cpp
  progress.cpp
  prepare_bake.cpp
  bake_blocks.cpp
  plan_shards.cpp
  finish_bake.cpp
  shard_files.cpp
  bake_shard.cpp
  merge_shards.cpp
  inspect.cpp
  library_versions.cpp
  bake.cpp
)
target_include_directories(clearroute_bake_core PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(clearroute_bake_core
  PUBLIC clearroute::runtime clearroute_cli_headers GDAL::GDAL
  PRIVATE draco::draco meshoptimizer::meshoptimizer OpenMeshTools OpenMeshCore Eigen3::Eigen nlohmann_json::nlohmann_json
          GeographicLib::GeographicLib
          OpenImageIO::OpenImageIO TBB::tbb OpenSSL::Crypto ZLIB::ZLIB BZip2::BZip2 EXPAT::EXPAT Threads::Threads)
clearroute_set_warnings(clearroute_bake_core)

# The command line (CLI11, heavy to parse) lives in main.cpp and the shared cli/ helper only.
add_executable(clearroute-bake main.cpp)
target_link_libraries(clearroute-bake PRIVATE clearroute_bake_core clearroute_cli)
clearroute_set_warnings(clearroute-bake)

# The deterministic synthetic mountain region used by the demo and the large-DEM benchmark.
add_library(clearroute_synth_core STATIC synth_region.cpp)
target_include_directories(clearroute_synth_core PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(clearroute_synth_core PUBLIC GDAL::GDAL)
clearroute_set_warnings(clearroute_synth_core)

add_executable(clearroute-synth synth_main.cpp)
target_link_libraries(clearroute-synth PRIVATE clearroute_synth_core clearroute_cli)
clearroute_set_warnings(clearroute-synth)

install(TARGETS clearroute-bake clearroute-synth RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})

# clearroute-panorama: variational panoramic maps; needs the bake's DEM and OSM reading.
add_subdirectory(panorama)
