# clearroute-bake: the offline tool. bake_core holds the stages so tests can call them directly.
# libosmium (OSM PBF/XML input) is header-only; it needs zlib, bzip2 and expat.
find_package(ZLIB REQUIRED)
find_package(BZip2 REQUIRED)
find_package(EXPAT REQUIRED)

add_library(clearroute_bake_core STATIC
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
  write_file.cpp
  checksum.cpp
  progress.cpp
  inspect.cpp
  bake.cpp
)
target_include_directories(clearroute_bake_core PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(clearroute_bake_core
  PUBLIC clearroute::runtime GDAL::GDAL
  PRIVATE draco::draco meshoptimizer::meshoptimizer OpenMeshTools OpenMeshCore Eigen3::Eigen nlohmann_json::nlohmann_json
          GeographicLib::GeographicLib
          OpenImageIO::OpenImageIO TBB::tbb OpenSSL::Crypto ZLIB::ZLIB BZip2::BZip2 EXPAT::EXPAT Threads::Threads)
clearroute_set_warnings(clearroute_bake_core)

# CLI11 is heavy to parse: it lives in main.cpp only.
add_executable(clearroute-bake main.cpp)
target_link_libraries(clearroute-bake PRIVATE clearroute_bake_core CLI11::CLI11)
clearroute_set_warnings(clearroute-bake)

# The deterministic synthetic mountain region used by the demo and the large-DEM benchmark.
add_library(clearroute_synth_core STATIC synth_region.cpp)
target_include_directories(clearroute_synth_core PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(clearroute_synth_core PUBLIC GDAL::GDAL)
clearroute_set_warnings(clearroute_synth_core)

add_executable(clearroute-synth synth_main.cpp)
target_link_libraries(clearroute-synth PRIVATE clearroute_synth_core CLI11::CLI11)
clearroute_set_warnings(clearroute-synth)

# clearroute-panorama (issue 6): variational panoramic maps; needs the bake's DEM and OSM reading.
add_subdirectory(panorama)
