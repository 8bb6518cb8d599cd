# The runtime library. Public headers: include/clearroute/. It never depends on bake/.
# Draco and meshoptimizer decode tiles; libcurl for HTTP(S) tile fetching; threads for the prefetch loader.
find_package(CURL REQUIRED)
add_library(clearroute_runtime
  src/format/glb.cpp
  src/format/glb_writer.cpp
  src/format/tile_reader.cpp
  src/format/tileset_reader.cpp
  src/format/routing_graph_reader.cpp
  src/geo/geodesy.cpp
  src/nav/route.cpp
  src/nav/camera.cpp
  src/nav/drive.cpp
  src/stream/fetch.cpp
  src/stream/tile_cache.cpp
  src/stream/level_selection.cpp
)
add_library(clearroute::runtime ALIAS clearroute_runtime)
target_include_directories(clearroute_runtime PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include
                                              PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)
target_link_libraries(clearroute_runtime
  PRIVATE draco::draco meshoptimizer::meshoptimizer nlohmann_json::nlohmann_json GeographicLib::GeographicLib CURL::libcurl Threads::Threads)
set_target_properties(clearroute_runtime PROPERTIES POSITION_INDEPENDENT_CODE ON)
clearroute_set_warnings(clearroute_runtime)


# The deterministic CPU reference renderer and the route-visibility metric (render.h, visibility.h).
add_library(clearroute_render STATIC
  src/render/rasterizer.cpp
  src/render/lines.cpp
  src/render/png_io.cpp
  src/render/route_visibility.cpp
)
target_include_directories(clearroute_render PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include
                                             PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)
target_link_libraries(clearroute_render PUBLIC clearroute_runtime PRIVATE OpenImageIO::OpenImageIO)
set_target_properties(clearroute_render PROPERTIES POSITION_INDEPENDENT_CODE ON)
clearroute_set_warnings(clearroute_render)

# The occlusion-free deformation (Takahashi et al. 2006, Sec. 4.4 to 7): landmark selection,
# 2D arrangement (CGAL only in cdt.cpp), multilevel B-spline displacement, temporal blending.
add_library(clearroute_deform STATIC
  src/deform/mba.cpp
  src/deform/cdt.cpp
  src/deform/arrange_landmarks.cpp
  src/deform/select_landmarks.cpp
  src/deform/deform_terrain.cpp
  src/deform/temporal_blend.cpp
)
target_include_directories(clearroute_deform PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include
                                             PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)
target_link_libraries(clearroute_deform PUBLIC clearroute_runtime PRIVATE CGAL::CGAL)
set_target_properties(clearroute_deform PROPERTIES POSITION_INDEPENDENT_CODE ON)
clearroute_set_warnings(clearroute_deform)

add_subdirectory(tools)

# The variational panorama solver (Degener & Klein 2009; panorama.h): energies with analytic
# gradients, a coarse-to-fine control grid and L-BFGS (LBFGS++, header-only).
add_library(clearroute_panorama STATIC
  src/panorama/control_grid.cpp
  src/panorama/energy.cpp
  src/panorama/solve.cpp
  src/panorama/terrain_grid.cpp
)
target_include_directories(clearroute_panorama PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include
                                               PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)
target_link_libraries(clearroute_panorama PUBLIC clearroute_runtime PRIVATE LBFGSpp Eigen3::Eigen)
set_target_properties(clearroute_panorama PROPERTIES POSITION_INDEPENDENT_CODE ON)
clearroute_set_warnings(clearroute_panorama)
