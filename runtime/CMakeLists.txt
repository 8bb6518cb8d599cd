# The runtime: the libraries a head unit links, one per floor of README.md's layout, each with its
# export macro (clearroute/<name>_export.h, hidden visibility by default), installed with its
# headers and exported as clearroute::<name> (the package's components). It never depends on
# bake/. Each library finds the dependencies it uses here, and nothing else is found for it.
include(GenerateExportHeader)

find_package(Threads REQUIRED)
find_package(draco CONFIG REQUIRED)
find_package(meshoptimizer CONFIG REQUIRED)  # the meshopt tile codec's decoder (tile.cpp)
find_package(nlohmann_json 3.11 CONFIG REQUIRED)
find_package(OpenSSL REQUIRED)  # libcrypto: the tiles' SHA-256 (sha256.h)
find_package(CURL REQUIRED)
find_package(EXPAT REQUIRED)
find_package(PNG REQUIRED)
find_package(Eigen3 3.4 CONFIG REQUIRED)
include(GeographicLibTarget)
# LBFGS++ (header-only, no CMake config in Debian) for the variational panorama solver.
find_path(LBFGSPP_INCLUDE_DIR LBFGS.h REQUIRED)
if(NOT TARGET LBFGSpp)
  add_library(LBFGSpp INTERFACE)
  target_include_directories(LBFGSpp INTERFACE ${LBFGSPP_INCLUDE_DIR})
  target_link_libraries(LBFGSpp INTERFACE Eigen3::Eigen)
endif()
# EGL and OpenGL ES 3 (glvnd's libEGL and libGLESv2) for the GL renderer; Mesa's EGL and DRI
# drivers (libegl-mesa0, libgl1-mesa-dri) give llvmpipe where there is no GPU.
if(CLEARROUTE_BUILD_GL)
  find_package(PkgConfig REQUIRED)
  pkg_check_modules(EGL IMPORTED_TARGET egl)
  pkg_check_modules(GLESV2 IMPORTED_TARGET glesv2)
  if(NOT EGL_FOUND OR NOT GLESV2_FOUND)
    message(FATAL_ERROR "CLEARROUTE_BUILD_GL: EGL or GLESv2 not found (Debian: libegl-dev libgles-dev, which "
                        "scripts/setup installs); or configure with -DCLEARROUTE_BUILD_GL=OFF")
  endif()
endif()

set(CLEARROUTE_GENERATED_INCLUDE ${CMAKE_CURRENT_BINARY_DIR}/include)
# clearroute/version.h from project(VERSION).
configure_file(${PROJECT_SOURCE_DIR}/cmake/version.h.in ${CLEARROUTE_GENERATED_INCLUDE}/clearroute/version.h @ONLY)
# Shared libraries change their ABI with every minor version before 1.0: libclearroute_core.so.0.1.
set(CLEARROUTE_SOVERSION ${PROJECT_VERSION_MAJOR}.${PROJECT_VERSION_MINOR})
set(CLEARROUTE_LIBRARIES)

# clearroute_add_library(NAME source...): the library clearroute_NAME (static, or shared with
# BUILD_SHARED_LIBS), alias clearroute::NAME, its export macro CLEARROUTE_<NAME>_EXPORT in
# clearroute/NAME_export.h, hidden visibility, version and SOVERSION, our warnings.
function(clearroute_add_library name)
  set(target clearroute_${name})
  add_library(${target} ${ARGN})
  add_library(clearroute::${name} ALIAS ${target})
  string(TOUPPER ${name} upper)
  generate_export_header(${target} EXPORT_MACRO_NAME CLEARROUTE_${upper}_EXPORT
                         EXPORT_FILE_NAME ${CLEARROUTE_GENERATED_INCLUDE}/clearroute/${name}_export.h
                         STATIC_DEFINE CLEARROUTE_${upper}_STATIC)
  target_include_directories(${target}
    PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include> $<BUILD_INTERFACE:${CLEARROUTE_GENERATED_INCLUDE}>
           $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>
    PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)
  set_target_properties(${target} PROPERTIES EXPORT_NAME ${name} POSITION_INDEPENDENT_CODE ON
                        CXX_VISIBILITY_PRESET hidden VISIBILITY_INLINES_HIDDEN ON
                        VERSION ${PROJECT_VERSION} SOVERSION ${CLEARROUTE_SOVERSION}
                        INSTALL_RPATH "$ORIGIN")  # installed shared libraries find each other beside them
  clearroute_set_warnings(${target})
  set(CLEARROUTE_LIBRARIES ${CLEARROUTE_LIBRARIES} ${target} PARENT_SCOPE)
endfunction()

# Floor 0, core: WGS84 / ECEF / ENU frames (GeographicLib), camera matrices and projection, the
# result and error types, the version.
clearroute_add_library(core src/geo/geodesy.cpp src/geo/projection.cpp)
target_link_libraries(clearroute_core PRIVATE GeographicLib::GeographicLib)

# Floor 1, format: the one reader and writer of our formats (tiles: Draco or meshopt; tileset.json, GLB).
clearroute_add_library(format
  src/format/glb.cpp
  src/format/glb_write.cpp
  src/format/road_class.cpp
  src/format/routing_graph.cpp
  src/format/sha256.cpp
  src/format/tile.cpp
  src/format/tile_index.cpp
  src/format/tileset.cpp
)
target_link_libraries(clearroute_format PUBLIC clearroute_core
                                        PRIVATE draco::draco meshoptimizer::meshoptimizer OpenSSL::Crypto $<BUILD_INTERFACE:nlohmann_json::nlohmann_json>)

# Floor 2, stream: fetchers (a directory, HTTP through libcurl) and the tile cache with its
# prefetch threads.
clearroute_add_library(stream src/stream/fetch.cpp src/stream/level_selection.cpp src/stream/tile_cache.cpp)
target_link_libraries(clearroute_stream PUBLIC clearroute_format PRIVATE CURL::libcurl Threads::Threads)

# Floor 2, nav: routes on the graph and from a head unit's polyline (GeoJSON, GPX through expat),
# the navigation camera, the simulated drive.
clearroute_add_library(nav
  src/nav/camera.cpp
  src/nav/drive.cpp
  src/nav/route.cpp
  src/nav/route_file.cpp
  src/nav/route_match.cpp
)
target_link_libraries(clearroute_nav PUBLIC clearroute_format
                                     PRIVATE EXPAT::EXPAT $<BUILD_INTERFACE:nlohmann_json::nlohmann_json>)

# Floor 3, deform: the occlusion-free view (Takahashi et al. 2006, Sec. 4.4 to 7): landmark
# selection, the 2D arrangement over our own constrained Delaunay triangulation (cdt.cpp, exact
# predicates in predicates.cpp; no CGAL), multilevel B-splines, the floor, the temporal blend.
clearroute_add_library(deform
  src/deform/arrange_landmarks.cpp
  src/deform/arrangement_input.cpp
  src/deform/cdt.cpp
  src/deform/deform.cpp
  src/deform/deform_frame.cpp
  src/deform/mba.cpp
  src/deform/occlusion_free_view.cpp
  src/deform/predicates.cpp
  src/deform/select_landmarks.cpp
  src/deform/sight_lines.cpp
  src/deform/temporal_blend.cpp
)
target_link_libraries(clearroute_deform PUBLIC clearroute_nav)
# The exact predicates' error terms need every product rounded on its own (no fused multiply-add).
if(CMAKE_CXX_COMPILER_ID MATCHES "GNU|Clang")
  set_source_files_properties(src/deform/predicates.cpp PROPERTIES COMPILE_OPTIONS -ffp-contract=off)
endif()

# Floor 3, panorama: the variational panorama solver (Degener & Klein 2009): energies with
# analytic gradients, a coarse-to-fine control grid and L-BFGS (LBFGS++ and Eigen, header-only).
clearroute_add_library(panorama
  src/panorama/control_grid.cpp
  src/panorama/panorama.cpp
  src/panorama/panorama_energy.cpp
  src/panorama/terrain_grid.cpp
)
target_link_libraries(clearroute_panorama PUBLIC clearroute_render PRIVATE $<BUILD_INTERFACE:LBFGSpp>)

# Floor 4, render: the deterministic CPU reference renderer, the route-visibility metric and the
# PNG codec (libpng).
clearroute_add_library(render
  src/render/car_wedge.cpp
  src/render/image.cpp
  src/render/render.cpp
  src/render/render_lines.cpp
  src/render/visibility.cpp
)
target_link_libraries(clearroute_render PUBLIC clearroute_nav PRIVATE PNG::PNG)

# Floor 4, deform_shader: the deformation on the GPU for any renderer: the reference GLSL ES 3.00
# shaders of shaders/, embedded at build time (cmake/EmbedShaders.cmake writes them into a source,
# so the strings are the files and the installed library carries them), and the uniform values and
# field texture they take (deform_shader.h). No GL calls.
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
clearroute_add_library(deform_shader src/gl/deform_shader.cpp ${_shader_cpp})
target_link_libraries(clearroute_deform_shader PUBLIC clearroute_deform clearroute_render)

# Floor 4, gl: the GL renderer (gl_renderer.h): OpenGL ES 3.0 through headless EGL, the reference
# shaders, route visibility from its depth buffer through visibility.h.
if(CLEARROUTE_BUILD_GL)
  clearroute_add_library(gl src/gl/egl_context.cpp src/gl/gl_renderer.cpp)
  # EGL_NO_X11: EGL's native types without Xlib's headers (we never open a window).
  target_compile_definitions(clearroute_gl PRIVATE EGL_NO_X11)
  target_link_libraries(clearroute_gl PUBLIC clearroute_deform_shader PRIVATE PkgConfig::EGL PkgConfig::GLESV2)
endif()

# The C API (clearroute.h): opaque handles over the stream, the route matcher and the view.
clearroute_add_library(c src/c_api/clearroute.cpp)
target_link_libraries(clearroute_c PUBLIC clearroute_core PRIVATE clearroute_stream clearroute_nav clearroute_deform)

# core, format, stream and nav together, as the bake, the tools and the tests use them (in this
# build only; not installed).
add_library(clearroute_runtime INTERFACE)
add_library(clearroute::runtime ALIAS clearroute_runtime)
target_link_libraries(clearroute_runtime INTERFACE clearroute_core clearroute_format clearroute_stream clearroute_nav)

# --- the installed package: libraries, headers, clearrouteConfig.cmake with one component per
# library (find_package(clearroute COMPONENTS deform render)), its version file ---
install(TARGETS ${CLEARROUTE_LIBRARIES} EXPORT clearrouteTargets
        ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR} LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}
        RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR} INCLUDES DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
set(_no_gl_header)
if(NOT CLEARROUTE_BUILD_GL)
  set(_no_gl_header PATTERN gl_renderer.h EXCLUDE)
endif()
install(DIRECTORY include/clearroute ${CLEARROUTE_GENERATED_INCLUDE}/clearroute
        DESTINATION ${CMAKE_INSTALL_INCLUDEDIR} FILES_MATCHING PATTERN "*.h" ${_no_gl_header})
set(_cmake_dir ${CMAKE_INSTALL_LIBDIR}/cmake/clearroute)
install(EXPORT clearrouteTargets NAMESPACE clearroute:: DESTINATION ${_cmake_dir})
include(CMakePackageConfigHelpers)
set(CLEARROUTE_SHARED ${BUILD_SHARED_LIBS})
set(CLEARROUTE_COMPONENTS)
foreach(_target IN LISTS CLEARROUTE_LIBRARIES)
  string(REPLACE "clearroute_" "" _component ${_target})
  list(APPEND CLEARROUTE_COMPONENTS ${_component})
endforeach()
configure_package_config_file(${PROJECT_SOURCE_DIR}/cmake/clearrouteConfig.cmake.in
                              ${CMAKE_CURRENT_BINARY_DIR}/clearrouteConfig.cmake INSTALL_DESTINATION ${_cmake_dir})
write_basic_package_version_file(${CMAKE_CURRENT_BINARY_DIR}/clearrouteConfigVersion.cmake
                                 COMPATIBILITY SameMinorVersion)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/clearrouteConfig.cmake ${CMAKE_CURRENT_BINARY_DIR}/clearrouteConfigVersion.cmake
              ${PROJECT_SOURCE_DIR}/cmake/GeographicLibTarget.cmake DESTINATION ${_cmake_dir})
