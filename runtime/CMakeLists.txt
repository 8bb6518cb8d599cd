# The runtime library. Public headers: include/clearroute/. It never depends on bake/.
# libcurl for HTTP(S) tile fetching; threads for the prefetch loader; expat for GPX route files.
find_package(CURL REQUIRED)
find_package(EXPAT REQUIRED)
add_library(clearroute_runtime
  src/format/glb.cpp
  src/format/glb_write.cpp
  src/format/tile.cpp
  src/format/tileset.cpp
  src/format/routing_graph.cpp
  src/format/road_class.cpp
  src/geo/geodesy.cpp
  src/geo/projection.cpp
  src/nav/route.cpp
  src/nav/route_match.cpp
  src/nav/route_file.cpp
  src/nav/camera.cpp
  src/nav/drive.cpp
  src/stream/fetch.cpp
  src/stream/tile_cache.cpp
)
add_library(clearroute::runtime ALIAS clearroute_runtime)
target_include_directories(clearroute_runtime PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include
                                              PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)
target_link_libraries(clearroute_runtime
  PRIVATE draco::draco nlohmann_json::nlohmann_json GeographicLib::GeographicLib CURL::libcurl EXPAT::EXPAT
          Threads::Threads)
set_target_properties(clearroute_runtime PROPERTIES POSITION_INDEPENDENT_CODE ON)
clearroute_set_warnings(clearroute_runtime)


# The deterministic CPU reference renderer and the route-visibility metric (render.h, visibility.h).
add_library(clearroute_render STATIC
  src/render/render.cpp
  src/render/render_lines.cpp
  src/render/image.cpp
  src/render/visibility.cpp
  src/render/car_wedge.cpp
)
target_include_directories(clearroute_render PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include
                                             PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)
target_link_libraries(clearroute_render PUBLIC clearroute_runtime PRIVATE OpenImageIO::OpenImageIO)
set_target_properties(clearroute_render PROPERTIES POSITION_INDEPENDENT_CODE ON)
clearroute_set_warnings(clearroute_render)

# The occlusion-free deformation (Takahashi et al. 2006, Sec. 4.4 to 7): landmark selection,
# 2D arrangement over our own constrained Delaunay triangulation (cdt.cpp, exact predicates in
# predicates.cpp; no CGAL), multilevel B-spline displacement, temporal blending.
add_library(clearroute_deform STATIC
  src/deform/mba.cpp
  src/deform/predicates.cpp
  src/deform/cdt.cpp
  src/deform/arrangement_input.cpp
  src/deform/arrange_landmarks.cpp
  src/deform/select_landmarks.cpp
  src/deform/deform.cpp
  src/deform/deform_frame.cpp
  src/deform/temporal_blend.cpp
  src/deform/occlusion_free_view.cpp
  src/deform/sight_lines.cpp
)
target_include_directories(clearroute_deform PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include
                                             PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)
target_link_libraries(clearroute_deform PUBLIC clearroute_runtime)
# The exact predicates' error terms need every product rounded on its own (no fused multiply-add).
if(CMAKE_CXX_COMPILER_ID MATCHES "GNU|Clang")
  set_source_files_properties(src/deform/predicates.cpp PROPERTIES COMPILE_OPTIONS -ffp-contract=off)
endif()
set_target_properties(clearroute_deform PROPERTIES POSITION_INDEPENDENT_CODE ON)
clearroute_set_warnings(clearroute_deform)

# The deformation on the GPU: the reference GLSL ES 3.00 shaders of shaders/, embedded at build
# time (cmake/EmbedShaders.cmake writes them into a source, so the strings are the files), and the
# uniform values and field texture they take (deform_shader.h). No GL calls: any renderer can use it.
set(_shaders kDeformGlsl=deform.glsl kTerrainVert=terrain.vert kTerrainFrag=terrain.frag kLineVert=line.vert
             kLineFrag=line.frag kCarVert=car.vert kSolidFrag=solid.frag)
set(_shader_files)
set(_shader_pairs)
foreach(_pair IN LISTS _shaders)
  string(REPLACE "=" ";" _parts "${_pair}")
  list(GET _parts 0 _name)
  list(GET _parts 1 _file)
  list(APPEND _shader_files ${CMAKE_CURRENT_SOURCE_DIR}/shaders/${_file})
  list(APPEND _shader_pairs "${_name}=${CMAKE_CURRENT_SOURCE_DIR}/shaders/${_file}")
endforeach()
list(JOIN _shader_pairs "|" _shader_arg)
set(_shader_cpp ${CMAKE_CURRENT_BINARY_DIR}/generated/shader_files.cpp)
add_custom_command(OUTPUT ${_shader_cpp}
  COMMAND ${CMAKE_COMMAND} -DOUTPUT=${_shader_cpp} -DHEADER=gl/shader_files.h "-DSHADERS=${_shader_arg}"
          -P ${PROJECT_SOURCE_DIR}/cmake/EmbedShaders.cmake
  DEPENDS ${_shader_files} ${PROJECT_SOURCE_DIR}/cmake/EmbedShaders.cmake
  COMMENT "Embedding runtime/shaders/" VERBATIM)
add_library(clearroute_deform_shader STATIC src/gl/deform_shader.cpp ${_shader_cpp})
target_include_directories(clearroute_deform_shader PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include
                                                    PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)
target_link_libraries(clearroute_deform_shader PUBLIC clearroute_runtime)
set_target_properties(clearroute_deform_shader PROPERTIES POSITION_INDEPENDENT_CODE ON)
clearroute_set_warnings(clearroute_deform_shader)

# The GL renderer (gl_renderer.h): OpenGL ES 3.0 through headless EGL, the reference shaders,
# route visibility from its depth buffer through visibility.h.
if(CLEARROUTE_BUILD_GL)
  add_library(clearroute_gl STATIC src/gl/egl_context.cpp src/gl/gl_renderer.cpp)
  target_include_directories(clearroute_gl PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include
                                           PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)
  # EGL_NO_X11: EGL's native types without Xlib's headers (we never open a window).
  target_compile_definitions(clearroute_gl PRIVATE EGL_NO_X11)
  target_link_libraries(clearroute_gl PUBLIC clearroute_deform_shader clearroute_render
                                      PRIVATE PkgConfig::EGL PkgConfig::GLESV2)
  set_target_properties(clearroute_gl PROPERTIES POSITION_INDEPENDENT_CODE ON)
  clearroute_set_warnings(clearroute_gl)
endif()

add_subdirectory(tools)

# The variational panorama solver (Degener & Klein 2009; panorama.h): energies with analytic
# gradients, a coarse-to-fine control grid and L-BFGS (LBFGS++, header-only).
add_library(clearroute_panorama STATIC
  src/panorama/control_grid.cpp
  src/panorama/panorama_energy.cpp
  src/panorama/panorama.cpp
  src/panorama/terrain_grid.cpp
)
target_include_directories(clearroute_panorama PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include
                                               PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)
target_link_libraries(clearroute_panorama PUBLIC clearroute_runtime PRIVATE LBFGSpp Eigen3::Eigen)
set_target_properties(clearroute_panorama PROPERTIES POSITION_INDEPENDENT_CODE ON)
clearroute_set_warnings(clearroute_panorama)
