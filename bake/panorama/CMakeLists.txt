# clearroute-panorama (Degener & Klein 2009): features, region, solver, outputs. The core is a
# library so tests can call it; CLI11 only in panorama_main.cpp.
add_library(clearroute_panorama_core STATIC
  read_features.cpp
  rasterize_features.cpp
  extract_region.cpp
  panorama_tool.cpp
)
target_include_directories(clearroute_panorama_core PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(clearroute_panorama_core
  PUBLIC clearroute_bake_core clearroute_panorama clearroute_render clearroute::runtime GDAL::GDAL
  PRIVATE nlohmann_json::nlohmann_json ZLIB::ZLIB BZip2::BZip2 EXPAT::EXPAT Threads::Threads)
clearroute_set_warnings(clearroute_panorama_core)

add_executable(clearroute-panorama panorama_main.cpp)
target_link_libraries(clearroute-panorama PRIVATE clearroute_panorama_core clearroute_cli)
clearroute_set_warnings(clearroute-panorama)
install(TARGETS clearroute-panorama RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
