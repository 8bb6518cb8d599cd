# The runtime library. Public headers: include/clearroute/. It never depends on bake/.
add_library(clearroute_runtime
  src/format/glb.cpp
  src/format/tile_reader.cpp
  src/format/tileset_reader.cpp
  src/format/routing_graph_reader.cpp
  src/geo/geodesy.cpp
  src/nav/route.cpp
)
add_library(clearroute::runtime ALIAS clearroute_runtime)
target_include_directories(clearroute_runtime PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include
                                              PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)
target_link_libraries(clearroute_runtime
  PRIVATE draco::draco nlohmann_json::nlohmann_json GeographicLib::GeographicLib)
set_target_properties(clearroute_runtime PROPERTIES POSITION_INDEPENDENT_CODE ON)
clearroute_set_warnings(clearroute_runtime)
